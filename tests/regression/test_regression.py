"""Point-mass regression: short seeded runs of each paper scenario against stored values.

The stored values come from ``python -m soarlab.regression --write`` (see its docstring); a change
that moves them must regenerate them with that command and say why in its commit.

Tolerances: the runs are deterministic, so the same code on the same numpy reproduces the values
exactly. The relative tolerance of 1e-6 leaves room only for last-bit differences in libm between
machines, amplified over at most 15 s of flight; a change to physics, control or seeding moves these
numbers by far more.
"""

from __future__ import annotations

import json

import pytest

from soarlab.regression import CASES, EXPECTED, METRICS, run_case

STORED = json.loads(EXPECTED.read_text())["cases"]


def test_every_case_is_stored():
    assert set(STORED) == set(CASES)
    for name, duration in CASES.items():
        assert STORED[name]["duration_s"] == duration


@pytest.mark.parametrize("name", sorted(CASES))
def test_paper_scenario_regression(name: str):
    measured = run_case(name, CASES[name])
    stored = STORED[name]
    assert measured["flight_status"] == stored["flight_status"]
    for key in (*METRICS, "theta_norm"):
        assert measured[key] == pytest.approx(stored[key], rel=1e-6, abs=1e-9), key
