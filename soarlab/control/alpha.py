"""The angle-of-attack policy every controller uses: alpha is not a learned action (MODELS.md §4).

Either held (default: the airframe's best-glide alpha, supplied by the caller), or a low-level damping
loop on the flight-path rate, the paper's suggestion (section 7) for the phugoid:

    alpha = clip(alpha_0 - k_q * gammadot, alpha_0 - authority, alpha_0 + authority).

``gammadot > 0`` (flight path curving up, phugoid climbing) lowers alpha and so the lift, which opposes
the motion. ``k_q`` is in seconds (radians of alpha per rad/s of flight-path rate).

A third policy, ``AirRelativeAlpha``, holds the *air-relative* angle of attack instead, as a statically
stable glider trims (or an alpha-vane loop would). Beeler's alpha is relative to the inertial velocity,
so a held alpha gains ``w / V`` in an updraft ``w``: entering a 2 m/s core at 15 m/s adds about 8 deg,
enough to pull the point mass up into a stall (seen in ``scenarios/thermal_death.yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

from soarlab.aircraft.base import AircraftState
from soarlab.errors import check_finite, check_non_negative, check_positive
from soarlab.numerics import kernel

CONSTANT, DAMPED, AIR_RELATIVE, AIR_RELATIVE_DAMPED = 0, 1, 2, 3
"""Alpha-mode codes, as ``alpha_command`` takes them (the order of ``registry.ALPHA_MODES``)."""


@kernel(inline=True)
def damping_offset_rad(k_q_s: float, gammadot_radps: float, authority_rad: float) -> float:
    """``-k_q gammadot`` clipped to ``+-authority`` (paper section 7)."""
    delta = -k_q_s * gammadot_radps
    return authority_rad if delta > authority_rad else -authority_rad if delta < -authority_rad else delta


@kernel(inline=True)
def wind_angle_of_attack_of(
    V_mps: float, gamma_rad: float, chi_rad: float, mu_rad: float, wn: float, we: float, wu: float
) -> float:
    """``atan2(W.n_up, V - W.e_V)``: what the wind adds to alpha at zero sideslip (``AirRelativeAlpha``)."""
    sg, cg = math.sin(gamma_rad), math.cos(gamma_rad)
    sc, cc = math.sin(chi_rad), math.cos(chi_rad)
    sm, cm = math.sin(mu_rad), math.cos(mu_rad)
    along = wn * cg * cc + we * cg * sc + wu * sg
    up = sm * (-wn * sc + we * cc) + cm * (-wn * sg * cc - we * sg * sc + wu * cg)
    return math.atan2(up, V_mps - along)


@kernel(inline=True)
def alpha_command(
    mode: int, alpha_0_rad: float, k_q_s: float, authority_rad: float, gammadot_radps: float,
    alpha_air_rad: float, alpha_rad: float, V_mps: float, gamma_rad: float, chi_rad: float, mu_rad: float,
    wn: float, we: float, wu: float,
) -> float:  # fmt: skip
    """The angle of attack each alpha mode commands in a state (the classes below say what each does)."""
    if mode == CONSTANT:
        return alpha_0_rad
    target = alpha_0_rad
    if mode == DAMPED or (mode == AIR_RELATIVE_DAMPED and k_q_s != 0.0):
        target += damping_offset_rad(k_q_s, gammadot_radps, authority_rad)
    if mode == DAMPED:
        return target
    if math.isfinite(alpha_air_rad):
        return target - (alpha_air_rad - alpha_rad)
    return target - wind_angle_of_attack_of(V_mps, gamma_rad, chi_rad, mu_rad, wn, we, wu)


def alpha_command_at(
    mode: int, alpha_0_rad: float, k_q_s: float, authority_rad: float, state: AircraftState
) -> float:
    """``alpha_command`` at ``state``."""
    return alpha_command(
        mode, alpha_0_rad, k_q_s, authority_rad, state.gammadot_radps,
        float(getattr(state, "alpha_air_rad", math.nan)), state.alpha_rad, state.V_mps, state.gamma_rad,
        state.chi_rad, state.mu_rad, state.wind_north_mps, state.wind_east_mps, state.wind_up_mps,
    )  # fmt: skip


@runtime_checkable
class AlphaPolicy(Protocol):
    """An alpha policy: its ``alpha_command`` mode and parameters, and the command in a state."""

    alpha_0_rad: float
    k_q_s: float
    authority_rad: float

    @property
    def mode(self) -> int: ...

    def alpha_rad(self, state: AircraftState) -> float:
        """The angle of attack to command in ``state``."""
        ...


@dataclass(frozen=True, slots=True)
class ConstantAlpha:
    """Hold one angle of attack."""

    alpha_0_rad: float

    def __post_init__(self) -> None:
        check_finite("alpha_0_rad", self.alpha_0_rad)

    mode: ClassVar[int] = CONSTANT
    k_q_s: ClassVar[float] = 0.0
    authority_rad: ClassVar[float] = 0.0

    def alpha_rad(self, state: AircraftState) -> float:
        return self.alpha_0_rad


@dataclass(frozen=True, slots=True)
class GammadotDamping:
    """``alpha = alpha_0 - k_q gammadot``, clipped to ``alpha_0 +- authority_rad`` (paper section 7).

    A default gain of about ``CL V / (g CLalpha)`` (0.2 s for the Beeler glider at best glide) makes the
    lift change caused by ``gammadot`` of the order of the weight change that drives it.
    """

    alpha_0_rad: float
    k_q_s: float = 0.2
    authority_rad: float = 0.05

    def __post_init__(self) -> None:
        check_finite("alpha_0_rad", self.alpha_0_rad)
        check_non_negative("alpha_k_q_s", self.k_q_s)
        check_positive("alpha_authority_rad", self.authority_rad)

    mode: ClassVar[int] = DAMPED

    def alpha_rad(self, state: AircraftState) -> float:
        return alpha_command_at(DAMPED, self.alpha_0_rad, self.k_q_s, self.authority_rad, state)


@dataclass(frozen=True, slots=True)
class AirRelativeAlpha:
    """Command the inertial alpha that makes the air-relative alpha equal ``alpha_0``.

    When the state carries a vane reading ``alpha_air_rad``, the wind's share of the angle is
    ``alpha_air - alpha`` and the command is ``alpha_0 - (alpha_air - alpha)``. Otherwise it is computed
    from the reported wind ``W``: with ``beta = 0`` and the trajectory/wind axes of
    ``soarlab.aircraft.point_mass`` the air-relative velocity in body axes is the vector
    ``(V - W.e_V, W.n_up)`` rotated by alpha, with ``n_up = sin(mu) e_chi + cos(mu) e_gamma`` (the lift
    direction), so exactly ``alpha_w = alpha + atan2(W.n_up, V - W.e_V)`` (approximate with sideslip).
    Either way the wind's share is that of the state's own attitude, one control period old.

    With ``k_q_s > 0`` the air-relative target is itself damped on the flight-path rate, as in
    ``GammadotDamping``: ``alpha_0 - k_q gammadot``, clipped to ``alpha_0 +- authority_rad`` (the
    ``air_relative_damped`` mode, the paper's suggested low-level loop on an airframe that weathercocks).
    """

    alpha_0_rad: float
    k_q_s: float = 0.0
    authority_rad: float = 0.05

    def __post_init__(self) -> None:
        check_finite("alpha_0_rad", self.alpha_0_rad)
        check_non_negative("alpha_k_q_s", self.k_q_s)
        check_positive("alpha_authority_rad", self.authority_rad)

    @property
    def mode(self) -> int:
        return AIR_RELATIVE_DAMPED if self.k_q_s else AIR_RELATIVE

    def alpha_rad(self, state: AircraftState) -> float:
        return alpha_command_at(self.mode, self.alpha_0_rad, self.k_q_s, self.authority_rad, state)


def wind_angle_of_attack_rad(state: AircraftState) -> float:
    """``wind_angle_of_attack_of`` at ``state``."""
    return wind_angle_of_attack_of(
        state.V_mps, state.gamma_rad, state.chi_rad, state.mu_rad,
        state.wind_north_mps, state.wind_east_mps, state.wind_up_mps,
    )  # fmt: skip
