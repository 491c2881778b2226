"""The fast engine's driver: scenarios in, K roll-outs flown in lockstep by the compiled kernels, results out.

Each scenario is first built by the reference (``soarlab.sim.build``): its field, point mass, Q-learner
and guard are the objects whose constants the kernels read, so nothing is configured twice. Roll-outs
of one batch differ only in their seeds (``scenario.rollouts.rollout_scenario``), so only the first of
them is built so; the others are its *siblings* (``_Rollout.sibling``), which share its seed-free
objects and draw only what their seeds decide. Per roll-out, from its seeds:

- the thermal schedule: every generation of every slot up to the end of the flight, as lanes
  (``kernels`` module docstring), drawn by the field's compiled draws (``ThermalField.slot_lanes``:
  the numbers its own chains hold);
- the noise: the field's own noise blocks (``ThermalField.noise_block``);
- the exploration uniforms: the learner's stream in blocks of 4096, the numbers of
  ``Generator.random`` that ``QLearningController._uniform`` draws, from a compiled PCG64 state
  (``seeding.compiled_generator``);
- the start (``sim.initial_state``).

The kernels then fly every roll-out a chunk of control steps at a time (the roll-outs share nothing;
with ``parallel`` they are spread over the cores), and after each chunk the decimated log of each
roll-out goes to memory or, row by row, into its run directory exactly as ``soarlab.sim`` writes it.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from soarlab import sim
from soarlab.aircraft.base import FlightStatus, InitialState
from soarlab.aircraft.kinematics import wrap_angle_rad
from soarlab.aircraft.point_mass import PointMassGlider
from soarlab.atmosphere.field import NOISE_BLOCK, NoiseBlock, ThermalField
from soarlab.atmosphere.lanes import ACTING_ROWS, LANE_COLUMNS, lane_rows
from soarlab.control.arena import ArenaGuard
from soarlab.control.baselines import ClimbRule, FixedBank, Straight
from soarlab.control.cue_sarsa import CueSarsaController, save_table
from soarlab.control.features import READINGS, norm
from soarlab.control.q_lambda import QLambdaController
from soarlab.control.q_learning import QLearningController, save_theta
from soarlab.errors import ParameterError, SoarlabError
from soarlab.fast import jsbsim_loop, kernels
from soarlab.fast.coverage import unsupported_reason
from soarlab.fast.layout import (
    CONTROLLERS,
    ERRORS,
    N_COLUMNS,
    N_FEATURES,
    PARAMS,
    ROLLOUT,
    STATUS,
    THETA_SIZE,
    trajectory_columns,
)
from soarlab.numerics.pcg64 import fill_doubles
from soarlab.scenario.rollouts import rollout_scenario
from soarlab.scenario.schema import Scenario
from soarlab.seeding import compiled_generator, entropy_words, seed_sequence
from soarlab.units import RAD_PER_DEG

DEFAULT_CHUNK_STEPS: Final = 2048
"""Control steps per kernel call: long enough to hide Python's per-chunk work, short enough to keep the
per-chunk buffers (noise rows, uniforms, log rows) small for hundreds of roll-outs."""
SUMMARY_COLUMNS: Final = (
    "t_s", "z_m", "energy_height_m", "mu_rad", "beta_rad", "zdot_mps", "wind_up_mps", "guard_active",
    "reward_mps",
)  # fmt: skip
"""The log columns ``soarlab.metrics.summarise`` reads: always kept (72 bytes per logged row), so that a
roll-out's summary is ``summarise`` of its own decimated log even when the log itself is not kept."""
ORACLE_MAX_THERMALS: Final = 9
"""The oracle's thermal table lies in the learner's scratch ``F`` (9 rows): at most 9 lanes."""
_LANE_MARGIN_S: Final = 1.0
"""Thermal lanes reach this far past the flight's end (the last RK4 stages look ahead by one step)."""


@dataclass
class FastResult:
    """One roll-out's outcome, its summary (the keys of ``sim.run``'s summary.json) and its logs.

    ``error`` is empty, or the message of the soarlab error that ended the flight (where ``sim.run``
    raises). ``theta_rows`` is the theta log as an array (``t_s, theta_0, ...`` as ``sim`` logs them),
    ``theta_log`` the same as a DataFrame, built when first read (a DataFrame costs a roll-out about
    as much as building it); ``trajectory`` (every log column) and ``thermals`` are DataFrames kept only
    when asked for. ``wall_time_s`` in the summary is the batch's wall time divided by the number of
    roll-outs.
    """

    scenario: Scenario
    status: FlightStatus
    t_end_s: float
    control_steps: int
    error: str
    summary: dict[str, Any]
    theta_final: np.ndarray
    theta_rows: np.ndarray
    trajectory: Any = None
    thermals: Any = None

    @functools.cached_property
    def theta_log(self) -> Any:
        import pandas as pd

        size = self.theta_rows.shape[1] - 1
        return pd.DataFrame(self.theta_rows, columns=["t_s", *(f"theta_{i}" for i in range(size))])


def fly(
    scenarios: Sequence[Scenario],
    *,
    keep_trajectory: bool = False,
    keep_thermals: bool = False,
    out_dirs: Sequence[Path] | None = None,
    parallel: bool | None = None,
    chunk_steps: int = DEFAULT_CHUNK_STEPS,
    on_progress: Callable[[float], None] | None = None,
) -> list[FastResult]:
    """Fly every scenario (one roll-out each, all in lockstep) and return their results in order.

    With ``out_dirs``, roll-out k also writes ``out_dirs[k]`` as ``soarlab.sim.run`` does (manifest,
    trajectory, thermals, theta, theta_final.json, summary.json; no figures); an interruption
    (Ctrl-C) leaves each one's logs so far readable and its manifest marked ``incomplete``, then
    re-raises. ``parallel`` (default: when there are several roll-outs) spreads them over the cores.
    A roll-out stopped by a soarlab error (non-finite Q-values, say) has ``error`` set; the others fly
    on. ``on_progress(t_s)`` is called after every chunk with the simulated time the slowest flying
    roll-out has reached.
    """
    if isinstance(chunk_steps, bool) or not isinstance(chunk_steps, int) or chunk_steps < 1:
        raise ParameterError(f"chunk_steps: expected an integer >= 1, got {chunk_steps!r}")
    if out_dirs is not None and len(out_dirs) != len(scenarios):
        raise ParameterError(
            f"out_dirs: expected one directory per scenario ({len(scenarios)}), got {len(out_dirs)}"
        )
    if not scenarios:
        return []
    started = time.perf_counter()
    rollouts = build_rollouts(scenarios, keep_trajectory, keep_thermals, out_dirs)
    try:
        ends = _fly_rollouts(rollouts, chunk_steps, parallel, on_progress)
    except KeyboardInterrupt:
        for rollout in rollouts:
            if rollout.writers is not None and not rollout.closed:
                _abandon_run_dir(rollout, "interrupted by the user (Ctrl-C)")
        raise
    wall_s = (time.perf_counter() - started) / len(rollouts)
    return [rollout.finish(*ends[k], wall_s) for k, rollout in enumerate(rollouts)]


def build_rollouts(
    scenarios: Sequence[Scenario], keep_trajectory: bool, keep_thermals: bool, out_dirs: Sequence[Path] | None
) -> list[_Rollout]:
    """``fly``'s roll-outs before flight: each scenario built once (``_Rollout``), except those that
    differ from an earlier one only in their seeds, which are its siblings (``_Rollout.sibling``;
    point mass, no run directory, no thermal log)."""
    rollouts: list[_Rollout] = []
    templates: dict[str, _Rollout] = {}  # seedless scenario (as JSON) -> the roll-out built for it
    for k, scenario in enumerate(scenarios):
        out_dir = None if out_dirs is None else Path(out_dirs[k])
        key = _seedless(scenario).model_dump_json() if out_dir is None and not keep_thermals else None
        template = None if key is None else templates.get(key)
        if template is not None:
            rollouts.append(template.sibling(scenario, keep_trajectory=keep_trajectory))
            continue
        rollout = _Rollout(
            scenario, keep_trajectory=keep_trajectory, keep_thermals=keep_thermals, out_dir=out_dir
        )
        if key is not None and not rollout.jsbsim:
            templates[key] = rollout
        rollouts.append(rollout)
    return rollouts


def _fly_rollouts(rollouts, chunk_steps: int, parallel: bool | None, on_progress) -> list:
    """``fly``'s flying: each roll-out's final state row and theta, in order."""
    # The point-mass roll-outs fly in lockstep; the JSBSim ones one after the other, each with its own
    # JSBSim (jsbsim_loop), through the same batch arrays.
    ends: list[tuple[np.void, np.ndarray] | None] = [None] * len(rollouts)
    lockstep = [k for k, rollout in enumerate(rollouts) if not rollout.jsbsim]
    if lockstep:
        batch = _Batch([rollouts[k] for k in lockstep], chunk_steps)
        spread = len(lockstep) > 1 if parallel is None else parallel
        advance = kernels.advance_parallel if spread else kernels.advance_serial
        while not batch.all_done():
            batch.feed()
            advance(*batch.kernel_arguments())
            batch.drain()
            if on_progress is not None:
                on_progress(batch.slowest_t_s())
        for i, k in enumerate(lockstep):
            ends[k] = (batch.st[i], batch.theta[i])
    for k, rollout in enumerate(rollouts):
        if rollout.jsbsim:
            batch = _Batch([rollout], chunk_steps)
            jsbsim_loop.fly(rollout, batch, on_progress)
            ends[k] = (batch.st[0], batch.theta[0])
    return ends


def prepare(scenario: Scenario) -> None:
    """Compile, or load from numba's cache, the kernels a flight of ``scenario`` uses, by flying its
    first control step here: processes spawned afterwards load them from the cache."""
    fly([scenario.model_copy(update={"duration_s": scenario.timing.control_dt_s})], parallel=False)


def fly_one(scenario: Scenario, **options: Any) -> FastResult:
    """Fly one scenario (options as ``fly``); raise as ``sim.run`` does when a soarlab error ends it."""
    result = fly([scenario], parallel=False, **options)[0]
    if result.error:
        raise SoarlabError(f"error: {result.error}")
    return result


def run(scenario: Scenario, out_dir: Path, *, progress: bool = False) -> dict[str, Any]:
    """``soarlab.sim.run`` on the fast engine: write the run directory ``out_dir`` (a progress bar with
    ``progress``) and return the summary. Ctrl-C leaves readable logs and an incomplete manifest."""
    bar = sim.progress_bar(scenario, enabled=progress)
    try:
        result = fly([scenario], out_dirs=[Path(out_dir)], parallel=False, on_progress=sim.progress_to(bar))[
            0
        ]
    finally:
        if bar is not None:
            bar.close()
    if result.error:
        raise SoarlabError(f"error: {result.error}")
    return result.summary


def run_rollout(scenario: Scenario, index: int, out_dir: Path) -> dict[str, Any]:
    """``soarlab.batch.run_rollout`` on the fast engine (same signature, run directory and table row):
    fly roll-out ``index`` of ``scenario`` into ``out_dir``; pass it as ``run_batch(rollout_fn=...)``."""
    flown = rollout_scenario(scenario, index)
    result = fly([flown], out_dirs=[Path(out_dir)], parallel=False)[0]
    if result.error:
        raise SoarlabError(f"error: {result.error}")
    row: dict[str, Any] = {"rollout": int(index), "seed": flown.seed}
    row.update((k, v) for k, v in result.summary.items() if k not in ("wall_time_s", "steps_per_s"))
    theta = np.ascontiguousarray(result.theta_final).reshape(-1)
    row["theta_norm_final"] = norm(theta) if theta.size else math.nan
    return row


# ---------------------------------------------------------------------------------------------------
# One roll-out: the reference objects, its random streams and where its log goes.


class _Rollout:
    def __init__(
        self, scenario: Scenario, *, keep_trajectory: bool, keep_thermals: bool, out_dir: Path | None
    ) -> None:
        reason = unsupported_reason(scenario)
        if reason is not None:
            raise ParameterError(f"fast engine: cannot fly scenario {scenario.id!r}: {reason}")
        self.scenario = scenario
        self.flight = sim.build(scenario)
        self.field: ThermalField = self.flight.field
        self.learner = self.flight.learner
        self.recorder = sim.Recorder(self.flight, None)
        self.jsbsim = scenario.backend == "jsbsim"
        columns = sim.STATE_COLUMNS + sim.COMMAND_COLUMNS + self.recorder.controller_keys
        self.width = len(trajectory_columns(scenario.controller.type))
        """How many of the kernels' log columns this roll-out's controller fills."""
        self.columns = trajectory_columns(scenario.controller.type) + (
            jsbsim_loop.BACKEND_COLUMNS if self.jsbsim else ()
        )
        if columns + self.recorder.backend_keys != self.columns:
            raise SoarlabError(
                f"fast engine: the reference log columns {columns + self.recorder.backend_keys} differ "
                f"from the kernels' {self.columns}; soarlab/fast needs updating"
            )
        self.learns = isinstance(self.learner, QLearningController | CueSarsaController)
        self.theta_size = int(self.learner.theta.size) if self.learns else 0
        self.summary_columns = tuple(name for name in SUMMARY_COLUMNS if name in self.columns)
        self.summary_index = [self.columns.index(name) for name in self.summary_columns]
        self.params = _params(self)
        self.scripted_lanes = lane_rows(self.field.scripted)  # one lane each, one generation
        self._seed_streams(scenario)
        self.out_dir = out_dir
        self.writers = None if out_dir is None else _open_run_dir(self, out_dir)
        self._start_logs(keep_trajectory, keep_thermals)

    def sibling(self, scenario: Scenario, *, keep_trajectory: bool) -> _Rollout:
        """A roll-out of ``scenario``, which differs from this one's only in its seeds (``_seedless``),
        with no run directory and no thermal log: it shares this one's seed-free objects (learner,
        recorder, columns, the params but the start) and draws its own thermals, noise, start and
        exploration. Building it costs no ``sim.build``: the batch's roll-outs are cheap to set up."""
        other = object.__new__(_Rollout)
        other.__dict__.update(
            (name, getattr(self, name))
            for name in ("flight", "field", "learner", "recorder", "jsbsim", "width", "columns", "learns",
                         "theta_size", "summary_columns", "summary_index", "scripted_lanes")
        )  # fmt: skip
        other.scenario = scenario
        other.params = self.params.copy()
        for name, value in _initial_values(sim.initial_state(scenario), self.flight.aircraft).items():
            other.params[name] = value
        other._seed_streams(scenario)
        other.out_dir = None
        other.writers = None
        other._start_logs(keep_trajectory, keep_thermals=False)
        return other

    def _seed_streams(self, scenario: Scenario) -> None:
        """What the roll-out draws from its seeds: its thermals as lanes (the scripted ones first) and
        sim.build's exploration stream (a compiled PCG64 state of the same seed and purpose); its noise
        seed is made when the first noise block is drawn (``_noise_block``). The template's field is
        asked with the roll-out's own seeds, so a sibling's draws are its own."""
        self.noise_seed: np.random.SeedSequence | None = None  # made when the first block is drawn
        t_end_s = scenario.duration_s + _LANE_MARGIN_S
        slots = self.field.slot_lanes(t_end_s, entropy_words(scenario.seed, "thermals"))
        self.lanes = _lane_table(self.scripted_lanes, slots)
        controller = scenario.controller
        self.exploration = compiled_generator(
            scenario.seed if controller.seed is None else controller.seed, "exploration"
        )

    def _start_logs(self, keep_trajectory: bool, keep_thermals: bool) -> None:
        self.closed = False
        self.uniforms = np.empty(0)
        self.noise_blocks: dict[int, NoiseBlock] = {}
        self.summary_rows: list[np.ndarray] = []
        self.trajectory: list[np.ndarray] | None = [] if keep_trajectory else None
        self.theta_rows: list[np.ndarray] = []
        self.thermal_rows: list[tuple[float, ...]] | None = [] if keep_thermals else None

    # -- inputs of a chunk -----------------------------------------------------------------------------

    def uniforms_for(self, n_steps: int) -> np.ndarray:
        """At least the next ``2 n_steps + 2`` uniforms of the exploration stream (a reset and
        ``n_steps`` decisions, each drawing at most two): ``Generator.random``'s numbers, which do not
        depend on how many are drawn at a time."""
        need = 2 * n_steps + 2 - len(self.uniforms)
        if need > 0:
            more = np.empty(need)
            fill_doubles(self.exploration, more)
            self.uniforms = np.concatenate([self.uniforms, more])
        return self.uniforms

    def consumed(self, n_used: int) -> None:
        self.uniforms = self.uniforms[n_used:]

    def noise_rows(self, k_lo: int, out: np.ndarray) -> None:
        """The field's noise of intervals ``k_lo, k_lo + 1, ...`` into the rows of ``out``."""
        filled = 0
        while filled < len(out):
            block, row = divmod(k_lo + filled, NOISE_BLOCK)
            take = min(NOISE_BLOCK - row, len(out) - filled)
            out[filled : filled + take] = self._noise_block(block).upto(row + take)[row : row + take]
            filled += take

    def _noise_block(self, block: int) -> NoiseBlock:
        values = self.noise_blocks.get(block)
        if values is None:
            if self.noise_seed is None:
                self.noise_seed = seed_sequence(self.scenario.seed, "noise")
            values = self.field.noise_block(block, self.noise_seed)
            self.noise_blocks = {b: v for b, v in self.noise_blocks.items() if b == block - 1}
            self.noise_blocks[block] = values
        return values

    # -- outputs of a chunk ----------------------------------------------------------------------------

    def take_log(self, traj: np.ndarray, theta_rows: np.ndarray, thermal_times: np.ndarray) -> None:
        """One chunk's log: trajectory rows (the kernels' columns this controller fills, then the
        backend's), theta rows, and the ``(t, z)`` of the thermal-log steps."""
        self.summary_rows.append(traj[:, self.summary_index].copy())
        if self.trajectory is not None:
            self.trajectory.append(traj.copy())
        theta_rows = theta_rows[:, : 1 + self.theta_size].copy()
        self.theta_rows.append(theta_rows)
        if self.thermal_rows is None and self.writers is None:
            return
        records = [
            record
            for t_s, z_m in thermal_times.tolist()
            for record in self.field.thermal_records(t_s, z_m=z_m)
        ]
        if self.thermal_rows is not None:
            self.thermal_rows.extend(records)
        if self.writers is not None:
            for row in traj:
                self.writers["trajectory"].append(row)
            for record in records:
                self.writers["thermals"].append(record)
            if self.learns:
                for row in theta_rows:
                    self.writers["theta"].append(row)

    def finish(self, s: np.void, theta: np.ndarray, wall_s: float) -> FastResult:
        import pandas as pd

        from soarlab.metrics import summarise

        status = STATUS[int(s["status"])]
        error = ERRORS[int(s["error"])]
        steps = int(s["step"])
        t_end = float(s["t_s"])
        theta_final = (
            theta[: self.theta_size].reshape(self.learner.theta.shape).copy() if self.learns else np.empty(0)
        )
        logged = _Columns(_stack(self.summary_rows, len(self.summary_columns)), self.summary_columns)
        summary = {
            "flight_status": status.value,
            "t_end_s": t_end,
            "control_steps": steps,
            "wall_time_s": wall_s,
            "steps_per_s": steps / wall_s if wall_s > 0 else math.nan,
            **summarise(logged),
        }
        if self.writers is not None:
            _close_run_dir(self, summary, theta_final, status, error)
            self.closed = True
        return FastResult(
            scenario=self.scenario,
            status=status,
            t_end_s=t_end,
            control_steps=steps,
            error=error,
            summary=summary,
            theta_final=theta_final,
            theta_rows=_stack(self.theta_rows, 1 + self.theta_size),
            trajectory=None
            if self.trajectory is None
            else pd.DataFrame(_stack(self.trajectory, len(self.columns)), columns=self.columns),
            thermals=None
            if self.thermal_rows is None
            else pd.DataFrame(self.thermal_rows, columns=sim.THERMAL_COLUMNS),
        )


class _Columns:
    """A log's named columns, read as ``summarise`` reads a DataFrame (``len``, ``in``,
    ``[name].to_numpy()``): the same arrays without building one (a DataFrame costs about 1 ms per
    roll-out, as much as flying a short one)."""

    def __init__(self, rows: np.ndarray, names: Sequence[str]) -> None:
        columns = np.ascontiguousarray(rows.T)  # each column contiguous, as a DataFrame holds it
        self._columns = {name: _Column(columns[i]) for i, name in enumerate(names)}
        self._len = len(rows)

    def __len__(self) -> int:
        return self._len

    def __contains__(self, name: object) -> bool:
        return name in self._columns

    def __getitem__(self, name: str) -> _Column:
        return self._columns[name]


class _Column:
    __slots__ = ("_values",)

    def __init__(self, values: np.ndarray) -> None:
        self._values = values

    def to_numpy(self) -> np.ndarray:
        return self._values


def _stack(chunks: list[np.ndarray], width: int) -> np.ndarray:
    return np.concatenate(chunks) if chunks else np.empty((0, width))


def _point_mass_values(aircraft: PointMassGlider) -> dict[str, float]:
    """The point mass's part of ``layout.PARAMS`` (``point_mass._coefficients``, limits, density)."""
    af = aircraft.airframe
    return {
        "mass_kg": af.mass_kg,
        "wing_area_m2": af.wing_area_m2,
        "CLalpha_per_rad": af.CLalpha_per_rad,
        "alpha0_rad": af.alpha0_rad,
        "CCbeta_per_rad": af.CCbeta_per_rad,
        "CD0": af.CD0,
        "CdL": af.CdL,
        "CLmin": af.CLmin,
        "induced_k": af.induced_k,
        "S_over_SV": af.wing_area_m2 / af.vertical_tail_area_m2,
        "alpha_min_rad": af.alpha_min_rad,
        "alpha_max_rad": af.alpha_max_rad,
        "rho_kgpm3": aircraft.rho_kgpm3,
        "isa": int(aircraft.isa),
        "rk4": int(aircraft.integrator == "rk4"),
    }


def _initial_values(initial: InitialState, aircraft: Any) -> dict[str, float]:
    """The start's part of ``layout.PARAMS`` (the alpha held from the start: the scenario's, else the
    airframe's best glide)."""
    alpha0 = aircraft.airframe.best_glide_alpha_rad() if initial.alpha_rad is None else initial.alpha_rad
    return {
        "init_x_m": initial.x_m,
        "init_y_m": initial.y_m,
        "init_z_m": initial.z_m,
        "init_V_mps": initial.V_mps,
        "init_gamma_rad": initial.gamma_rad,
        "init_chi_rad": wrap_angle_rad(float(initial.heading_rad)),
        "init_alpha_rad": alpha0,
        "init_beta_rad": initial.beta_rad,
        "init_mu_rad": initial.mu_rad,
    }


def _params(rollout: _Rollout) -> np.ndarray:
    """The roll-out's ``layout.PARAMS`` record, read off the reference objects ``sim.build`` made."""
    from soarlab.aircraft.jsbsim import JSBSimGlider  # here: the backend imports the kernels

    flight, scenario, learner = rollout.flight, rollout.scenario, rollout.learner
    aircraft, guard, wind = flight.aircraft, flight.controller, rollout.field
    point_mass = isinstance(aircraft, PointMassGlider)
    if not (point_mass or isinstance(aircraft, JSBSimGlider)) or not isinstance(guard, ArenaGuard):
        raise ParameterError("fast engine: expected a PointMassGlider or JSBSimGlider under an ArenaGuard")
    if point_mass and aircraft.integrator not in ("rk4", "euler"):
        raise ParameterError(f"fast engine: integrator {aircraft.integrator!r} is not transcribed")
    policy = learner.alpha_policy
    timing, initial = scenario.timing, flight.initial
    noise = scenario.atmosphere.noise
    values = _point_mass_values(aircraft) if point_mass else {}
    values |= {
        "physics_dt_s": timing.control_dt_s / timing.physics_substeps,
        "substeps": timing.physics_substeps,
        "n_steps": round(scenario.duration_s / timing.control_dt_s),
        "log_every": rollout.recorder.every,
        "thermal_every": rollout.recorder.thermal_every,
        "theta_every": rollout.recorder.theta_every,
        "thermal_model": wind.model.code,
        "thermal_options": wind.model_option_values,
        "area_m2": wind.area_m2,
        "ambient_north_mps": wind.ambient_wind_mps[0],
        "ambient_east_mps": wind.ambient_wind_mps[1],
        "ambient_up_mps": wind.ambient_wind_mps[2],
        "has_noise": int(noise.horizontal_std_mps > 0.0 or noise.vertical_std_mps > 0.0),
        "inv_noise_dt": 1.0 / wind.noise_dt_s,
        **_controller_values(learner, scenario.controller.type, wind),
        "alpha_mode": policy.mode,
        "alpha_0_rad": policy.alpha_0_rad,
        "alpha_k_q_s": policy.k_q_s,
        "alpha_authority_rad": policy.authority_rad,
        "guard_enabled": int(guard.enabled),
        "arena_radius_m": guard.radius_m,
        "centre_x_m": guard.centre_x_m,
        "centre_y_m": guard.centre_y_m,
        "enter_radius_m": guard.radius_m - guard.hysteresis_m,
        "guard_bank_rad": guard.bank_rad,
        "heading_tolerance_rad": guard.tolerance_rad,
        "max_bank_step_rad": guard._max_step_rad,  # bank_rate * control_dt, not kept elsewhere
        **_initial_values(initial, aircraft),
    }
    record = np.zeros((), dtype=PARAMS)
    for name, value in values.items():
        record[name] = value
    return record


def _controller_values(controller: Any, name: str, field: ThermalField | None = None) -> dict[str, Any]:
    """The controller's part of ``layout.PARAMS``: its code and the parameters its kernels take."""
    from soarlab.control.ekf_thermal import EkfThermal
    from soarlab.control.oracle import Oracle

    values: dict[str, Any] = {"controller": CONTROLLERS.index(name)}
    if isinstance(controller, EkfThermal):
        return values | {"ekf_params": controller.parameters}
    if isinstance(controller, Oracle):
        lanes = 0 if field is None else len(field.scripted) + field.n_thermals
        if lanes > ORACLE_MAX_THERMALS:
            raise ParameterError(
                f"fast engine: the oracle reads at most {ORACLE_MAX_THERMALS} thermals (its table is the "
                f"learner's 9-row scratch), the scenario has {lanes}; fly it on the reference engine"
            )
        return values | {"oracle_params": controller.parameters}
    if isinstance(controller, QLearningController):
        config = controller.config
        gains = config.scales().gains()
        return values | {
            "epsilon": config.epsilon,
            "learning_rate": config.learning_rate,
            "discount": config.discount,
            "dmu_rad": config.dmu_deg * RAD_PER_DEG,
            "dbeta_rad": config.dbeta_deg * RAD_PER_DEG,
            "mu_max_rad": config.mu_max_deg * RAD_PER_DEG,
            "beta_max_rad": config.beta_max_deg * RAD_PER_DEG,
            "gain_zdot": gains[0],
            "gain_gammadot": gains[1],
            "gain_mu": gains[2],
            "gain_beta": gains[3],
            "reward_scale": config.reward_scale,
            "reward_baseline_mps": config.reward_baseline_mps,
            "reading": READINGS[controller.reading].code,
            "n_actions": controller.n_actions,
            "trace_factor": controller.trace_factor if isinstance(controller, QLambdaController) else 0.0,
        }
    if isinstance(controller, CueSarsaController):
        config = controller.config
        decision_steps, interval_s, step_rad, half_levels, max_step_rad = controller.parameters
        return values | {
            "epsilon": config.epsilon,
            "learning_rate": config.learning_rate,
            "discount": config.discount,
            "reward_baseline_mps": config.reward_baseline_mps,
            "cue_decision_steps": decision_steps,
            "cue_interval_s": interval_s,
            "cue_step_rad": step_rad,
            "cue_half_levels": half_levels,
            "cue_max_step_rad": max_step_rad,
            "cue_az_width": config.az_width_mps2,
            "cue_az_levels": config.az_levels,
            "cue_dw_width": config.dw_width_mps,
            "cue_dw_levels": config.dw_levels,
            "cue_climb_width": config.climb_width_mps,
            "cue_climb_levels": config.climb_levels,
            "cue_span_m": config.span_m,
        }
    if isinstance(controller, FixedBank):
        return values | {"fixed_bank_rad": controller.bank_rad}
    if isinstance(controller, ClimbRule):
        bank, threshold, gain, max_step = controller.parameters
        return values | {
            "climb_bank_rad": bank,
            "climb_threshold_mps": threshold,
            "climb_gain": gain,
            "climb_max_step_rad": max_step,
        }
    if isinstance(controller, Straight):
        return values
    raise ParameterError(f"fast engine: controller {type(controller).__name__} has no kernels here")


def _lane_table(scripted: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """A roll-out's thermals as lanes, in the field's window order: an array (lanes, generations + 1,
    ``lanes.LANE_COLUMNS``) with a lane per scripted thermal (rows ``scripted``), then each random
    slot's generations (``ThermalField.slot_lanes``). The extra generation, never born (birth and death
    at +inf), ends every lane (``lanes.refresh_lanes``)."""
    depth = max(slots.shape[1], 2 if len(scripted) else 1)
    table = np.full((len(scripted) + len(slots), depth, len(LANE_COLUMNS)), np.inf)
    table[: len(scripted), 0] = scripted
    table[len(scripted) :, : slots.shape[1]] = slots
    return table


def _seedless(scenario: Scenario) -> Scenario:
    """``scenario`` with its seeds (the scenario's and the controller's) set to 0: roll-outs of one
    batch share it (``scenario.rollouts.rollout_scenario`` changes only those). Compared as JSON, so
    that ``0.0`` and ``-0.0`` differ and a batch finds its template in a dict."""
    update: dict[str, Any] = {"seed": 0}
    if scenario.controller.seed is not None:
        update["controller"] = scenario.controller.model_copy(update={"seed": 0})
    return scenario.model_copy(update=update)


# ---------------------------------------------------------------------------------------------------
# The batch: the arrays the kernels work on, one row per roll-out.


class _Batch:
    def __init__(self, rollouts: list[_Rollout], chunk_steps: int) -> None:
        self.rollouts = rollouts
        self.chunk_steps = chunk_steps
        K = len(rollouts)
        self.params = np.array([r.params for r in rollouts], dtype=PARAMS)
        p = self.params
        self.st = np.zeros(K, dtype=ROLLOUT)
        # Rows as wide as the largest table in the batch (a cue learner's may exceed the Q-learner's).
        theta_width = max([THETA_SIZE, *(r.theta_size for r in rollouts)])
        self.theta = np.zeros((K, theta_width))
        for k, r in enumerate(rollouts):
            if r.learns:
                self.theta[k, : r.theta_size] = r.learner.theta.ravel()
        self.phi_prev = np.zeros((K, N_FEATURES))
        shape = np.max([r.lanes.shape for r in rollouts], axis=0)
        self.lanes = np.full((K, *shape), np.inf)
        for k, r in enumerate(rollouts):
            self.lanes[k, : r.lanes.shape[0], : r.lanes.shape[1]] = r.lanes
        self.gen = np.zeros((K, shape[0]), dtype=np.int64)
        # Noise intervals one chunk can reach, from two before its start to two after its last stage.
        noisy = p["has_noise"] == 1
        intervals = p["inv_noise_dt"] * p["physics_dt_s"] * p["substeps"] * (chunk_steps + 1)
        self.noise = np.zeros((K, math.ceil(float(np.max(intervals[noisy]))) + 5 if noisy.any() else 1, 3))
        self.noise_k0 = np.zeros(K, dtype=np.int64)
        self.uniforms = np.zeros((K, 2 * chunk_steps + 2 + 4096))
        rows = chunk_steps + 2
        self.traj = np.zeros((K, rows // int(np.min(p["log_every"])) + 3, N_COLUMNS))
        self.theta_log = np.zeros((K, rows // int(np.min(p["theta_every"])) + 3, 1 + theta_width))
        self.therm = np.zeros((K, rows // int(np.min(p["thermal_every"])) + 3, 2))
        self.traj_n = np.zeros(K, dtype=np.int64)
        self.theta_n = np.zeros(K, dtype=np.int64)
        self.therm_n = np.zeros(K, dtype=np.int64)
        self.acting = np.full((K, len(ACTING_ROWS), shape[0]), np.nan)  # NaN: no instant asked yet
        self.F = np.zeros((K, 9, N_FEATURES))
        self.q = np.zeros((K, 9))
        self.eff = np.zeros((K, 6))
        self.flying = np.zeros(K, dtype=bool)

    def all_done(self) -> bool:
        return bool(np.all(self.st["done"]))

    def slowest_t_s(self) -> float:
        """The simulated time of the roll-out furthest behind, among those still flying (else the end
        of the longest)."""
        flying = self.st["done"] == 0
        return float(np.min(self.st["t_s"][flying]) if flying.any() else np.max(self.st["t_s"]))

    def feed(self) -> None:
        """Noise rows and exploration uniforms for the next chunk of every roll-out still flying."""
        self.flying = self.st["done"] == 0
        for k in np.flatnonzero(self.flying):
            r, s, p = self.rollouts[k], self.st[k], self.params[k]
            # The chunk's steps, at most: a short flight draws only the noise and uniforms it reaches.
            steps = min(self.chunk_steps, int(p["n_steps"]) - int(s["step"]) + 1)
            if p["has_noise"]:
                self.noise_k0[k] = max(math.floor(float(s["t_s"]) * float(p["inv_noise_dt"])) - 2, 0)
                reach = float(p["inv_noise_dt"] * p["physics_dt_s"] * p["substeps"]) * (steps + 1)
                rows = min(math.ceil(reach) + 5, len(self.noise[k]))
                r.noise_rows(int(self.noise_k0[k]), self.noise[k, :rows])
                self.noise[k, rows:] = np.nan  # never reached; NaN would end the flight, not mislead it
            values = r.uniforms_for(steps)
            self.uniforms[k, : len(values)] = values
            s["u_next"] = 0
            s["u_len"] = len(values)
        self.traj_n[:] = 0
        self.theta_n[:] = 0
        self.therm_n[:] = 0

    def kernel_arguments(self) -> tuple:
        return (
            self.params, self.st, self.theta, self.phi_prev, self.lanes, self.gen, self.noise,
            self.noise_k0, self.uniforms, self.chunk_steps, self.traj, self.traj_n, self.theta_log,
            self.theta_n, self.therm, self.therm_n, self.acting, self.F, self.q, self.eff,
        )  # fmt: skip

    def drain(self) -> None:
        for k in np.flatnonzero(self.flying):
            r = self.rollouts[k]
            r.consumed(int(self.st[k]["u_next"]))
            r.take_log(
                self.traj[k, : self.traj_n[k], : r.width],
                self.theta_log[k, : self.theta_n[k]],
                self.therm[k, : self.therm_n[k]],
            )


# ---------------------------------------------------------------------------------------------------
# Run directories, as soarlab.sim.run writes them.


def _open_run_dir(rollout: _Rollout, out_dir: Path) -> dict[str, Any]:
    from soarlab import runs
    from soarlab.scenario.load import scenario_to_dict

    out_dir.mkdir(parents=True, exist_ok=True)
    rollout.resolved = scenario_to_dict(rollout.scenario)
    runs.atomic_write_json(
        out_dir / runs.MANIFEST, runs.manifest(rollout.resolved, status="incomplete", reason="running")
    )
    fmt = rollout.scenario.logging.format
    theta_columns = ("t_s", *(f"theta_{i}" for i in range(rollout.theta_size)))
    writers = {
        "trajectory": runs.TableWriter(out_dir / "trajectory", rollout.columns, fmt),
        "thermals": runs.TableWriter(out_dir / "thermals", sim.THERMAL_COLUMNS, fmt),
    }
    if rollout.learns:
        writers["theta"] = runs.TableWriter(out_dir / "theta", theta_columns, fmt)
    return writers


def _abandon_run_dir(rollout: _Rollout, reason: str) -> None:
    """An interrupted roll-out's run directory: its logs so far closed (readable), its manifest marked
    incomplete with ``reason``."""
    from soarlab import runs

    tables = {name: writer.close().name for name, writer in rollout.writers.items()}
    runs.atomic_write_json(
        rollout.out_dir / runs.MANIFEST,
        runs.manifest(
            rollout.resolved, status="incomplete", reason=reason, tables=tables, engine="soarlab.fast"
        ),
    )
    rollout.closed = True


def _close_run_dir(
    rollout: _Rollout, summary: dict[str, Any], theta: np.ndarray, status: FlightStatus, error: str
) -> None:
    from soarlab import runs

    out_dir, learner = rollout.out_dir, rollout.learner
    tables = {name: writer.close().name for name, writer in rollout.writers.items()}
    if isinstance(learner, CueSarsaController):
        save_table(out_dir / "theta_final.json", theta, learner.config)
    elif rollout.learns:
        scales = learner.config.scales()
        save_theta(out_dir / "theta_final.json", theta, reading=learner.reading, scales=scales)
    runs.atomic_write_json(out_dir / runs.SUMMARY, summary)
    runs.atomic_write_json(
        out_dir / runs.MANIFEST,
        runs.manifest(
            rollout.resolved,
            status="incomplete" if error else "complete",
            reason=f"error: {error}" if error else "",
            flight_status=status.value,
            tables=tables,
            engine="soarlab.fast",
        ),
    )
