"""Beeler et al. (2003) point-mass glider in wind (MODELS.md §3), as used by Lecarpentier et al. (2017).

Rotation convention (stated once here, shown by ``tests/aircraft/test_point_mass.py``):

- Trajectory axes of the *inertial* velocity, as earth-frame (north, east, up) vectors:
  ``e_V = (cos g cos c, cos g sin c, sin g)``, ``e_gamma = (-sin g cos c, -sin g sin c, cos g)``,
  ``e_chi = (-sin c, cos c, 0)`` with ``g = gamma``, ``c = chi``.
- Kinematic wind axes (x forward, y right wing, z down, right-handed): ``x_w = e_V``,
  ``y_w = cos mu e_chi - sin mu e_gamma``, ``z_w = -sin mu e_chi - cos mu e_gamma``. A positive bank
  ``mu`` lowers the right wing and tilts the lift towards ``e_chi``: the aircraft turns towards +chi.
- Body axes from wind axes by the usual aerospace sequence, ``-beta`` about ``z_w`` then ``alpha``
  about the new y axis: the unit vector of the inertial velocity has body components
  ``(cos alpha cos beta, sin beta, sin alpha cos beta)``.
- Air-relative velocity ``va = V e_V - W`` in body axes ``(u, v, w)`` gives ``alpha_w = atan2(w, u)``,
  ``beta_w = atan2(v, sqrt(u^2 + w^2))`` and the airspeed ``|va|``. Drag acts along ``-va``; lift is
  perpendicular to ``va`` in the body x-z plane, upward (body ``-z``) for positive ``CL``; the side
  force ``C = q S CC`` acts along ``-y`` of the air-relative wind axes, so a positive sideslip (air
  flowing in from the right) pushes the aircraft to the left: the side force opposes the sideslip.

With ``W = 0`` the aerodynamic force in kinematic wind axes is exactly ``(-D, -C, -L)`` and the
projections reduce to the six equations of MODELS.md §3 (with ``g cos(gamma) / V`` outside the
bracket, MODELS.md's correction of the paper's typesetting).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from soarlab.aircraft.airframes import BeelerAirframe, get_airframe
from soarlab.aircraft.base import (
    FLYING_CODE,
    GROUND_CONTACT_CODE,
    LOSS_OF_CONTROL_CODE,
    STALL_CODE,
    STATUS_BY_CODE,
    ZERO_SPEED_CODE,
    AircraftState,
    Command,
    FlightStatus,
    InitialState,
    WindField,
    point_wind,
)
from soarlab.aircraft.integrators import get_integrator
from soarlab.aircraft.kinematics import energy_height_m, wrap_angle_rad
from soarlab.errors import BackendError, ParameterError, check_positive
from soarlab.numerics import kernel
from soarlab.units import G_MPS2, RHO_SEA_LEVEL_KGPM3

MIN_SPEED_MPS = 1.0
"""Below this inertial speed or airspeed the flight ends (ZERO_SPEED): the equations divide by V."""

GAMMA_LIMIT_RAD = math.radians(89.0)
"""Beyond this |gamma| the flight ends (LOSS_OF_CONTROL): the course is undefined in vertical flight
and chidot divides by cos(gamma)."""

_TINY = 1e-12

# ISA troposphere and lower stratosphere (ICAO 1993), for the optional density with height.
_ISA_T0_K = 288.15
_ISA_LAPSE_KPM = 0.0065
_ISA_R_JPKGK = 287.05287
_ISA_G0_MPS2 = 9.80665
_ISA_EXPONENT = _ISA_G0_MPS2 / (_ISA_R_JPKGK * _ISA_LAPSE_KPM) - 1.0
_ISA_TROPOPAUSE_M = 11000.0
_ISA_T11_K = _ISA_T0_K - _ISA_LAPSE_KPM * _ISA_TROPOPAUSE_M
_ISA_RHO11_KGPM3 = RHO_SEA_LEVEL_KGPM3 * (_ISA_T11_K / _ISA_T0_K) ** _ISA_EXPONENT


@kernel(inline=True)
def isa_density_kgpm3(z_m: float) -> float:
    """ISA density at geometric height ``z_m`` (taken as geopotential), sea level 1.225 kg/m^3."""
    if z_m <= _ISA_TROPOPAUSE_M:
        return RHO_SEA_LEVEL_KGPM3 * (1.0 - _ISA_LAPSE_KPM * z_m / _ISA_T0_K) ** _ISA_EXPONENT
    return _ISA_RHO11_KGPM3 * math.exp(
        -_ISA_G0_MPS2 * (z_m - _ISA_TROPOPAUSE_M) / (_ISA_R_JPKGK * _ISA_T11_K)
    )


@kernel(inline=True)
def flight_status_code(
    z_m: float, V_mps: float, airspeed_mps: float, gamma_rad: float, alpha_w_rad: float,
    alpha_min_rad: float, alpha_max_rad: float,
) -> int:  # fmt: skip
    """The flight-end checks at a finite state, in their order: ground contact (z <= 0), zero speed,
    loss of control (|gamma| > ``GAMMA_LIMIT_RAD``), stall (air-relative alpha outside the range), else
    flying; as ``FlightStatus.code``."""
    if z_m <= 0.0:
        return GROUND_CONTACT_CODE
    if V_mps < MIN_SPEED_MPS or airspeed_mps < MIN_SPEED_MPS:
        return ZERO_SPEED_CODE
    if abs(gamma_rad) > GAMMA_LIMIT_RAD:
        return LOSS_OF_CONTROL_CODE
    if not alpha_min_rad <= alpha_w_rad <= alpha_max_rad:
        return STALL_CODE
    return FLYING_CODE


@dataclass(frozen=True, slots=True)
class AirData:
    """Air-relative read-outs of one state: the angles the coefficients see, and ``|va|``."""

    alpha_w_rad: float
    beta_w_rad: float
    airspeed_mps: float


@lru_cache(maxsize=64)
def coefficients(airframe: BeelerAirframe) -> tuple[float, ...]:
    """The airframe's constants in the order ``rates`` takes them, ``m`` to ``S_SV``."""
    return (
        airframe.mass_kg,
        airframe.wing_area_m2,
        airframe.CLalpha_per_rad,
        airframe.alpha0_rad,
        airframe.CCbeta_per_rad,
        airframe.CD0,
        airframe.CdL,
        airframe.CLmin,
        airframe.induced_k,
        airframe.wing_area_m2 / airframe.vertical_tail_area_m2,
    )


@kernel(inline=True)
def drag_polar(CL: float, CC: float, CD0: float, CdL: float, CLmin: float, k: float, S_SV: float) -> float:
    """Beeler et al. (2003)'s drag polar (MODELS.md §3): ``CD0 + CdL (CL - CLmin)^2 + k (CL^2 + CC^2
    S/S_V)``, with ``k = 1 / (pi e AR)``."""
    excess = CL - CLmin
    return CD0 + CdL * excess * excess + k * (CL * CL + CC * CC * S_SV)


@kernel(inline=True)
def rates(
    V: float, gamma: float, chi: float, ca: float, sa: float, cb: float, sb: float, cm: float, sm: float,
    wn: float, we: float, wu: float, rho: float, m: float, S: float, CLa: float, alpha0: float,
    CCb: float, CD0: float, CdL: float, CLmin: float, k: float, S_SV: float,
) -> tuple[float, float, float, float, float, float, float, float, float]:  # fmt: skip
    """MODELS.md §3's recipe on floats: ``(xdot, ydot, zdot, Vdot, gammadot, chidot, alpha_w, beta_w,
    |va|)``. ``ca, sa, cb, sb, cm, sm`` are cos/sin of the commanded alpha, beta, mu; ``m .. S_SV`` the
    airframe's constants (``coefficients``). NaNs where the equations are singular (V, |va| or
    cos(gamma) zero, or air flowing exactly along body y)."""
    cg, sg = math.cos(gamma), math.sin(gamma)
    cc, sc = math.cos(chi), math.sin(chi)

    # Wind on the trajectory axes, then on the kinematic wind axes.
    w_V = cg * (wn * cc + we * sc) + wu * sg
    w_gamma = -sg * (wn * cc + we * sc) + wu * cg
    w_chi = -wn * sc + we * cc
    ax = V - w_V
    ay = sm * w_gamma - cm * w_chi
    az = sm * w_chi + cm * w_gamma

    # va in body axes (wind-to-body rotation).
    u = ca * cb * ax - ca * sb * ay - sa * az
    v = sb * ax + cb * ay
    w = sa * cb * ax - sa * sb * ay + ca * az
    r = math.sqrt(u * u + w * w)
    A = math.sqrt(r * r + v * v)
    if not (abs(V) > _TINY and r > _TINY and abs(cg) > _TINY):
        return (math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)
    alpha_w = math.atan2(w, u)
    beta_w = math.atan2(v, r)

    CL = CLa * (alpha_w - alpha0)
    CC = CCb * beta_w
    CD = drag_polar(CL, CC, CD0, CdL, CLmin, k, S_SV)
    qS = 0.5 * rho * A * A * S
    L, C, D = qS * CL, qS * CC, qS * CD

    # Body force: drag along -va, lift along -z of the air-relative wind axes, side force along -y.
    D_A, L_r, C_rA = D / A, L / r, C / (r * A)
    Fbx = -D_A * u + C_rA * u * v + L_r * w
    Fby = -D_A * v - C_rA * r * r
    Fbz = -D_A * w + C_rA * w * v - L_r * u

    # Back to kinematic wind axes (body-to-wind, the transpose).
    Fwx = ca * cb * Fbx + sb * Fby + sa * cb * Fbz
    Fwy = -ca * sb * Fbx + cb * Fby - sa * sb * Fbz
    Fwz = -sa * Fbx + ca * Fbz

    Vcg = V * cg
    return (
        Vcg * cc,
        Vcg * sc,
        V * sg,
        Fwx / m - G_MPS2 * sg,
        ((-sm * Fwy - cm * Fwz) / m - G_MPS2 * cg) / V,
        (cm * Fwy - sm * Fwz) / (m * Vcg),
        alpha_w,
        beta_w,
        A,
    )


def _unpack(x: Sequence[float] | np.ndarray, command: Command | Sequence[float], wind: Any) -> tuple:
    state = np.asarray(x, dtype=float).reshape(6).tolist()
    if isinstance(command, Command):
        angles = (command.alpha_rad, command.beta_rad, command.mu_rad)
    else:
        angles = tuple(float(a) for a in command)
    wn, we, wu = np.asarray(wind, dtype=float).reshape(3).tolist()
    return state, trig(*angles), (wn, we, wu)


def derivatives(
    x: Sequence[float] | np.ndarray,
    command: Command | Sequence[float],
    wind: Sequence[float] | np.ndarray,
    airframe: BeelerAirframe,
    rho_kgpm3: float = RHO_SEA_LEVEL_KGPM3,
) -> np.ndarray:
    """dx/dt of the state ``x = (x_m, y_m, z_m, V_mps, gamma_rad, chi_rad)`` under ``command``
    ``(alpha, beta, mu)`` in the wind ``(north, east, up)`` m/s at the aircraft (MODELS.md §3; frames
    in the module docstring). NaN where the equations are singular."""
    state, angles, w = _unpack(x, command, wind)
    r = rates(state[3], state[4], state[5], *angles, *w, float(rho_kgpm3), *coefficients(airframe))
    return np.array(r[:6])


def air_data(
    x: Sequence[float] | np.ndarray,
    command: Command | Sequence[float],
    wind: Sequence[float] | np.ndarray,
    airframe: BeelerAirframe,
) -> AirData:
    """The air-relative angles and airspeed that ``derivatives`` feeds the coefficients."""
    state, angles, w = _unpack(x, command, wind)
    r = rates(state[3], state[4], state[5], *angles, *w, RHO_SEA_LEVEL_KGPM3, *coefficients(airframe))
    return AirData(alpha_w_rad=r[6], beta_w_rad=r[7], airspeed_mps=r[8])


class PointMassGlider:
    """The Beeler point mass behind ``soarlab.aircraft.base.Aircraft`` (MODELS.md §3).

    The command is held over each step and applied exactly (no actuator dynamics). The wind is asked
    at every integrator stage's position and time. Density is ``rho_kgpm3`` (default 1.225 kg/m^3), or
    ISA with height when ``isa`` is true. A flight ends (and further steps raise) at ground contact
    (z <= 0), stall (air-relative alpha outside the airframe's range), zero speed (V or airspeed below
    ``MIN_SPEED_MPS``), |gamma| above ``GAMMA_LIMIT_RAD`` (LOSS_OF_CONTROL), or a non-finite value
    (NON_FINITE). When the new state cannot be evaluated (a non-finite wind, or V through zero within
    one step: ZERO_SPEED) the returned state is the last finite one, at its own time, with the status.
    """

    def __init__(
        self,
        airframe: BeelerAirframe,
        wind: WindField,
        *,
        rho_kgpm3: float | None = None,
        isa: bool = False,
        integrator: str = "rk4",
    ) -> None:
        if not isinstance(airframe, BeelerAirframe):
            raise ParameterError(f"airframe: expected a BeelerAirframe, got {type(airframe).__name__}")
        if not callable(getattr(wind, "wind_at", None)):
            raise ParameterError(f"wind: expected a WindField with wind_at(position_m, t_s), got {wind!r}")
        if not isinstance(isa, bool):
            raise ParameterError(f"isa: expected true or false, got {isa!r}")
        if isa and rho_kgpm3 is not None:
            raise ParameterError(
                f"rho_kgpm3: a fixed density ({rho_kgpm3!r}) cannot be combined with isa=True"
            )
        self.airframe = airframe
        self.wind = wind
        self._wind_at_point = point_wind(wind)
        self.isa = isa
        self.rho_kgpm3 = RHO_SEA_LEVEL_KGPM3 if rho_kgpm3 is None else check_positive("rho_kgpm3", rho_kgpm3)
        self.integrator = integrator
        self._integrate = get_integrator(integrator)
        self._p = coefficients(airframe)
        self._x: tuple[float, ...] | None = None
        self._t_s = 0.0
        self._state: AircraftState | None = None
        self._k_angles: tuple[float, float, float] | None = None
        self._k_now: tuple[float, ...] | None = None

    def log_fields(self) -> dict[str, float]:
        """The point mass logs nothing beyond its AircraftState."""
        return {}

    def close(self) -> None:
        """Nothing to release."""

    def reset(self, initial: InitialState) -> AircraftState:
        """Start a flight. ``initial.alpha_rad`` None means the airframe's best-glide alpha."""
        alpha = self.airframe.best_glide_alpha_rad() if initial.alpha_rad is None else initial.alpha_rad
        self._x = (
            float(initial.x_m),
            float(initial.y_m),
            float(initial.z_m),
            float(initial.V_mps),
            float(initial.gamma_rad),
            wrap_angle_rad(float(initial.heading_rad)),
        )
        self._t_s = 0.0
        self._state = None
        angles = (float(alpha), float(initial.beta_rad), float(initial.mu_rad))
        state = self._enter(self._x, 0.0, angles, trig(*angles))
        if state is None:
            raise BackendError(
                f"pointmass: non-finite wind or rates at the initial state {initial!r}; "
                "check the wind field at the start position"
            )
        return state

    def step(self, command: Command, dt_s: float) -> AircraftState:
        """Advance ``dt_s`` seconds holding ``command``; returns the state at the end of the step."""
        if self._state is None or self._x is None:
            raise BackendError("pointmass: step() called before reset()")
        if self._state.status.ended:
            raise BackendError(
                f"pointmass: the flight ended at t = {self._state.t_s:.6g} s "
                f"({self._state.status.value}); call reset() to fly again"
            )
        dt_s = check_positive("dt_s", dt_s)
        alpha, beta, mu = angles = (command.alpha_rad, command.beta_rad, command.mu_rad)
        if not (math.isfinite(alpha) and math.isfinite(beta) and math.isfinite(mu)):
            raise ParameterError(f"command: expected finite alpha_rad, beta_rad, mu_rad, got {command!r}")
        cos_sin = trig(alpha, beta, mu)
        k1 = self._k_now if angles == self._k_angles else None
        x = self._integrate(self._rates_function(cos_sin), self._t_s, self._x, dt_s, k1)
        x = (*x[:5], wrap_angle_rad(x[5])) if math.isfinite(x[5]) else x
        state = self._enter(x, self._t_s + dt_s, angles, cos_sin)
        if state is None:
            # Singular at the new state: V passed through zero within the step, or something broke.
            slowed = math.isfinite(sum(x)) and x[3] < MIN_SPEED_MPS
            status = FlightStatus.ZERO_SPEED if slowed else FlightStatus.NON_FINITE
            self._state = self._state._replace(status=status)
            return self._state
        return state

    def _rates_function(
        self, cos_sin: tuple[float, ...]
    ) -> Callable[[float, Sequence[float]], tuple[float, ...]]:
        wind_at, p, isa, rho = self._wind_at_point, self._p, self.isa, self.rho_kgpm3

        def rates_of(t_s: float, x: Sequence[float]) -> tuple[float, ...]:
            wn, we, wu = wind_at(x[0], x[1], x[2], t_s)
            density = isa_density_kgpm3(x[2]) if isa else rho
            return rates(x[3], x[4], x[5], *cos_sin, wn, we, wu, density, *p)[:6]

        return rates_of

    def _enter(
        self, x: tuple[float, ...], t_s: float, angles: tuple[float, float, float], cos_sin: tuple[float, ...]
    ) -> AircraftState | None:
        """Make ``x`` at ``t_s`` the current state and return it, with the derivative and wind there;
        None (and nothing changed) if the state, wind or derivative there is not finite."""
        if not math.isfinite(sum(x)):
            return None
        wn, we, wu = self._wind_at_point(x[0], x[1], x[2], t_s)
        density = isa_density_kgpm3(x[2]) if self.isa else self.rho_kgpm3
        r = rates(x[3], x[4], x[5], *cos_sin, wn, we, wu, density, *self._p)
        if not math.isfinite(sum(r) + wn + we + wu):
            return None
        z, V, gamma = x[2], x[3], x[4]
        airspeed = r[8]
        code = flight_status_code(
            z, V, airspeed, gamma, r[6], self.airframe.alpha_min_rad, self.airframe.alpha_max_rad
        )
        status = STATUS_BY_CODE[code]
        state = AircraftState(
            t_s=t_s,
            x_m=x[0],
            y_m=x[1],
            z_m=z,
            V_mps=V,
            gamma_rad=gamma,
            chi_rad=x[5],
            alpha_rad=angles[0],
            beta_rad=angles[1],
            mu_rad=angles[2],
            zdot_mps=r[2],
            gammadot_radps=r[4],
            energy_height_m=energy_height_m(z, V),
            energy_rate_mps=r[2] + V * r[3] / G_MPS2,
            airspeed_mps=airspeed,
            wind_north_mps=wn,
            wind_east_mps=we,
            wind_up_mps=wu,
            status=status,
            alpha_air_rad=r[6],
            beta_air_rad=r[7],
        )
        self._x, self._t_s, self._state = x, t_s, state
        self._k_angles, self._k_now = angles, r[:6]
        return state


@kernel(inline=True)
def trig(alpha: float, beta: float, mu: float) -> tuple[float, float, float, float, float, float]:
    """``(cos alpha, sin alpha, cos beta, sin beta, cos mu, sin mu)``: what ``rates`` takes."""
    return (math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta), math.cos(mu), math.sin(mu))


OPTIONS = ("rho_kgpm3", "isa", "integrator")
"""The option keys ``build`` accepts."""


def build(airframe: str, wind: WindField, options: Mapping[str, Any]) -> PointMassGlider:
    """Registry factory (``soarlab.aircraft.registry``): a PointMassGlider flying the named airframe."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ParameterError(
            f"pointmass options: unknown key {unknown[0]!r}; expected some of {list(OPTIONS)}"
        )
    return PointMassGlider(get_airframe(airframe), wind, **dict(options))
