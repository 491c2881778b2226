"""Synthetic aircraft states for the controller tests."""

from __future__ import annotations

import math

import pytest

from soarlab.aircraft.base import AircraftState
from soarlab.units import G_MPS2


def make_state(
    t_s: float = 0.0,
    *,
    x_m: float = 0.0,
    y_m: float = 0.0,
    z_m: float = 300.0,
    V_mps: float = 15.0,
    chi_rad: float = 0.0,
    mu_rad: float = 0.0,
    beta_rad: float = 0.0,
    zdot_mps: float = 0.0,
    gammadot_radps: float = 0.0,
    energy_height_m: float | None = None,
    energy_rate_mps: float = 0.0,
) -> AircraftState:
    """A state whose energy height is z + V^2 / (2 g) unless given."""
    if energy_height_m is None:
        energy_height_m = z_m + V_mps * V_mps / (2.0 * G_MPS2)
    return AircraftState(
        t_s=t_s,
        x_m=x_m,
        y_m=y_m,
        z_m=z_m,
        V_mps=V_mps,
        gamma_rad=math.asin(max(-1.0, min(1.0, zdot_mps / V_mps))) if V_mps > 0 else 0.0,
        chi_rad=chi_rad,
        alpha_rad=0.07,
        beta_rad=beta_rad,
        mu_rad=mu_rad,
        zdot_mps=zdot_mps,
        gammadot_radps=gammadot_radps,
        energy_height_m=energy_height_m,
        energy_rate_mps=energy_rate_mps,
        airspeed_mps=V_mps,
        wind_north_mps=0.0,
        wind_east_mps=0.0,
        wind_up_mps=0.0,
    )


@pytest.fixture
def state_factory():
    return make_state
