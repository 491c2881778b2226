"""soarlab.batch: roll-out seeds, worker-count independence, resuming, refusal, the command."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from soarlab import runs, sim
from soarlab.batch import (
    BATCH_MANIFEST,
    LOCK,
    ROLLOUTS,
    finished_rollouts,
    read_batch,
    read_batch_manifest,
    read_rollout_table,
    rollout_dir,
    rollout_scenario,
    rollout_seed,
    run_batch,
    run_rollout,
)
from soarlab.cli import main
from soarlab.errors import ParameterError, SoarlabError
from soarlab.scenario import load_scenario
from soarlab.seeding import PURPOSES

SCENARIOS = Path(__file__).parents[1] / "scenarios"
TINY = ("timing.control_dt_s=0.01", "duration_s=1.5")
N = 4


def tiny(*extra: str, **shortcuts):
    return load_scenario(SCENARIOS / "still_air.yaml", [*TINY, *extra], **shortcuts)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """An uninterrupted batch of N tiny roll-outs flown in this process."""
    out = tmp_path_factory.mktemp("reference")
    run_batch(tiny(), out, N, workers=1)
    return out


class Recording:
    """A roll-out function that records the indices it flies and raises KeyboardInterrupt (as Ctrl-C
    does) when asked to fly its ``stop_after + 1``-th roll-out."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.stop_after = stop_after
        self.flown: list[int] = []

    def __call__(self, scenario, index, out_dir):
        if self.stop_after is not None and len(self.flown) == self.stop_after:
            raise KeyboardInterrupt
        self.flown.append(index)
        return run_rollout(scenario, index, out_dir)


# -- seeds ---------------------------------------------------------------------------------------------


def test_rollout_seed_is_the_documented_seed_sequence_word():
    key = PURPOSES.index("rollouts")
    for seed, index in [(1, 0), (1, 7), (123456789, 49)]:
        word = np.random.SeedSequence(seed, spawn_key=(key, index)).generate_state(1, np.uint64)[0]
        assert rollout_seed(seed, index) == int(word) >> 1
        assert rollout_seed(seed, index) == rollout_seed(seed, index)


def test_rollout_seeds_are_distinct_non_negative_int64():
    seeds = [rollout_seed(1, i) for i in range(2000)] + [rollout_seed(2, i) for i in range(2000)]
    assert len(set(seeds)) == len(seeds)
    assert all(0 <= s < 2**63 for s in seeds)


@pytest.mark.parametrize("index", [-1, True, 1.5, "3"])
def test_rollout_seed_rejects_bad_index(index):
    with pytest.raises(
        ParameterError,
        match=re.escape(f"index: expected a non-negative integer roll-out index, got {index!r}"),
    ):
        rollout_seed(1, index)


def test_rollout_row_is_a_single_run_with_the_rollout_seed(reference: Path, tmp_path: Path):
    seed = rollout_seed(tiny().seed, 2)
    single = sim.run(tiny(seed=seed), tmp_path, progress=False).summary
    row = read_batch(reference).iloc[2]
    assert row["seed"] == seed
    for key in ("t_end_s", "altitude_change_m", "energy_change_m", "mean_reward_mps", "mean_abs_mu_deg"):
        assert row[key] == single[key], key


# -- the table -------------------------------------------------------------------------------------------


def test_table_rows_and_persisted_logs(reference: Path):
    table = read_batch(reference)
    scenario = tiny()
    assert list(table["rollout"]) == list(range(N))
    assert list(table["seed"]) == [rollout_seed(scenario.seed, i) for i in range(N)]
    assert set(table["flight_status"]) == {"flying"}
    assert not any("wall" in c or "per_s" in c for c in table.columns)
    # Independent noise and exploration: no two roll-outs lose the same height.
    assert table["altitude_change_m"].nunique() == N
    for i in range(N):
        theta = read_rollout_table(reference, i, "theta")
        # Logged at theta_rate_hz = 10 Hz over 1.5 s: t = 0, 0.1, ..., 1.5.
        assert len(theta) == 16
        last = theta.iloc[-1][[f"theta_{k}" for k in range(15)]].to_numpy(dtype=float)
        assert table["theta_norm_final"][i] == pytest.approx(np.linalg.norm(last), rel=1e-12)
        assert not list(rollout_dir(reference, i).glob("trajectory.*"))
        assert not list(rollout_dir(reference, i).glob("thermals.*"))
    manifest = read_batch_manifest(reference)
    assert manifest["status"] == "complete"
    assert manifest["scenario"]["seed"] == scenario.seed
    assert sorted(manifest["timing"]["rollout_wall_s"]) == [str(i) for i in range(N)]


def test_two_workers_give_the_same_bytes_as_one(reference: Path, tmp_path: Path):
    result = run_batch(tiny(), tmp_path, N, workers=2)
    assert result.workers == 2
    assert result.computed == tuple(range(N))
    assert (tmp_path / "batch.parquet").read_bytes() == (reference / "batch.parquet").read_bytes()


def test_batches_in_shared_workers_use_one_pool_and_give_the_same_bytes(
    reference: Path, tmp_path: Path, monkeypatch
):
    """Inside ``shared_workers`` two 2-worker batches start one pool between them, not one each, and
    each table is the one a batch in its own pool (and one in this process) writes."""
    import soarlab.batch as batches

    started = []
    real = batches._new_pool
    monkeypatch.setattr(batches, "_new_pool", lambda workers: started.append(workers) or real(workers))
    with batches.shared_workers(2):
        first = run_batch(tiny(), tmp_path / "first", N, workers=2)
        second = run_batch(tiny(), tmp_path / "second", N, workers=2)
    assert started == [2]
    assert first.computed == second.computed == tuple(range(N))
    for out in (tmp_path / "first", tmp_path / "second"):
        assert (out / "batch.parquet").read_bytes() == (reference / "batch.parquet").read_bytes()
    run_batch(tiny(), tmp_path / "alone", N, workers=2)  # outside: a pool of its own again
    assert started == [2, 2]


# -- resuming ---------------------------------------------------------------------------------------------


def test_interrupted_batch_resumes_to_the_same_bytes(reference: Path, tmp_path: Path):
    interrupting = Recording(stop_after=2)
    with pytest.raises(KeyboardInterrupt):
        run_batch(tiny(), tmp_path, N, workers=1, rollout_fn=interrupting)
    assert finished_rollouts(tmp_path) == [0, 1]
    assert not (tmp_path / "batch.parquet").exists()
    assert not [p for p in (tmp_path / ROLLOUTS).iterdir() if p.name.startswith(".")]
    assert read_batch_manifest(tmp_path)["status"] == "incomplete"
    assert not (tmp_path / LOCK).exists()
    stamps = {i: (rollout_dir(tmp_path, i) / "result.json").stat().st_mtime_ns for i in (0, 1)}

    resuming = Recording()
    result = run_batch(tiny(), tmp_path, N, workers=1, rollout_fn=resuming)
    assert resuming.flown == [2, 3]
    assert result.computed == (2, 3) and result.reused == (0, 1)
    assert {i: (rollout_dir(tmp_path, i) / "result.json").stat().st_mtime_ns for i in (0, 1)} == stamps
    assert (tmp_path / "batch.parquet").read_bytes() == (reference / "batch.parquet").read_bytes()


def test_killed_batch_leftovers_are_cleaned_and_lost_results_flown_again(reference: Path, tmp_path: Path):
    batch = tmp_path / "batch"
    shutil.copytree(reference, batch)
    (rollout_dir(batch, 1) / "result.json").unlink()
    shutil.rmtree(rollout_dir(batch, 3))
    half_flown = batch / ROLLOUTS / ".003.abcd.tmp"
    half_flown.mkdir()
    (half_flown / "theta.parquet").write_bytes(b"partial")
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    (batch / LOCK).write_text(dead.stdout)
    (batch / "batch.parquet").unlink()

    resuming = Recording()
    result = run_batch(tiny(), batch, N, workers=1, rollout_fn=resuming)
    assert resuming.flown == [1, 3]
    assert not half_flown.exists()
    assert (batch / "batch.parquet").read_bytes() == (reference / "batch.parquet").read_bytes()
    assert result.table["altitude_change_m"].tolist() == read_batch(reference)["altitude_change_m"].tolist()


def test_extending_a_batch_flies_only_the_new_rollouts(reference: Path, tmp_path: Path):
    batch = tmp_path / "batch"
    shutil.copytree(reference, batch)
    resuming = Recording()
    result = run_batch(tiny(), batch, N + 1, workers=1, keep_logs=True, fmt="csv", rollout_fn=resuming)
    assert resuming.flown == [N]
    assert list(result.table["rollout"]) == list(range(N + 1))
    old = read_batch(reference)
    np.testing.assert_array_equal(result.table["energy_change_m"][:N], old["energy_change_m"])
    assert (rollout_dir(batch, N) / "trajectory.parquet").exists()
    assert not (batch / "batch.parquet").exists()
    assert (batch / "batch.csv").exists()


def test_a_live_lock_is_refused(reference: Path, tmp_path: Path):
    batch = tmp_path / "batch"
    shutil.copytree(reference, batch)
    (batch / LOCK).write_text(f"{os.getppid()}\n")
    with pytest.raises(SoarlabError, match="another soarlab batch"):
        run_batch(tiny(), batch, N, workers=1)


# -- refusals ---------------------------------------------------------------------------------------------


def test_another_scenario_is_refused(reference: Path, tmp_path: Path):
    batch = tmp_path / "batch"
    shutil.copytree(reference, batch)
    before = (batch / BATCH_MANIFEST).read_bytes()
    with pytest.raises(SoarlabError, match=r"different resolved scenario \(seed: 1 stored, 5 now"):
        run_batch(tiny(seed=5), batch, N, workers=1)
    with pytest.raises(SoarlabError, match=r"controller\.params\.epsilon: 0\.01 stored, 0\.02 now"):
        run_batch(tiny("controller.params.epsilon=0.02"), batch, N, workers=1)
    assert (batch / BATCH_MANIFEST).read_bytes() == before


def test_a_foreign_directory_is_refused(tmp_path: Path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(SoarlabError, match="not a soarlab batch directory"):
        run_batch(tiny(), tmp_path, 1, workers=1)
    (tmp_path / "notes.txt").unlink()
    (tmp_path / "rollouts").mkdir()
    (tmp_path / "rollouts" / "000").mkdir()  # a roll-out directory, but no manifest: not resumable
    with pytest.raises(SoarlabError, match=r"not empty \(rollouts\) and not a soarlab batch directory"):
        run_batch(tiny(), tmp_path, 1, workers=1)


def test_a_batch_stopped_before_its_first_manifest_is_flown_afresh(tmp_path: Path):
    """Ctrl-C between creating ``rollouts/`` and writing the manifest leaves the lock and an empty
    ``rollouts/``: the same command then flies the batch, as the interruption message promises."""
    (tmp_path / "rollouts").mkdir()
    (tmp_path / ".batch.lock").write_text("")
    result = run_batch(tiny(), tmp_path, 1, workers=1)
    assert result.table_path.exists() and read_batch_manifest(tmp_path)["status"] == "complete"


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        # "rollouts" and "format" are the command's option names (--rollouts, --format), not run_batch's.
        ("n_rollouts", 0, "rollouts: expected a positive integer up to 100000, got 0"),
        ("n_rollouts", 100_001, "rollouts: expected a positive integer up to 100000, got 100001"),
        ("workers", 0, "workers: expected a positive integer, got 0"),
        ("fmt", "xlsx", "format: expected one of ('parquet', 'csv'), got 'xlsx'"),
    ],
)
def test_bad_arguments_raise(tmp_path: Path, key: str, value, message: str):
    arguments = {"n_rollouts": 1, "workers": 1, "fmt": "parquet", key: value}
    n = arguments.pop("n_rollouts")
    with pytest.raises(ParameterError, match=re.escape(message)):
        run_batch(tiny(), tmp_path, n, **arguments)
    assert not list(tmp_path.iterdir())


# -- the command --------------------------------------------------------------------------------------


def test_command_writes_the_table_and_prints_median_and_iqr(tmp_path: Path, capsys):
    out = tmp_path / "cli"
    argv = ["batch", str(SCENARIOS / "still_air.yaml"), "--rollouts", "3", "--workers", "1"]
    argv += ["--out", str(out), "--format", "csv"] + [arg for s in TINY for arg in ("--set", s)]
    assert main(argv) == 0
    table = read_batch(out)
    assert list(table["rollout"]) == [0, 1, 2]
    text = capsys.readouterr().out
    line = next(ln for ln in text.splitlines() if ln.strip().startswith("altitude change"))
    median, low, _, high = line.split()[-4:]
    q25, q50, q75 = np.percentile(table["altitude_change_m"], [25, 50, 75])
    assert (float(median), float(low), float(high)) == pytest.approx((q50, q25, q75), abs=0.051)
    assert "flying 3" in text
    # A roll-out directory is a run directory whose manifest carries the roll-out's seed.
    assert runs.read_manifest(rollout_dir(out, 1))["seed"] == rollout_seed(1, 1)
    assert json.loads((rollout_dir(out, 1) / "result.json").read_text())["row"]["seed"] == rollout_seed(1, 1)


def test_rollout_scenario_changes_only_the_seed():
    base = tiny()
    flown = rollout_scenario(base, 3)
    assert flown.seed == rollout_seed(base.seed, 3)
    assert flown.model_copy(update={"seed": base.seed}) == base


def test_a_parallel_fast_batch_prepares_the_kernels_once_before_its_workers(tmp_path, monkeypatch):
    """Spawned workers would each compile the fast engine's kernels on a fresh checkout; the parent
    compiles (or loads) them first, once, with the batch's own scenario cut to one control step."""
    from soarlab.fast import engine

    prepared = []
    original = engine.prepare
    monkeypatch.setattr(engine, "prepare", lambda scenario: prepared.append(scenario) or original(scenario))
    scenario = load_scenario(SCENARIOS / "thermal_birth.yaml", ["duration_s=0.5", "logging.figures=false"])
    run_batch(scenario, tmp_path / "b", 2, workers=2)
    assert [s.id for s in prepared] == ["thermal_birth"]
    run_batch(scenario, tmp_path / "c", 2, workers=1)  # one worker: this process compiles anyway
    assert len(prepared) == 1
