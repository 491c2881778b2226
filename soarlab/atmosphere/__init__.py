"""The atmosphere: Allen (2006) thermals with the paper's drift, life cycle, respawn and noise
(MODELS.md §1-2)."""

from __future__ import annotations

from soarlab.atmosphere.allen import (
    ThermalProfile,
    environment_sink_mps,
    mean_updraft_mps,
    outer_radius_m,
    peak_updraft_mps,
    thermal_profile,
    thermal_updraft_mps,
)
from soarlab.atmosphere.field import Thermal, ThermalField, ThermalRanges, ThermalSnapshot
from soarlab.atmosphere.lifecycle import life_coefficient

__all__ = [
    "Thermal",
    "ThermalField",
    "ThermalProfile",
    "ThermalRanges",
    "ThermalSnapshot",
    "environment_sink_mps",
    "life_coefficient",
    "mean_updraft_mps",
    "outer_radius_m",
    "peak_updraft_mps",
    "thermal_profile",
    "thermal_updraft_mps",
]
