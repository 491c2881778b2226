"""The baselines on the fast engine: on either backend, a fast run directory is the reference's, exactly.

Both engines call the same kernels (``control.baselines.climb_rule_smooth`` and ``climb_rule_bank``,
``alpha.alpha_command``, ``arena.steer_to_centre``), so every logged value agrees to the bit. The cases
cover each baseline, a guard take-over and return (a fixed bank that circles out of a small arena, and a
climb rule that restarts its smoother when the guard hands back), on the point mass and the JSBSim twin.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from soarlab import batch, fast, runs, sim
from soarlab.fast import coverage, layout

CASES = {
    "straight": ("controller={type: straight}",),
    "fixed_bank": ("controller={type: fixed_bank, params: {bank_deg: 30}}", "arena.radius_m=200"),
    "climb_rule": (
        "controller={type: climb_rule, params: {bank_deg: 40, bank_rate_dps: 20, smoothing_tau_s: 1}}",
        "controller.alpha.mode=air_relative",
        "arena.radius_m=160",
        "duration_s=60",
    ),
}


def test_the_engine_flies_every_controller_coverage_names():
    assert coverage.FLOWN_CONTROLLERS == layout.CONTROLLERS
    assert set(layout.CONTROLLER_COLUMNS) == set(layout.CONTROLLERS)


@pytest.mark.parametrize("backend", ["pointmass", "jsbsim"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_a_baseline_flies_the_same_run_directory_on_both_engines(lab, tmp_path, name, backend):
    flown = lab.scenario("thermal_birth", "duration_s=30", *CASES[name], backend=backend)  # last one wins
    reference, compiled = tmp_path / "reference", tmp_path / "fast"
    reference.mkdir()
    sim.run(flown, reference, progress=False)
    fast.run(flown, compiled)
    assert sorted(p.name for p in compiled.iterdir()) == sorted(p.name for p in reference.iterdir())
    assert not (compiled / "theta_final.json").exists()
    for table in ("trajectory", "thermals"):
        pd.testing.assert_frame_equal(
            runs.read_table(reference, table), runs.read_table(compiled, table), check_exact=True
        )
    lab.assert_same_summary(runs.read_summary(reference), runs.read_summary(compiled))
    traj = runs.read_trajectory(reference)
    if name != "straight":
        assert traj["guard_active"].max() == 1.0  # the guard took over
    if backend == "pointmass" and name != "straight":
        assert traj["guard_active"].iloc[-1] == 0.0  # and handed back: the controller resumed
    if name == "climb_rule":
        assert traj["circling"].max() == 1.0  # it found lift and circled


def test_a_baseline_batch_row_is_the_same_on_both_engines(lab, tmp_path):
    flown = lab.scenario("thermal_birth", *CASES["climb_rule"], "duration_s=5")
    (tmp_path / "reference").mkdir()
    reference = batch.run_rollout(flown, 3, tmp_path / "reference")
    compiled = fast.run_rollout(flown, 3, tmp_path / "fast")
    assert reference.keys() == compiled.keys()
    for key, value in reference.items():
        both_nan = isinstance(value, float) and np.isnan(value) and np.isnan(compiled[key])
        assert both_nan or value == compiled[key], key
    assert np.isnan(compiled["theta_norm_final"])
