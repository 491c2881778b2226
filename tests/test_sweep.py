"""soarlab.sweep: rows equal batch roll-outs, executors agree bytewise, dead workers retried, bad keys."""

from __future__ import annotations

import importlib
import json
import math
import re
import textwrap
from pathlib import Path

import pytest

from soarlab.batch import run_rollout
from soarlab.cli import main
from soarlab.errors import ScenarioError, SoarlabError
from soarlab.sweep import fly_sweep, load_sweep, run_sweep, write_manifest, write_table

STILL_AIR = Path(__file__).parents[1] / "scenarios" / "still_air.yaml"
KEY = "controller.params.discount"
VALUES = (0.99, 0.999)
SEEDS = 2


def write_sweep(directory: Path, grid: str = f"{KEY}: [0.99, 0.999]") -> Path:
    path = directory / "tiny_sweep.yaml"
    path.write_text(
        f"scenario: {STILL_AIR}\ngrid: {{{grid}}}\nseeds: {SEEDS}\n"
        "overrides: [duration_s=1, timing.control_dt_s=0.01]\n"
    )
    return path


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    return load_sweep(write_sweep(tmp_path_factory.mktemp("sweep")))


@pytest.fixture(scope="module")
def one_worker_bytes(sweep, tmp_path_factory) -> bytes:
    path = tmp_path_factory.mktemp("one") / "sweep.parquet"
    return write_table(run_sweep(sweep, workers=1), path).read_bytes()


def read(data: bytes, directory: Path):
    import pandas as pd

    path = directory / "read.parquet"
    path.write_bytes(data)
    return pd.read_parquet(path)


def same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_table_holds_grid_values_and_batch_rows(sweep, one_worker_bytes, tmp_path):
    table = read(one_worker_bytes, tmp_path)
    assert list(table.columns[:4]) == ["cell", KEY, "rollout", "seed"]
    assert "retries" not in table.columns  # how the executor fared is not the sweep's result
    assert table["cell"].tolist() == [0, 0, 1, 1]
    assert table["rollout"].tolist() == [0, 1, 0, 1]
    assert table[KEY].tolist() == [VALUES[0], VALUES[0], VALUES[1], VALUES[1]]
    for record in table.to_dict("records"):
        cell = sweep.cells[record["cell"]]
        assert cell.controller.params["discount"] == record[KEY]
        assert cell.duration_s == 1 and cell.timing.control_dt_s == 0.01
        out = tmp_path / f"ref-{record['cell']}-{record['rollout']}"
        out.mkdir()
        expected = run_rollout(cell, record["rollout"], out)
        for key, value in expected.items():
            assert same(record[key], value), (key, record[key], value)
    # The two cells differ only in the discount, which changes the learner's theta.
    assert table["seed"].tolist()[:2] == table["seed"].tolist()[2:]
    assert table["theta_norm_final"][0] != table["theta_norm_final"][2]


def test_two_workers_give_the_same_bytes(sweep, one_worker_bytes, tmp_path):
    """... and report each roll-out once as it finishes (the command's progress bar ticks on it)."""
    from soarlab.sweep import fly_sweep

    finished = []
    run = fly_sweep(sweep, workers=2, on_done=finished.append)
    assert write_table(run.table, tmp_path / "two.parquet").read_bytes() == one_worker_bytes
    assert sorted(finished) == sorted(sweep.tasks()) and len(finished) == len(set(finished))


def test_dask_cluster_gives_the_same_bytes(sweep, one_worker_bytes, tmp_path):
    from distributed import Client, LocalCluster

    with (
        LocalCluster(n_workers=2, processes=True, host="127.0.0.1", dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        table = run_sweep(sweep, executor="dask", scheduler=client)
    assert write_table(table, tmp_path / "dask.parquet").read_bytes() == one_worker_bytes


DYING = '''
import os
from pathlib import Path

from soarlab.batch import run_rollout


def dies_once(scenario, index, out_dir):
    """Kill the worker on the first attempt of cell discount=0.999, roll-out 1 (a marker file)."""
    marker = Path(__file__).parent / "died"
    if scenario.controller.params["discount"] == 0.999 and index == 1 and not marker.exists():
        marker.write_text("1")
        os._exit(1)
    return run_rollout(scenario, index, out_dir)
'''


def dying_rollout_fn(directory: Path, monkeypatch):
    directory.mkdir()
    (directory / "sweep_dying.py").write_text(textwrap.dedent(DYING))
    monkeypatch.syspath_prepend(str(directory))  # the spawned workers import it by name
    return importlib.import_module("sweep_dying").dies_once


def retries(run) -> list[int]:
    """The retries of each roll-out, in table order (cell, rollout)."""
    return [run.retries[task] for task in sorted(run.retries)]


def test_dead_worker_costs_only_its_rollout(sweep, one_worker_bytes, tmp_path, monkeypatch):
    fn = dying_rollout_fn(tmp_path / "helper", monkeypatch)
    run = fly_sweep(sweep, workers=1, rollout_fn=fn, max_retries=2)
    assert (tmp_path / "helper" / "died").exists()
    assert retries(run) == [0, 0, 0, 1]  # cell 1 roll-out 1 died once
    # the retry is in the manifest, and the table's bytes are those of a sweep without a death
    assert (
        write_table(run.table, tmp_path / "t.parquet", sweep).read_bytes()
        == write_table(run_sweep(sweep, workers=1), tmp_path / "u.parquet", sweep).read_bytes()
    )
    manifest = json.loads(write_manifest(run, tmp_path / "t.parquet", sweep).read_text())
    assert (manifest["rollouts"], manifest["rollouts_retried"], manifest["retries_total"]) == (4, 1, 1)
    assert manifest["retried"] == [{"cell": 1, "rollout": 1, "retries": 1}]

    (tmp_path / "helper" / "died").unlink()
    with pytest.raises(SoarlabError, match="cell 1 roll-out 1: failed after 0 retries"):
        run_sweep(sweep, workers=1, rollout_fn=fn, max_retries=0)


def test_bad_grid_key_fails_naming_it_before_flying(tmp_path, capsys):
    out = tmp_path / "out.parquet"
    path = write_sweep(tmp_path, grid="controller.params.discont: [0.9]")
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    assert "controller.params.discont" in capsys.readouterr().err
    assert not out.exists() and not out.with_name("out-logs").exists()

    with pytest.raises(ScenarioError, match=r"timing\.control_dt: unknown key"):
        load_sweep(write_sweep(tmp_path, grid="timing.control_dt: [0.02]"))
    with pytest.raises(ScenarioError, match=r"seeds: must be >= 1"):
        path.write_text(f"scenario: {STILL_AIR}\ngrid: {{{KEY}: [0.9]}}\nseeds: 0\n")
        load_sweep(path)
    with pytest.raises(ScenarioError, match=r"grid: .*non-empty"):
        path.write_text(f"scenario: {STILL_AIR}\ngrid: {{{KEY}: []}}\nseeds: 1\n")
        load_sweep(path)
    shapes = {
        "{}": "grid: expected at least one dotted scenario key with a list of values, got an empty grid",
        f"{{{KEY}: 2}}": f"grid: grid key '{KEY}': expected a list of values, got 2",
        "[1, 2]": "grid: expected a mapping of dotted scenario keys to lists of values, got [1, 2]",
    }
    for grid, message in shapes.items():
        path.write_text(f"scenario: {STILL_AIR}\ngrid: {grid}\nseeds: 1\n")
        with pytest.raises(ScenarioError, match=re.escape(message)):
            load_sweep(path)


def test_a_bad_override_in_a_sweep_file_names_the_file_not_the_command_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(f"scenario: {STILL_AIR}\ngrid: {{{KEY}: [0.9]}}\nseeds: 1\noverrides: [duration_s]\n")
    with pytest.raises(
        ScenarioError, match=re.escape(f"{path}: overrides: expected KEY.PATH=VALUE, got 'duration_s'")
    ):
        load_sweep(path)


def test_dask_lost_worker_is_resubmitted(sweep, one_worker_bytes, tmp_path, monkeypatch):
    import dask
    from distributed import Client, LocalCluster

    fn = dying_rollout_fn(tmp_path / "helper", monkeypatch)
    # No silent rescheduling: the future of a task whose worker died errors (KilledWorker) at once.
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        LocalCluster(n_workers=2, processes=True, host="127.0.0.1", dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        run = fly_sweep(sweep, executor="dask", scheduler=client, rollout_fn=fn)
    assert (tmp_path / "helper" / "died").exists()
    # Retries count the attempts that started and never ended: only the roll-out that killed its
    # worker, once. One queued on that worker, or finished there with its result lost with the worker,
    # is flown again but failed in nothing.
    assert retries(run) == [0, 0, 0, 1]
    assert write_table(run.table, tmp_path / "dask.parquet").read_bytes() == one_worker_bytes


def test_dask_scheduler_reruns_are_counted(sweep, one_worker_bytes, tmp_path, monkeypatch):
    """With Dask's default allowed-failures the scheduler re-runs the lost task itself and the client
    sees no error: the table still counts the death, from the scheduler's own record of it."""
    from distributed import Client, LocalCluster

    fn = dying_rollout_fn(tmp_path / "helper", monkeypatch)
    with (
        LocalCluster(n_workers=2, processes=True, host="127.0.0.1", dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        run = fly_sweep(sweep, executor="dask", scheduler=client, rollout_fn=fn)
    assert (tmp_path / "helper" / "died").exists()
    assert retries(run) == [0, 0, 0, 1]
    assert write_table(run.table, tmp_path / "dask.parquet").read_bytes() == one_worker_bytes
