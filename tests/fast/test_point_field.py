"""The compiled one-point wind (soarlab/fast/point_field.py) is ThermalField.wind_at_point to the bit:
through respawns, drift, life cycles, noise and scripted thermals, in time order and out of it, and in
a whole JSBSim flight."""

from __future__ import annotations

import numpy as np
import pytest

from soarlab import sim
from soarlab.aircraft.base import CalmAir
from soarlab.atmosphere.field import Thermal, ThermalField, ThermalRanges
from soarlab.errors import ParameterError
from soarlab.fast.point_field import CompiledField, compiled_field

from .conftest import scenario

SHORT_LIVES = ThermalRanges(
    w_star_mps=(1.5, 3.0),
    zi_m=(800.0, 1200.0),
    vx_mps=(-1.0, 1.0),
    vy_mps=(-1.0, 1.0),
    t_off_s=(0.0, 5.0),
    t_life_s=(5.0, 15.0),
    xi=(0.1, 1.0),
)
"""Thermals living 5-15 s: a 120 s schedule holds many generations of every slot."""


def short_lived_field() -> ThermalField:
    scripted = [Thermal(x0_m=0.0, y0_m=0.0, t_birth_s=3.0, t_off_s=1.0, t_life_s=50.0, w_star_mps=2.5)]
    return ThermalField.from_seed(
        4, 12, ranges=SHORT_LIVES, scripted=scripted, noise_std_horizontal_mps=0.2,
        noise_std_vertical_mps=0.3, ambient_wind_mps=(0.5, -1.0, -0.1),
    )  # fmt: skip


def queries(field: ThermalField, n: int, t_end: float, seed: int):
    """Points near and far from the thermals present, at increasing times up to ``t_end``."""
    rng = np.random.default_rng(seed)
    for t in np.sort(rng.uniform(0.0, t_end, n)):
        snap = field.thermals_at(float(t))
        k = rng.integers(len(snap))
        r, angle = rng.uniform(0.0, 200.0), rng.uniform(0.0, 2.0 * np.pi)
        z = rng.uniform(-10.0, 1300.0)
        yield snap.x_m[k] + r * np.cos(angle), snap.y_m[k] + r * np.sin(angle), z, float(t)


def test_the_compiled_query_is_the_fields_to_the_bit():
    reference, compiled = short_lived_field(), CompiledField(short_lived_field(), 120.0)
    answers = [
        (compiled.wind_at_point(*q), reference.wind_at_point(*q)) for q in queries(reference, 4000, 120.0, 1)
    ]
    assert all(got == expected for got, expected in answers)
    assert sum(expected[2] > 0.5 for _, expected in answers) > 200  # many of the points were in lift


def test_out_of_order_and_out_of_range_queries_still_agree():
    reference, compiled = short_lived_field(), CompiledField(short_lived_field(), 60.0)
    points = list(queries(reference, 600, 90.0, 2))
    np.random.default_rng(3).shuffle(points)
    assert all(compiled.wind_at_point(*q) == reference.wind_at_point(*q) for q in points)  # t > 60 s too
    with pytest.raises(ParameterError, match="t_s"):
        compiled.wind_at_point(0.0, 0.0, 100.0, -1.0)
    position = np.array([[0.0, 0.0, 300.0], [50.0, 0.0, 600.0]])
    assert np.array_equal(compiled.wind_at(position, 10.0), reference.wind_at(position, 10.0))


def test_only_thermal_fields_are_compiled():
    calm = CalmAir()
    assert compiled_field(calm, 10.0) is calm
    with pytest.raises(ParameterError, match="field: expected a ThermalField"):
        CompiledField(calm, 10.0)


def test_a_jsbsim_flight_is_the_same_with_the_compiled_wind():
    """sim.build gives the JSBSim backend the compiled field by default; the flight is the same."""
    flown = scenario("thermal_birth", "duration_s=1.0", backend="jsbsim")
    flights = [sim.build(flown, compiled_wind=compiled) for compiled in (False, True)]
    assert isinstance(flights[1].aircraft.wind, CompiledField)
    assert isinstance(sim.build(flown).aircraft.wind, CompiledField)
    assert isinstance(sim.build(scenario("thermal_birth")).aircraft.wind, ThermalField)  # the point mass
    logs = []
    for flight in flights:
        state = flight.aircraft.reset(flight.initial)
        command = flight.controller.reset(state)
        log = [tuple(state)]
        for _ in range(1000):
            state = flight.aircraft.step(command, 0.001)
            command = flight.controller.act(state)
            log.append((*state, command.alpha_rad, command.beta_rad, command.mu_rad))
        logs.append(log)
    assert logs[0] == logs[1]
    assert max(row[17] for row in logs[0]) - min(row[17] for row in logs[0]) > 0.05  # the updraft varied
