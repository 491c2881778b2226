"""``soarlab.metrics.summarise``: the summary of a flight's log, checked on a log whose every metric is
worked out by hand, and against the oracle written with numpy's own ``mean``, ``nanmean`` and
``median`` (``tests/oracles/metrics.py``), bit for bit, on drawn logs: NaN rewards, ties, an even and an
odd number of steps, one row or many."""

from __future__ import annotations

import math
import struct

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from soarlab.metrics import summarise
from tests.oracles.metrics import summarise as oracle_summarise

COLUMNS = ("t_s", "z_m", "energy_height_m", "mu_rad", "beta_rad", "zdot_mps", "wind_up_mps")


def _bits(value: float) -> bytes:
    return struct.pack("<d", value)


def test_a_log_worked_out_by_hand():
    """Five rows 0.02 s apart (duration 0.08 s). Bank 0, 20, 20, 5, 30 deg: three rows at or above 10
    deg, so 3/5 of the rows circle and time circling is 3 x 0.02 s; their climb rates 1, 2, 4 m/s have
    mean 7/3. Height 1000 -> 1001.6 m: sink -1.6 / 0.08 = -20 m/s. The first reward is NaN (none yet),
    the rest average (1 + 2 + 3 + 6) / 4 = 3."""
    mu_deg = np.array([0.0, 20.0, 20.0, 5.0, 30.0])
    log = pd.DataFrame(
        {
            "t_s": [0.0, 0.02, 0.04, 0.06, 0.08],
            "z_m": [1000.0, 1000.5, 1001.0, 1001.2, 1001.6],
            "energy_height_m": [1010.0, 1010.0, 1011.0, 1011.0, 1012.0],
            "mu_rad": np.radians(mu_deg),
            "beta_rad": [0.0, -0.1, 0.1, 0.0, 0.0],
            "zdot_mps": [0.5, 1.0, 2.0, -3.0, 4.0],
            "wind_up_mps": [0.0, 1.0, 2.0, -1.0, 3.0],
            "guard_active": [0.0, 0.0, 1.0, 1.0, 0.0],
            "reward_mps": [math.nan, 1.0, 2.0, 3.0, 6.0],
        }
    )
    got = summarise(log)
    assert got["duration_s"] == 0.08
    assert got["altitude_change_m"] == 1001.6 - 1000.0
    assert got["energy_change_m"] == 2.0
    assert got["z_max_m"] == 1001.6
    assert math.isclose(got["mean_sink_mps"], -20.0, rel_tol=1e-12)
    assert got["fraction_circling"] == 3 / 5
    assert got["time_circling_s"] == 3 * 0.02
    assert math.isclose(got["climb_rate_circling_mps"], 7.0 / 3.0, rel_tol=1e-15)
    assert math.isclose(got["mean_abs_mu_deg"], 15.0, rel_tol=1e-15)  # (0 + 20 + 20 + 5 + 30) / 5
    assert math.isclose(got["mean_abs_beta_deg"], math.degrees(0.2 / 5), rel_tol=1e-15)
    assert got["fraction_in_lift"] == 3 / 5  # 1, 2 and 3 m/s; 0 is not lift
    assert got["fraction_guard"] == 2 / 5
    assert got["mean_reward_mps"] == 3.0


@st.composite
def logs(draw) -> pd.DataFrame:
    n = draw(st.integers(1, 300))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    # Steps: one value repeated (a uniform log) or several, so that the median meets ties and both parities.
    step_values = rng.choice([0.001, 0.02, 0.1, 1.0 / 3.0], size=draw(st.integers(1, 4)))
    t = np.concatenate([[draw(st.floats(0.0, 1e4))], rng.choice(step_values, size=n - 1)]).cumsum()
    log = {name: rng.normal(0.0, 3.0, n) for name in COLUMNS[1:]}
    log["t_s"] = t
    log["mu_rad"] = rng.uniform(-0.8, 0.8, n)
    if draw(st.booleans()):
        log["guard_active"] = rng.integers(0, 2, n).astype(float)
    if draw(st.booleans()):
        rewards = rng.normal(0.0, 1.0, n)
        rewards[rng.random(n) < draw(st.sampled_from([0.0, 0.3, 1.0]))] = math.nan
        log["reward_mps"] = rewards
    return pd.DataFrame(log)


@settings(max_examples=200, derandomize=True, deadline=None)
@given(logs())
def test_the_summary_is_numpys_mean_nanmean_and_median_to_the_bit(log):
    expected = oracle_summarise(log)
    got = summarise(log)
    assert list(got) == list(expected)
    assert {key: _bits(value) for key, value in got.items()} == {
        key: _bits(value) for key, value in expected.items()
    }
