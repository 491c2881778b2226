"""Beeler et al. (2003) parametric glider: geometry in, aerodynamic coefficients out (MODELS.md §3).

One ``BeelerAirframe`` is one parameter set. The default is the paper's small glider; the others
stay inside Beeler's published validity range (span 1.52-3.55 m, AR 6-16, mass 0.23-5.44 kg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from soarlab.errors import ParameterError, check_finite, check_positive
from soarlab.units import G_MPS2, RAD_PER_DEG, RHO_SEA_LEVEL_KGPM3


@dataclass(frozen=True)
class BeelerAirframe:
    """Inputs of MODELS.md §3; every derived quantity is computed once in ``__post_init__``.

    ``alpha_min_rad``/``alpha_max_rad`` bound the air-relative angle of attack the linear lift model
    is trusted over. Beeler's model has no stall; soarlab ends a flight outside this range (status
    STALL). The default upper bound, 12 deg, is where CL reaches about 1.3, a usual maximum for
    small-glider sections at low Reynolds number.
    """

    name: str = "beeler_glider"
    mass_kg: float = 1.36
    span_m: float = 1.524
    aspect_ratio: float = 16.0
    tail_arm_per_span: float = 0.28
    horizontal_tail_volume: float = 0.4
    vertical_tail_volume: float = 0.02
    section_lift_slope_per_deg: float = 0.1
    zero_lift_alpha_deg: float = -2.5
    oswald: float = 0.95
    Cd0_profile: float = 0.01
    CdL: float = 0.05
    CLmin: float = 0.4
    alpha_min_rad: float = -6.0 * RAD_PER_DEG
    alpha_max_rad: float = 12.0 * RAD_PER_DEG
    beta_max_rad: float = 45.0 * RAD_PER_DEG

    # Derived (MODELS.md §3), not constructor arguments.
    wing_area_m2: float = field(init=False)
    chord_m: float = field(init=False)
    tail_arm_m: float = field(init=False)
    horizontal_tail_area_m2: float = field(init=False)
    vertical_tail_area_m2: float = field(init=False)
    fin_aspect_ratio: float = field(init=False)
    fuselage_area_m2: float = field(init=False)
    alpha0_rad: float = field(init=False)
    CLalpha_per_rad: float = field(init=False)
    CCbeta_per_rad: float = field(init=False)
    CD0: float = field(init=False)
    induced_k: float = field(init=False)
    """1 / (pi e AR)."""

    def __post_init__(self) -> None:
        for name in (
            "mass_kg", "span_m", "aspect_ratio", "tail_arm_per_span", "horizontal_tail_volume",
            "vertical_tail_volume", "section_lift_slope_per_deg", "oswald", "CdL",
        ):  # fmt: skip
            check_positive(f"airframe.{name}", getattr(self, name))
        for name in ("zero_lift_alpha_deg", "Cd0_profile", "CLmin", "alpha_min_rad"):
            check_finite(f"airframe.{name}", getattr(self, name))
        check_positive("airframe.beta_max_rad", self.beta_max_rad)
        if not check_finite("airframe.alpha_max_rad", self.alpha_max_rad) > self.alpha_min_rad:
            raise ParameterError(
                f"airframe.alpha_max_rad: must be > alpha_min_rad ({self.alpha_min_rad}), "
                f"got {self.alpha_max_rad!r}"
            )

        b, AR = self.span_m, self.aspect_ratio
        S = b * b / AR
        chord = 1.03 * b / AR
        l_t = self.tail_arm_per_span * b
        S_T = self.horizontal_tail_volume * chord * S / l_t
        S_V = self.vertical_tail_volume * b * S / l_t
        AR_V = AR / 2.0
        S_F = 0.01553571429 * b * b + 0.01950357142 * b - 0.01030412685
        if S_F <= 0.0:
            raise ParameterError(
                f"airframe.span_m: fuselage area formula gives {S_F:.4g} m^2 <= 0 at span {b} m; "
                "Beeler's fit is valid for spans of 1.52-3.55 m"
            )
        a0 = self.section_lift_slope_per_deg / RAD_PER_DEG
        e = self.oswald
        derived = {
            "wing_area_m2": S,
            "chord_m": chord,
            "tail_arm_m": l_t,
            "horizontal_tail_area_m2": S_T,
            "vertical_tail_area_m2": S_V,
            "fin_aspect_ratio": AR_V,
            "fuselage_area_m2": S_F,
            "alpha0_rad": self.zero_lift_alpha_deg * RAD_PER_DEG,
            "CLalpha_per_rad": a0 / (1.0 + a0 / (math.pi * e * AR)),
            "CCbeta_per_rad": a0 / (1.0 + a0 / (math.pi * e * AR_V)) * S_V / S,
            "CD0": 0.008 * S_F / S + 0.01 * (S_T + S_V) / S + 0.002 + self.Cd0_profile,
            "induced_k": 1.0 / (math.pi * e * AR),
        }
        for key, value in derived.items():
            object.__setattr__(self, key, value)

    def lift_coefficient(self, alpha_w_rad: float) -> float:
        """CL = CLalpha (alpha_w - alpha0)."""
        return self.CLalpha_per_rad * (alpha_w_rad - self.alpha0_rad)

    def side_force_coefficient(self, beta_w_rad: float) -> float:
        """CC = CCbeta beta_w (its direction, opposing the sideslip, is the dynamics' business)."""
        return self.CCbeta_per_rad * beta_w_rad

    def drag_coefficient(self, CL: float, CC: float) -> float:
        """CD = CD0 + CdL (CL - CLmin)^2 + (CL^2 + CC^2 S/S_V) / (pi e AR): ``point_mass.drag_polar``,
        imported here so that reading an airframe (a report, a polar file) loads no compiler."""
        from soarlab.aircraft.point_mass import drag_polar

        S_over_SV = self.wing_area_m2 / self.vertical_tail_area_m2
        return drag_polar(CL, CC, self.CD0, self.CdL, self.CLmin, self.induced_k, S_over_SV)

    def best_glide_CL(self) -> float:
        """CL of maximum CL/CD at beta = 0.

        d(CL/CD)/dCL = 0 gives CD = CL dCD/dCL, i.e. CD0 + CdL CLmin^2 = (CdL + k) CL^2.
        """
        return math.sqrt((self.CD0 + self.CdL * self.CLmin**2) / (self.CdL + self.induced_k))

    def alpha_for_CL(self, CL: float) -> float:
        """The air-relative angle of attack that gives a lift coefficient."""
        return CL / self.CLalpha_per_rad + self.alpha0_rad

    def best_glide_alpha_rad(self) -> float:
        return self.alpha_for_CL(self.best_glide_CL())

    def weight_N(self) -> float:
        return self.mass_kg * G_MPS2

    def steady_airspeed_mps(self, CL: float, rho_kgpm3: float = RHO_SEA_LEVEL_KGPM3) -> float:
        """Airspeed of a wings-level steady glide at CL, small-angle form L = W (for orientation only;
        the polar solves the exact balance)."""
        return math.sqrt(2.0 * self.weight_N() / (rho_kgpm3 * self.wing_area_m2 * CL))


AIRFRAMES: dict[str, BeelerAirframe] = {
    "beeler_glider": BeelerAirframe(),
    # A larger model sailplane, inside Beeler's validity range, for scale studies.
    "beeler_3m": BeelerAirframe(name="beeler_3m", mass_kg=4.0, span_m=3.0, aspect_ratio=14.0),
}


def get_airframe(name: str) -> BeelerAirframe:
    """Look up a point-mass parameter set by name."""
    try:
        return AIRFRAMES[name]
    except KeyError:
        raise ParameterError(
            f"airframe: unknown point-mass airframe {name!r}; expected one of {sorted(AIRFRAMES)}"
        ) from None


def beeler_airframe_of(airframe: Any) -> Any:
    """The Beeler airframe whose polar and geometry ``airframe`` flies: ``airframe`` itself when it is a
    ``BeelerAirframe``, the one a JSBSim twin copies (its ``twin_of``) for a twin, and ``airframe``
    unchanged otherwise (an airframe that copies none). Callers that need a Beeler polar refuse the
    last case themselves (``isinstance(..., BeelerAirframe)``); callers that only want a span take what
    the airframe has."""
    if isinstance(airframe, BeelerAirframe):
        return airframe
    twin_of = getattr(airframe, "twin_of", None)
    return airframe if twin_of is None else get_airframe(twin_of)
