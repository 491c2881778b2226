"""The compiled engine's loop: K roll-outs of field, point mass, Q-learner and arena guard in lockstep.

The formulas are not here: each is a kernel of its model's module, called here and by the readable
objects alike, so both paths give the same bits by construction:

- the field: ``lanes.refresh_lanes`` and ``lanes.life_all`` over the thermals as *lanes* (below), then
  the thermal model's blend, ``registry.vertical_lanes`` (MODELS.md §1-2; ``atmosphere/``);
- the point mass: ``point_mass.rates``, ``point_mass.trig``, ``point_mass.isa_density_kgpm3``,
  ``point_mass.flight_status_code`` (MODELS.md §3), stepped by ``integrators.stage_state`` and
  ``integrators.rk4_state``;
- the learner: ``features.observe_features``, ``features.q_values``, ``features.td_error``,
  ``features.td_step`` (``trace_step`` for Q(lambda)), ``features.first_max``,
  ``features.greedy_action`` (MODELS.md §4).

What is here is the engine's state keeping: the roll-out's record (``layout.ROLLOUT``), the lanes, the
learner's and the guard's bookkeeping, the log rows, and ``_advance``, the control loop (physics
substeps, then the controller, then the log) for one roll-out.

Thermals come as *lanes*: one per scripted thermal, one per random slot, each a list of generations
(``atmosphere.lanes.LANE_COLUMNS``) with a pointer to the current one. Times only grow within a
flight, so the pointers only move forward. Noise comes as the rows of the field's own noise blocks
that the current chunk of steps can reach; exploration uniforms as the next values of the learner's
own Generator.
Division by zero gives IEEE infinities (numpy's error model); the flight-end checks catch them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from soarlab._numba import drop_stale_cache
from soarlab.aircraft.integrators import rk4_state, stage_state
from soarlab.aircraft.kinematics import energy_height_m, wrap_angle_rad
from soarlab.aircraft.point_mass import (
    MIN_SPEED_MPS,
    flight_status_code,
    isa_density_kgpm3,
    rates,
    trig,
)
from soarlab.atmosphere.field import _INTERVAL_EPS
from soarlab.atmosphere.lanes import (
    HALF_LIFE,
    RATE,
    T_BIRTH,
    T_DEATH,
    TMID,
    VX,
    VY,
    WSTAR,
    XA,
    YA,
    ZI,
    D,
    life_all,
    refresh_lanes,
)
from soarlab.atmosphere.lifecycle import point_life
from soarlab.atmosphere.registry import vertical_lanes
from soarlab.control.alpha import alpha_command
from soarlab.control.arena import steer_to_centre
from soarlab.control.baselines import climb_rule_bank, climb_rule_smooth
from soarlab.control.cue_sarsa import bank_level_of, bank_toward, cue_state, sarsa_update
from soarlab.control.cues import updraft_acceleration_mps2, wing_tips_m
from soarlab.control.ekf_thermal import M_MODE, M_NETTO, M_RESYNC, M_X, ekf_thermal_act
from soarlab.control.features import (
    clip,
    effective_increments,
    first_max,
    greedy_action,
    norm,
    observe_features,
    q_values,
    td_error,
    td_step,
    tie_count,
    trace_step,
)
from soarlab.control.oracle import (
    N_BANK,
    N_CIRCLING,
    N_CLIMB,
    N_RADIUS,
    oracle_act,
    oracle_due,
)
from soarlab.control.oracle import N_RESYNC as O_RESYNC
from soarlab.control.oracle import T_BIRTH as O_BIRTH
from soarlab.control.oracle import T_C as O_C
from soarlab.control.oracle import T_DEATH as O_DEATH
from soarlab.control.oracle import T_VX as O_VX
from soarlab.control.oracle import T_VY as O_VY
from soarlab.control.oracle import T_WSTAR as O_WSTAR
from soarlab.control.oracle import T_X as O_X
from soarlab.control.oracle import T_Y as O_Y
from soarlab.control.oracle import T_ZI as O_ZI
from soarlab.fast.layout import (
    CLIMB_RULE,
    CUE_SARSA,
    EKF_THERMAL,
    ERR_COMMAND,
    ERR_INITIAL,
    ERR_NOISE,
    ERR_Q_NONFINITE,
    ERR_UNIFORMS,
    FIXED_BANK,
    FLYING,
    N_FEATURES,
    NON_FINITE,
    ORACLE,
    QLAMBDA,
    QLEARNING,
    ZERO_SPEED,
)
from soarlab.numerics import distance_m
from soarlab.units import G_MPS2

drop_stale_cache(__file__)

_NAN = math.nan

# ---------------------------------------------------------------------------------------------------
# Arrays without reference counts.


@intrinsic
def _borrowed(typingctx, array):
    """A view of ``array`` without its reference count (no meminfo), as ``numba.carray`` makes.

    Numba increments and decrements the count of every array a compiled function receives, with atomic
    instructions; in the stage loop that is dozens per step, and K roll-outs sliced from one batch array
    share one count, so parallel threads fight over one cache line. The batch arrays outlive every
    kernel call (the driver holds them), so the kernels can borrow them.
    """
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, args):
        source = context.make_array(signature.args[0])(context, builder, value=args[0])
        view = context.make_array(signature.return_type)(context, builder)
        context.populate_array(
            view, data=source.data, shape=source.shape, strides=source.strides, itemsize=source.itemsize,
            meminfo=None,
        )  # fmt: skip
        return view._getvalue()

    return array(array), codegen


@intrinsic
def borrowed_block(typingctx, buf, offset, shape):
    """``buf[offset : offset + prod(shape)].reshape(shape)`` of a contiguous 1-D ``buf``, as a view
    without a reference count (as ``_borrowed``) and without numba's reshape, which calls a C helper: a
    roll-out's arrays laid end to end in one buffer (``fast.jsbsim_loop``), taken apart at every step.
    The caller vouches that the block lies within ``buf`` and that ``buf`` outlives the view."""
    if not (isinstance(buf, types.Array) and buf.ndim == 1 and buf.layout == "C"):
        return None
    if not (isinstance(offset, types.Integer) and isinstance(shape, types.UniTuple)):
        return None
    if not isinstance(shape.dtype, types.Integer):
        return None
    block = types.Array(buf.dtype, shape.count, "C")

    def codegen(context, builder, signature, args):
        source = context.make_array(signature.args[0])(context, builder, value=args[0])
        start = context.cast(builder, args[1], signature.args[1], types.intp)
        sizes = [
            context.cast(builder, size, shape.dtype, types.intp)
            for size in cgutils.unpack_tuple(builder, args[2], shape.count)
        ]
        itemsize = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(buf.dtype)))
        strides, stride = [], itemsize
        for size in reversed(sizes):
            strides.insert(0, stride)
            stride = builder.mul(stride, size)
        view = context.make_array(block)(context, builder)
        context.populate_array(
            view, data=builder.gep(source.data, [start]), shape=sizes, strides=strides, itemsize=itemsize,
            meminfo=None,
        )  # fmt: skip
        return view._getvalue()

    return block(buf, offset, shape), codegen


# ---------------------------------------------------------------------------------------------------
# The thermal field (MODELS.md §1-2).


@njit(cache=True, error_model="numpy", inline="always")
def _vertical_mps(
    p, lanes: np.ndarray, gen: np.ndarray, s, x: float, y: float, z: float, t: float, acting: np.ndarray
) -> tuple[bool, float]:
    """``ThermalField._point_vertical`` over the thermals present at ``t``: ``(any present, w)``.

    The lanes' state is refreshed only when it can change: their generations at a birth or death
    (``lanes.refresh_lanes``), their life coefficients and centres when the instant changes
    (``lanes.life_all``; an RK4 step's stages come two at an instant). Then the model's blend,
    ``registry.vertical_lanes``, as the readable field calls it.
    """
    if t >= s.field_next_t_s:
        next_t, present = refresh_lanes(lanes, gen, t, acting)
        s.field_next_t_s = next_t
        s.field_present = 1 if present else 0
        s.field_t_s = _NAN  # the life coefficients are due again
    if t != s.field_t_s:
        life_all(lanes, gen, t, acting)
        s.field_t_s = t
    w = vertical_lanes(p.thermal_model, acting, lanes.shape[0], x, y, z, p.area_m2, p.thermal_options)
    return s.field_present != 0, w


@njit(cache=True, error_model="numpy", inline="always")
def _wind(p, s, lanes, gen, noise, noise_k0, x, y, z, t, acting) -> tuple[float, float, float]:
    """``ThermalField.wind_at`` at one point: ``(ambient + noise)`` then ``+ vertical`` on 'up'."""
    wn = p.ambient_north_mps
    we = p.ambient_east_mps
    wu = p.ambient_up_mps
    if p.has_noise:
        row = math.floor(t * p.inv_noise_dt + _INTERVAL_EPS) - noise_k0
        if row < 0 or row >= noise.shape[0]:
            s.error = ERR_NOISE
            return _NAN, _NAN, _NAN
        wn = wn + noise[row, 0]
        we = we + noise[row, 1]
        wu = wu + noise[row, 2]
    present, w = _vertical_mps(p, lanes, gen, s, x, y, z, t, acting)
    if present:
        wu += w
    return wn, we, wu


# ---------------------------------------------------------------------------------------------------
# The point mass (MODELS.md §3).


@njit(cache=True, error_model="numpy", inline="always")
def _density(p, z: float) -> float:
    """``point_mass.isa_density_kgpm3`` when ``isa``, else the fixed density."""
    return isa_density_kgpm3(z) if p.isa else p.rho_kgpm3


@njit(cache=True, error_model="numpy", inline="always")
def _rates(p, V, gamma, chi, ca, sa, cb, sb, cm, sm, wn, we, wu, rho):
    """``point_mass.rates`` with the roll-out's airframe constants."""
    return rates(
        V, gamma, chi, ca, sa, cb, sb, cm, sm, wn, we, wu, rho, p.mass_kg, p.wing_area_m2,
        p.CLalpha_per_rad, p.alpha0_rad, p.CCbeta_per_rad, p.CD0, p.CdL, p.CLmin, p.induced_k, p.S_over_SV,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _finite_sum(x) -> bool:
    """``math.isfinite(sum(x))``."""
    return math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5])


@njit(cache=True, error_model="numpy")
def _physics_step(p, s, lanes, gen, noise, noise_k0, acting, integrate: bool) -> bool:
    """``PointMassGlider.step`` holding the roll-out's command over ``physics_dt_s`` (``integrate``), or
    ``PointMassGlider.reset``'s entry of the current state (not ``integrate``). False when the new state
    cannot be entered (the status is then set as the reference sets it, the state left unchanged).

    The stages run in one loop so that the wind and the rates have one call site (small compiled code):
    stage 0 is ``k1`` at ``(t, x)``, skipped when the derivative cached by the last ``_enter`` was taken
    with the same angles, and otherwise taken with the wind ``_enter`` found there (the field is a pure
    function of position and time); 1-3 are RK4's ``k2..k4`` (``integrators.rk4_step``); the last is
    ``PointMassGlider._enter`` at the new state.
    """
    alpha, beta, mu = s.cmd_alpha_rad, s.cmd_beta_rad, s.cmd_mu_rad
    if not (math.isfinite(alpha) and math.isfinite(beta) and math.isfinite(mu)):
        s.error = ERR_COMMAND
        return False
    ca, sa, cb, sb, cm, sm = trig(alpha, beta, mu)
    dt = p.physics_dt_s
    half = 0.5 * dt
    t = s.t_s
    x = (s.x_m, s.y_m, s.z_m, s.V_mps, s.gamma_rad, s.chi_rad)
    k1 = k2 = k3 = k4 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    last = (4 if p.rk4 else 1) if integrate else 0
    stage = 0
    if integrate and s.k_valid and alpha == s.k_alpha_rad and beta == s.k_beta_rad and mu == s.k_mu_rad:
        k1 = (s.k0, s.k1, s.k2, s.k3, s.k4, s.k5)
        stage = 1
    while True:
        xs, ts = x, t
        if stage == last:
            if integrate:
                xs = rk4_state(x, dt, k1, k2, k3, k4) if p.rk4 else stage_state(x, dt, k1)
                if math.isfinite(xs[5]):
                    xs = (xs[0], xs[1], xs[2], xs[3], xs[4], wrap_angle_rad(xs[5]))
                ts = t + dt
            if not _finite_sum(xs):
                break
        elif stage == 1:
            xs, ts = stage_state(x, half, k1), t + half
        elif stage == 2:
            xs, ts = stage_state(x, half, k2), t + half
        elif stage == 3:
            xs, ts = stage_state(x, dt, k3), t + dt
        if stage == 0 and integrate:
            # k1 is taken at the current state, where _enter already asked the field for the wind.
            wn, we, wu = s.wind_north_mps, s.wind_east_mps, s.wind_up_mps
        else:
            wn, we, wu = _wind(p, s, lanes, gen, noise, noise_k0, xs[0], xs[1], xs[2], ts, acting)
        r = _rates(p, xs[3], xs[4], xs[5], ca, sa, cb, sb, cm, sm, wn, we, wu, _density(p, xs[2]))
        if stage == last:
            if math.isfinite(r[0] + r[1] + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8] + wn + we + wu):
                _enter(p, s, xs, ts, alpha, beta, mu, wn, we, wu, r)
                return True
            break
        k = (r[0], r[1], r[2], r[3], r[4], r[5])
        if stage == 0:
            k1 = k
        elif stage == 1:
            k2 = k
        elif stage == 2:
            k3 = k
        else:
            k4 = k
        stage += 1
    # PointMassGlider.step: singular at the new state (V through zero within the step, or a failure).
    if integrate:
        s.status = ZERO_SPEED if _finite_sum(xs) and xs[3] < MIN_SPEED_MPS else NON_FINITE
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _enter(p, s, x, t, alpha, beta, mu, wn, we, wu, r) -> None:
    """``PointMassGlider._enter`` once the wind ``(wn, we, wu)`` and rates ``r`` at ``x`` are known
    finite: the flight-end checks, then the new AircraftState and the cached derivative."""
    z, V, gamma = x[2], x[3], x[4]
    airspeed = r[8]
    status = flight_status_code(z, V, airspeed, gamma, r[6], p.alpha_min_rad, p.alpha_max_rad)
    s.t_s = t
    s.x_m = x[0]
    s.y_m = x[1]
    s.z_m = z
    s.V_mps = V
    s.gamma_rad = gamma
    s.chi_rad = x[5]
    s.alpha_rad = alpha
    s.beta_rad = beta
    s.mu_rad = mu
    s.zdot_mps = r[2]
    s.gammadot_radps = r[4]
    s.energy_height_m = energy_height_m(z, V)
    s.energy_rate_mps = r[2] + V * r[3] / G_MPS2
    s.airspeed_mps = airspeed
    s.wind_north_mps = wn
    s.wind_east_mps = we
    s.wind_up_mps = wu
    s.status = status
    s.alpha_air_rad = r[6]
    s.beta_air_rad = r[7]
    s.k_valid = 1
    s.k_alpha_rad = alpha
    s.k_beta_rad = beta
    s.k_mu_rad = mu
    s.k0, s.k1, s.k2, s.k3, s.k4, s.k5 = r[0], r[1], r[2], r[3], r[4], r[5]


# ---------------------------------------------------------------------------------------------------
# The Q-learner (MODELS.md §4) and its alpha policy.


@njit(cache=True, error_model="numpy", inline="always")
def _q_values(p, theta: np.ndarray, F: np.ndarray, q: np.ndarray) -> None:
    """``features.q_values`` with the roll-out's reading."""
    q_values(p.reading, p.n_actions, theta, F, q)


@njit(cache=True, error_model="numpy")
def _observe(p, s, mu: float, beta: float, theta, F, q, eff) -> None:
    """``QLearningController._observe``: features of every action at the state, and their Q-values.

    ``eff`` receives ``(eff_dmu[0..2], eff_dbeta[0..2])`` for the commanded pair ``(mu, beta)``.
    """
    effective_increments(mu, beta, p.dmu_rad, p.dbeta_rad, p.mu_max_rad, p.beta_max_rad, eff)
    observe_features(
        p.reading, F, s.zdot_mps, s.gammadot_radps, s.mu_rad, s.beta_rad, eff,
        p.gain_zdot, p.gain_gammadot, p.gain_mu, p.gain_beta, p.dmu_rad,
    )  # fmt: skip
    _q_values(p, theta, F, q)


@njit(cache=True, error_model="numpy")
def _update(p, s, theta, phi_prev, F, q) -> None:
    """``QLearningController._update``: reward from the two energy heights, TD step on theta."""
    energy_rate, reward, delta = td_error(
        s.energy_height_m, s.E_prev_m, s.t_s - s.t_prev_s, p.reward_scale, p.reward_baseline_mps,
        p.discount, first_max(q, p.n_actions), s.q_prev,
    )  # fmt: skip
    if p.controller == QLAMBDA:
        trace_step(p.reading, theta, s.trace, p.trace_factor, s.a_prev, phi_prev, p.learning_rate * delta)
    else:
        td_step(p.reading, theta, s.a_prev, phi_prev, p.learning_rate * delta)
    _q_values(p, theta, F, q)
    s.measured_energy_rate_mps = energy_rate
    s.reward_mps = reward
    s.td_error = delta
    s.updated = 1


@njit(cache=True, error_model="numpy", inline="always")
def _uniform(s, uniforms: np.ndarray) -> float:
    """The next U[0, 1) of the learner's exploration stream."""
    i = s.u_next
    if i >= s.u_len:
        s.error = ERR_UNIFORMS
        return 0.5
    s.u_next = i + 1
    return uniforms[i]


@njit(cache=True, error_model="numpy", inline="always")
def _alpha(p, s) -> float:
    """``alpha.alpha_command`` of the roll-out's alpha policy at its state."""
    return alpha_command(
        p.alpha_mode, p.alpha_0_rad, p.alpha_k_q_s, p.alpha_authority_rad, s.gammadot_radps, s.alpha_air_rad,
        s.alpha_rad, s.V_mps, s.gamma_rad, s.chi_rad, s.mu_rad, s.wind_north_mps, s.wind_east_mps,
        s.wind_up_mps,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _choose(p, s, phi_prev, F, q, eff, uniforms) -> None:
    """``QLearningController._choose``: epsilon-greedy action, applied to the commanded pair."""
    n = p.n_actions
    if _uniform(s, uniforms) < p.epsilon:
        action = int(_uniform(s, uniforms) * n)
        s.exploratory = 1
    else:
        q_max = first_max(q, n)
        count = tie_count(q, n, q_max)
        if count == 0:
            s.error = ERR_Q_NONFINITE
            return
        action = greedy_action(q, n, q_max, 0 if count == 1 else int(_uniform(s, uniforms) * count))
        s.exploratory = 0
    s.action = action
    if n == 9:
        i, j = action // 3, action % 3
    else:
        i, j = action, 1
    s.mu_cmd_rad += eff[i]
    s.beta_cmd_rad += eff[3 + j]
    row = 0 if p.reading == 1 else action
    for f in range(N_FEATURES):
        phi_prev[f] = F[row, f]
    s.q_prev = q[action]
    s.a_prev = action
    s.E_prev_m = s.energy_height_m
    s.t_prev_s = s.t_s
    s.pending = 1
    s.alpha_cmd_rad = _alpha(p, s)
    s.cmd_alpha_rad = s.alpha_cmd_rad
    s.cmd_beta_rad = s.beta_cmd_rad
    s.cmd_mu_rad = s.mu_cmd_rad
    if p.controller == QLAMBDA and s.exploratory and q[action] < first_max(q, n):
        s.trace[:] = 0.0  # Watkins's cut: the trace credits greedy continuations only


@njit(cache=True, error_model="numpy", inline="always")
def _learns(p) -> bool:
    """Whether the roll-out's controller is the paper's learner (with or without a trace)."""
    return p.controller == QLEARNING or p.controller == QLAMBDA


@njit(cache=True, error_model="numpy", inline="always")
def _clear_log(s) -> None:
    s.reward_mps = _NAN
    s.measured_energy_rate_mps = _NAN
    s.td_error = _NAN
    s.updated = 0


@njit(cache=True, error_model="numpy", inline="always")
def _sync_commands(p, s) -> None:
    s.mu_cmd_rad = clip(s.mu_rad, p.mu_max_rad)
    s.beta_cmd_rad = clip(s.beta_rad, p.beta_max_rad) if p.n_actions == 9 else 0.0


@njit(cache=True, error_model="numpy")
def _learner_reset(p, s, theta, phi_prev, F, q, eff, uniforms) -> None:
    """``QLearningController.reset`` (and ``QLambdaController``'s, which clears its trace)."""
    if p.controller == QLAMBDA:
        s.trace[:] = 0.0
    s.pending = 0
    s.resync = 0
    _sync_commands(p, s)
    _clear_log(s)
    _observe(p, s, s.mu_cmd_rad, s.beta_cmd_rad, theta, F, q, eff)
    _choose(p, s, phi_prev, F, q, eff, uniforms)


@njit(cache=True, error_model="numpy")
def _learner_act(p, s, theta, phi_prev, F, q, eff, uniforms) -> None:
    """``QLearningController.act``."""
    if s.resync:
        _sync_commands(p, s)
        s.resync = 0
    _observe(p, s, s.mu_cmd_rad, s.beta_cmd_rad, theta, F, q, eff)
    if s.pending:
        _update(p, s, theta, phi_prev, F, q)
    else:
        _clear_log(s)
    _choose(p, s, phi_prev, F, q, eff, uniforms)


@njit(cache=True, error_model="numpy", inline="always")
def _learner_pause(p, s) -> None:
    """``QLearningController.pause`` (and ``QLambdaController``'s, which clears its trace)."""
    if p.controller == QLAMBDA:
        s.trace[:] = 0.0
    s.pending = 0
    s.resync = 1
    _clear_log(s)


# ---------------------------------------------------------------------------------------------------
# The baselines (control.baselines) and the controller the roll-out flies.


@njit(cache=True, error_model="numpy", inline="always")
def _baseline_command(p, s) -> None:
    """The baseline's command at the state: ``Straight``, ``FixedBank`` or ``ClimbRule._command``."""
    if p.controller == CLIMB_RULE:
        circling, s.mu_cmd_rad = climb_rule_bank(
            s.climb_smoothed_mps, s.mu_cmd_rad, p.climb_threshold_mps, p.climb_bank_rad, p.climb_max_step_rad
        )
        s.circling = 1 if circling else 0
    elif p.controller == FIXED_BANK:
        s.mu_cmd_rad = p.fixed_bank_rad
    else:
        s.mu_cmd_rad = 0.0
    s.beta_cmd_rad = 0.0
    s.alpha_cmd_rad = _alpha(p, s)
    s.cmd_alpha_rad = s.alpha_cmd_rad
    s.cmd_beta_rad = 0.0
    s.cmd_mu_rad = s.mu_cmd_rad


@njit(cache=True, error_model="numpy", inline="always")
def _climb_rule_start(s) -> None:
    s.climb_smoothed_mps = s.zdot_mps
    s.mu_cmd_rad = s.mu_rad
    s.resync = 0


# -- the cue learner (control.cue_sarsa): CueSarsaController's reset, act, pause ------------------------


@njit(cache=True, error_model="numpy")
def _cue_start(p, s) -> None:
    """``CueSarsaController._start``: resume from the aircraft's bank, fresh interval means."""
    s.resync = 0
    s.mu_cmd_rad = s.mu_rad
    s.cue_level = bank_level_of(s.mu_rad, p.cue_step_rad, p.cue_half_levels)
    s.cue_count = 0
    s.cue_sum_up = 0.0
    s.cue_mean_prev = _NAN


@njit(cache=True, error_model="numpy")
def _cue_decide(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting, az: float) -> None:
    """``CueSarsaController._decide`` (noise-free cues): the wing tips' updraft from ``_wind``, the
    reward of the interval, the epsilon-greedy action, the SARSA update, the new bank level."""
    xr, yr, zr, xl, yl, zl = wing_tips_m(
        s.x_m, s.y_m, s.z_m, s.chi_rad, s.gamma_rad, s.beta_rad, s.mu_rad, p.cue_span_m
    )
    right = _wind(p, s, lanes, gen, noise, noise_k0, xr, yr, zr, s.t_s, acting)[2]
    left = _wind(p, s, lanes, gen, noise, noise_k0, xl, yl, zl, s.t_s, acting)[2]
    if s.error:
        return
    dw = right - left
    reward = _NAN
    if s.pending:
        reward = (s.energy_height_m - s.E_prev_m) / p.cue_interval_s - p.reward_baseline_mps
    row = cue_state(
        az, dw, reward, s.cue_level, p.cue_az_width, p.cue_az_levels, p.cue_dw_width, p.cue_dw_levels,
        p.cue_climb_width, p.cue_climb_levels, p.cue_half_levels,
    )  # fmt: skip
    for a in range(3):
        q[a] = theta[3 * row + a]
    if _uniform(s, uniforms) < p.epsilon:
        action = int(_uniform(s, uniforms) * 3)
        s.exploratory = 1
    else:
        q_max = first_max(q, 3)
        count = tie_count(q, 3, q_max)
        if count == 0:
            s.error = ERR_Q_NONFINITE
            return
        action = greedy_action(q, 3, q_max, 0 if count == 1 else int(_uniform(s, uniforms) * count))
        s.exploratory = 0
    if s.pending:
        i = 3 * s.cue_state + s.a_prev
        theta[i], s.td_error = sarsa_update(
            theta[i], reward, p.discount, theta[3 * row + action], p.learning_rate
        )
        s.updated = 1
    else:
        s.td_error = _NAN
        s.updated = 0
    s.reward_mps = reward
    s.cue_az = az
    s.cue_dw = dw
    s.action = action
    level = s.cue_level + action - 1
    half = p.cue_half_levels
    s.cue_level = half if level > half else -half if level < -half else level
    s.cue_state = row
    s.a_prev = action
    s.E_prev_m = s.energy_height_m
    s.pending = 1


@njit(cache=True, error_model="numpy", inline="always")
def _cue_command(p, s) -> None:
    s.beta_cmd_rad = 0.0
    s.alpha_cmd_rad = _alpha(p, s)
    s.cmd_alpha_rad = s.alpha_cmd_rad
    s.cmd_beta_rad = 0.0
    s.cmd_mu_rad = s.mu_cmd_rad


@njit(cache=True, error_model="numpy")
def _cue_reset(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting) -> None:
    s.pending = 0
    _cue_start(p, s)
    _cue_decide(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting, _NAN)
    _cue_command(p, s)


@njit(cache=True, error_model="numpy")
def _cue_act(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting) -> None:
    if s.resync:
        _cue_start(p, s)
        _cue_decide(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting, _NAN)
        _cue_command(p, s)
        return
    s.cue_count += 1
    s.cue_sum_up += s.wind_up_mps
    if s.cue_count >= p.cue_decision_steps:
        mean = s.cue_sum_up / s.cue_count
        az = updraft_acceleration_mps2(mean, s.cue_mean_prev, p.cue_interval_s)
        s.cue_mean_prev = mean
        s.cue_count = 0
        s.cue_sum_up = 0.0
        _cue_decide(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting, az)
    else:
        s.updated = 0
    s.mu_cmd_rad = bank_toward(s.mu_cmd_rad, s.cue_level * p.cue_step_rad, p.cue_max_step_rad)
    _cue_command(p, s)


# -- end of the cue learner -------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _controller_reset(
    p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting
) -> None:
    """The roll-out's controller's ``reset``."""
    if _learns(p):
        _learner_reset(p, s, theta, phi_prev, F, q, eff, uniforms)
        return
    if p.controller == CUE_SARSA:
        _cue_reset(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting)
        return
    if p.controller == EKF_THERMAL or p.controller == ORACLE:
        _thermalling_reset(p, s, F, lanes, gen)
        return
    if p.controller == CLIMB_RULE:
        _climb_rule_start(s)
    _baseline_command(p, s)


@njit(cache=True, error_model="numpy")
def _controller_act(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting) -> None:
    """The roll-out's controller's ``act``."""
    if _learns(p):
        _learner_act(p, s, theta, phi_prev, F, q, eff, uniforms)
        return
    if p.controller == CUE_SARSA:
        _cue_act(p, s, theta, q, uniforms, lanes, gen, noise, noise_k0, acting)
        return
    if p.controller == EKF_THERMAL or p.controller == ORACLE:
        _thermalling_act(p, s, F, lanes, gen)
        return
    if p.controller == CLIMB_RULE:
        if s.resync:
            _climb_rule_start(s)
        else:
            s.climb_smoothed_mps = climb_rule_smooth(s.climb_smoothed_mps, s.zdot_mps, p.climb_gain)
    _baseline_command(p, s)


@njit(cache=True, error_model="numpy", inline="always")
def _controller_pause(p, s) -> None:
    """The roll-out's controller's ``pause``: the guard flies (the climb rule, the cue learner,
    ``ekf_thermal`` and the oracle restart on return)."""
    if _learns(p):
        _learner_pause(p, s)
    elif p.controller == CLIMB_RULE:
        s.resync = 1
    elif p.controller == CUE_SARSA:
        s.pending = 0
        s.resync = 1
    elif p.controller == EKF_THERMAL:
        s.ekf_memory[M_RESYNC] = 1.0
    elif p.controller == ORACLE:
        s.oracle_memory[O_RESYNC] = 1.0


# ---------------------------------------------------------------------------------------------------
# The thermalling baselines (control.ekf_thermal, control.oracle): one kernel a step each, on their own
# memory and parameter arrays; the oracle reads the thermals through ``_oracle_table``.


@njit(cache=True, error_model="numpy", inline="always")
def _oracle_table(lanes: np.ndarray, gen: np.ndarray, t: float, table: np.ndarray) -> int:
    """The thermals present at ``t`` as ``oracle.TABLE_COLUMNS`` rows of ``table`` (as
    ``Oracle.thermal_table`` reads them off ``ThermalField.thermals_at``), lane by lane: how many. The
    lanes' pointers are not moved (the field's own bookkeeping keeps them)."""
    n = 0
    for lane in range(lanes.shape[0]):
        g = gen[lane]
        while lanes[lane, g, T_DEATH] <= t:
            g += 1
        if lanes[lane, g, T_BIRTH] > t:
            continue
        row = table[n]
        row[O_X] = lanes[lane, g, XA] + lanes[lane, g, VX] * t
        row[O_Y] = lanes[lane, g, YA] + lanes[lane, g, VY] * t
        row[O_VX] = lanes[lane, g, VX]
        row[O_VY] = lanes[lane, g, VY]
        row[O_WSTAR] = lanes[lane, g, WSTAR]
        row[O_ZI] = lanes[lane, g, ZI]
        row[O_C] = point_life(
            t, lanes[lane, g, TMID], lanes[lane, g, HALF_LIFE], lanes[lane, g, D], lanes[lane, g, RATE]
        )
        row[O_BIRTH] = lanes[lane, g, T_BIRTH]
        row[O_DEATH] = lanes[lane, g, T_DEATH]
        n += 1
    return n


@njit(cache=True, error_model="numpy")
def _thermalling_act(p, s, F, lanes, gen) -> None:
    """``EkfThermal.act`` or ``Oracle.act`` (``F``, the learner's scratch, holds the oracle's table)."""
    if p.controller == EKF_THERMAL:
        s.mu_cmd_rad, alpha_0 = ekf_thermal_act(
            s.ekf_memory, p.ekf_params, s.t_s, s.x_m, s.y_m, s.z_m, s.chi_rad, s.airspeed_mps, s.mu_rad,
            s.energy_rate_mps, s.zdot_mps, s.wind_north_mps, s.wind_east_mps, p.alpha_0_rad,
        )  # fmt: skip
    else:
        m = s.oracle_memory
        plan = oracle_due(m)
        n = _oracle_table(lanes, gen, s.t_s, F) if plan else 0
        s.mu_cmd_rad, alpha_0 = oracle_act(
            m, p.oracle_params, F, n, plan, s.t_s, s.x_m, s.y_m, s.z_m, s.chi_rad, s.airspeed_mps, s.mu_rad,
            p.alpha_0_rad,
        )  # fmt: skip
    s.alpha_cmd_rad = alpha_command(
        p.alpha_mode, alpha_0, p.alpha_k_q_s, p.alpha_authority_rad, s.gammadot_radps, s.alpha_air_rad,
        s.alpha_rad, s.V_mps, s.gamma_rad, s.chi_rad, s.mu_rad, s.wind_north_mps, s.wind_east_mps,
        s.wind_up_mps,
    )  # fmt: skip
    s.beta_cmd_rad = 0.0
    s.cmd_alpha_rad = s.alpha_cmd_rad
    s.cmd_beta_rad = 0.0
    s.cmd_mu_rad = s.mu_cmd_rad


@njit(cache=True, error_model="numpy")
def _thermalling_reset(p, s, F, lanes, gen) -> None:
    """``EkfThermal.reset`` or ``Oracle.reset``: clear the memory, resync, act."""
    if p.controller == EKF_THERMAL:
        s.ekf_memory[:] = 0.0
        s.ekf_memory[M_RESYNC] = 1.0
    else:
        s.oracle_memory[:] = 0.0
        s.oracle_memory[O_RESYNC] = 1.0
    _thermalling_act(p, s, F, lanes, gen)


# ---------------------------------------------------------------------------------------------------
# The arena guard.


@njit(cache=True, error_model="numpy")
def _distance(p, s) -> float:
    s.arena_distance_m = distance_m(s.x_m - p.centre_x_m, s.y_m - p.centre_y_m)
    return s.arena_distance_m


@njit(cache=True, error_model="numpy")
def _steer(p, s) -> None:
    """``ArenaGuard._steer``: bank towards the centre at a limited roll rate."""
    s.turn_sign, s.guard_mu_cmd_rad = steer_to_centre(
        s.x_m, s.y_m, s.chi_rad, p.centre_x_m, p.centre_y_m, p.heading_tolerance_rad, p.guard_bank_rad,
        p.max_bank_step_rad, s.turn_sign, s.guard_mu_cmd_rad,
    )  # fmt: skip
    s.cmd_alpha_rad = _alpha(p, s)
    s.cmd_beta_rad = 0.0
    s.cmd_mu_rad = s.guard_mu_cmd_rad


@njit(cache=True, error_model="numpy")
def _take_over(p, s) -> None:
    _controller_pause(p, s)
    s.guard_active = 1
    s.turn_sign = 0
    s.guard_mu_cmd_rad = s.mu_rad
    _steer(p, s)


@njit(cache=True, error_model="numpy")
def _guard_reset(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting) -> None:
    """``ArenaGuard.reset`` (the field's arrays for a controller that senses the air)."""
    s.guard_active = 0
    _controller_reset(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting)
    if _distance(p, s) > p.arena_radius_m and p.guard_enabled:
        _take_over(p, s)


@njit(cache=True, error_model="numpy")
def _guard_act(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting) -> None:
    """``ArenaGuard.act`` (the field's arrays for a controller that senses the air)."""
    r = _distance(p, s)
    if not p.guard_enabled:
        _controller_act(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting)
    elif s.guard_active:
        if r < p.enter_radius_m:
            s.guard_active = 0
            _controller_act(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting)
        else:
            _steer(p, s)
    elif r > p.arena_radius_m:
        _take_over(p, s)
    else:
        _controller_act(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting)


# ---------------------------------------------------------------------------------------------------
# The loop (sim.fly) and its log (sim._Recorder).


@njit(cache=True, error_model="numpy")
def _record(p, s, theta, force, traj, traj_n, theta_log, theta_n, therm, therm_n) -> None:
    """``_Recorder.record``: a trajectory row, a thermal-log time and a theta row when due."""
    step = s.step
    if force or step % p.log_every == 0:
        row = traj[traj_n[0]]
        row[0] = s.t_s
        row[1] = s.x_m
        row[2] = s.y_m
        row[3] = s.z_m
        row[4] = s.V_mps
        row[5] = s.gamma_rad
        row[6] = s.chi_rad
        row[7] = s.alpha_rad
        row[8] = s.beta_rad
        row[9] = s.mu_rad
        row[10] = s.zdot_mps
        row[11] = s.gammadot_radps
        row[12] = s.energy_height_m
        row[13] = s.energy_rate_mps
        row[14] = s.airspeed_mps
        row[15] = s.wind_north_mps
        row[16] = s.wind_east_mps
        row[17] = s.wind_up_mps
        row[18] = s.alpha_air_rad
        row[19] = s.beta_air_rad
        row[20] = s.cmd_alpha_rad
        row[21] = s.cmd_beta_rad
        row[22] = s.cmd_mu_rad
        c = 23  # the controller's columns (layout.CONTROLLER_COLUMNS), then the guard's
        if _learns(p):
            row[23] = s.reward_mps
            row[24] = s.measured_energy_rate_mps
            row[25] = s.td_error
            row[26] = float(s.updated)
            row[27] = norm(theta[: p.n_actions * N_FEATURES if p.reading == 1 else N_FEATURES])
            row[28] = float(s.exploratory)
            row[29] = float(s.action)
            c = 30
        elif p.controller == CLIMB_RULE:
            row[23] = s.climb_smoothed_mps
            row[24] = float(s.circling)
            c = 25
        elif p.controller == CUE_SARSA:
            row[23] = s.reward_mps
            row[24] = s.td_error
            row[25] = float(s.updated)
            row[26] = s.cue_az
            row[27] = s.cue_dw
            row[28] = float(s.cue_state)
            row[29] = float(s.cue_level)
            row[30] = float(s.action)
            row[31] = float(s.exploratory)
            c = 32
        elif p.controller == EKF_THERMAL:  # ekf_thermal.LOG_FIELDS
            m = s.ekf_memory
            row[23] = m[M_NETTO]
            row[24] = m[M_MODE]
            row[25] = m[M_X]
            row[26] = m[M_X + 1]
            row[27] = m[M_X + 2]
            row[28] = m[M_X + 3]
            c = 29
        elif p.controller == ORACLE:  # oracle.LOG_FIELDS
            m = s.oracle_memory
            row[23] = m[N_CIRCLING]
            row[24] = m[N_CLIMB]
            row[25] = m[N_RADIUS]
            row[26] = m[N_BANK]
            c = 27
        row[c] = s.mu_cmd_rad
        row[c + 1] = s.beta_cmd_rad
        row[c + 2] = s.alpha_cmd_rad
        row[c + 3] = float(s.guard_active)
        row[c + 4] = s.arena_distance_m
        traj_n[0] += 1
    if force or step % p.thermal_every == 0:
        therm[therm_n[0], 0] = s.t_s
        therm[therm_n[0], 1] = s.z_m
        therm_n[0] += 1
    if force or step % p.theta_every == 0:
        row = theta_log[theta_n[0]]
        row[0] = s.t_s
        for f in range(theta.shape[0]):
            row[1 + f] = theta[f]
        theta_n[0] += 1


@njit(cache=True, error_model="numpy")
def _advance(
    p, s, theta, phi_prev, lanes, gen, noise, noise_k0, uniforms, n_chunk,
    traj, traj_n, theta_log, theta_n, therm, therm_n, acting, F, q, eff,
) -> None:  # fmt: skip
    """``sim.fly`` for one roll-out, for up to ``n_chunk`` control steps (the first call also resets).

    ``acting`` (``atmosphere.lanes.ACTING_ROWS`` x lanes, see ``_vertical_mps``), ``F`` (9 x 15),
    ``q`` (9) and ``eff`` (6) are scratch.
    """
    if not s.started:
        s.started = 1
        s.step = 0
        s.t_s = 0.0
        s.k_valid = 0
        s.x_m, s.y_m, s.z_m = p.init_x_m, p.init_y_m, p.init_z_m
        s.V_mps, s.gamma_rad, s.chi_rad = p.init_V_mps, p.init_gamma_rad, p.init_chi_rad
        s.cmd_alpha_rad, s.cmd_beta_rad, s.cmd_mu_rad = p.init_alpha_rad, p.init_beta_rad, p.init_mu_rad
        if not _physics_step(p, s, lanes, gen, noise, noise_k0, acting, False):
            s.status = NON_FINITE
            if not s.error:
                s.error = ERR_INITIAL
            s.done = 1
            return
        _guard_reset(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting)
        _record(p, s, theta, True, traj, traj_n, theta_log, theta_n, therm, therm_n)
        if s.error or p.n_steps == 0 or s.status != FLYING:  # a start already ended: no step is flown
            s.done = 1
            return
    for _ in range(n_chunk):
        if s.done:
            return
        s.step += 1
        for _sub in range(p.substeps):
            _physics_step(p, s, lanes, gen, noise, noise_k0, acting, True)
            if s.status != FLYING or s.error:
                break
        logged = False
        if s.status == FLYING and not s.error:
            _guard_act(p, s, theta, phi_prev, F, q, eff, uniforms, lanes, gen, noise, noise_k0, acting)
            if not s.error:
                _record(p, s, theta, False, traj, traj_n, theta_log, theta_n, therm, therm_n)
                logged = s.step % p.log_every == 0
                if s.step < p.n_steps:
                    continue
        # The flight is over (ended in its physics, failed or complete): sim.fly's final forced record,
        # unless this step's state is already the log's last row.
        s.done = 1
        if not logged:
            _record(p, s, theta, True, traj, traj_n, theta_log, theta_n, therm, therm_n)
        return


@njit(cache=True, error_model="numpy")
def advance_serial(
    params, st, theta, phi_prev, lanes, gen, noise, noise_k0, uniforms, n_chunk,
    traj, traj_n, theta_log, theta_n, therm, therm_n, acting, F, q, eff,
) -> None:  # fmt: skip
    """Advance every roll-out by up to ``n_chunk`` control steps, one after the other."""
    for k in range(params.shape[0]):
        _advance(
            params[k], st[k], _borrowed(theta[k]), _borrowed(phi_prev[k]), _borrowed(lanes[k]),
            _borrowed(gen[k]), _borrowed(noise[k]), noise_k0[k], _borrowed(uniforms[k]), n_chunk,
            _borrowed(traj[k]), _borrowed(traj_n[k:k + 1]), _borrowed(theta_log[k]),
            _borrowed(theta_n[k:k + 1]), _borrowed(therm[k]), _borrowed(therm_n[k:k + 1]),
            _borrowed(acting[k]), _borrowed(F[k]), _borrowed(q[k]), _borrowed(eff[k]),
        )  # fmt: skip


@njit(cache=True, error_model="numpy", parallel=True)
def advance_parallel(
    params, st, theta, phi_prev, lanes, gen, noise, noise_k0, uniforms, n_chunk,
    traj, traj_n, theta_log, theta_n, therm, therm_n, acting, F, q, eff,
) -> None:  # fmt: skip
    """``advance_serial`` with the roll-outs spread over the CPU's cores (they share nothing)."""
    for k in prange(params.shape[0]):
        _advance(
            params[k], st[k], _borrowed(theta[k]), _borrowed(phi_prev[k]), _borrowed(lanes[k]),
            _borrowed(gen[k]), _borrowed(noise[k]), noise_k0[k], _borrowed(uniforms[k]), n_chunk,
            _borrowed(traj[k]), _borrowed(traj_n[k:k + 1]), _borrowed(theta_log[k]),
            _borrowed(theta_n[k:k + 1]), _borrowed(therm[k]), _borrowed(therm_n[k:k + 1]),
            _borrowed(acting[k]), _borrowed(F[k]), _borrowed(q[k]), _borrowed(eff[k]),
        )  # fmt: skip


# ---------------------------------------------------------------------------------------------------
# The controller alone, for the benchmarks.


@njit(cache=True, error_model="numpy")
def decide_many(params, st, theta, phi_prev, uniforms, F, q, eff, n: int, dt_s: float) -> None:
    """``n`` decisions of roll-out 0's guarded learner (``_guard_act``: observe, TD update, epsilon-greedy
    choice), each on its state moved on by ``dt_s`` (with 1 mm of energy height gained): what one
    control period costs the controller, for the benchmarks."""
    p = params[0]
    s = st[0]
    # The Q-learner does not sense the air: empty field arrays for the guard's signature.
    lanes, gen = np.zeros((0, 1, 13)), np.zeros(0, dtype=np.int64)
    noise, acting = np.zeros((1, 3)), np.zeros((19, 0))
    for _ in range(n):
        s.t_s += dt_s
        s.energy_height_m += 1e-3
        s.u_next = 0
        _guard_act(
            p, s, _borrowed(theta[0]), _borrowed(phi_prev[0]), _borrowed(F[0]), _borrowed(q[0]),
            _borrowed(eff[0]), _borrowed(uniforms[0]), lanes, gen, noise, 0, acting,
        )  # fmt: skip
