"""The study's plumbing: shorthand settings, condition metrics and the criteria, on hand-made data."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from soarlab.errors import ParameterError
from soarlab.study.conditions import condition, condition_metrics, death_time_s
from soarlab.study.criteria import evaluate
from soarlab.study.sweep import variant_scenario


def test_control_rate_keeps_the_bank_rate_and_horizon_sets_the_discount():
    """10 Hz: dmu = 3 deg/s * 0.1 s = 0.3 deg; substeps keep the RK4 step at 0.01 s; a 10 s horizon
    is eta = 1 - 0.1 / 10 = 0.99 (the paper's eta at 1 kHz is a 0.001 / 0.01 = 0.1 s horizon)."""
    s = variant_scenario("young_thermal", {"control_hz": 10, "horizon_s": 10})
    assert s.timing.control_dt_s == pytest.approx(0.1)
    assert s.timing.physics_substeps == 10
    p = s.controller.params
    assert p["dmu_deg"] == pytest.approx(0.3) and p["dbeta_deg"] == pytest.approx(0.3)
    assert p["discount"] == pytest.approx(0.99)
    faithful = variant_scenario("young_thermal", {})
    assert faithful.timing.control_dt_s == 0.001 and faithful.controller.params["discount"] == 0.99
    base = variant_scenario("still_air", {"controller.type": "straight", "control_hz": 100})
    assert base.controller.params == {} and base.timing.physics_substeps == 1
    with pytest.raises(ParameterError, match="condition"):
        condition("nowhere")


def test_death_time_is_birth_plus_latency_plus_life():
    s = variant_scenario("thermal_death", {})
    assert death_time_s(s) == pytest.approx(-100.0 + 0.0 + 250.0)
    assert math.isnan(death_time_s(variant_scenario("young_thermal", {})))  # dies at 594 s > 300 s


def test_young_thermal_starts_within_100_m_of_a_thermal_out_of_latency():
    """The issue's young-thermal clause: every roll-out starts within 100 m of the centre, and the
    thermal has left its latency (t_birth + t_off < 0) but is still young (less than 12 s into a
    600 s life). The start circle at 25 deg and 16.75 m/s has radius V^2 / (g tan mu) = 61.3 m."""
    from soarlab.batch import rollout_scenario
    from soarlab.sim import initial_state
    from soarlab.units import G_MPS2

    s = variant_scenario("young_thermal", {})
    (th,) = s.atmosphere.thermals.scripted
    assert -12.0 < th.t_birth_s + th.t_off_s < 0.0 < th.t_birth_s + th.t_off_s + th.t_life_s - s.duration_s
    radius_m = s.initial.V_mps**2 / (G_MPS2 * math.tan(math.radians(s.initial.mu_deg)))
    assert radius_m == pytest.approx(math.hypot(th.x_m, th.y_m), abs=0.5)
    distances = []
    for i in range(20):
        start = initial_state(rollout_scenario(s, i))
        distances.append(math.hypot(start.x_m - th.x_m, start.y_m - th.y_m))
    assert max(distances) <= 100.0
    assert min(distances) >= radius_m - s.initial.random_offset_m


def test_condition_metrics_on_a_synthetic_trajectory():
    """10 Hz rows over 0..200 s: bank 20 deg before t = 100 s, 2 deg after; lift 1 m/s before 100 s;
    the glider climbs 0.5 m/s. The window [100, 160] s holds 601 rows of 2 deg."""
    t = np.round(np.arange(0.0, 200.01, 0.1), 6)
    mu = np.where(t < 100.0, math.radians(20.0), math.radians(2.0))
    traj = pd.DataFrame(
        {
            "t_s": t,
            "z_m": 300.0 + 0.5 * t,
            "mu_rad": mu,
            "wind_up_mps": np.where(t < 100.0, 1.0, 0.0),
            "guard_active": (t >= 190.0).astype(float),
        }
    )
    m = condition_metrics(traj, t_death_s=100.0)
    assert m["altitude_change_m"] == pytest.approx(100.0)
    assert m["mean_sink_mps"] == pytest.approx(-0.5)
    assert m["mean_abs_mu_in_lift_deg"] == pytest.approx(20.0)
    assert m["mean_abs_mu_after_death_deg"] == pytest.approx(2.0)
    assert m["mean_abs_mu_deg"] == pytest.approx((1000 * 20.0 + 1001 * 2.0) / 2001)
    assert m["fraction_guard"] == pytest.approx(101 / 2001)
    assert math.isnan(condition_metrics(traj)["mean_abs_mu_after_death_deg"])


def _rows(variant: str, cond: str, dz: list[float], **metrics: float) -> list[dict]:
    return [
        {"variant": variant, "condition": cond, "rollout": i, "altitude_change_m": z,
         "mean_sink_mps": metrics.get("sink", 0.8), "mean_abs_mu_deg": metrics.get("mu", 1.0),
         "mean_abs_mu_in_lift_deg": 15.0, "mean_abs_mu_after_death_deg": metrics.get("after", 1.0)}
        for i, z in enumerate(dz)
    ]  # fmt: skip


def test_criteria_pass_and_fail_at_their_thresholds():
    """Climb rule median +100 m: a median gain of 50 m passes (half), 49 m fails; a sink 5.1 % above
    the straight baseline's fails; mean |mu| 5 deg after the death fails (strictly below 5)."""
    base = _rows("baseline_straight", "still_air", [-240.0] * 3, sink=0.8)
    base += _rows("baseline_climb_rule", "young_thermal", [90.0, 100.0, 110.0])
    good = _rows("good", "still_air", [-240.0] * 3, sink=0.84) + _rows("good", "young_thermal", [40, 50, 60])
    good += _rows("good", "thermal_death", [-200.0] * 3, after=4.9)
    bad = _rows("bad", "still_air", [-240.0] * 3, sink=0.8408) + _rows("bad", "young_thermal", [40, 49, 60])
    bad += _rows("bad", "thermal_death", [-200.0] * 3, after=5.0)
    result = evaluate(pd.DataFrame(base + good + bad)).set_index("variant")
    assert bool(result.loc["good", "passes"]) and result.loc["good", "criteria_met"] == "5/5"
    assert not bool(result.loc["bad", "passes"]) and result.loc["bad", "criteria_met"] == "2/5"
    assert result.loc["good", "climb_rule_dz_median_m"] == pytest.approx(100.0)


def test_a_sweep_on_the_twin_flies_its_baselines_on_the_twin_under_their_own_names():
    """``backend`` in a sweep's base is a platform key: the baselines share it and are named apart, so
    their cached cells never replace the point-mass ones; the criteria then read those baselines."""
    from pathlib import Path

    from soarlab.study.__main__ import baseline_names, baselines
    from soarlab.study.sweep import load_sweep

    sweeps = Path(__file__).resolve().parents[2] / "sweeps"
    twin = load_sweep(sweeps / "best_jsbsim.yaml")
    assert twin.platform == {"backend": "jsbsim"}
    names = baseline_names(twin)
    assert names["young_thermal"] == names["thermal_death"] == "baseline_climb_rule_jsbsim"
    flown = baselines(twin).variants
    assert set(flown) == {"baseline_straight_jsbsim", "baseline_climb_rule_jsbsim"}
    assert variant_scenario("still_air", flown["baseline_straight_jsbsim"]).backend == "jsbsim"
    point_mass = load_sweep(sweeps / "best.yaml")
    assert point_mass.platform == {} and set(baselines(point_mass).variants) == {
        "baseline_straight",
        "baseline_climb_rule",
    }
    rows = _rows("baseline_climb_rule_jsbsim", "young_thermal", [90.0, 100.0, 110.0])
    rows += _rows("v", "young_thermal", [40.0, 50.0, 60.0])
    result = evaluate(pd.DataFrame(rows), names).set_index("variant")
    assert result.loc["v", "climb_rule_dz_median_m"] == pytest.approx(100.0)
    assert result.loc["v", "criteria_met"] == "2/2"
