"""soarlab.convergence against closed forms: theta_t = theta* + a_j exp(-t/tau) v.

With ``||v|| = 5``, ``tau = 8 s`` and a grid of step ``h = 0.1 s`` over ``[0, 60] s``:

- two roll-outs with ``a = +2`` and ``a = -2`` average to ``theta_opt_hat = theta*`` exactly (the tail
  means are ``theta* +- 2 S v`` with the same ``S``), so each error is ``||(+-2) exp(-t/tau) v|| =
  10 exp(-t/tau)``, the mean is that, the std 0, and the mean falls to 10 % of its start at
  ``t = tau ln 10 = 18.4207 s``;
- two roll-outs with ``a = 1`` and ``a = 3`` have tail means ``theta* + a_j S v`` with
  ``S = mean_k exp(-t_k / tau)`` over the tail grid ``t_k = 40 + k h, k = 0..200``, i.e.
  ``S = exp(-40/tau) (1 - r^201) / (201 (1 - r))`` with ``r = exp(-h / tau)`` (a geometric sum), so
  ``theta_opt_hat = theta* + 2 S v`` and ``e_j(t) = 5 |a_j exp(-t/tau) - 2 S|``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soarlab import batch
from soarlab.control.features import ObservationScales
from soarlab.control.q_learning import load_theta
from soarlab.convergence import (
    analyse,
    common_grid,
    run_chain,
    settling_time,
    theta_on_grid,
    write_theta_like,
)
from soarlab.errors import ParameterError
from soarlab.report.model_figures import convergence_plot

TAU_S = 8.0
H_S = 0.1
T_END_S = 60.0
TAIL_S = 20.0
THETA_STAR = np.linspace(-1.0, 1.0, 15)
V = np.zeros(15)
V[[0, 3]] = (3.0, 4.0)  # ||v|| = 5


def synthetic_log(a: float, *, t_end_s: float = T_END_S) -> pd.DataFrame:
    t_s = np.arange(round(t_end_s / H_S) + 1) * H_S
    theta = THETA_STAR + a * np.exp(-t_s / TAU_S)[:, None] * V
    return pd.DataFrame({"t_s": t_s, **{f"theta_{i}": theta[:, i] for i in range(15)}})


def test_opposite_amplitudes_give_theta_star_and_exponential_error():
    conv = analyse([synthetic_log(2.0), synthetic_log(-2.0)], tail_s=TAIL_S, fraction=0.1, dt_s=H_S)
    np.testing.assert_allclose(conv.theta_opt_hat, THETA_STAR, rtol=0, atol=1e-13)
    expected = 10.0 * np.exp(-conv.t_s / TAU_S)
    np.testing.assert_allclose(conv.mean, expected, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(conv.std, 0.0, atol=1e-13)
    assert conv.settling_time_s == pytest.approx(TAU_S * math.log(10.0), rel=1e-10)
    assert conv.n_tail == 2
    # Each roll-out moves by 10 (exp(-40/tau) - exp(-60/tau)) = 0.0619 in the tail: well inside the
    # settling band 0.1 * 10 = 1.
    assert conv.tail_drift == pytest.approx(10.0 * (math.exp(-40 / TAU_S) - math.exp(-60 / TAU_S)), rel=1e-9)
    assert conv.converged_in_tail


def test_same_sign_amplitudes_against_the_geometric_sum():
    r = math.exp(-H_S / TAU_S)
    S = math.exp(-40.0 / TAU_S) * (1.0 - r**201) / (201 * (1.0 - r))
    conv = analyse([synthetic_log(1.0), synthetic_log(3.0)], tail_s=TAIL_S, dt_s=H_S)
    np.testing.assert_allclose(conv.theta_opt_hat, THETA_STAR + 2.0 * S * V, rtol=0, atol=1e-13)
    for t in (0.0, 5.0, 30.0, 59.9):
        k = round(t / H_S)
        decay = math.exp(-t / TAU_S)
        e1, e3 = 5.0 * abs(decay - 2.0 * S), 5.0 * abs(3.0 * decay - 2.0 * S)
        assert conv.error[:, k] == pytest.approx([e1, e3], rel=1e-9)
        assert conv.mean[k] == pytest.approx((e1 + e3) / 2.0, rel=1e-9)
        assert conv.std[k] == pytest.approx(abs(e1 - e3) / math.sqrt(2.0), rel=1e-9)


def test_a_rollout_that_ends_early_drops_out():
    conv = analyse([synthetic_log(2.0), synthetic_log(-2.0), synthetic_log(5.0, t_end_s=30.0)], dt_s=H_S)
    assert conv.count[round(30.0 / H_S)] == 3
    assert conv.count[round(30.0 / H_S) + 1] == 2
    assert np.all(np.isnan(conv.error[2, round(30.0 / H_S) + 1 :]))
    assert conv.n_tail == 2
    np.testing.assert_allclose(conv.theta_opt_hat, THETA_STAR, atol=1e-13)
    k = round(10.0 / H_S)
    expected = [10.0 * math.exp(-10 / TAU_S)] * 2 + [25.0 * math.exp(-10 / TAU_S)]
    assert conv.mean[k] == pytest.approx(np.mean(expected), rel=1e-12)


def test_a_drifting_theta_is_flagged():
    """theta = theta* + c t v drifts by c * tail * ||v|| = 0.05 * 20 * 5 = 5 within the tail window."""
    t_s = np.arange(601) * H_S
    theta = THETA_STAR + 0.05 * t_s[:, None] * V
    log = pd.DataFrame({"t_s": t_s, **{f"theta_{i}": theta[:, i] for i in range(15)}})
    conv = analyse([log], tail_s=TAIL_S, dt_s=H_S)
    assert conv.tail_drift == pytest.approx(5.0, rel=1e-9)
    assert not conv.converged_in_tail
    # theta_opt_hat is theta at the window's middle, t = 50 s: the error dips to zero there.
    assert conv.mean[500] == pytest.approx(0.0, abs=1e-12)


def test_theta_on_grid_interpolates_and_is_nan_outside():
    log = pd.DataFrame({"t_s": [0.0, 1.0, 3.0], "theta_0": [0.0, 2.0, 6.0], "theta_1": [1.0, 1.0, 0.0]})
    out = theta_on_grid(log, [0.5, 2.0, 3.0, 3.5])
    np.testing.assert_allclose(out[:3], [[1.0, 1.0], [4.0, 0.5], [6.0, 0.0]])
    assert np.all(np.isnan(out[3]))
    np.testing.assert_allclose(common_grid([log], 0.5), np.arange(7) * 0.5)
    repeated = pd.concat([log, log.iloc[[-1]]], ignore_index=True)  # a forced final record
    np.testing.assert_array_equal(theta_on_grid(repeated, [0.5, 2.0, 3.0]), out[:3])
    with pytest.raises(ParameterError, match="non-decreasing"):
        theta_on_grid(log.iloc[::-1], [0.5])


def test_tail_longer_than_the_flight_raises():
    with pytest.raises(ParameterError, match="tail_s"):
        analyse([synthetic_log(1.0)], tail_s=61.0, dt_s=H_S)


# -- settling time ------------------------------------------------------------------------------------


def test_settling_of_an_exponential_is_tau_ln_one_over_fraction():
    t = np.arange(0.0, 50.0, 0.25)
    for fraction in (0.1, 0.05, 0.5):
        mean = 7.0 * np.exp(-t / 6.0)
        assert settling_time(t, mean, fraction) == pytest.approx(6.0 * math.log(1.0 / fraction), rel=1e-10)


def test_settling_waits_for_the_last_excursion():
    """10 until t = 5, 0.5 (below the threshold 1) until 10, back up to 2 until 12, then 0.5: the last
    sample above is t_k = 11.9 (value 2), the next is 0.5, so the log-linear crossing of 1 lies at
    t_k + h ln(2/1) / ln(2/0.5) = 11.9 + 0.1 / 2 = 11.95 s."""
    t = np.arange(0.0, 20.0, 0.1)
    mean = np.where(t < 5.0 - 1e-9, 10.0, 0.5)
    mean[(t > 10.0 - 1e-9) & (t < 12.0 - 1e-9)] = 2.0
    assert settling_time(t, mean, 0.1) == pytest.approx(11.95, rel=1e-12)


def test_settling_to_zero_interpolates_linearly():
    """From 4 to 0 between t = 1 and t = 2: a threshold of 0.25 * 4 = 1 is crossed at 1 + 3/4."""
    assert settling_time([0.0, 1.0, 2.0, 3.0], [4.0, 4.0, 0.0, 0.0], 0.25) == pytest.approx(1.75)


def test_never_settling_gives_nan():
    t = np.arange(0.0, 10.0, 0.1)
    assert math.isnan(settling_time(t, 5.0 + np.sin(t), 0.1))
    assert math.isnan(settling_time(t, np.r_[np.exp(-t[:-1]), 1.0], 0.1))
    assert math.isnan(settling_time([0.0, 1.0], [math.nan, 1.0], 0.1))


@pytest.mark.parametrize("fraction", [0.0, -0.1, 1.5, math.nan])
def test_bad_fraction_raises(fraction):
    with pytest.raises(ParameterError, match="fraction"):
        settling_time([0.0, 1.0], [1.0, 0.0], fraction)


# -- warm-start files and the chain ---------------------------------------------------------------------


def test_theta_written_like_a_template_loads_as_a_warm_start(tmp_path: Path):
    scales = ObservationScales(zdot_mps=5.0, gammadot_radps=0.5, mu_rad=0.4, beta_rad=0.7)
    from soarlab.control.q_learning import save_theta

    save_theta(tmp_path / "template.json", np.zeros(15), reading="post_action", scales=scales)
    theta = np.arange(15) / 7.0
    path = write_theta_like(tmp_path / "hat.json", theta, tmp_path / "template.json")
    np.testing.assert_array_equal(load_theta(path, reading="post_action", scales=scales), theta)
    with pytest.raises(ParameterError, match="shape"):
        write_theta_like(tmp_path / "bad.json", np.zeros(14), tmp_path / "template.json")


def test_chain_warm_starts_each_scenario_from_the_previous_estimate(tmp_path: Path):
    tiny = ["timing.control_dt_s=0.01", "duration_s=1.5", "logging.theta_rate_hz=10"]
    result = run_chain(
        ["still_air", "thermal_birth"],
        tmp_path,
        2,
        overrides=tiny,
        workers=1,
        tail_s=0.5,
        draw=convergence_plot,
    )
    first, second = result.steps
    assert first.warm_start is None
    assert second.warm_start == first.theta_opt_hat_path.resolve()
    manifest = batch.read_batch_manifest(second.batch_dir)
    assert manifest["scenario"]["controller"]["warm_start"] == str(first.theta_opt_hat_path.resolve())
    # The warm-start file holds the first scenario's estimate ...
    hat = np.asarray(json.loads(first.theta_opt_hat_path.read_text())["theta"])
    np.testing.assert_array_equal(hat, first.convergence.theta_opt_hat)
    # ... the mean of the two roll-outs' theta over t in [1.0, 1.5] (6 logged rows each) ...
    tails = [batch.read_rollout_table(first.batch_dir, i, "theta") for i in (0, 1)]
    expected = np.mean(
        [log[log["t_s"] >= 1.0 - 1e-9].iloc[:, 1:].to_numpy().mean(axis=0) for log in tails], axis=0
    )
    np.testing.assert_allclose(hat, expected, rtol=1e-12, atol=1e-15)
    # ... and every second-scenario learner starts from it.
    for i in (0, 1):
        start = batch.read_rollout_table(second.batch_dir, i, "theta").iloc[0, 1:].to_numpy()
        np.testing.assert_array_equal(start, hat)
    np.testing.assert_allclose(
        second.convergence.mean[0], np.linalg.norm(hat - second.convergence.theta_opt_hat)
    )
    table = pd.read_csv(result.settling_path)
    assert list(table["scenario"]) == ["still_air", "thermal_birth"]
    assert list(table["warm_start_from"].fillna("")) == ["", "still_air"]
    np.testing.assert_allclose(
        table["settling_time_s"], [s.convergence.settling_time_s for s in result.steps], equal_nan=True
    )
    assert result.figure_path.stat().st_size > 0
    assert "Warm starts: still_air -> thermal_birth" in result.statement
    # Re-running analyses again without flying anything.
    again = run_chain(["still_air", "thermal_birth"], tmp_path, 2, overrides=tiny, workers=1, tail_s=0.5)
    assert again.figure_path is None  # nothing drawn unless asked: drawing is the reports' job
    np.testing.assert_array_equal(again.steps[1].convergence.mean, second.convergence.mean)


def test_chain_scenario_must_exist(tmp_path: Path):
    from soarlab.errors import SoarlabError

    with pytest.raises(SoarlabError, match="no scenario file 'no_such_scenario'"):
        run_chain(["no_such_scenario"], tmp_path, 1)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"tail_s": 20.0},
            "tail_s: the tail window must fit in the flights (short_birth: duration_s 10 s), got 20.0; "
            "pass a shorter --tail-s or a longer duration_s",
        ),
        ({"fraction": 2.0}, "fraction: must be in (0.0, 1.0], got 2.0"),
        ({"tail_s": -1.0}, "tail_s: must be > 0, got -1.0"),
    ],
)
def test_the_analysis_settings_are_refused_before_any_batch_flies(tmp_path: Path, options, message):
    """The chain's second scenario is the one too short for the window: the first must not fly."""
    import re

    scenarios = Path(__file__).parents[1] / "scenarios"
    text = (scenarios / "thermal_birth.yaml").read_text()
    short = tmp_path / "short_birth.yaml"
    short.write_text(
        text.replace("id: thermal_birth", "id: short_birth").replace("duration_s: 100", "duration_s: 10")
    )
    with pytest.raises(ParameterError, match=re.escape(message)):
        run_chain(["still_air", str(short)], tmp_path / "chain", 1, **options)
    assert not (tmp_path / "chain").exists()
