"""Shared helpers: scenarios, reference runs (soarlab.sim into a run directory) and log comparison."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from soarlab import runs, sim
from soarlab.scenario import load_scenario

SCENARIOS = Path(__file__).parents[2] / "scenarios"
PAPER_SCENARIOS = ("still_air", "thermal_birth", "thermal_death", "long_flight")
TOLERANCE = 0.0
"""|fast - reference| for every logged value: both paths call the same kernels, so they agree exactly."""
WALL_CLOCK_KEYS = ("wall_time_s", "steps_per_s")


def scenario(name: str, *overrides: str, **shortcuts):
    return load_scenario(SCENARIOS / f"{name}.yaml", ["logging.figures=false", *overrides], **shortcuts)


def reference_run(flown, out_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """The reference loop's trajectory, theta log and summary for ``flown``."""
    out_dir.mkdir(parents=True)
    sim.run(flown, out_dir, progress=False)
    return runs.read_trajectory(out_dir), runs.read_table(out_dir, "theta"), runs.read_summary(out_dir)


def deviations(expected: pd.DataFrame, actual: pd.DataFrame) -> dict[str, float]:
    """Largest |actual - expected| per column; NaNs must sit at the same rows (they count as 0)."""
    assert list(actual.columns) == list(expected.columns)
    assert len(actual) == len(expected)
    worst = {}
    for column in expected.columns:
        a, b = expected[column].to_numpy(dtype=float), actual[column].to_numpy(dtype=float)
        nan = np.isnan(a)
        assert np.array_equal(nan, np.isnan(b)), f"{column}: NaNs at different rows"
        same = np.array_equal(a[~nan], b[~nan])
        worst[column] = 0.0 if same else float(np.max(np.abs(a[~nan] - b[~nan]), initial=0.0))
    return worst


def assert_same_summary(expected: dict, actual: dict) -> None:
    assert set(actual) == set(expected)
    for key, value in expected.items():
        if key in WALL_CLOCK_KEYS:
            continue
        if isinstance(value, float) and math.isnan(value):
            assert math.isnan(actual[key]), key
        elif isinstance(value, str):
            assert actual[key] == value, key
        else:
            assert actual[key] == value, (key, value, actual[key])


@pytest.fixture
def lab():
    """The helpers above, for the test modules (conftest is not importable under importlib mode)."""
    return SimpleNamespace(
        scenario=scenario,
        reference_run=reference_run,
        deviations=deviations,
        assert_same_summary=assert_same_summary,
        PAPER_SCENARIOS=PAPER_SCENARIOS,
        TOLERANCE=TOLERANCE,
    )
