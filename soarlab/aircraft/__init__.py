"""Aircraft backends behind one interface (``base.Aircraft``)."""

from __future__ import annotations

from soarlab.aircraft.airframes import AIRFRAMES, BeelerAirframe, get_airframe
from soarlab.aircraft.base import (
    Aircraft,
    AircraftState,
    CalmAir,
    Command,
    FlightStatus,
    InitialState,
    UniformWind,
    WindField,
)

__all__ = [
    "AIRFRAMES",
    "Aircraft",
    "AircraftState",
    "BeelerAirframe",
    "CalmAir",
    "Command",
    "FlightStatus",
    "InitialState",
    "UniformWind",
    "WindField",
    "get_airframe",
]
