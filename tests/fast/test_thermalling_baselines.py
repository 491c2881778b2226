"""ekf_thermal and the oracle on the fast engine: on either backend a fast run directory is the
reference's, exactly; and, in the slow tier, what they must show on fresh roll-outs.

Both engines call the same kernels (``ekf_thermal.ekf_thermal_act``, ``oracle.oracle_act``,
``alpha.alpha_command``, ``arena.steer_to_centre``); the oracle reads the thermals through
``Oracle.thermal_table`` (from ``ThermalField.thermals_at``) in the reference and ``kernels._oracle_table``
(from the lanes) in the engine, so the equality also checks that the two tables agree.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from soarlab import fast, runs, sim
from soarlab.control.oracle import Oracle
from soarlab.scenario.rollouts import rollout_scenario

CASES = {
    # ekf_thermal cruises out of the arena first (10 s of cruise before it may enter): the guard takes
    # over, hands back, and on the way back it finds the thermal.
    "ekf_thermal": ("controller={type: ekf_thermal}", "duration_s=90"),
    "oracle": ("controller={type: oracle}", "duration_s=30"),
    # Two options that are not ArduPilot's: the circle at a thermalling alpha (which the engine hands
    # to the alpha policy, as the oracle's), and a lower climb exit.
    "ekf_thermal_options": (
        "controller={type: ekf_thermal, params: {thermal_stall_margin_deg: 4, climb_exit_mps: -0.5}}",
        "duration_s=90",
    ),
    # The cruise options: the polar's minimum-sink alpha in cruise (the engine hands it to the alpha
    # policy), and the search ring (small here, so that the glider meets the young thermal in 90 s).
    "ekf_thermal_cruise": (
        "controller={type: ekf_thermal, params: {thermal_stall_margin_deg: 4, vspeed_mps: 0.35, "
        "cruise_speed: min_sink, cruise: ring, ring_radius_m: 80}}",
        "duration_s=90",
    ),
    # The search spiral (small, as the ring above), out and in between 40 and 120 m.
    "ekf_thermal_spiral": (
        "controller={type: ekf_thermal, params: {thermal_stall_margin_deg: 4, vspeed_mps: 0.35, "
        "cruise: spiral, spiral_inner_m: 40, spiral_outer_m: 120}}",
        "duration_s=90",
    ),
}


def reference_flight(flown):
    """``sim.build`` with the oracle given its field (``build_controller(..., field=)``)."""
    flight = sim.build(flown)
    if isinstance(flight.learner, Oracle):
        flight.learner.bind_field(flight.field)
    return flight


@pytest.mark.parametrize("backend", ["pointmass", "jsbsim"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_a_thermalling_baseline_flies_the_same_run_directory_on_both_engines(lab, tmp_path, name, backend):
    flown = lab.scenario(
        "learner_young_thermal", *CASES[name], "controller.alpha.mode=air_relative", backend=backend
    )
    reference, compiled = tmp_path / "reference", tmp_path / "fast"
    reference.mkdir()
    sim.run(flown, reference, progress=False, flight=reference_flight(flown))
    fast.run(flown, compiled)
    assert sorted(p.name for p in compiled.iterdir()) == sorted(p.name for p in reference.iterdir())
    for table in ("trajectory", "thermals"):
        pd.testing.assert_frame_equal(
            runs.read_table(reference, table), runs.read_table(compiled, table), check_exact=True
        )
    lab.assert_same_summary(runs.read_summary(reference), runs.read_summary(compiled))
    traj = runs.read_trajectory(reference)
    assert traj["circling"].max() == 1.0  # it found the thermal and circled
    if name == "ekf_thermal":
        assert traj["guard_active"].max() == 1.0  # the guard took over
        if backend == "pointmass":
            assert traj["guard_active"].iloc[-1] == 0.0  # and handed back


def _medians(lab, name: str, controller: str, n: int, backend: str = "pointmass") -> tuple[float, float]:
    """Median altitude change and flight time of roll-outs 0..n-1 of a scenario flown by a controller,
    on the fast engine (fresh roll-out seeds: the scenario's own, never used to choose a parameter)."""
    base = lab.scenario(name, f"controller.type={controller}", "controller.params={}", backend=backend)
    results = fast.fly([rollout_scenario(base, i) for i in range(n)], keep_trajectory=True)
    dz = [r.trajectory["z_m"].iloc[-1] - r.trajectory["z_m"].iloc[0] for r in results]
    return float(np.median(dz)), float(np.median([r.t_end_s for r in results]))


def test_ekf_thermal_climbs_in_the_young_thermal_and_the_oracle_soars_the_long_flight(lab):
    # The criteria: ekf_thermal's young-thermal median over 20 roll-outs gains height; the oracle's
    # long-flight median gains height and flies the whole 1200 s.
    dz, _ = _medians(lab, "learner_young_thermal", "ekf_thermal", 20)
    assert dz > 0.0
    dz, _ = _medians(lab, "learner_young_thermal", "ekf_thermal", 20, backend="jsbsim")
    assert dz > 0.0  # on JSBSim too (11 of these 20 roll-outs gain: docs/baselines.md)
    dz, t_end = _medians(lab, "long_flight", "oracle", 8)
    assert dz > 0.0
    assert t_end == pytest.approx(1200.0)
