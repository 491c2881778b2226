"""The fast engine's JSBSim loop: ``soarlab.sim.fly`` with the JSBSim backend, everything but JSBSim
compiled.

Python keeps JSBSim's ``run()`` (the wrapper turns JSBSim's C++ exceptions into Python errors); one
compiled call, ``step``, does everything between two steps as the reference does it, in its order: the
24 reads the backend makes and its density hold and ground reactions (``JSBSimGlider._housekeeping``),
on the property nodes through ``aircraft.jsbsim.native``; then ``after_run``: the field's wind at the
new position (``kernels._wind``), the backend's measurements and state (``aircraft.jsbsim.kernels``),
and at the end of a control step the guarded controller and the log (``kernels._guard_act``,
``kernels._record``), and the next step's surfaces; then the wind and surface writes. Where the node
calls cannot be compiled (``aircraft.jsbsim.native.unavailable``; ``NATIVE_NODES``) the reads, writes
and housekeeping stay Python calls around ``after_run``, a quarter slower. The arrays the kernels work
on lie in two flat buffers (``FLOAT_PARTS``, ``INT_PARTS``), so that a call passes two arrays, not
twenty.

It reproduces the reference to the bit (``tests/fast/test_jsbsim_loop.py``, both ways): the JSBSim
calls are the same, and the arithmetic is the backend's and the models' own kernels.
"""

from __future__ import annotations

import warnings
from typing import Final

import numpy as np
from numba import njit

from soarlab._numba import drop_stale_cache, entry_point
from soarlab.aircraft.jsbsim import kernels as jk
from soarlab.aircraft.jsbsim import native
from soarlab.control.cues import gradient_roll_rate_radps, wing_tips_m
from soarlab.fast import kernels as fk
from soarlab.fast.layout import (
    FLYING,
    GROUND_CONTACT,
    LOSS_OF_CONTROL,
    NON_FINITE,
    STALL,
    ZERO_SPEED,
)
from soarlab.numerics import ieee_remainder
from soarlab.units import FT_PER_M, M_PER_FT, RHO_KGPM3_PER_SLUG_FT3

drop_stale_cache(__file__)

BACKEND_COLUMNS: Final = (
    "mu_air_rad", "alpha_error_rad", "beta_error_rad", "mu_error_rad", "elevator_norm", "aileron_norm",
    "rudder_norm", "rho_kgpm3",
)  # fmt: skip
"""``JSBSimGlider.log_fields``'s keys, in order: the log columns after the fast engine's own."""

# Counters in ``Loop.ints``.
I_J, I_NJS, I_SUB, I_SUBSTEPS, I_STEPS, I_NOISE_K0, I_CHUNK, I_MODE, I_GROUND_ON, I_GRADIENT_NEW = range(10)
N_INTS = 10
# Floats in ``Loop.floats``: JSBSim's step, the origin of the local frame, the last density read; for
# the compiled housekeeping, the density to hold (NaN: none), the sea-level pressure as built and its
# scale (``JSBSimGlider._hold_density``), the height below which the ground reactions run (m); with
# ``roll_gradient`` the span between the wing tips (NaN: no gradient moment) and the last air roll rate
# taken between them, to be written (``I_GRADIENT_NEW``) before the next JSBSim step.
(F_DT, F_X0, F_Y0, F_RHO, F_RHO_TARGET, F_SEA_LEVEL_PRESSURE, F_PRESSURE_SCALE, F_CONTACT_CHECK, F_SPAN,
 F_GRADIENT) = range(10)  # fmt: skip
N_FLOATS = 10
# The node addresses ``step`` reads and writes (``jsbsim_native``): the backend's LOOP_READS and
# STATE_READS, the wind and surfaces it writes, the housekeeping's two, the gradient roll rate (without
# ``roll_gradient`` another node, never written), then the contact points' flags.
N_READS = 24
N_WIND = N_READS
N_SURFACES = N_WIND + 3
N_SEA_LEVEL_PRESSURE = N_SURFACES + 3
N_GROUND_REACTIONS = N_SEA_LEVEL_PRESSURE + 1
N_GRADIENT = N_GROUND_REACTIONS + 1
N_CONTACTS = N_GRADIENT + 1
# What ``after_run`` and ``step`` ask of the Python loop next.
GO_ON, CHUNK_DONE, FLIGHT_DONE = range(3)
_LAYOUT_STATUS = np.array([FLYING, NON_FINITE, GROUND_CONTACT, ZERO_SPEED, STALL, LOSS_OF_CONTROL])
"""The fast engine's status code of each ``jsbsim_kernels`` status code."""

FLOAT_PARTS: Final = (
    ("theta", 1), ("phi_prev", 1), ("lanes", 3), ("noise", 2), ("uniforms", 1), ("traj", 2),
    ("theta_log", 2), ("therm", 2), ("acting", 2), ("F", 2), ("q", 1), ("eff", 1), ("work", 1),
    ("extra", 2), ("floats", 1),
)  # fmt: skip
INT_PARTS: Final = (("gen", 1), ("traj_n", 1), ("theta_n", 1), ("therm_n", 1), ("ints", 1))
"""The roll-out's arrays (``engine._Batch``'s row of them, the backend's work array, the log's backend
columns ``extra``, the counters), with their dimensions, as they lie in the two flat buffers the
kernels get: one float64 and one int64 array instead of twenty arguments (a third of a call's cost).
The int buffer starts with a header, four numbers a part (offset, shape), floats first."""
_HEADER = 4 * (len(FLOAT_PARTS) + len(INT_PARTS))
(THETA, PHI_PREV, LANES, NOISE, UNIFORMS, TRAJ, THETA_LOG, THERM, ACTING, F, Q, EFF, WORK, EXTRA,
 FLOATS) = range(len(FLOAT_PARTS))  # fmt: skip
GEN, TRAJ_N, THETA_N, THERM_N, INTS = range(len(FLOAT_PARTS), len(FLOAT_PARTS) + len(INT_PARTS))


@njit(cache=True, inline="always")
def _v1(buf, ib, part: int):
    return fk.borrowed_block(buf, ib[4 * part], (ib[4 * part + 1],))


@njit(cache=True, inline="always")
def _v2(buf, ib, part: int):
    return fk.borrowed_block(buf, ib[4 * part], (ib[4 * part + 1], ib[4 * part + 2]))


@njit(cache=True, inline="always")
def _v3(buf, ib, part: int):
    return fk.borrowed_block(buf, ib[4 * part], (ib[4 * part + 1], ib[4 * part + 2], ib[4 * part + 3]))


@njit(cache=True, inline="always")
def _record(params, st, fb, ib, force: bool) -> None:
    """``kernels._record`` and, for a new trajectory row, its backend columns (``log_fields``)."""
    p, s = params[0], st[0]
    traj_n = _v1(ib, ib, TRAJ_N)
    before = traj_n[0]
    fk._record(
        p, s, _v1(fb, ib, THETA), force, _v2(fb, ib, TRAJ), traj_n, _v2(fb, ib, THETA_LOG),
        _v1(ib, ib, THETA_N), _v2(fb, ib, THERM), _v1(ib, ib, THERM_N),
    )  # fmt: skip
    if traj_n[0] > before:
        w, row = _v1(fb, ib, WORK), _v2(fb, ib, EXTRA)[before]
        mu = w[jk.AIR + 2]
        row[0] = mu
        row[1] = w[jk.COMMAND] - w[jk.AIR]
        row[2] = w[jk.COMMAND + 1] - w[jk.AIR + 1]
        row[3] = ieee_remainder(w[jk.COMMAND + 2] - mu, jk._TWO_PI)
        row[4] = w[jk.SURFACES]
        row[5] = w[jk.SURFACES + 1]
        row[6] = w[jk.SURFACES + 2]
        row[7] = _v1(fb, ib, FLOATS)[F_RHO] * RHO_KGPM3_PER_SLUG_FT3


@njit(cache=True, inline="always")
def _next_surfaces(st, fb, ib, mode: int) -> tuple[float, float, float]:
    s = st[0]
    return jk.loop_surfaces(
        _v1(fb, ib, WORK), mode, s.cmd_alpha_rad, s.cmd_beta_rad, s.cmd_mu_rad, s.alpha_rad, s.beta_rad,
        s.mu_rad,
    )  # fmt: skip


@njit(cache=True, inline="always")
def _end(params, st, fb, ib, logged: bool) -> int:
    """``sim.fly``'s end (its ``finally``): the final forced record, unless this step's state is
    already the log's last row (``logged``)."""
    st[0].done = 1
    if not logged:
        _record(params, st, fb, ib, True)
    return FLIGHT_DONE


@njit(cache=True, inline="always")
def _take_state(s, t, x, y, z, values, wn, we, wu, status, alpha_air, beta_air) -> None:
    s.t_s = t
    s.x_m = x
    s.y_m = y
    s.z_m = z
    s.V_mps, s.gamma_rad, s.chi_rad, s.alpha_rad, s.beta_rad, s.mu_rad = values[:6]
    s.zdot_mps, s.gammadot_radps, s.energy_height_m, s.energy_rate_mps, s.airspeed_mps = values[6:]
    s.wind_north_mps = wn
    s.wind_east_mps = we
    s.wind_up_mps = wu
    s.alpha_air_rad = alpha_air
    s.beta_air_rad = beta_air
    s.status = _LAYOUT_STATUS[status]


@njit(cache=True, inline="always")
def _feed_gradient(p, s, fb, ib, floats, span: float, t: float) -> bool:
    """``JSBSimGlider._feed_gradient``: the air roll rate of the wing tips' updraft difference at the
    roll-out's state (``cues.wing_tips_m``, ``kernels._wind``, ``cues.gradient_roll_rate_radps``) into
    ``floats[F_GRADIENT]``; whether the field failed (as the reference's wind query raising)."""
    xr, yr, zr, xl, yl, zl = wing_tips_m(
        s.x_m, s.y_m, s.z_m, s.chi_rad, s.gamma_rad, s.beta_rad, s.mu_rad, span
    )  # fmt: skip
    lanes, gen, noise, k0, acting = (
        _v3(fb, ib, LANES), _v1(ib, ib, GEN), _v2(fb, ib, NOISE), _v1(ib, ib, INTS)[I_NOISE_K0],
        _v2(fb, ib, ACTING),
    )  # fmt: skip
    right = fk._wind(p, s, lanes, gen, noise, k0, xr, yr, zr, t, acting)[2]
    left = fk._wind(p, s, lanes, gen, noise, k0, xl, yl, zl, t, acting)[2]
    floats[F_GRADIENT] = gradient_roll_rate_radps(right, left, span)
    return s.error != 0


@njit(cache=True, error_model="numpy")
def begin(params, st, fb, ib, t, x, y, z, values, wn, we, wu, status, alpha_air, beta_air):
    """After ``JSBSimGlider.reset``: its state into the roll-out, the guarded learner's reset and the
    first log row; ``(elevator, aileron, rudder)`` for the first JSBSim step and whether to go on."""
    p, s, ints = params[0], st[0], _v1(ib, ib, INTS)
    _take_state(s, t, x, y, z, values, wn, we, wu, status, alpha_air, beta_air)
    s.started = 1
    s.step = 0
    fk._guard_reset(
        p, s, _v1(fb, ib, THETA), _v1(fb, ib, PHI_PREV), _v2(fb, ib, F), _v1(fb, ib, Q), _v1(fb, ib, EFF),
        _v1(fb, ib, UNIFORMS), _v3(fb, ib, LANES), _v1(ib, ib, GEN), _v2(fb, ib, NOISE), ints[I_NOISE_K0],
        _v2(fb, ib, ACTING),
    )  # fmt: skip
    _record(params, st, fb, ib, True)
    if s.error or p.n_steps == 0 or s.status != FLYING:  # a start already ended: no step is flown
        s.done = 1
        return 0.0, 0.0, 0.0, FLIGHT_DONE
    s.step = 1
    ints[I_J] = 0
    ints[I_SUB] = 0
    elevator, aileron, rudder = _next_surfaces(st, fb, ib, ints[I_MODE])
    return elevator, aileron, rudder, GO_ON


@njit(cache=True, error_model="numpy")
def after_run(
    params, st, fb, ib, touching, north, east, agl, alpha, beta, phi, theta, alphadot, betadot, phidot,
    vt, rho, vn, ve, vd, u, v, w, udot, vdot, wdot, p_rate, q_rate, r_rate,
):  # fmt: skip
    """After one JSBSim step (JSBSim's reads, feet and radians): the rest of the reference's step.
    Returns the wind to inject (ft/s north, east, down), the next surfaces (elevator, aileron, rudder)
    and what to do next, as one flat tuple (three nested ones cost a tenth of a microsecond more)."""
    p, s, ints, floats, work = params[0], st[0], _v1(ib, ib, INTS), _v1(fb, ib, FLOATS), _v1(fb, ib, WORK)
    floats[F_RHO] = rho
    ints[I_STEPS] += 1
    ints[I_J] += 1
    t = ints[I_STEPS] * floats[F_DT]
    z = agl * M_PER_FT
    x, y = floats[F_X0] + north * M_PER_FT, floats[F_Y0] + east * M_PER_FT
    wn, we, wu = fk._wind(
        p, s, _v3(fb, ib, LANES), _v1(ib, ib, GEN), _v2(fb, ib, NOISE), ints[I_NOISE_K0], x, y, z, t,
        _v2(fb, ib, ACTING),
    )  # fmt: skip
    n_ft, e_ft, d_ft = wn * FT_PER_M, we * FT_PER_M, -wu * FT_PER_M
    if s.error:  # the state stays the last one, as when the reference's wind query raises
        return n_ft, e_ft, d_ft, 0.0, 0.0, 0.0, _end(params, st, fb, ib, False)
    if ints[I_J] < ints[I_NJS]:
        status = jk._sense(work, touching, alpha, beta, phi, theta, alphadot, betadot, phidot, vt, z)
        if status == jk.FLYING:
            elevator, aileron, rudder = _next_surfaces(st, fb, ib, jk.KEEP)
            return n_ft, e_ft, d_ft, elevator, aileron, rudder, GO_ON
    code, values, alpha_air, beta_air = jk.read_out(
        work, touching, alpha, beta, phi, theta, alphadot, betadot, phidot, vt, z,
        vn, ve, vd, u, v, w, udot, vdot, wdot, p_rate, q_rate, r_rate, wn, we, wu,
    )  # fmt: skip
    _take_state(s, t, x, y, z, values, wn, we, wu, code, alpha_air, beta_air)
    if code != jk.FLYING:
        return n_ft, e_ft, d_ft, 0.0, 0.0, 0.0, _end(params, st, fb, ib, False)
    span = floats[F_SPAN]
    if span == span:  # roll_gradient: JSBSimGlider._feed_gradient at the state just read
        if _feed_gradient(p, s, fb, ib, floats, span, t):
            return n_ft, e_ft, d_ft, 0.0, 0.0, 0.0, _end(params, st, fb, ib, False)
        ints[I_GRADIENT_NEW] = 1
    ints[I_J] = 0
    ints[I_SUB] += 1
    if ints[I_SUB] < ints[I_SUBSTEPS]:
        elevator, aileron, rudder = _next_surfaces(st, fb, ib, ints[I_MODE])
        return n_ft, e_ft, d_ft, elevator, aileron, rudder, GO_ON
    ints[I_SUB] = 0
    fk._guard_act(
        p, s, _v1(fb, ib, THETA), _v1(fb, ib, PHI_PREV), _v2(fb, ib, F), _v1(fb, ib, Q), _v1(fb, ib, EFF),
        _v1(fb, ib, UNIFORMS), _v3(fb, ib, LANES), _v1(ib, ib, GEN), _v2(fb, ib, NOISE), ints[I_NOISE_K0],
        _v2(fb, ib, ACTING),
    )  # fmt: skip
    if s.error:  # the controller failed (non-finite Q-values, say): sim.fly's finally logs the state
        return n_ft, e_ft, d_ft, 0.0, 0.0, 0.0, _end(params, st, fb, ib, False)
    _record(params, st, fb, ib, False)
    if s.step >= p.n_steps:
        return n_ft, e_ft, d_ft, 0.0, 0.0, 0.0, _end(params, st, fb, ib, s.step % p.log_every == 0)
    s.step += 1
    ints[I_J] = 0
    elevator, aileron, rudder = _next_surfaces(st, fb, ib, ints[I_MODE])
    ints[I_CHUNK] -= 1
    return n_ft, e_ft, d_ft, elevator, aileron, rudder, CHUNK_DONE if ints[I_CHUNK] <= 0 else GO_ON


@njit(cache=True, inline="always")
def _housekeeping(nodes, floats, ints, agl: float, rho: float) -> bool:
    """``JSBSimGlider._housekeeping`` (with ``_hold_density`` and ``_switch_ground_reactions``) on the
    nodes: whether a contact point touches."""
    target = floats[F_RHO_TARGET]
    if target == target and abs(rho - target) > 1e-6 * target:  # NaN: no density to hold
        if rho > 0.0:
            floats[F_PRESSURE_SCALE] *= target / rho
            native.put(nodes[N_SEA_LEVEL_PRESSURE], floats[F_SEA_LEVEL_PRESSURE] * floats[F_PRESSURE_SCALE])
    low = agl * M_PER_FT < floats[F_CONTACT_CHECK]
    if low != (ints[I_GROUND_ON] != 0):
        native.put(nodes[N_GROUND_REACTIONS], 1.0 if low else 0.0)
        ints[I_GROUND_ON] = low
    if low:
        for k in range(N_CONTACTS, nodes.size):
            if native.get(nodes[k]) > 0.5:
                return True
    return False


@njit(cache=True, error_model="numpy")
def step(params, st, fb, ib, nodes) -> int:
    """The Python loop's work after a JSBSim step, on the nodes (``jsbsim_native``): the 24 reads, the
    housekeeping, ``after_run`` and, unless the flight is over, the 6 writes for the next step."""
    g = native.get
    north, east, agl, alpha = g(nodes[0]), g(nodes[1]), g(nodes[2]), g(nodes[3])
    beta, phi, theta, alphadot = g(nodes[4]), g(nodes[5]), g(nodes[6]), g(nodes[7])
    betadot, phidot, vt, rho = g(nodes[8]), g(nodes[9]), g(nodes[10]), g(nodes[11])
    vn, ve, vd, u, v, w = g(nodes[12]), g(nodes[13]), g(nodes[14]), g(nodes[15]), g(nodes[16]), g(nodes[17])
    udot, vdot, wdot = g(nodes[18]), g(nodes[19]), g(nodes[20])
    p_rate, q_rate, r_rate = g(nodes[21]), g(nodes[22]), g(nodes[23])
    touching = _housekeeping(nodes, _v1(fb, ib, FLOATS), _v1(ib, ib, INTS), agl, rho)
    wn_ft, we_ft, wd_ft, elevator, aileron, rudder, go = after_run(
        params, st, fb, ib, touching, north, east, agl, alpha, beta, phi, theta, alphadot, betadot,
        phidot, vt, rho, vn, ve, vd, u, v, w, udot, vdot, wdot, p_rate, q_rate, r_rate,
    )  # fmt: skip
    if go != FLIGHT_DONE:
        ints = _v1(ib, ib, INTS)
        if ints[I_GRADIENT_NEW]:
            native.put(nodes[N_GRADIENT], _v1(fb, ib, FLOATS)[F_GRADIENT])
            ints[I_GRADIENT_NEW] = 0
        native.put(nodes[N_WIND], wn_ft)
        native.put(nodes[N_WIND + 1], we_ft)
        native.put(nodes[N_WIND + 2], wd_ft)
        native.put(nodes[N_SURFACES], elevator)
        native.put(nodes[N_SURFACES + 1], aileron)
        native.put(nodes[N_SURFACES + 2], rudder)
    return go


# ---------------------------------------------------------------------------------------------------
# The Python side: JSBSim's calls, the backend's housekeeping, and the chunks' feed and drain.


def _flatten(arrays: dict[str, np.ndarray], parts, dtype, header: int) -> tuple[np.ndarray, dict, list]:
    """One buffer holding ``arrays`` in ``parts`` order (after ``header`` slots), the views into it that
    replace them, and their header entries (offset, shape)."""
    sizes = [arrays[name].size for name, _ in parts]
    buffer = np.zeros(header + sum(sizes), dtype=dtype)
    views, entries, offset = {}, [], header
    for (name, ndim), size in zip(parts, sizes, strict=True):
        source = arrays[name]
        if source.ndim != ndim:
            raise ValueError(f"jsbsim_loop: {name} has {source.ndim} dimensions, expected {ndim}")
        view = buffer[offset : offset + size].reshape(source.shape)
        view[...] = source
        views[name] = view
        entries.append((offset, *source.shape, *(0,) * (3 - ndim)))
        offset += size
    return buffer, views, entries


def fly(rollout, batch, on_progress=None) -> None:
    """Fly ``rollout`` (an ``engine._Rollout`` of a JSBSim scenario) to its end on ``batch`` (its
    one-roll-out ``engine._Batch``, whose arrays it moves into the kernels' buffers), its log going to
    ``rollout.take_log`` chunk by chunk, and the simulated time reached to ``on_progress`` (if given)
    after each."""
    from soarlab.aircraft.jsbsim.glider import CONTACT_CHECK_M

    aircraft = rollout.flight.aircraft
    timing = rollout.scenario.timing
    state = aircraft.reset(rollout.flight.initial)
    handles = aircraft.loop_handles()
    ints = np.zeros(N_INTS, dtype=np.int64)
    ints[I_NJS] = handles.substeps(timing.control_dt_s / timing.physics_substeps)
    ints[I_SUBSTEPS] = timing.physics_substeps
    ints[I_MODE] = jk.SHIFT if handles.inertial else jk.SET
    floats = np.zeros(N_FLOATS)
    floats[F_DT] = aircraft.dt_s
    floats[F_X0], floats[F_Y0] = handles.origin_m
    floats[F_RHO] = handles.rho_slugft3
    floats[F_RHO_TARGET] = np.nan if handles.rho_target_slugft3 is None else handles.rho_target_slugft3
    floats[F_SEA_LEVEL_PRESSURE] = handles.sea_level_pressure_psf
    floats[F_PRESSURE_SCALE] = handles.pressure_scale
    floats[F_CONTACT_CHECK] = CONTACT_CHECK_M
    floats[F_SPAN] = np.nan if handles.gradient is None else handles.gradient[1]
    ints[I_GROUND_ON] = handles.ground_reactions_on
    rows = {name: getattr(batch, name)[0] for name in ("theta", "phi_prev", "lanes", "noise", "uniforms")}
    rows |= {name: getattr(batch, name)[0] for name in ("traj", "theta_log", "therm", "acting", "F", "q")}
    rows |= {"eff": batch.eff[0], "work": handles.work, "floats": floats, "gen": batch.gen[0], "ints": ints}
    rows["extra"] = np.zeros((batch.traj.shape[1], len(BACKEND_COLUMNS)))
    rows |= {name: getattr(batch, name) for name in ("traj_n", "theta_n", "therm_n")}
    fb, views, float_entries = _flatten(rows, FLOAT_PARTS, np.float64, 0)
    ib, int_views, int_entries = _flatten(rows, INT_PARTS, np.int64, _HEADER)
    views |= int_views
    ib[:_HEADER] = np.ravel(float_entries + int_entries)
    # From here on the batch's, the backend's and this loop's arrays are the views into the buffers.
    for name in ("theta", "phi_prev", "lanes", "noise", "uniforms", "traj", "theta_log", "therm", "acting"):
        setattr(batch, name, views[name][np.newaxis])
    for name in ("F", "q", "eff", "gen"):
        setattr(batch, name, views[name][np.newaxis])
    for name in ("traj_n", "theta_n", "therm_n"):
        setattr(batch, name, views[name])
    handles.share_work(views["work"])
    ints, floats, extra = views["ints"], views["floats"], views["extra"]
    params, st = batch.params, batch.st

    def feed() -> None:
        batch.feed()
        ints[I_NOISE_K0] = batch.noise_k0[0]
        ints[I_CHUNK] = batch.chunk_steps

    def drain() -> None:
        n = int(batch.traj_n[0])
        rollout.consumed(int(st[0]["u_next"]))
        rollout.take_log(
            np.hstack([batch.traj[0, :n, : rollout.width], extra[:n]]),
            batch.theta_log[0, : batch.theta_n[0]],
            batch.therm[0, : batch.therm_n[0]],
        )
        if on_progress is not None:
            on_progress(float(st[0]["t_s"]))

    feed()
    values = tuple(state[4:15])  # V_mps .. airspeed_mps, in AircraftState's order
    wn, we, wu = state.wind_north_mps, state.wind_east_mps, state.wind_up_mps
    *surfaces, go = begin(
        params, st, fb, ib, state.t_s, state.x_m, state.y_m, state.z_m, values, wn, we, wu,
        jk.STATUS_NAMES.index(state.status.name), state.alpha_air_rad, state.beta_air_rad,
    )  # fmt: skip
    wind = (wn * FT_PER_M, we * FT_PER_M, -wu * FT_PER_M)  # as reset injected it
    nodes, why = _nodes(aircraft) if NATIVE_NODES else (None, None)
    if why is not None:
        warnings.warn(f"soarlab: JSBSim's nodes through Python calls, a quarter slower: {why}", stacklevel=2)
    if nodes is None:
        _python_loop(aircraft, params, st, fb, ib, go, wind, surfaces, drain, feed, ints, floats)
        kept = (None, None)  # the backend's own housekeeping ran
    else:
        _native_loop(aircraft, params, st, fb, ib, nodes, go, wind, surfaces, drain, feed)
        kept = (float(floats[F_PRESSURE_SCALE]), bool(ints[I_GROUND_ON]))  # the backend's goes on from here
    drain()
    handles.finish(*kept)  # its own step() would not know where this loop left JSBSim: reset() first


NATIVE_NODES = True
"""Whether ``fly`` reads and writes JSBSim's nodes from compiled code where ``jsbsim_native`` can (False:
through the Python wrapper, as the backend does; the tests fly both and find the same bits)."""


def _nodes(aircraft) -> tuple[np.ndarray | None, str | None]:
    """The addresses ``step`` uses (``N_*``), or why there are none."""
    handles = aircraft.loop_handles()
    reads = [getter.__self__ for getter in (*handles.loop_getters, *handles.state_getters)]
    writes = [setter.__self__ for setter in (*handles.set_wind, *handles.set_surfaces)]
    housekeeping = [handles.nodes["sea_level_pressure"], handles.nodes["ground_reactions"]]
    gradient = housekeeping[0] if handles.gradient is None else handles.gradient[0]
    contacts = [getter.__self__ for getter in handles.contacts]
    return native.addresses([*reads, *writes, *housekeeping, gradient, *contacts])


def inject_first(aircraft, wind, surfaces) -> None:
    """The first JSBSim step's wind (ft/s north, east, down) and surfaces, through the wrapper: the
    compiled step writes those of every later one."""
    node = aircraft.loop_handles().nodes
    for name, value in zip(("wind_north", "wind_east", "wind_down"), wind, strict=True):
        node[name].set_double_value(value)
    for name, value in zip(("elevator", "aileron", "rudder"), surfaces, strict=True):
        node[name].set_double_value(value)


def _native_loop(aircraft, params, st, fb, ib, nodes, go, wind, surfaces, drain, feed) -> None:
    """JSBSim's steps from Python, everything between them one compiled ``step`` call."""
    from soarlab.errors import BackendError

    inject_first(aircraft, wind, surfaces)
    run = aircraft.fdm.run
    compiled_step = entry_point(step, params, st, fb, ib, nodes)
    while go != FLIGHT_DONE:
        if not run():
            raise BackendError("jsbsim: FGFDMExec.run() reported the simulation terminated")
        go = compiled_step(params, st, fb, ib, nodes)
        if go == CHUNK_DONE:
            drain()
            feed()
            go = GO_ON


def _python_loop(aircraft, params, st, fb, ib, go, wind, surfaces, drain, feed, ints, floats) -> None:
    """JSBSim's steps, reads and writes from Python, the rest one compiled ``after_run`` call (``ints``
    and ``floats``: the views of the counters and floats in the buffers)."""
    from soarlab.errors import BackendError

    handles = aircraft.loop_handles()
    set_north, set_east, set_down = handles.set_wind
    set_elevator, set_aileron, set_rudder = handles.set_surfaces
    run = aircraft.fdm.run
    after = entry_point(after_run, params, st, fb, ib, False, *(0.0,) * 24)
    # The 24 getters as locals: a tuple index per call is 4 % of a step here.
    g0, g1, g2, g3, g4, g5, g6, g7, g8, g9, g10, g11 = handles.loop_getters
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9, h10, h11 = handles.state_getters
    housekeeping = handles.housekeeping
    set_gradient = None if handles.gradient is None else handles.gradient[0].set_double_value
    wn_ft, we_ft, wd_ft = wind
    elevator, aileron, rudder = surfaces
    while go != FLIGHT_DONE:
        set_north(wn_ft)
        set_east(we_ft)
        set_down(wd_ft)
        set_elevator(elevator)
        set_aileron(aileron)
        set_rudder(rudder)
        if not run():
            raise BackendError("jsbsim: FGFDMExec.run() reported the simulation terminated")
        north, east, agl, alpha, beta, phi, theta = g0(), g1(), g2(), g3(), g4(), g5(), g6()
        alphadot, betadot, phidot, vt, rho = g7(), g8(), g9(), g10(), g11()
        vn, ve, vd, u, v, w = h0(), h1(), h2(), h3(), h4(), h5()
        udot, vdot, wdot, p, q, r = h6(), h7(), h8(), h9(), h10(), h11()
        _, touching = housekeeping(agl, rho)  # the backend's density hold and ground reactions
        wn_ft, we_ft, wd_ft, elevator, aileron, rudder, go = after(
            params, st, fb, ib, touching, north, east, agl, alpha,
            beta, phi, theta, alphadot, betadot, phidot, vt, rho, vn, ve, vd, u, v, w, udot, vdot, wdot,
            p, q, r,
        )  # fmt: skip
        if ints[I_GRADIENT_NEW]:
            set_gradient(floats[F_GRADIENT])
            ints[I_GRADIENT_NEW] = 0
        if go == CHUNK_DONE:
            drain()
            feed()
            go = GO_ON
