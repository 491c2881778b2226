"""The scenario file schema: typed, unit-carrying keys, validated on load (pydantic v2).

Every model forbids unknown keys and is frozen. Angles are given in degrees in files (``_deg``) and
converted to radians where the objects are built (``soarlab.sim``). Controller and backend parameters
are validated by the constructors they are passed to, so their names live in one place only.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

SCHEMA_VERSION = 1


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
    x_m: float = 0.0
    y_m: float = 0.0
    z_m: float = Field(default=300.0, gt=0.0)
    V_mps: float = Field(default=15.0, gt=0.0)
    heading_deg: float = 0.0
    gamma_deg: float = Field(default=0.0, ge=-90.0, le=90.0)
    alpha_deg: float | None = Field(default=None, description="None: the airframe's best-glide alpha.")
    mu_deg: float = Field(default=0.0, ge=-90.0, le=90.0)
    beta_deg: float = Field(default=0.0, ge=-90.0, le=90.0)
    random_heading: bool = Field(
        default=False, description="Draw the heading uniformly from the initial-state stream."
    )
    random_offset_m: float = Field(
        default=0.0, ge=0.0, description="Offset the start uniformly within this horizontal radius."
    )


class GuardConfig(_Model):
    enabled: bool = True
    bank_deg: float = Field(default=25.0, gt=0.0, lt=90.0)
    hysteresis_m: float = Field(default=20.0, ge=0.0)


class ArenaConfig(_Model):
    radius_m: float = Field(default=550.0, gt=0.0, description="The paper's arena is 1100 m wide.")
    guard: GuardConfig = GuardConfig()


class TimingConfig(_Model):
    control_dt_s: float = Field(default=0.001, gt=0.0, le=1.0, description="The paper: 1 kHz.")
    physics_substeps: int = Field(default=1, ge=1, le=1000)


class NoiseConfig(_Model):
    horizontal_std_mps: float = Field(default=0.0, ge=0.0)
    vertical_std_mps: float = Field(default=0.0, ge=0.0)
    dt_s: float = Field(default=0.001, gt=0.0, description="Noise is piecewise constant over dt_s.")


class WindConfig(_Model):
    north_mps: float = 0.0
    east_mps: float = 0.0
    up_mps: float = 0.0


class ThermalRangesConfig(_Model):
    """Ranges [low, high] that a respawned (or initial random) thermal's parameters are drawn from."""

    w_star_mps: tuple[float, float] = (2.56, 2.56)
    zi_m: tuple[float, float] = (1401.0, 1401.0)
    vx_mps: tuple[float, float] = (0.0, 0.0)
    vy_mps: tuple[float, float] = (0.0, 0.0)
    t_off_s: tuple[float, float] = (0.0, 30.0)
    t_life_s: tuple[float, float] = (300.0, 600.0)
    xi: tuple[float, float] = (0.2, 0.8)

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

    x_m: float
    y_m: float
    w_star_mps: float = Field(default=2.56, gt=0.0)
    zi_m: float = Field(default=1401.0, gt=0.0)
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    t_birth_s: float = 0.0
    t_off_s: float = Field(default=0.0, ge=0.0)
    t_life_s: float = Field(default=600.0, gt=0.0)
    xi: float = Field(default=0.5, gt=0.0, le=1.0)


class ThermalsConfig(_Model):
    count: int = Field(default=0, ge=0, description="Random thermals kept alive (respawned on death).")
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
    alpha_deg: float | None = Field(default=None, description="None: the airframe's best-glide alpha.")
    damping_gain_s: float | None = Field(
        default=None,
        ge=0.0,
        description="alpha -= gain * gammadot (damped mode); None: the policy's default.",
    )


class ControllerConfig(_Model):
    type: str = "qlearning"
    params: dict[str, Any] = Field(default_factory=dict, description="Checked by the controller.")
    alpha: AlphaConfig = AlphaConfig()
    warm_start: str | None = Field(default=None, description="Path of a saved theta to start from.")
    seed: int | None = Field(
        default=None, ge=0, description="Exploration seed; None: spawned from the scenario seed."
    )


class LoggingConfig(_Model):
    rate_hz: float = Field(default=50.0, gt=0.0, description="Trajectory rows per simulated second.")
    thermal_rate_hz: float = Field(default=1.0, gt=0.0)
    theta_rate_hz: float = Field(default=10.0, gt=0.0)
    format: Literal["parquet", "csv"] = "parquet"
    figures: bool = True


class Scenario(_Model):
    """One scenario file. ``id`` names it; ``version`` is the schema version it was written for."""

    id: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    version: Literal[1] = SCHEMA_VERSION
    description: str = ""
    seed: int = Field(ge=0)
    backend: str = "pointmass"
    duration_s: float = Field(gt=0.0)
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
