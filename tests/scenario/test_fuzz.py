"""Fuzzing: valid scenarios drawn across the schema's ranges fly on both backends, in bounded time, with
no NaN or inf in any logged state, and end with a complete manifest.

hypothesis draws every key the schema bounds (soarlab.scenario.schema), from the edges of the ranges
as much as from the middle: starts from 1 m to 30 km up at 0.1 to 100 m/s in any attitude, winds and
noise up to the bounds, thermals of every strength, size, drift and life, steps from 10 us to 1 s.
Flights are short (a few thousand physics steps), so the test stays fast; the number of examples per
backend is ``SOARLAB_FUZZ_EXAMPLES`` (default 12 on the point mass, 6 on JSBSim, derandomized), the
physics steps per flight at most ``SOARLAB_FUZZ_PHYSICS_STEPS`` (2000); ``SOARLAB_FUZZ_RANDOM`` set
draws afresh (with ``--hypothesis-seed``) instead of the fixed derandomized examples.

A drawn scenario that ``validate`` refuses is discarded (``hypothesis.reject``): the draws respect the
cross-key rules (start inside the arena, thermals fitting in it, whole numbers of steps), so few are.
What is asserted of the rest: ``build_flight`` (what validate does) accepted it, so ``soarlab.sim.run``
must fly it without raising, within ``MAX_WALL_S``, every state finite.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

from soarlab import runs, sim
from soarlab.batch import build_flight
from soarlab.errors import SoarlabError
from soarlab.scenario.load import validate_mapping
from soarlab.scenario.schema import THERMAL_BOUNDS

EXAMPLES = int(os.environ.get("SOARLAB_FUZZ_EXAMPLES", "0"))
MAX_WALL_S = 30.0
"""A flight of the default 2000 physics steps takes well under a second; 30 s means it hung."""
MAX_PHYSICS = int(os.environ.get("SOARLAB_FUZZ_PHYSICS_STEPS", "2000"))
"""Physics steps per fuzzed flight at most (control steps x substeps), so each example is quick."""
BEELER_ALPHA_DEG = (-6.0, 12.0)
"""The default airframe's flyable alpha range (both backends fly beeler_glider by default)."""


def log_uniform(low: float, high: float) -> st.SearchStrategy[float]:
    """Floats spread over decades (and the two ends themselves)."""
    return st.one_of(
        st.just(low),
        st.just(high),
        st.floats(math.log10(low), math.log10(high)).map(lambda e: min(max(10.0**e, low), high)),
    )


def pair(low: float, high: float, *, log: bool = False) -> st.SearchStrategy[list[float]]:
    values = log_uniform(low, high) if log else st.floats(low, high)
    return st.tuples(values, values).map(lambda ab: sorted(ab))


def thermal_value(name: str, zi_max_m: float) -> st.SearchStrategy[float]:
    low, high = THERMAL_BOUNDS[name]
    if name == "zi_m":
        high = min(high, zi_max_m)
    if low > 0.0:
        return log_uniform(low, high)
    return st.floats(low, high)


@st.composite
def scenarios(draw: Any, backend: str) -> dict[str, Any]:
    """A scenario mapping within every bound of the schema, fitting its cross-key rules."""
    if backend == "jsbsim":  # JSBSim integrates in whole 1 ms steps
        substeps = draw(st.integers(1, 4))
        control_dt_s = substeps * draw(st.integers(1, 5)) * 1e-3
    else:
        substeps = draw(st.one_of(st.just(1), st.integers(1, 1000)))
        control_dt_s = draw(log_uniform(1e-5, 1.0))
    steps = draw(st.integers(1, max(1, MAX_PHYSICS // substeps)))
    control_hz = 1.0 / control_dt_s
    radius_m = draw(log_uniform(10.0, 1e6))
    r_m = draw(st.floats(0.0, 1.0)) * radius_m
    angle = draw(st.floats(0.0, 2.0 * math.pi))
    x_m, y_m = r_m * math.cos(angle), r_m * math.sin(angle)
    # Thermals fit the arena: r2bar(0.9 zi) < 0.077 zi, so zi <= 3 R keeps five within pi R^2.
    zi_max_m = 3.0 * radius_m
    ranges = {name: pair(*THERMAL_BOUNDS[name], log=THERMAL_BOUNDS[name][0] > 0) for name in THERMAL_BOUNDS}
    ranges["zi_m"] = pair(THERMAL_BOUNDS["zi_m"][0], min(THERMAL_BOUNDS["zi_m"][1], zi_max_m), log=True)
    scripted = st.fixed_dictionaries(
        {
            "x_m": st.floats(-1e6, 1e6),
            "y_m": st.floats(-1e6, 1e6),
            "t_birth_s": st.floats(-1e7, 1e7),
            **{name: thermal_value(name, zi_max_m) for name in THERMAL_BOUNDS},
        }
    )
    alpha_deg = st.one_of(st.none(), st.floats(*BEELER_ALPHA_DEG))
    alpha_mode = draw(st.sampled_from(["constant", "damped", "air_relative", "air_relative_damped"]))
    damped = alpha_mode.endswith("damped")
    return {
        "id": "fuzz",
        "seed": draw(st.integers(0, 2**63 - 1)),
        "backend": backend,
        "duration_s": steps * control_dt_s,
        "initial": {
            "x_m": x_m,
            "y_m": y_m,
            "z_m": draw(log_uniform(1.0, 30_000.0)),
            "V_mps": draw(log_uniform(0.1, 100.0)),
            "heading_deg": draw(st.floats(-360.0, 360.0)),
            "gamma_deg": draw(st.floats(-90.0, 90.0, exclude_min=True, exclude_max=True)),
            "alpha_deg": draw(alpha_deg),
            "mu_deg": draw(st.floats(-90.0, 90.0)),
            "beta_deg": draw(st.floats(-90.0, 90.0, exclude_min=True, exclude_max=True)),
            "random_heading": draw(st.booleans()),
            "random_offset_m": draw(st.floats(0.0, 1.0)) * (radius_m - r_m),
        },
        "arena": {
            "radius_m": radius_m,
            "guard": {
                "enabled": draw(st.booleans()),
                "bank_deg": draw(st.floats(1.0, 85.0)),
                "hysteresis_m": draw(st.floats(0.0, 1.0, exclude_max=True)) * radius_m,
            },
        },
        "timing": {"control_dt_s": control_dt_s, "physics_substeps": substeps},
        "atmosphere": {
            "thermals": {
                "count": draw(st.integers(0, 3)),
                "ranges": {name: draw(strategy) for name, strategy in ranges.items()},
                "scripted": draw(st.lists(scripted, max_size=2)),
            },
            "noise": {
                "horizontal_std_mps": draw(st.floats(0.0, 20.0)),
                "vertical_std_mps": draw(st.floats(0.0, 20.0)),
                "dt_s": draw(log_uniform(1e-5, 1e4)),
            },
            "wind_mps": {key: draw(st.floats(-50.0, 50.0)) for key in ("north_mps", "east_mps", "up_mps")},
        },
        "controller": {
            "type": draw(st.sampled_from(["qlearning", "qlambda", "straight", "fixed_bank", "climb_rule"])),
            "alpha": {
                "mode": alpha_mode,
                "alpha_deg": draw(alpha_deg),
                "damping_gain_s": draw(st.one_of(st.none(), st.floats(0.0, 100.0))) if damped else None,
            },
        },
        "logging": {
            "rate_hz": control_hz / draw(st.integers(1, 50)),
            "thermal_rate_hz": control_hz / draw(st.integers(1, 200)),
            "theta_rate_hz": control_hz / draw(st.integers(1, 100)),
            "format": draw(st.sampled_from(["parquet", "csv"])),
            "figures": False,
        },
    }


def fly_fuzzed(raw: dict[str, Any], out: Path) -> None:
    """Validate as ``soarlab validate`` does (refused: discarded); else fly and check the run."""
    try:
        scenario = validate_mapping(raw, "fuzz")
        flight = build_flight(scenario)
    except SoarlabError:
        reject()
    started = time.perf_counter()
    result = sim.run(scenario, out, progress=False, flight=flight)
    assert time.perf_counter() - started < MAX_WALL_S
    manifest = runs.read_manifest(out)
    assert (manifest["status"], manifest["reason"]) == ("complete", "")
    traj = runs.read_trajectory(out)
    states = traj[list(sim.STATE_COLUMNS)].to_numpy(dtype=float)
    assert len(states) >= 2 or result.outcome.steps == 0  # the start and the end
    assert np.isfinite(states).all()
    assert result.outcome.t_end_s <= scenario.duration_s * (1.0 + 1e-9)


def fuzz_settings(default: int) -> settings:
    return settings(
        max_examples=EXAMPLES or default,
        deadline=None,
        derandomize="SOARLAB_FUZZ_RANDOM" not in os.environ,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )


@fuzz_settings(12)
@given(raw=scenarios("pointmass"))
def test_fuzzed_point_mass_scenarios_fly(raw, tmp_path_factory):
    fly_fuzzed(raw, tmp_path_factory.mktemp("fuzz"))


@fuzz_settings(6)
@given(raw=scenarios("jsbsim"))
def test_fuzzed_jsbsim_scenarios_fly(raw, tmp_path_factory):
    fly_fuzzed(raw, tmp_path_factory.mktemp("fuzz"))
