"""The fast engine's driver: lockstep batches, chunking, run directories, batch rows, refusals, lanes."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from soarlab import batch, fast, runs, seeding, sim
from soarlab.atmosphere.lanes import LANE_COLUMNS, T_BIRTH, T_DEATH, VX, XA, YA
from soarlab.control import registry
from soarlab.errors import ParameterError
from soarlab.fast import coverage, engine


def _frames_equal(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_roll_outs_in_lockstep_are_the_roll_outs_alone(lab):
    scenarios = [lab.scenario("long_flight", "duration_s=1.5", seed=seed) for seed in (11, 12, 13)]
    together = fast.fly(scenarios, keep_trajectory=True, parallel=True)
    serial = fast.fly(scenarios, keep_trajectory=True, parallel=False)
    for flown, a, b in zip(scenarios, together, serial, strict=True):
        alone = fast.fly_one(flown, keep_trajectory=True)
        _frames_equal(alone.trajectory, a.trajectory)
        _frames_equal(alone.trajectory, b.trajectory)
        _frames_equal(alone.theta_log, a.theta_log)
    assert not together[0].trajectory["wind_up_mps"].equals(together[1].trajectory["wind_up_mps"])


def test_a_batchs_cheap_roll_outs_fly_as_each_alone(lab):
    # Roll-outs differing only in their seeds share one template's objects (engine._Rollout.sibling)
    # and draw their own thermals, noise, start and exploration; each must be its own flight, alone.
    # Random start, scripted and random thermals, noise, a fixed exploration seed, and a second
    # scenario in the same batch (its own template).
    base = lab.scenario(
        "long_flight", "duration_s=1.5", "initial.random_heading=true", "initial.random_offset_m=200",
        "controller.params.epsilon=0.3", "atmosphere.noise.vertical_std_mps=0.5", seed=5,
    )  # fmt: skip
    base = base.model_copy(update={"controller": base.controller.model_copy(update={"seed": 77})})
    other = lab.scenario("thermal_birth", "duration_s=1.5", seed=6)
    scenarios = [*(batch.rollout_scenario(base, i) for i in range(3)), other, batch.rollout_scenario(base, 3)]
    flown = fast.fly(scenarios, keep_trajectory=True, parallel=False)
    for scenario, result in zip(scenarios, flown, strict=True):
        alone = fast.fly_one(scenario, keep_trajectory=True)
        _frames_equal(alone.trajectory, result.trajectory)
        _frames_equal(alone.theta_log, result.theta_log)
        assert {k: v for k, v in alone.summary.items() if k not in ("wall_time_s", "steps_per_s")} == {
            k: v for k, v in result.summary.items() if k not in ("wall_time_s", "steps_per_s")
        }
    starts = {(float(r.trajectory["x_m"][0]), float(r.trajectory["chi_rad"][0])) for r in flown}
    assert len(starts) == len(scenarios)  # every roll-out drew its own start


def test_slot_lanes_of_another_seed_are_that_seeds_field(lab):
    flown = lab.scenario("long_flight", seed=3)
    field = sim.build(flown).field
    other = sim.build(flown.model_copy(update={"seed": 4})).field
    words = seeding.entropy_words(4, "thermals")
    assert np.array_equal(field.slot_lanes(300.0, words), other.slot_lanes(300.0))
    assert not np.array_equal(field.slot_lanes(300.0), other.slot_lanes(300.0))


def test_the_chunk_length_changes_nothing(lab):
    # 7 steps per chunk: noise rows, uniforms and log rows cross many chunk boundaries.
    flown = lab.scenario("thermal_birth", "duration_s=0.5", "controller.params.epsilon=0.5")
    short = fast.fly_one(flown, keep_trajectory=True, keep_thermals=True, chunk_steps=7)
    usual = fast.fly_one(flown, keep_trajectory=True, keep_thermals=True)
    _frames_equal(usual.trajectory, short.trajectory)
    _frames_equal(usual.theta_log, short.theta_log)
    _frames_equal(usual.thermals, short.thermals)


def test_a_fast_run_directory_is_a_reference_run_directory(lab, tmp_path):
    flown = lab.scenario("thermal_birth", "duration_s=2", "logging.theta_rate_hz=20")
    ref, new = tmp_path / "ref", tmp_path / "fast"
    ref.mkdir()
    summary = fast.run(flown, new)
    sim.run(flown, ref, progress=False)
    for table in ("trajectory", "thermals", "theta"):
        expected, actual = runs.read_table(ref, table), runs.read_table(new, table)
        assert max(lab.deviations(expected, actual).values()) <= lab.TOLERANCE, table
    _frames_equal(runs.read_table(ref, "thermals"), runs.read_table(new, "thermals"))
    lab.assert_same_summary(runs.read_summary(ref), runs.read_summary(new))
    assert runs.read_summary(new) == json.loads(json.dumps(summary))
    manifest = runs.read_manifest(new)
    assert manifest["status"] == "complete" and manifest["engine"] == "soarlab.fast"
    assert manifest["scenario"] == runs.read_manifest(ref)["scenario"]
    theta_ref = json.loads((ref / "theta_final.json").read_text())
    theta_new = json.loads((new / "theta_final.json").read_text())
    assert {k: v for k, v in theta_new.items() if k != "theta"} == {
        k: v for k, v in theta_ref.items() if k != "theta"
    }
    assert np.max(np.abs(np.subtract(theta_new["theta"], theta_ref["theta"]))) <= lab.TOLERANCE


def test_the_batch_row_is_the_reference_row(lab, tmp_path):
    flown = lab.scenario("thermal_death", "duration_s=1")
    (tmp_path / "ref").mkdir()
    (tmp_path / "fast").mkdir()
    expected = batch.run_rollout(flown, 3, tmp_path / "ref")
    actual = fast.run_rollout(flown, 3, tmp_path / "fast")
    assert actual["seed"] == expected["seed"] == batch.rollout_seed(flown.seed, 3)
    lab.assert_same_summary(expected, actual)


def test_scenarios_it_does_not_cover_are_refused_by_name(lab, monkeypatch):
    """Every built-in controller has kernels but ``ppo_policy`` (a trained torch network, flown by the
    readable loop only); one registered from outside (here the straight baseline's builder under another
    name) has none either, and the engine says so rather than fly something else."""
    monkeypatch.setitem(registry.CONTROLLERS, "level", registry.CONTROLLERS["straight"])
    plug_in = lab.scenario("thermal_birth", "controller={type: level}")
    policy = lab.scenario("thermal_birth", "controller={type: ppo_policy}")
    assert fast.unsupported_reason(policy).startswith("controller 'ppo_policy' (the fast engine flies ")
    for name in registry.CONTROLLERS:
        if name not in ("level", "ppo_policy"):
            assert (
                fast.unsupported_reason(lab.scenario("thermal_birth", f"controller={{type: {name}}}")) is None
            )
    assert fast.unsupported_reason(lab.scenario("thermal_birth", backend="jsbsim")) is None
    refusal = "fast engine: cannot fly scenario 'thermal_birth': controller 'level' "
    refusal += f"(the fast engine flies {', '.join(coverage.FLOWN_CONTROLLERS)})"
    with pytest.raises(ParameterError, match=re.escape(refusal)):
        fast.fly([plug_in])


def test_bad_arguments_are_refused(lab):
    flown = lab.scenario("still_air", "duration_s=0.1")
    with pytest.raises(ParameterError, match=re.escape("chunk_steps: expected an integer >= 1, got 0")):
        fast.fly([flown], chunk_steps=0)
    with pytest.raises(
        ParameterError, match=re.escape("out_dirs: expected one directory per scenario (2), got 1")
    ):
        fast.fly([flown, flown], out_dirs=["a"])
    assert fast.fly([]) == []


def test_lanes_hold_the_fields_thermals_at_every_time(lab):
    flown = lab.scenario(
        "long_flight",
        "atmosphere.thermals.ranges.t_life_s=[20, 40]",
        "atmosphere.thermals.ranges.t_off_s=[0, 5]",
    )
    field = sim.build(flown).field
    table = field.slot_lanes(200.0)
    assert table.shape[0] == field.n_thermals and table.shape[2] == len(LANE_COLUMNS)
    for t in np.linspace(0.0, 200.0, 97):
        snapshot = field.thermals_at(float(t))
        present = (table[:, :, T_BIRTH] <= t) & (t < table[:, :, T_DEATH])
        lane, generation = np.nonzero(present)
        assert np.array_equal(lane, np.arange(field.n_thermals))  # one generation per slot, in order
        rows = table[lane, generation]
        assert np.array_equal(rows[:, XA] + rows[:, VX] * t, snapshot.x_m)  # field._Window's own formula
        assert np.array_equal(rows[:, YA] + table[lane, generation, VX + 1] * t, snapshot.y_m)


def test_the_summary_reads_the_log_as_summarise_reads_a_data_frame():
    # engine._Columns stands in for the DataFrame summarise reads; over more rows than numpy's reduction
    # buffer (8192), so that a strided column summed in buffered chunks would show.
    from soarlab.metrics import summarise

    rows = np.random.default_rng(7).standard_normal((20_000, len(engine.SUMMARY_COLUMNS)))
    rows[::3, engine.SUMMARY_COLUMNS.index("reward_mps")] = np.nan
    expected = summarise(pd.DataFrame(rows, columns=engine.SUMMARY_COLUMNS))
    actual = summarise(engine._Columns(rows, engine.SUMMARY_COLUMNS))
    assert actual.keys() == expected.keys()
    assert all(actual[k] == expected[k] or (np.isnan(actual[k]) and np.isnan(expected[k])) for k in expected)
