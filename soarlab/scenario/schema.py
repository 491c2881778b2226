"""The scenario file schema: typed, unit-carrying keys, validated on load (pydantic v2).

Every model forbids unknown keys and is frozen. Angles are given in degrees in files (``_deg``) and
converted to radians where the objects are built (``soarlab.sim``). Controller and backend parameters
are validated by the constructors they are passed to, so their names live in one place only; the
airframe's flyable alpha range is checked there too (``soarlab.sim.build``), since only the built
aircraft knows it.

Numbers are strict about booleans: pydantic (and ``float()`` in the constructors' checks) would read a
YAML ``true`` (or ``yes``, ``on``) as 1, so ``Number``/``Integer`` fields and controller parameters
refuse one, naming the key. An integer is still a valid ``Number``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

SCHEMA_VERSION = 1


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
    x_m: Number = 0.0
    y_m: Number = 0.0
    z_m: Number = Field(default=300.0, gt=0.0)
    V_mps: Number = Field(default=15.0, gt=0.0)
    heading_deg: Number = 0.0
    gamma_deg: Number = Field(default=0.0, ge=-90.0, le=90.0)
    alpha_deg: Number | None = Field(default=None, description="None: the airframe's best-glide alpha.")
    mu_deg: Number = Field(default=0.0, ge=-90.0, le=90.0)
    beta_deg: Number = Field(default=0.0, ge=-90.0, le=90.0)
    random_heading: bool = Field(
        default=False, description="Draw the heading uniformly from the initial-state stream."
    )
    random_offset_m: Number = Field(
        default=0.0, ge=0.0, description="Offset the start uniformly within this horizontal radius."
    )


class GuardConfig(_Model):
    enabled: bool = True
    bank_deg: Number = Field(default=25.0, gt=0.0, lt=90.0)
    hysteresis_m: Number = Field(default=20.0, ge=0.0)


class ArenaConfig(_Model):
    radius_m: Number = Field(default=550.0, gt=0.0, description="The paper's arena is 1100 m wide.")
    guard: GuardConfig = GuardConfig()


class TimingConfig(_Model):
    control_dt_s: Number = Field(default=0.001, gt=0.0, le=1.0, description="The paper: 1 kHz.")
    physics_substeps: Integer = Field(default=1, ge=1, le=1000)


class NoiseConfig(_Model):
    horizontal_std_mps: Number = Field(default=0.0, ge=0.0)
    vertical_std_mps: Number = Field(default=0.0, ge=0.0)
    dt_s: Number = Field(default=0.001, gt=0.0, description="Noise is piecewise constant over dt_s.")


class WindConfig(_Model):
    north_mps: Number = 0.0
    east_mps: Number = 0.0
    up_mps: Number = 0.0


class ThermalRangesConfig(_Model):
    """Ranges [low, high] that a respawned (or initial random) thermal's parameters are drawn from."""

    w_star_mps: tuple[Number, Number] = (2.56, 2.56)
    zi_m: tuple[Number, Number] = (1401.0, 1401.0)
    vx_mps: tuple[Number, Number] = (0.0, 0.0)
    vy_mps: tuple[Number, Number] = (0.0, 0.0)
    t_off_s: tuple[Number, Number] = (0.0, 30.0)
    t_life_s: tuple[Number, Number] = (300.0, 600.0)
    xi: tuple[Number, Number] = (0.2, 0.8)

    @field_validator("w_star_mps", "zi_m", "t_life_s", "xi")
    @classmethod
    def _positive(cls, pair: tuple[float, float], info: Any) -> tuple[float, float]:
        if pair[0] <= 0.0:
            raise ValueError(f"must be > 0, got {pair[0]}")
        return _check_range(info.field_name, pair)

    @field_validator("t_off_s")
    @classmethod
    def _non_negative(cls, pair: tuple[float, float], info: Any) -> tuple[float, float]:
        if pair[0] < 0.0:
            raise ValueError(f"must be >= 0, got {pair[0]}")
        return _check_range(info.field_name, pair)

    @field_validator("vx_mps", "vy_mps")
    @classmethod
    def _ordered(cls, pair: tuple[float, float], info: Any) -> tuple[float, float]:
        return _check_range(info.field_name, pair)

    @field_validator("xi")
    @classmethod
    def _xi(cls, pair: tuple[float, float]) -> tuple[float, float]:
        if pair[1] > 1.0:
            raise ValueError(f"must be in (0, 1], got {pair[1]}")
        return pair


class ScriptedThermalConfig(_Model):
    """A thermal with fixed parameters and birth time (the paper's scenarios); it is not respawned."""

    x_m: Number
    y_m: Number
    w_star_mps: Number = Field(default=2.56, gt=0.0)
    zi_m: Number = Field(default=1401.0, gt=0.0)
    vx_mps: Number = 0.0
    vy_mps: Number = 0.0
    t_birth_s: Number = 0.0
    t_off_s: Number = Field(default=0.0, ge=0.0)
    t_life_s: Number = Field(default=600.0, gt=0.0)
    xi: Number = Field(default=0.5, gt=0.0, le=1.0)


class ThermalsConfig(_Model):
    count: Integer = Field(default=0, ge=0, description="Random thermals kept alive (respawned on death).")
    ranges: ThermalRangesConfig = ThermalRangesConfig()
    scripted: tuple[ScriptedThermalConfig, ...] = ()


class AtmosphereConfig(_Model):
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
        default=None, ge=0, description="Exploration seed; None: spawned from the scenario seed."
    )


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

    id: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    version: Annotated[
        Literal[1], BeforeValidator(_refuse_booleans("expected 1, got {value!r} (a boolean)"))
    ] = SCHEMA_VERSION
    description: str = ""
    seed: Integer = Field(ge=0)
    backend: str = "pointmass"
    duration_s: Number = Field(gt=0.0)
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
            raise ValueError(f"expected one of {backend_names()}, got {name!r}")
        return name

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
    def _logging_within_control_rate(self) -> Scenario:
        """Rows are logged at control steps (``soarlab.sim``), so no log asked for is faster than the
        control rate. A default rate above it (10 Hz theta with a 0.5 s control step, say) is not the
        user's doing: it logs at every control step."""
        dt_s = self.timing.control_dt_s
        for key in ("rate_hz", "thermal_rate_hz", "theta_rate_hz"):
            rate_hz = getattr(self.logging, key)
            # 1e-9: a dt written as 1 / rate may round up by an ulp
            if key in self.logging.model_fields_set and rate_hz * dt_s > 1.0 + 1e-9:
                raise ValueError(
                    f"logging.{key}: must be <= the control rate, {1.0 / dt_s:g} Hz "
                    f"(1 / timing.control_dt_s = 1 / {dt_s:g} s), got {rate_hz!r}"
                )
        return self
