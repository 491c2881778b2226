"""The one interface both aircraft backends implement, and the values that cross it.

Frames and signs, stated once for all of soarlab:

- Earth frame: x north, y east, z up, origin on the ground (z = 0 is ground contact).
- ``V_mps`` is the inertial (ground-referenced) speed; ``gamma_rad`` the inertial flight-path angle,
  positive climbing; ``chi_rad`` the course, from x (north) towards y (east).
- ``alpha_rad``, ``beta_rad``, ``mu_rad`` orient the airframe relative to the inertial velocity, as in
  Beeler et al. (2003) and the paper; positive ``mu`` banks right (turns towards +chi).
- Wind is an earth-frame vector ``(north, east, up)`` in m/s: an updraft has a positive third component.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from soarlab.errors import check_finite, check_positive


class FlightStatus(enum.Enum):
    """Why a flight is (or is not yet) over. Anything but ``FLYING`` ends the flight."""

    FLYING = "flying"
    GROUND_CONTACT = "ground_contact"
    STALL = "stall"
    ZERO_SPEED = "zero_speed"
    NON_FINITE = "non_finite"
    LOSS_OF_CONTROL = "loss_of_control"

    @property
    def ended(self) -> bool:
        return self is not FlightStatus.FLYING

    @property
    def code(self) -> int:
        """The status as the small integer kernels use (``STATUS_BY_CODE[code] is self``)."""
        return STATUS_BY_CODE.index(self)


STATUS_BY_CODE: tuple[FlightStatus, ...] = tuple(FlightStatus)
"""Every status by its kernel code: ``FLYING_CODE`` .. ``LOSS_OF_CONTROL_CODE``."""
FLYING_CODE, GROUND_CONTACT_CODE, STALL_CODE, ZERO_SPEED_CODE, NON_FINITE_CODE, LOSS_OF_CONTROL_CODE = range(
    6
)


@dataclass(frozen=True, slots=True)
class Command:
    """Targets for the aerodynamic angles, in radians (held exactly by the point mass,
    tracked by inner loops on JSBSim)."""

    alpha_rad: float
    beta_rad: float = 0.0
    mu_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class InitialState:
    """Where and how a flight starts. ``heading_rad`` is the initial course chi."""

    x_m: float = 0.0
    y_m: float = 0.0
    z_m: float = 300.0
    V_mps: float = 15.0
    heading_rad: float = 0.0
    gamma_rad: float = 0.0
    alpha_rad: float | None = None
    """None means the airframe's best-glide angle of attack."""
    beta_rad: float = 0.0
    mu_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "z_m", "heading_rad", "gamma_rad", "beta_rad", "mu_rad"):
            check_finite(f"initial.{name}", getattr(self, name))
        check_positive("initial.V_mps", self.V_mps)
        check_positive("initial.z_m", self.z_m)
        if self.alpha_rad is not None:
            check_finite("initial.alpha_rad", self.alpha_rad)


class AircraftState(NamedTuple):
    """What a backend reports after every step, in SI (see the module docstring for frames).

    An immutable record like the frozen dataclasses beside it, but a ``NamedTuple``: both backends
    build one at every step (1 kHz), and a NamedTuple is built about 15 times faster (0.15 us against
    2.1 us for 21 fields of a frozen slots dataclass, CPython 3.11), a tenth of a JSBSim step. Being a
    tuple, it also unpacks and compares element-wise; ``_fields`` names the fields in order.

    ``energy_height_m`` is ``z + V^2 / (2 g)`` with the inertial speed; ``energy_rate_mps`` its
    time derivative, the paper's reward. ``wind_*_mps`` is the wind felt at the aircraft.
    ``alpha_air_rad``/``beta_air_rad`` are the angles to the air-relative velocity, what a vane on
    board would read; in wind they differ from ``alpha_rad``/``beta_rad`` (MODELS.md §3).
    """

    t_s: float
    x_m: float
    y_m: float
    z_m: float
    V_mps: float
    gamma_rad: float
    chi_rad: float
    alpha_rad: float
    beta_rad: float
    mu_rad: float
    zdot_mps: float
    gammadot_radps: float
    energy_height_m: float
    energy_rate_mps: float
    airspeed_mps: float
    wind_north_mps: float
    wind_east_mps: float
    wind_up_mps: float
    status: FlightStatus = FlightStatus.FLYING
    alpha_air_rad: float = math.nan
    beta_air_rad: float = math.nan

    @property
    def position_m(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])


@runtime_checkable
class WindField(Protocol):
    """Anything that answers the wind at earth-frame positions and a time.

    ``position_m`` has shape (..., 3); the result has the same shape, components (north, east, up)
    in m/s. It must not depend on the order of calls: the same (position, t) gives the same wind.

    A field may also offer ``wind_at_point(x_m, y_m, z_m, t_s) -> (north, east, up)``, the same
    numbers in plain floats without the arrays (``point_wind``): backends query one point per step.
    """

    def wind_at(self, position_m: np.ndarray, t_s: float) -> np.ndarray: ...


def point_wind(wind: WindField) -> Callable[[float, float, float, float], tuple[float, float, float]]:
    """``wind``'s one-point query: its ``wind_at_point``, or ``wind_at`` at one point as floats."""
    method = getattr(wind, "wind_at_point", None)
    if callable(method):
        return method
    wind_at = wind.wind_at

    def at_point(x_m: float, y_m: float, z_m: float, t_s: float) -> tuple[float, float, float]:
        north, east, up = wind_at(np.array([x_m, y_m, z_m]), t_s).tolist()
        return north, east, up

    return at_point


@runtime_checkable
class FlyableRange(Protocol):
    """What the loop needs of an airframe: its name and the air-relative alpha range it flies in (a
    backend ends a flight with status STALL outside it)."""

    name: str
    alpha_min_rad: float
    alpha_max_rad: float


@runtime_checkable
class Aircraft(Protocol):
    """An aircraft backend. The wind field is given at construction; the backend asks it for the
    wind at its own position. After a step whose state has ``status.ended``, further steps raise.

    Besides ``reset`` and ``step``, what the loop uses: ``airframe``, the flyable range the scenario's
    alphas are checked against (None for a backend without one); ``log_fields``, the backend's own
    columns of the trajectory log (the same keys at every step; none is ``{}``); ``close``, to release
    what the backend holds (a no-op for most)."""

    airframe: FlyableRange | None

    def reset(self, initial: InitialState) -> AircraftState: ...

    def step(self, command: Command, dt_s: float) -> AircraftState: ...

    def log_fields(self) -> dict[str, float]: ...

    def close(self) -> None: ...


def missing_members(obj: object, protocol: type) -> list[str]:
    """The members of ``protocol`` (its methods and annotated attributes) that ``obj`` does not have:
    what the registries check a plug-in against, so that the loop never has to probe."""
    names = [name for name in vars(protocol) if not name.startswith("_")]
    names += list(vars(protocol).get("__annotations__", {}))
    return sorted({name for name in names if not hasattr(obj, name)})


class CalmAir:
    """A wind field with no wind anywhere: still air."""

    def wind_at(self, position_m: np.ndarray, t_s: float) -> np.ndarray:
        return np.zeros(np.shape(position_m), dtype=float)

    def wind_at_point(self, x_m: float, y_m: float, z_m: float, t_s: float) -> tuple[float, float, float]:
        return 0.0, 0.0, 0.0


class UniformWind:
    """The same wind vector everywhere and always (tests, calibration)."""

    def __init__(self, north_mps: float = 0.0, east_mps: float = 0.0, up_mps: float = 0.0) -> None:
        self._wind = np.array(
            [
                check_finite("north_mps", north_mps),
                check_finite("east_mps", east_mps),
                check_finite("up_mps", up_mps),
            ]
        )

        self._point = tuple(self._wind.tolist())

    def wind_at(self, position_m: np.ndarray, t_s: float) -> np.ndarray:
        return np.broadcast_to(self._wind, np.shape(position_m)).copy()

    def wind_at_point(self, x_m: float, y_m: float, z_m: float, t_s: float) -> tuple[float, float, float]:
        return self._point
