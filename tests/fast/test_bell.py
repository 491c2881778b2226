"""The Gaussian bell thermal model on both engines and both backends: the compiled engine's run
directory is the readable loop's, exactly, because both call ``registry.vertical_lanes`` over the same
lanes; and the glider circling the drifting core at a fixed bank climbs, as the model says it must."""

from __future__ import annotations

import pandas as pd
import pytest

from soarlab import fast, runs, sim


@pytest.mark.parametrize("backend", ["pointmass", "jsbsim"])
def test_a_bell_thermal_flies_the_same_run_directory_on_both_engines(lab, tmp_path, backend):
    flown = lab.scenario("bell_thermal", "duration_s=20", backend=backend)
    reference, compiled = tmp_path / "reference", tmp_path / "fast"
    reference.mkdir()
    sim.run(flown, reference, progress=False)
    fast.run(flown, compiled)
    for table in ("trajectory", "thermals"):
        pd.testing.assert_frame_equal(
            runs.read_table(reference, table), runs.read_table(compiled, table), check_exact=True
        )
    lab.assert_same_summary(runs.read_summary(reference), runs.read_summary(compiled))
    thermals = runs.read_table(reference, "thermals")
    assert thermals["r2_m"].unique().tolist() == [80.0]  # the bell's R, logged as the outer radius


def test_circling_the_bell_climbs_within_what_the_air_gives(lab, tmp_path):
    """The 30-deg circle (radius V^2 / (g tan 30 deg) = 40 m at 15 m/s) is centred on the core at the
    start, where the updraft is W exp(-(40/80)^2) - S = 3 e^-0.25 - 0.5 = 1.84 m/s, more than the
    glider's sink in the turn; the core then drifts away at 0.5 m/s. So the energy height must rise,
    and never faster than the strongest air anywhere, W - S = 2.5 m/s (a glider sinks in still air)."""
    flown = lab.scenario("bell_thermal", "duration_s=60", "atmosphere.noise.vertical_std_mps=0")
    out = tmp_path / "run"
    fast.run(flown, out)
    traj = runs.read_trajectory(out)
    assert traj["wind_up_mps"].max() <= 3.0 - 0.5
    gain_mps = (traj["energy_height_m"].iloc[-1] - traj["energy_height_m"].iloc[0]) / traj["t_s"].iloc[-1]
    assert 0.0 < gain_mps < 3.0 - 0.5
