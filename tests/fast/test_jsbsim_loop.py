"""The fast engine's JSBSim loop (soarlab/fast/jsbsim_loop.py) reproduces ``soarlab.sim`` on the JSBSim
backend for the same seeds: every log column (the backend's own included), the theta log, the thermal
log and the summary, with no deviation at all, at 1 kHz and at 100 Hz with substeps, in either command
frame, on both airframes, for any chunk length, and for flights that complete, land or fail. The
reference asks the field's own point query (``ThermalField.wind_at_point``), so the lanes' field is
checked against it too. The loop reads and writes JSBSim's nodes from compiled code (``jsbsim_native``); the
flights that exercise every read, write and the housekeeping fly with the Python calls too."""

from __future__ import annotations

import pytest

from soarlab import batch, fast, runs, sim
from soarlab.aircraft.base import FlightStatus
from soarlab.errors import SoarlabError
from soarlab.fast import jsbsim_loop
from soarlab.fast.jsbsim_loop import BACKEND_COLUMNS


@pytest.fixture(params=["compiled node calls", "Python node calls"])
def node_calls(request, monkeypatch):
    monkeypatch.setattr(jsbsim_loop, "NATIVE_NODES", request.param == "compiled node calls")
    return request.param


def _reference(flown, out_dir):
    """``sim.run``; the SoarlabError that ends a failing flight, if any."""
    out_dir.mkdir(parents=True)
    try:
        sim.run(flown, out_dir, progress=False)
    except SoarlabError as error:
        return error
    return None


def _compare(lab, flown, tmp_path, **options):
    assert _reference(flown, tmp_path / "reference") is None
    traj, theta = (
        runs.read_trajectory(tmp_path / "reference"),
        runs.read_table(tmp_path / "reference", "theta"),
    )
    summary = runs.read_summary(tmp_path / "reference")
    result = fast.fly_one(flown, keep_trajectory=True, keep_thermals=True, **options)
    assert list(result.trajectory.columns[-len(BACKEND_COLUMNS) :]) == list(BACKEND_COLUMNS)
    worst = lab.deviations(traj, result.trajectory)
    assert max(worst.values()) == 0.0, {k: v for k, v in worst.items() if v > 0.0}
    assert max(lab.deviations(theta, result.theta_log).values()) == 0.0
    thermals = runs.read_table(tmp_path / "reference", "thermals")
    assert max(lab.deviations(thermals, result.thermals).values()) == 0.0
    lab.assert_same_summary(summary, result.summary)
    return traj, result


def test_the_paper_setting_at_1_khz(lab, tmp_path, node_calls):
    """thermal_birth on the twin: one JSBSim step per control step, noise, the learner at 1 kHz."""
    flown = lab.scenario("thermal_birth", "duration_s=3", backend="jsbsim")
    traj, result = _compare(lab, flown, tmp_path)
    assert result.control_steps == 3000 and result.status is FlightStatus.FLYING
    assert len(traj) == 3 * flown.logging.rate_hz + 1
    assert traj["alpha_error_rad"].abs().max() > 0.0  # the loops were tracking something


def test_100_hz_control_substeps_air_frame_exploration_and_small_chunks(lab, tmp_path):
    """Ten JSBSim steps per control step in two physics substeps, the air-relative command frame, 30 %
    exploration, and chunks of 7 control steps (the noise and exploration buffers refilled often)."""
    flown = lab.scenario(
        "learner_young_thermal",
        "duration_s=6",
        "timing.control_dt_s=0.01",
        "timing.physics_substeps=2",
        "aircraft.options.command_frame=air",
        "controller.params.epsilon=0.3",
        backend="jsbsim",
    )
    _, result = _compare(lab, flown, tmp_path, chunk_steps=7)
    assert result.control_steps == 600
    assert 0.2 < result.trajectory["exploratory"].mean() < 0.4


def test_a_flight_that_ends_on_the_ground(lab, tmp_path, node_calls):
    flown = lab.scenario(
        "thermal_birth", "duration_s=30", "initial.z_m=8", "initial.gamma_deg=-5", backend="jsbsim"
    )
    traj, result = _compare(lab, flown, tmp_path)
    assert result.status is FlightStatus.GROUND_CONTACT and result.t_end_s < 30.0
    assert traj["t_s"].iloc[-1] == result.t_end_s  # the final state was logged


@pytest.mark.parametrize("name", ["thermal_birth", "sgs126_thermal_birth"])
def test_the_node_calls_are_compiled_on_both_airframes(lab, name):
    """Otherwise every JSBSim batch silently takes the Python calls, a quarter slower."""
    flight = sim.build(lab.scenario(name, backend="jsbsim"))
    nodes, why = jsbsim_loop._nodes(flight.aircraft)
    assert why is None
    assert nodes.size == jsbsim_loop.N_CONTACTS + len(flight.aircraft._contacts) > jsbsim_loop.N_CONTACTS


def test_the_bundled_full_size_glider(lab, tmp_path):
    flown = lab.scenario("sgs126_thermal_birth", "duration_s=3")
    assert flown.backend == "jsbsim"
    _compare(lab, flown, tmp_path)


def test_the_batch_row_is_the_reference_row(lab, tmp_path):
    flown = lab.scenario("thermal_birth", "duration_s=1", backend="jsbsim")
    assert batch.default_rollout_fn(flown) is fast.run_rollout
    (tmp_path / "ref").mkdir()
    (tmp_path / "fast").mkdir()
    expected = batch.run_rollout(flown, 3, tmp_path / "ref")
    actual = fast.run_rollout(flown, 3, tmp_path / "fast")
    assert actual["seed"] == expected["seed"] == batch.rollout_seed(flown.seed, 3)
    lab.assert_same_summary(expected, actual)


def test_a_flight_whose_learner_fails_logs_the_same_last_state(lab, tmp_path):
    """A learning rate of 1e12 makes theta diverge within a few steps: the reference raises at the
    non-finite Q-values and logs the state it had (sim.fly's finally); the fast loop reports the same
    error and writes the same rows."""
    flown = lab.scenario(
        "thermal_birth", "duration_s=5", "controller.params.learning_rate=1e12", backend="jsbsim"
    )
    error = _reference(flown, tmp_path / "reference")
    assert error is not None and "non-finite Q-values" in str(error)
    result = fast.fly([flown], keep_trajectory=True)[0]
    assert "non-finite Q-values" in result.error
    traj = runs.read_trajectory(tmp_path / "reference")
    assert 2 <= len(traj) == len(result.trajectory) < 20
    assert max(lab.deviations(traj, result.trajectory).values()) == 0.0


def test_the_buffer_views_are_the_flat_buffers_blocks_and_write_through():
    """``_v1``-``_v3`` take a part out of a flat buffer by its header entry (offset, shape) without
    numba's reshape: each must be exactly ``buf[o : o + n].reshape(shape)``, share its memory, and
    leave the buffer's own reference count alone (a borrowed view owns nothing)."""
    import sys

    import numpy as np
    from numba import njit

    buf = np.arange(100.0)
    ib = np.array([7, 5, 0, 0, 20, 3, 4, 0, 40, 2, 3, 4], dtype=np.int64)

    @njit
    def views(buf, ib):
        a, b, c = jsbsim_loop._v1(buf, ib, 0), jsbsim_loop._v2(buf, ib, 1), jsbsim_loop._v3(buf, ib, 2)
        c[1, 2, 3] = -1.0
        return a.copy(), b.copy(), c.copy()

    count = sys.getrefcount(buf)
    one, two, three = views(buf, ib)
    assert sys.getrefcount(buf) == count
    np.testing.assert_array_equal(one, np.arange(7.0, 12.0))
    np.testing.assert_array_equal(two, np.arange(20.0, 32.0).reshape(3, 4))
    expected = np.arange(40.0, 64.0).reshape(2, 3, 4)
    expected[1, 2, 3] = -1.0
    np.testing.assert_array_equal(three, expected)
    written = np.arange(100.0)
    written[40 + 1 * 12 + 2 * 4 + 3] = -1.0  # the write went to the buffer itself, and nowhere else
    np.testing.assert_array_equal(buf, written)
