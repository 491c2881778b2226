"""The cue learner on the fast engine: its run directory is the readable loop's, exactly.

Both paths call the same kernels (``cues.wing_tips_m``, ``cue_sarsa.cue_state``, ``sarsa_update``,
``bank_toward``, ``bank_level_of``) and ask the same field for the wing tips' updraft (the engine through
``kernels._wind``), so every logged value, the table included, agrees to the bit. The cases: a young
thermal with much exploration (ties and random actions), and a small arena whose guard takes over and
hands back in still air (the learner resumes from the aircraft's bank); and on the JSBSim twin, with
and without the gradient's rolling moment.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soarlab import batch, fast, runs, sim
from soarlab.fast import coverage

CASES = {
    "exploring": ("learner_young_thermal_cues", "duration_s=40", "controller.params.epsilon=0.3"),
    "guarded": ("learner_still_air_cues", "duration_s=100", "arena.radius_m=150"),
}


def reference_run(flown, out_dir) -> None:
    """``sim.run`` of the flight ``soarlab run`` builds (``batch.build_flight``, which binds the cue
    learner to the flight's air)."""
    flight = batch.build_flight(flown)
    out_dir.mkdir()
    sim.run(flown, out_dir, progress=False, flight=flight)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_cue_learner_flies_the_same_run_directory_on_both_engines(lab, tmp_path, name):
    flown = lab.scenario(*CASES[name])
    assert coverage.unsupported_reason(flown) is None
    reference, compiled = tmp_path / "reference", tmp_path / "fast"
    reference_run(flown, reference)
    fast.run(flown, compiled)
    assert sorted(p.name for p in compiled.iterdir()) == sorted(p.name for p in reference.iterdir())
    for table in ("trajectory", "thermals", "theta"):
        pd.testing.assert_frame_equal(
            runs.read_table(reference, table), runs.read_table(compiled, table), check_exact=True
        )
    assert (compiled / "theta_final.json").read_bytes() == (reference / "theta_final.json").read_bytes()
    lab.assert_same_summary(runs.read_summary(reference), runs.read_summary(compiled))
    traj = runs.read_trajectory(reference)
    assert traj["updated"].sum() >= 15  # it decided and learned, about once a second while it flew
    assert traj["bank_level"].nunique() >= 2  # and changed its bank
    if name == "guarded":
        assert traj["guard_active"].max() == 1.0
        assert traj["guard_active"].iloc[-1] == 0.0
    table = json.loads((reference / "theta_final.json").read_text())["table"]
    assert any(value != 0.0 for row in table for value in row)


@pytest.mark.parametrize("gradient", ["gradient moment", "cue only"])
def test_the_cue_learner_on_the_twin_flies_the_same_run_directory_on_both_engines(
    lab, tmp_path, gradient, monkeypatch
):
    """The JSBSim fast loop with the cue learner, and with ``roll_gradient`` the tips' air roll rate
    written after every step as ``JSBSimGlider._feed_gradient`` writes it (the loop takes the tips'
    updraft from the lanes, the backend from the field's point query). The gradient case flies with
    JSBSim's nodes through Python calls too."""
    from soarlab.fast import jsbsim_loop

    options = ["aircraft.options={roll_gradient: true}"] if gradient == "gradient moment" else []
    flown = lab.scenario(
        "learner_young_thermal_cues", "duration_s=12", "controller.params.epsilon=0.3", *options,
        backend="jsbsim",
    )  # fmt: skip
    assert coverage.unsupported_reason(flown) is None
    reference = tmp_path / "reference"
    reference_run(flown, reference)
    traj = runs.read_trajectory(reference)
    assert traj["updated"].sum() >= 8 and traj["bank_level"].nunique() >= 2
    calls = ("compiled", "python") if gradient == "gradient moment" else ("compiled",)
    for call in calls:
        monkeypatch.setattr(jsbsim_loop, "NATIVE_NODES", call == "compiled")
        compiled = tmp_path / f"fast_{call}"
        fast.run(flown, compiled)
        for table in ("trajectory", "thermals", "theta"):
            pd.testing.assert_frame_equal(
                runs.read_table(reference, table), runs.read_table(compiled, table), check_exact=True
            )
        assert (compiled / "theta_final.json").read_bytes() == (reference / "theta_final.json").read_bytes()
        lab.assert_same_summary(runs.read_summary(reference), runs.read_summary(compiled))


def test_the_gradient_moment_changes_the_twin_flight(lab):
    """The moment acts in the fast loop: the same flight with it rolls otherwise than without it.
    (``tests/aircraft/test_roll_gradient.py`` checks the moment itself against strip theory.)"""
    base = ("learner_young_thermal_cues", "duration_s=12")
    on = fast.fly_one(
        lab.scenario(*base, "aircraft.options={roll_gradient: true}", backend="jsbsim"), keep_trajectory=True
    )
    off = fast.fly_one(lab.scenario(*base, backend="jsbsim"), keep_trajectory=True)
    assert (on.trajectory["mu_rad"] - off.trajectory["mu_rad"]).abs().max() > 1e-6


def test_noisy_cues_are_left_to_the_readable_loop(lab):
    noisy = lab.scenario("learner_young_thermal_cues", "controller.params.dw_noise_mps=0.01")
    assert "sensor noise" in coverage.unsupported_reason(noisy)


TRAINED_TABLE = Path(__file__).resolve().parents[2] / "docs" / "results" / "cues" / "table.json"
ROLLOUTS = 20


COARSE = ("timing.control_dt_s=0.01", "timing.physics_substeps=1")


def young_thermal_climbs(lab, *overrides: str) -> None:
    """The table ``docs/learner_cues.md`` reports (``experiments/cues_study.py train``), warm-starting
    the 20 seeded roll-outs of ``scenarios/learner_young_thermal_cues.yaml`` on the compiled point
    mass, still learning online, against ``climb_rule`` from the same starts. The thresholds are the
    learner study's (``soarlab.study.criteria``): the median roll-out gains altitude, and at least
    ``GAIN_FRACTION`` of climb_rule's median gain; and it circles (mean |mu| in lift above 10 deg, the
    learner study's regression threshold). No number is pinned."""
    from soarlab.scenario.rollouts import rollout_scenario
    from soarlab.study.conditions import condition_metrics
    from soarlab.study.criteria import GAIN_FRACTION

    learner = lab.scenario("learner_young_thermal_cues", f"controller.warm_start={TRAINED_TABLE}", *overrides)
    rule = lab.scenario("learner_young_thermal_cues", "controller={type: climb_rule}", *overrides)
    medians, in_lift = {}, {}
    for name, scenario in (("learner", learner), ("climb_rule", rule)):
        results = fast.fly([rollout_scenario(scenario, i) for i in range(ROLLOUTS)], keep_trajectory=True)
        metrics = [condition_metrics(r.trajectory) for r in results]
        medians[name] = float(np.median([m["altitude_change_m"] for m in metrics]))
        in_lift[name] = float(np.mean([m["mean_abs_mu_in_lift_deg"] for m in metrics]))
    assert in_lift["learner"] > 10.0, f"mean |mu| in lift {in_lift['learner']:.1f} deg: it does not circle"
    assert medians["learner"] > 0.0, f"median altitude change {medians['learner']:+.1f} m: it does not climb"
    assert medians["learner"] >= GAIN_FRACTION * medians["climb_rule"], medians


def test_the_trained_cue_learner_circles_and_climbs_in_the_young_thermal(lab):
    """``young_thermal_climbs`` at the scenario's own 1 ms control period, as the study flies it."""
    young_thermal_climbs(lab)


def test_the_trained_cue_learner_circles_and_climbs_at_a_coarse_period(lab):
    """``young_thermal_climbs`` at the study's coarse timing (``cues_study.py --timing coarse``: 0.01 s
    control period, one RK4 step each), ten times fewer steps, so the quick tier keeps the claim: the
    learner still decides once a second, and the thresholds are the same."""
    young_thermal_climbs(lab, *COARSE)
