"""The simulation loop: scenario -> thermal field + aircraft backend + controller -> streamed log.

Reads top to bottom: ``build`` turns a validated scenario into objects (every random stream spawned from
the one scenario seed, one per purpose), ``fly`` runs the 1 kHz observe-and-control loop, and ``run``
wraps it with a run directory, a progress bar and the summary. Physics substeps divide each control
period; the controller sees every control step; the log keeps every ``log_every``-th one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from soarlab.aircraft.base import Aircraft, AircraftState, Command, FlightStatus, FlyableRange, InitialState
from soarlab.aircraft.registry import build_aircraft
from soarlab.control.arena import ArenaGuard
from soarlab.control.registry import build_controller
from soarlab.errors import ParameterError, SoarlabError
from soarlab.scenario.schema import Scenario
from soarlab.seeding import generator, seed_sequence

if TYPE_CHECKING:
    from soarlab.atmosphere.field import ThermalField

STATE_COLUMNS = tuple(name for name in AircraftState._fields if name != "status")
COMMAND_COLUMNS = ("cmd_alpha_rad", "cmd_beta_rad", "cmd_mu_rad")
THERMAL_COLUMNS = ("t_s", "thermal_id", "x_m", "y_m", "w_star_mps", "zi_m", "c", "r2_m")


@dataclass(frozen=True)
class Flight:
    """The objects one scenario builds."""

    scenario: Scenario
    field: ThermalField
    aircraft: Aircraft
    controller: ArenaGuard
    initial: InitialState

    @property
    def learner(self) -> Any:
        return self.controller.inner


@dataclass(frozen=True)
class FlightOutcome:
    status: FlightStatus
    t_end_s: float
    steps: int
    wall_s: float
    interrupted: str = ""


def build_field(scenario: Scenario) -> ThermalField:
    from soarlab.atmosphere.field import ThermalField

    return ThermalField.from_config(
        scenario.atmosphere,
        arena_radius_m=scenario.arena.radius_m,
        thermal_seed=seed_sequence(scenario.seed, "thermals"),
        noise_seed=seed_sequence(scenario.seed, "noise"),
    )


def initial_state(scenario: Scenario) -> InitialState:
    """The scenario's start, with the optional random heading and offset from the initial-state stream."""
    cfg = scenario.initial
    drawn = cfg.random_heading or cfg.random_offset_m > 0.0
    rng = generator(scenario.seed, "initial_state") if drawn else None
    heading_deg = rng.uniform(0.0, 360.0) if cfg.random_heading else cfg.heading_deg
    x_m, y_m = cfg.x_m, cfg.y_m
    if cfg.random_offset_m > 0.0:
        radius = cfg.random_offset_m * math.sqrt(rng.uniform())
        angle = rng.uniform(0.0, 2.0 * math.pi)
        x_m, y_m = x_m + radius * math.cos(angle), y_m + radius * math.sin(angle)
    return InitialState(
        x_m=x_m,
        y_m=y_m,
        z_m=cfg.z_m,
        V_mps=cfg.V_mps,
        heading_rad=math.radians(heading_deg),
        gamma_rad=math.radians(cfg.gamma_deg),
        alpha_rad=None if cfg.alpha_deg is None else math.radians(cfg.alpha_deg),
        beta_rad=math.radians(cfg.beta_deg),
        mu_rad=math.radians(cfg.mu_deg),
    )


def build(scenario: Scenario) -> Flight:
    """Turn a validated scenario into its field, aircraft and (guarded) controller."""
    field = build_field(scenario)
    aircraft = build_aircraft(scenario.backend, field, scenario.aircraft.airframe, scenario.aircraft.options)
    check_alpha_range(scenario, aircraft.airframe)
    alpha_cfg = scenario.controller.alpha
    inner = build_controller(
        scenario.controller.type,
        scenario.controller.params,
        alpha_rad=None if alpha_cfg.alpha_deg is None else math.radians(alpha_cfg.alpha_deg),
        alpha_mode=alpha_cfg.mode,
        alpha_damping_gain_s=alpha_cfg.damping_gain_s,
        airframe=aircraft.airframe,
        rng=generator(
            scenario.seed if scenario.controller.seed is None else scenario.controller.seed, "exploration"
        ),
        control_dt_s=scenario.timing.control_dt_s,
        field=field,
        sensor_rng=generator(scenario.seed, "cue_noise"),
    )
    if scenario.controller.warm_start is not None:
        inner.load_theta(scenario.controller.warm_start)
    guard = scenario.arena.guard
    controller = ArenaGuard(
        inner,
        arena_radius_m=scenario.arena.radius_m,
        bank_rad=math.radians(guard.bank_deg),
        hysteresis_m=guard.hysteresis_m,
        enabled=guard.enabled,
        control_dt_s=scenario.timing.control_dt_s,
    )
    return Flight(scenario, field, aircraft, controller, initial_state(scenario))


def check_alpha_range(scenario: Scenario, airframe: FlyableRange | None) -> None:
    """Refuse a start alpha or a held alpha outside the airframe's flyable range.

    Both backends end a flight with status STALL once the air-relative alpha leaves
    ``[airframe.alpha_min_rad, airframe.alpha_max_rad]`` (``BeelerAirframe``; ``JSBSimAirframe`` has its
    own range per airframe), so such a value would stall at the first step. ``controller.alpha.alpha_deg``
    is the alpha every alpha mode holds or damps about (``soarlab.control.alpha``). An airframe without
    the range (a backend of another kind, ``airframe`` None) is not checked.
    """
    if airframe is None:
        return
    low_rad, high_rad, name = airframe.alpha_min_rad, airframe.alpha_max_rad, airframe.name
    low_deg, high_deg = math.degrees(low_rad), math.degrees(high_rad)
    for key, value_deg in (
        ("initial.alpha_deg", scenario.initial.alpha_deg),
        ("controller.alpha.alpha_deg", scenario.controller.alpha.alpha_deg),
    ):
        if value_deg is not None and not low_rad <= math.radians(value_deg) <= high_rad:
            raise ParameterError(
                f"{key}: must be within the flyable range of airframe {name!r} on {scenario.backend}, "
                f"[{low_deg:g}, {high_deg:g}] deg (outside it the flight stalls at once), "
                f"got {value_deg:g} deg"
            )


class Recorder:
    """Decimated logging of the trajectory, the thermals and theta into ``TableWriter``s."""

    def __init__(self, flight: Flight, out_dir: Path | None) -> None:
        from soarlab.runs import TableWriter

        cfg = flight.scenario.logging
        dt = flight.scenario.timing.control_dt_s
        self.every = max(1, round(1.0 / (cfg.rate_hz * dt)))
        self.thermal_every = max(1, round(1.0 / (cfg.thermal_rate_hz * dt)))
        self.theta_every = max(1, round(1.0 / (cfg.theta_rate_hz * dt)))
        self.flight = flight
        self.controller_keys = tuple(flight.controller.log_fields())
        self.backend_fields: Callable[[], dict[str, float]] = flight.aircraft.log_fields
        self.backend_keys = tuple(self.backend_fields())
        theta = flight.learner.theta
        self.theta_size = 0 if theta is None else int(theta.size)
        self.writers: dict[str, TableWriter] = {}
        self.last_step = self.last_thermal_step = self.last_theta_step = -1
        if out_dir is None:
            return
        fmt = cfg.format
        self.writers["trajectory"] = TableWriter(
            out_dir / "trajectory",
            STATE_COLUMNS + COMMAND_COLUMNS + self.controller_keys + self.backend_keys,
            fmt,
        )
        self.writers["thermals"] = TableWriter(out_dir / "thermals", THERMAL_COLUMNS, fmt)
        if self.theta_size:
            columns = ("t_s", *(f"theta_{i}" for i in range(self.theta_size)))
            self.writers["theta"] = TableWriter(out_dir / "theta", columns, fmt)

    def record(self, step: int, state: AircraftState, command: Command, *, force: bool = False) -> None:
        if not self.writers:
            return
        if force or step % self.every == 0:
            self.last_step = step
            row = [getattr(state, name) for name in STATE_COLUMNS]
            row += [command.alpha_rad, command.beta_rad, command.mu_rad]
            fields = self.flight.controller.log_fields()
            row += [float(fields[key]) for key in self.controller_keys]
            if self.backend_keys:
                extra = self.backend_fields()
                row += [float(extra[key]) for key in self.backend_keys]
            self.writers["trajectory"].append(row)
        # The final forced record adds a thermal or theta row only if its own grid skipped this step.
        if step % self.thermal_every == 0 or (force and step != self.last_thermal_step):
            self.last_thermal_step = step
            for thermal in self.flight.field.thermal_records(state.t_s, z_m=state.z_m):
                self.writers["thermals"].append(thermal)
        if self.theta_size and (step % self.theta_every == 0 or (force and step != self.last_theta_step)):
            self.last_theta_step = step
            self.writers["theta"].append([state.t_s, *self.flight.learner.theta.ravel()])

    def close(self) -> dict[str, str]:
        return {name: writer.close().name for name, writer in self.writers.items()}


def fly_period(aircraft: Aircraft, command: Command, substeps: int, physics_dt_s: float) -> AircraftState:
    """One control period of physics: ``substeps`` steps of ``physics_dt_s`` holding ``command``, cut
    short when the flight ends (the loop's, and the Gymnasium environment's, step)."""
    for _ in range(substeps):
        state = aircraft.step(command, physics_dt_s)
        if state.status is not FlightStatus.FLYING:
            break
    return state


def fly(
    flight: Flight,
    recorder: Recorder,
    *,
    on_progress: Callable[[float], None] | None = None,
) -> FlightOutcome:
    """Fly until the scenario's duration, ground contact or a failure status."""
    scenario = flight.scenario
    control_dt = scenario.timing.control_dt_s
    substeps = scenario.timing.physics_substeps
    physics_dt = control_dt / substeps
    n_steps = round(scenario.duration_s / control_dt)
    progress_every = max(1, round(1.0 / control_dt))
    aircraft, controller = flight.aircraft, flight.controller
    flying = FlightStatus.FLYING  # a local: an enum attribute lookup costs ~0.2 us, twice a step

    started = time.perf_counter()
    state = aircraft.reset(flight.initial)
    command = controller.reset(state)
    recorder.record(0, state, command, force=True)
    # A start the backend already reports as ended (stalled by the wind there, say) ends the flight at
    # t = 0 like any later stall: a normal end with its status, and no step is flown.
    if state.status is not flying:
        n_steps = 0
    step = 0
    interrupted = ""
    try:
        for step in range(1, n_steps + 1):
            # --- physics -------------------------------------------------------------------------
            state = fly_period(aircraft, command, substeps, physics_dt)
            if state.status is not flying:
                break
            # --- control: observe, learn, act ------------------------------------------------------
            command = controller.act(state)
            recorder.record(step, state, command)
            if on_progress is not None and step % progress_every == 0:
                on_progress(state.t_s)
    except KeyboardInterrupt:
        interrupted = "interrupted by the user (Ctrl-C)"
    except SoarlabError as error:
        interrupted = f"error: {error}"
    finally:
        if recorder.last_step != step:  # the final state: end of flight, failure or interruption
            recorder.record(step, state, command, force=True)
    return FlightOutcome(state.status, state.t_s, step, time.perf_counter() - started, interrupted)


@dataclass(frozen=True)
class RunResult:
    run_dir: Path | None
    outcome: FlightOutcome
    summary: dict[str, Any]


def run(
    scenario: Scenario,
    out_dir: Path | None,
    *,
    progress: bool = True,
    flight: Flight | None = None,
) -> RunResult:
    """Fly one scenario and write its run directory (manifest, logs, summary; the command draws the
    figures from them, ``report.run_figures``).

    The manifest says ``incomplete`` with the reason ``running`` (and this process's identity, see
    ``soarlab.runs.manifest``) while the flight is in progress, and ``complete`` only once every file is
    written. Any abnormal end rewrites it as ``incomplete`` with the reason, then re-raises: Ctrl-C, a
    soarlab error mid-flight or in ``aircraft.reset``, any other exception, and a log holding a
    non-finite state (NaN or inf), which is raised as a SoarlabError. The logs written up to then stay
    readable. ``flight`` is what ``build(scenario)`` returned, when the caller built it already (to check
    it before creating the run directory).
    """
    import contextlib

    from soarlab import runs
    from soarlab.metrics import summarise
    from soarlab.scenario.load import scenario_to_dict

    flight = build(scenario) if flight is None else flight
    resolved = scenario_to_dict(scenario)
    tables: dict[str, str] = {}
    flight_status: dict[str, str] = {}

    def write_manifest(status: str, reason: str) -> None:
        if out_dir is not None:
            manifest = runs.manifest(resolved, status=status, reason=reason, **flight_status, tables=tables)
            runs.atomic_write_json(out_dir / runs.MANIFEST, manifest)

    write_manifest("incomplete", runs.RUNNING)
    try:
        recorder = Recorder(flight, out_dir)
        bar = progress_bar(scenario, enabled=progress)
        try:
            outcome = fly(flight, recorder, on_progress=progress_to(bar))
        finally:
            tables.update(recorder.close())
            if bar is not None:
                bar.close()
        flight_status["flight_status"] = outcome.status.value
        learner = flight.learner
        if out_dir is not None and learner.theta is not None:
            learner.save_theta(out_dir / "theta_final.json")
        summary: dict[str, Any] = {}
        non_finite = ""
        if out_dir is not None:
            traj = runs.read_trajectory(out_dir)
            non_finite = runs.non_finite_state(traj, STATE_COLUMNS)
            summary = {
                "flight_status": outcome.status.value,
                "t_end_s": outcome.t_end_s,
                "control_steps": outcome.steps,
                "wall_time_s": outcome.wall_s,
                "steps_per_s": outcome.steps / outcome.wall_s if outcome.wall_s > 0 else math.nan,
                **summarise(traj),
            }
            runs.atomic_write_json(out_dir / runs.SUMMARY, summary)
        reason = outcome.interrupted or (f"error: {non_finite}" if non_finite else "")
        write_manifest("incomplete" if reason else "complete", reason)
    except BaseException as error:
        with contextlib.suppress(Exception):  # the original error is the one to report
            write_manifest("incomplete", runs.end_reason(error))
        raise
    if outcome.interrupted.startswith("interrupted"):
        raise KeyboardInterrupt
    if reason:
        # The manifest's reason says "error: ..."; the CLI adds its own "error:".
        raise SoarlabError(reason.removeprefix("error: "))
    return RunResult(out_dir, outcome, summary)


def progress_to(bar: Any) -> Callable[[float], None] | None:
    """The ``on_progress`` that moves ``bar`` (if any) to the simulated time reached."""
    if bar is None:
        return None
    reached = [0.0]

    def advance(t_s: float) -> None:
        t_s = min(t_s, bar.total)  # the last step may end a rounding past the duration
        bar.update(t_s - reached[0])
        reached[0] = t_s

    return advance


def progress_bar(scenario: Scenario, *, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=scenario.duration_s,
        unit="sim-s",
        desc=f"{scenario.id} ({scenario.backend})",
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} sim-s [{elapsed}<{remaining}]",
        leave=False,
    )
