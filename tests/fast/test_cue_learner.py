"""The cue learner on the fast engine: its run directory is the readable loop's, exactly.

Both paths call the same kernels (``cues.wing_tips_m``, ``cue_sarsa.cue_state``, ``sarsa_update``,
``bank_toward``, ``bank_level_of``) and ask the same field for the wing tips' updraft (the engine through
``kernels._wind``), so every logged value, the table included, agrees to the bit. The cases: a young
thermal with much exploration (ties and random actions), and a small arena whose guard takes over and
hands back in still air (the learner resumes from the aircraft's bank).
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from soarlab import fast, runs, sim
from soarlab.control.cue_sarsa import bind_flight
from soarlab.fast import coverage

CASES = {
    "exploring": ("learner_young_thermal_cues", "duration_s=40", "controller.params.epsilon=0.3"),
    "guarded": ("learner_still_air_cues", "duration_s=100", "arena.radius_m=150"),
}


def reference_run(flown, out_dir) -> None:
    """``sim.run`` with the cue learner bound to the flight's air, as the engine flies it."""
    flight = sim.build(flown)
    bind_flight(flight)
    out_dir.mkdir()
    sim.run(flown, out_dir, progress=False, figures=False, flight=flight)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_cue_learner_flies_the_same_run_directory_on_both_engines(lab, tmp_path, name):
    flown = lab.scenario(*CASES[name])
    assert coverage.unsupported_reason(flown) is None
    reference, compiled = tmp_path / "reference", tmp_path / "fast"
    reference_run(flown, reference)
    fast.run(flown, compiled, figures=False)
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


def test_noisy_cues_and_jsbsim_are_left_to_the_readable_loop(lab):
    noisy = lab.scenario("learner_young_thermal_cues", "controller.params.dw_noise_mps=0.01")
    assert "sensor noise" in coverage.unsupported_reason(noisy)
    twin = lab.scenario("learner_young_thermal_cues", backend="jsbsim")
    assert "jsbsim" in coverage.unsupported_reason(twin)
