"""The scenario file schema: typed, unit-carrying keys, validated on load (pydantic v2).

Every model forbids unknown keys and is frozen. Angles are given in degrees in files (``_deg``) and
converted to radians where the objects are built (``soarlab.sim``). Controller and backend parameters
are validated by the constructors they are passed to, so their names live in one place only; the
airframe's flyable alpha range is checked there too (``soarlab.sim.build``), since only the built
aircraft knows it.

Numbers are strict about booleans: pydantic (and ``float()`` in the constructors' checks) would read a
YAML ``true`` (or ``yes``, ``on``) as 1, so ``Number``/``Integer`` fields and controller parameters
refuse one, naming the key. An integer is still a valid ``Number``.

Every number has bounds that keep a flight finite in time, memory and arithmetic: a speed, updraft or
length far outside any glider's world (``1e308``) would overflow to inf and NaN, a denormal step or rate
(``1e-320``) would overflow ``1 / x`` or never end. The bounds are generous physical limits, stated with
each field; the cross-key checks at the end make the durations, steps and log rates fit together (whole
numbers of steps, never rounded) and bound the step and thermal-respawn counts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from soarlab.errors import SoarlabError, did_you_mean, short

SCHEMA_VERSION = 1

MAX_CONTROL_STEPS = 100_000_000
"""``duration_s / timing.control_dt_s`` at most: 28 simulated hours at 1 kHz, some ten minutes of the fast
engine and hours of the reference loop; beyond it a flight cannot end in bounded time."""
MAX_PHYSICS_STEPS = 1_000_000_000
"""``duration_s / timing.control_dt_s * timing.physics_substeps`` at most."""
MAX_THERMAL_GENERATIONS = 100_000
"""Random thermals drawn over a flight at most (``count`` slots, each respawned every ``t_off + t_life``):
each generation is drawn and kept, so a respawn rate without bound would exhaust time and memory."""
MAX_SEED = 2**63 - 1
"""Seeds are stored in int64 columns (batch and sweep tables)."""
STEP_TOLERANCE = 1e-9
"""Relative tolerance of "a whole number of steps": ``100 / 0.001`` is 100000.00000000001 in floats."""


def _refuse_booleans(message: str) -> Callable[[Any], Any]:
    """A before-validator raising ``message`` (formatted with the value) for a boolean."""

    def check(value: Any) -> Any:
        if isinstance(value, bool):
            raise ValueError(message.format(value=value))
        return value

    return check


Number = Annotated[float, BeforeValidator(_refuse_booleans("expected a number, got {value!r} (a boolean)"))]
Integer = Annotated[int, BeforeValidator(_refuse_booleans("expected an integer, got {value!r} (a boolean)"))]
ControllerParameter = Annotated[
    Any,
    BeforeValidator(
        _refuse_booleans("expected a number or a string, got {value!r}: no controller parameter is a boolean")
    ),
]


def whole_steps(span: float, step: float) -> int | None:
    """``span / step`` if it is a whole number >= 1 (within ``STEP_TOLERANCE``), else None."""
    ratio = span / step
    if not math.isfinite(ratio) or ratio < 1.0 - STEP_TOLERANCE:
        return None
    n = round(ratio)
    return n if abs(ratio - n) <= STEP_TOLERANCE * n else None


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _check_range(name: str, pair: tuple[float, float]) -> tuple[float, float]:
    low, high = pair
    if low > high:
        raise ValueError(f"{name}: low must be <= high, got [{low}, {high}]")
    return pair


class AircraftConfig(_Model):
    airframe: str | None = Field(
        default=None, description="Airframe name; None means the backend's default (beeler_glider)."
    )
    options: dict[str, Any] = Field(
        default_factory=dict, description="Backend-specific options, checked by the backend."
    )


class InitialConfig(_Model):
    x_m: Number = Field(default=0.0, ge=-1e6, le=1e6)
    y_m: Number = Field(default=0.0, ge=-1e6, le=1e6)
    z_m: Number = Field(
        default=300.0,
        gt=0.0,
        le=30_000.0,
        description="Above ground; 30 km is above the glider altitude record (23.2 km, 2018).",
    )
    V_mps: Number = Field(
        default=15.0,
        ge=0.1,
        le=100.0,
        description="100 m/s is far beyond any sailplane's never-exceed speed (about 75 m/s at most).",
    )
    heading_deg: Number = Field(default=0.0, ge=-360.0, le=360.0)
    gamma_deg: Number = Field(
        default=0.0, gt=-90.0, lt=90.0, description="Not vertical: the heading rate divides by cos(gamma)."
    )
    alpha_deg: Number | None = Field(default=None, description="None: the airframe's best-glide alpha.")
    mu_deg: Number = Field(default=0.0, ge=-90.0, le=90.0)
    beta_deg: Number = Field(
        default=0.0, gt=-90.0, lt=90.0, description="The point mass's rates divide by cos(beta)."
    )
    random_heading: bool = Field(
        default=False, description="Draw the heading uniformly from the initial-state stream."
    )
    random_offset_m: Number = Field(
        default=0.0, ge=0.0, le=1e6, description="Offset the start uniformly within this horizontal radius."
    )


class GuardConfig(_Model):
    enabled: bool = True
    bank_deg: Number = Field(
        default=25.0,
        ge=1.0,
        le=85.0,
        description="Below 1 deg the turn back is kilometres wide; above 85 deg it needs more than 11 g.",
    )
    hysteresis_m: Number = Field(default=20.0, ge=0.0, le=1e6)


class ArenaConfig(_Model):
    radius_m: Number = Field(
        default=550.0, ge=1.0, le=1e6, description="The paper's arena is 1100 m wide; 1 m to 1000 km."
    )
    guard: GuardConfig = GuardConfig()


class TimingConfig(_Model):
    control_dt_s: Number = Field(
        default=0.001, ge=1e-5, le=1.0, description="The paper: 1 kHz; 10 us to 1 s."
    )
    physics_substeps: Integer = Field(default=1, ge=1, le=1000)


class NoiseConfig(_Model):
    horizontal_std_mps: Number = Field(default=0.0, ge=0.0, le=20.0)
    vertical_std_mps: Number = Field(default=0.0, ge=0.0, le=20.0)
    dt_s: Number = Field(default=0.001, ge=1e-6, le=1e4, description="Noise is piecewise constant over dt_s.")


class WindConfig(_Model):
    north_mps: Number = Field(default=0.0, ge=-50.0, le=50.0)
    east_mps: Number = Field(default=0.0, ge=-50.0, le=50.0)
    up_mps: Number = Field(default=0.0, ge=-50.0, le=50.0)


THERMAL_BOUNDS: dict[str, tuple[float, float]] = {
    "w_star_mps": (1e-3, 20.0),
    "zi_m": (10.0, 10_000.0),
    "vx_mps": (-50.0, 50.0),
    "vy_mps": (-50.0, 50.0),
    "t_off_s": (0.0, 1e7),
    "t_life_s": (1e-3, 1e7),
    "xi": (1e-3, 1.0),
}
"""[low, high] of every thermal parameter. Allen's convective velocity scale w* is a few m/s (20 m/s is
beyond any measured); a mixing depth zi of 10 m to 10 km; drift as fast as the strongest wind; a life
from 1 ms (the default control step: a shorter thermal is never seen) to 115 days; the life-cycle shape
xi from 1e-3 to 1. Far below the lows (a denormal life or xi) the life-cycle constants ``(1 + xi) /
t_life`` and ``pi T' / xi`` overflow to inf, and an unbounded w* or drift overflows the field."""


def _check_bounds(name: str, value: float) -> float:
    low, high = THERMAL_BOUNDS[name]
    if not low <= value <= high:
        raise ValueError(f"must be in [{low:g}, {high:g}], got {value!r}")
    return value


class ThermalRangesConfig(_Model):
    """Ranges [low, high] that a respawned (or initial random) thermal's parameters are drawn from."""

    w_star_mps: tuple[Number, Number] = (2.56, 2.56)
    zi_m: tuple[Number, Number] = (1401.0, 1401.0)
    vx_mps: tuple[Number, Number] = (0.0, 0.0)
    vy_mps: tuple[Number, Number] = (0.0, 0.0)
    t_off_s: tuple[Number, Number] = (0.0, 30.0)
    t_life_s: tuple[Number, Number] = (300.0, 600.0)
    xi: tuple[Number, Number] = (0.2, 0.8)

    @field_validator("w_star_mps", "zi_m", "vx_mps", "vy_mps", "t_off_s", "t_life_s", "xi")
    @classmethod
    def _within_bounds(cls, pair: tuple[float, float], info: Any) -> tuple[float, float]:
        for value in pair:
            _check_bounds(info.field_name, value)
        return _check_range(info.field_name, pair)


class ScriptedThermalConfig(_Model):
    """A thermal with fixed parameters and birth time (the paper's scenarios); it is not respawned."""

    x_m: Number = Field(ge=-1e6, le=1e6)
    y_m: Number = Field(ge=-1e6, le=1e6)
    w_star_mps: Number = 2.56
    zi_m: Number = 1401.0
    vx_mps: Number = 0.0
    vy_mps: Number = 0.0
    t_birth_s: Number = Field(default=0.0, ge=-1e7, le=1e7)
    t_off_s: Number = 0.0
    t_life_s: Number = 600.0
    xi: Number = 0.5

    @field_validator("w_star_mps", "zi_m", "vx_mps", "vy_mps", "t_off_s", "t_life_s", "xi")
    @classmethod
    def _within_bounds(cls, value: float, info: Any) -> float:
        return _check_bounds(info.field_name, value)


class ThermalsConfig(_Model):
    count: Integer = Field(
        default=0, ge=0, le=1000, description="Random thermals kept alive (respawned on death)."
    )
    ranges: ThermalRangesConfig = ThermalRangesConfig()
    scripted: tuple[ScriptedThermalConfig, ...] = Field(
        default=(), max_length=1000, description="At most 1000: checking their overlaps is quadratic."
    )


class ThermalModelConfig(_Model):
    """Which thermal model the field's thermals follow (``soarlab.atmosphere.registry``), and its options."""

    type: str = Field(default="allen", description="allen (Allen 2006, the paper's) or bell (Gaussian).")
    options: dict[str, Number] = Field(
        default_factory=dict, description="The model's own options, e.g. bell: radius_m, sink_mps."
    )


class AtmosphereConfig(_Model):
    model: ThermalModelConfig = ThermalModelConfig()
    thermals: ThermalsConfig = ThermalsConfig()
    noise: NoiseConfig = NoiseConfig()
    wind_mps: WindConfig = Field(default=WindConfig(), description="Uniform ambient wind (north, east, up).")


class AlphaConfig(_Model):
    """How alpha is set. ``constant`` holds the commanded alpha, measured from the inertial velocity as in
    Beeler (2003) and the paper; ``damped`` subtracts a gammadot damping term; ``air_relative`` holds the
    angle to the air-relative velocity, as a statically stable airframe does by weathercocking;
    ``air_relative_damped`` holds that angle damped on gammadot (the paper's suggested low-level loop)."""

    mode: Literal["constant", "damped", "air_relative", "air_relative_damped"] = "constant"
    alpha_deg: Number | None = Field(default=None, description="None: the airframe's best-glide alpha.")
    damping_gain_s: Number | None = Field(
        default=None,
        ge=0.0,
        le=100.0,
        description="alpha -= gain * gammadot (damped mode); None: the policy's default.",
    )


class ControllerConfig(_Model):
    type: str = "qlearning"
    params: dict[str, ControllerParameter] = Field(
        default_factory=dict, description="Checked by the controller."
    )
    alpha: AlphaConfig = AlphaConfig()
    warm_start: str | None = Field(default=None, description="Path of a saved theta to start from.")
    seed: Integer | None = Field(
        default=None, ge=0, le=MAX_SEED, description="Exploration seed; None: spawned from the scenario seed."
    )

    @field_validator("type")
    @classmethod
    def _known_controller(cls, name: str) -> str:
        from soarlab.control.registry import controller_names

        if name not in controller_names():
            names = controller_names()
            raise ValueError(f"expected one of {names}, got {short(name)}{did_you_mean(name, names)}")
        return name


class LoggingConfig(_Model):
    rate_hz: Number = Field(
        default=50.0, gt=0.0, description="Trajectory rows per simulated second (<= the control rate)."
    )
    thermal_rate_hz: Number = Field(default=1.0, gt=0.0)
    theta_rate_hz: Number = Field(default=10.0, gt=0.0)
    format: Literal["parquet", "csv"] = "parquet"
    figures: bool = True


class Scenario(_Model):
    """One scenario file. ``id`` names it; ``version`` is the schema version it was written for."""

    id: str = Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.-]+$")
    version: Annotated[
        Literal[1], BeforeValidator(_refuse_booleans("expected 1, got {value!r} (a boolean)"))
    ] = SCHEMA_VERSION
    description: str = ""
    seed: Integer = Field(ge=0, le=MAX_SEED)
    backend: str = "pointmass"
    duration_s: Number = Field(gt=0.0, le=1e7)
    aircraft: AircraftConfig = AircraftConfig()
    initial: InitialConfig = InitialConfig()
    arena: ArenaConfig = ArenaConfig()
    timing: TimingConfig = TimingConfig()
    atmosphere: AtmosphereConfig = AtmosphereConfig()
    controller: ControllerConfig = ControllerConfig()
    logging: LoggingConfig = LoggingConfig()

    @field_validator("backend")
    @classmethod
    def _known_backend(cls, name: str) -> str:
        from soarlab.aircraft.registry import backend_names

        if name not in backend_names():
            raise ValueError(
                f"expected one of {backend_names()}, got {short(name)}{did_you_mean(name, backend_names())}"
            )
        return name

    @model_validator(mode="after")
    def _hysteresis_inside(self) -> Scenario:
        """The guard hands back control ``hysteresis_m`` inside the edge (``soarlab.control.arena``)."""
        guard = self.arena.guard
        if guard.hysteresis_m >= self.arena.radius_m:
            raise ValueError(
                f"arena.guard.hysteresis_m: must be < arena.radius_m ({self.arena.radius_m:g}), "
                f"got {guard.hysteresis_m!r}"
            )
        return self

    @model_validator(mode="after")
    def _gain_only_when_damped(self) -> Scenario:
        alpha = self.controller.alpha
        if alpha.mode in ("constant", "air_relative") and alpha.damping_gain_s not in (None, 0.0):
            raise ValueError(
                f"controller.alpha.damping_gain_s: only for the damped alpha modes (damped, "
                f"air_relative_damped), got {alpha.damping_gain_s!r} with mode {alpha.mode!r}"
            )
        return self

    @model_validator(mode="after")
    def _start_inside_arena(self) -> Scenario:
        r = math.hypot(self.initial.x_m, self.initial.y_m) + self.initial.random_offset_m
        if r > self.arena.radius_m:
            raise ValueError(
                f"initial: the start ({r:.1f} m from the centre) lies outside the arena "
                f"(arena.radius_m = {self.arena.radius_m})"
            )
        return self

    @model_validator(mode="after")
    def _steps_fit(self) -> Scenario:
        """The flight is a whole number of control steps, at least one, and a bounded number of control and
        physics steps: a duration is never rounded to the step, nor a step too fine to end."""
        dt_s, substeps = self.timing.control_dt_s, self.timing.physics_substeps
        ratio = self.duration_s / dt_s
        if ratio > MAX_CONTROL_STEPS * (1.0 + STEP_TOLERANCE):
            raise ValueError(
                f"duration_s / timing.control_dt_s: {self.duration_s:g} s / {dt_s:g} s = {ratio:.4g} control "
                f"steps, expected at most {MAX_CONTROL_STEPS:.0e} (a shorter flight or a longer step)"
            )
        steps = whole_steps(self.duration_s, dt_s)
        if steps is None:
            if ratio < 1.0:
                raise ValueError(
                    f"duration_s: must be at least one control step (timing.control_dt_s = {dt_s:g} s), "
                    f"got {self.duration_s!r}"
                )
            low, high = math.floor(ratio) * dt_s, math.ceil(ratio) * dt_s
            raise ValueError(
                f"duration_s: must be a whole number of control steps (timing.control_dt_s = {dt_s:g} s), "
                f"got {self.duration_s!r} = {ratio:.6g} steps; expected e.g. {low:.10g} or {high:.10g}"
            )
        if steps * substeps > MAX_PHYSICS_STEPS:
            raise ValueError(
                f"timing.physics_substeps: {steps} control steps x {substeps} substeps = "
                f"{steps * substeps:.4g} physics steps, expected at most {MAX_PHYSICS_STEPS:.0e}"
            )
        return self

    @model_validator(mode="after")
    def _respawns_bounded(self) -> Scenario:
        """Each random thermal slot is respawned every ``t_off_s + t_life_s``; the shortest cycle the
        ranges allow bounds how many generations the flight may draw."""
        thermals = self.atmosphere.thermals
        if thermals.count == 0:
            return self
        ranges = thermals.ranges
        cycle_s = ranges.t_off_s[0] + ranges.t_life_s[0]
        generations = thermals.count * (math.ceil(self.duration_s / cycle_s) + 1)
        if generations > MAX_THERMAL_GENERATIONS:
            raise ValueError(
                f"atmosphere.thermals: {thermals.count} thermal(s) respawned as often as every "
                f"{cycle_s:g} s (ranges.t_off_s low + ranges.t_life_s low) over duration_s = "
                f"{self.duration_s:g} s draw up to {generations:.4g} thermals, expected at most "
                f"{MAX_THERMAL_GENERATIONS}; raise the lows of ranges.t_life_s or ranges.t_off_s, "
                "or lower atmosphere.thermals.count"
            )
        return self

    @model_validator(mode="after")
    def _thermal_model_known(self) -> Scenario:
        """``atmosphere.model`` names a registered thermal model, and its options are that model's."""
        from soarlab.atmosphere.registry import THERMAL_MODELS

        config = self.atmosphere.model
        model = THERMAL_MODELS.get(config.type)
        if model is None:
            names = ", ".join(sorted(THERMAL_MODELS))
            raise ValueError(
                f"atmosphere.model.type: unknown thermal model {short(config.type)}"
                f"{did_you_mean(config.type, THERMAL_MODELS)}; expected one of {names}"
            )
        try:
            model.build_options(dict(config.options))
        except SoarlabError as error:
            raise ValueError(f"atmosphere.model.options.{error}") from None
        return self

    @model_validator(mode="after")
    def _field_builds(self) -> Scenario:
        """The thermal field's own checks (the thermals must leave room for the sink between them,
        ``soarlab.atmosphere.field``), reported under the scenario's keys."""
        from soarlab.atmosphere.field import ThermalField
        from soarlab.seeding import seed_sequence

        try:  # the field soarlab.sim.build_field builds
            ThermalField.from_config(
                self.atmosphere,
                arena_radius_m=self.arena.radius_m,
                thermal_seed=seed_sequence(self.seed, "thermals"),
                noise_seed=seed_sequence(self.seed, "noise"),
            )
        except SoarlabError as error:
            raise ValueError(field_error_in_keys(str(error))) from None
        return self

    @model_validator(mode="after")
    def _logging_within_control_rate(self) -> Scenario:
        """Rows are logged at control steps (``soarlab.sim``), every ``1 / (rate_hz * control_dt_s)``-th,
        so a rate must be the control rate divided by a whole number: 300 Hz at 1 kHz would log every
        3.33rd step, which is refused rather than rounded. A default rate above the control rate (10 Hz
        theta with a 0.5 s control step, say) is not the user's doing: it logs at every control step; a
        default rate that does not divide it is refused like a given one, naming the key to set."""
        dt_s = self.timing.control_dt_s
        control_hz = 1.0 / dt_s
        for key in ("rate_hz", "thermal_rate_hz", "theta_rate_hz"):
            rate_hz = getattr(self.logging, key)
            given = key in self.logging.model_fields_set
            what = f"logging.{key}" if given else f"logging.{key} (default {rate_hz:g} Hz)"
            # STEP_TOLERANCE: a dt written as 1 / rate may round up by an ulp
            if rate_hz * dt_s > 1.0 + STEP_TOLERANCE:
                if not given:
                    continue
                raise ValueError(
                    f"{what}: must be <= the control rate, {control_hz:g} Hz "
                    f"(1 / timing.control_dt_s = 1 / {dt_s:g} s), got {rate_hz!r}"
                )
            period = 1.0 / (rate_hz * dt_s)
            if not period <= MAX_CONTROL_STEPS:
                raise ValueError(
                    f"{what}: must be at least {control_hz / MAX_CONTROL_STEPS:.3g} Hz (a row at most every "
                    f"{MAX_CONTROL_STEPS:.0e} control steps), got {rate_hz!r}"
                )
            if whole_steps(1.0, rate_hz * dt_s) is None:
                n = math.floor(period)
                choices = ", ".join(f"{control_hz / k:.6g}" for k in (n, n + 1) if k >= 1)
                raise ValueError(
                    f"{what}: must be the control rate {control_hz:g} Hz divided by a whole number (a row "
                    f"every N control steps), got {rate_hz!r} (every {period:.4g} steps); expected e.g. "
                    f"{choices} Hz"
                )
        return self


FIELD_KEYS = {
    "n_thermals": "atmosphere.thermals.count",
    "arena_radius_m": "arena.radius_m",
    "noise_std_horizontal_mps": "atmosphere.noise.horizontal_std_mps",
    "noise_std_vertical_mps": "atmosphere.noise.vertical_std_mps",
    "noise_dt_s": "atmosphere.noise.dt_s",
    "ambient_wind_mps": "atmosphere.wind_mps",
}
"""The thermal field's parameter names and the scenario keys they come from."""


def field_error_in_keys(message: str) -> str:
    """A thermal-field error with its parameter name replaced by the scenario key it comes from."""
    name, sep, rest = message.partition(":")
    if sep and name in FIELD_KEYS:
        rest = rest.replace("A = pi", "A = pi arena.radius_m^2 = pi")
        return f"{FIELD_KEYS[name]}{sep}{rest}"
    return message
