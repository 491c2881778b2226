"""The netto variometer: the vertical motion of the air around the glider, from its own energy and polar.

A total-energy variometer reads the rate of change of the specific energy height,
``de/dt = zdot + V Vdot / g`` (``AircraftState.energy_rate_mps``). In still air a steady glide loses
energy at the polar's sink rate; whatever is left over is the air's own vertical motion, so

    netto = de/dt + sink(V, mu),

with ``sink(V, mu)`` the still-air sink of the airframe's polar at the current airspeed ``V`` and bank
``mu`` (``polar_sink_mps``). In a steady glide through still air netto is 0; in air rising uniformly at
``w`` it is ``w``. It is a cue any controller may observe: it needs only what a glider measures on
board (airspeed, bank, the total-energy climb rate) and its own polar.

The polar is the Beeler point mass's drag law (MODELS.md §3) at beta = 0, written as ArduPilot's
ArduSoar writes its own (``Variometer::calculate_aircraft_sinkrate``): the lift coefficient of the
turn at airspeed ``V`` is ``CL = K / (V^2 cos mu)`` with ``K = 2 m g / (rho S)`` (ArduPilot's
``SOAR_POLAR_K``), and the sink is ``V sin(atan(CD / (CL cos mu)))``, the exact steady-glide relation
``tan(gamma) = -CD / (CL cos mu)`` (``soarlab.polar``). Two differences from ArduPilot: the drag is
Beeler's ``CD = CD0 + CdL (CL - CLmin)^2 + k CL^2``, not ``CD0 + B CL^2``, and ``cos mu`` is exact, not
its two-term series. The lift balance drops ``cos(gamma)`` (it is 0.999 at the glider's 3 deg glide
angle), so in a steady glide netto is zero to a few times ``1 - cos(gamma)`` of the sink.

``K`` uses one fixed density (sea level, as ArduPilot's fixed ``SOAR_POLAR_K``): the glider does not
know the air density it flies in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from soarlab.aircraft.airframes import BeelerAirframe, beeler_airframe_of
from soarlab.aircraft.point_mass import drag_polar
from soarlab.errors import ParameterError
from soarlab.numerics import kernel
from soarlab.units import G_MPS2, RHO_SEA_LEVEL_KGPM3


@dataclass(frozen=True, slots=True)
class PolarCoefficients:
    """What ``polar_sink_mps`` takes of an airframe: ``K = 2 m g / (rho S)`` (m^2/s^2) and the drag law."""

    K_m2ps2: float
    CD0: float
    CdL: float
    CLmin: float
    induced_k: float

    @classmethod
    def of(cls, airframe: Any, rho_kgpm3: float = RHO_SEA_LEVEL_KGPM3) -> PolarCoefficients:
        """The polar of a Beeler airframe, or of the Beeler airframe a JSBSim twin copies (``twin_of``)."""
        airframe = cls.airframe_of(airframe)
        return cls(
            K_m2ps2=2.0 * airframe.mass_kg * G_MPS2 / (rho_kgpm3 * airframe.wing_area_m2),
            CD0=airframe.CD0,
            CdL=airframe.CdL,
            CLmin=airframe.CLmin,
            induced_k=airframe.induced_k,
        )

    @staticmethod
    def airframe_of(airframe: Any) -> BeelerAirframe:
        """The Beeler airframe itself, or the one a JSBSim twin copies (``airframes.beeler_airframe_of``);
        a ``ParameterError`` for an airframe with no Beeler polar."""
        airframe = beeler_airframe_of(airframe)
        if not isinstance(airframe, BeelerAirframe):
            raise ParameterError(
                f"airframe: the netto variometer needs a Beeler polar (a BeelerAirframe or a JSBSim twin of "
                f"one), got {getattr(airframe, 'name', airframe)!r}"
            )
        return airframe

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        return self.K_m2ps2, self.CD0, self.CdL, self.CLmin, self.induced_k


@kernel(inline=True)
def polar_sink_mps(
    airspeed_mps: float,
    bank_rad: float,
    K_m2ps2: float,
    CD0: float,
    CdL: float,
    CLmin: float,
    induced_k: float,
) -> float:
    """The still-air sink rate (positive down) of a steady turn at ``airspeed_mps`` and ``bank_rad``:
    ``CL = K / (V^2 cos mu)``, ``CD = CD0 + CdL (CL - CLmin)^2 + k CL^2`` (the point mass's
    ``drag_polar`` at ``CC = 0``), ``sink = V sin(atan(CD / (CL cos mu)))`` (module docstring)."""
    cos_mu = math.cos(bank_rad)
    CL = K_m2ps2 / (airspeed_mps * airspeed_mps * cos_mu)
    CD = drag_polar(CL, 0.0, CD0, CdL, CLmin, induced_k, 0.0)
    return airspeed_mps * math.sin(math.atan2(CD, CL * cos_mu))


@kernel(inline=True)
def netto_mps(
    energy_rate_mps: float,
    airspeed_mps: float,
    bank_rad: float,
    K_m2ps2: float,
    CD0: float,
    CdL: float,
    CLmin: float,
    induced_k: float,
) -> float:
    """The netto variometer: ``energy_rate_mps + polar_sink_mps(airspeed_mps, bank_rad, ...)``, the
    vertical speed of the air mass (m/s, positive up) as the glider measures it (module docstring).

    ``energy_rate_mps`` is the total-energy climb rate ``zdot + V Vdot / g``; the polar coefficients are
    ``PolarCoefficients.of(airframe).as_tuple()``."""
    return energy_rate_mps + polar_sink_mps(airspeed_mps, bank_rad, K_m2ps2, CD0, CdL, CLmin, induced_k)
