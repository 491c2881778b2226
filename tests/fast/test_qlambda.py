"""Q(lambda) on the fast engine: a fast run directory is the reference loop's, exactly, on either
backend. Both call ``features.td_error`` and ``features.trace_step``; the cases make the trace matter
(a large learning rate, so that theta moves within seconds), cut it (exploration) and clear it (the
arena guard takes over and hands back)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from soarlab import fast, runs, sim

QLAMBDA = (
    "controller={type: qlambda, params: {epsilon: 0.2, learning_rate: 0.05, discount: 0.99, dmu_deg: 0.5,"
    " dbeta_deg: 0.5, mu_max_deg: 45, beta_max_deg: 25, reading: post_action, trace_decay: 0.9},"
    " alpha: {mode: air_relative}}"
)


@pytest.mark.parametrize("backend", ["pointmass", "jsbsim"])
def test_qlambda_flies_the_same_run_directory_on_both_engines(lab, tmp_path, backend):
    flown = lab.scenario("thermal_birth", "duration_s=20", QLAMBDA, "arena.radius_m=160", backend=backend)
    reference, compiled = tmp_path / "reference", tmp_path / "fast"
    reference.mkdir()
    sim.run(flown, reference, progress=False)
    fast.run(flown, compiled)
    assert sorted(p.name for p in compiled.iterdir()) == sorted(p.name for p in reference.iterdir())
    for table in ("trajectory", "thermals", "theta"):
        pd.testing.assert_frame_equal(
            runs.read_table(reference, table), runs.read_table(compiled, table), check_exact=True
        )
    assert (reference / "theta_final.json").read_bytes() == (compiled / "theta_final.json").read_bytes()
    lab.assert_same_summary(runs.read_summary(reference), runs.read_summary(compiled))
    traj = runs.read_trajectory(reference)
    assert traj["exploratory"].max() == 1.0  # Watkins's cut happened
    assert traj["guard_active"].max() == 1.0  # the trace was cleared for the guard
    theta = runs.read_table(reference, "theta").drop(columns="t_s").to_numpy()
    assert np.abs(theta[-1] - theta[0]).max() > 0.0  # it learned
