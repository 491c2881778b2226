"""A run never misstates its state: the log on disk is readable at every moment, a killed run reads as
killed, and every abnormal end marks the manifest incomplete with the reason."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from soarlab import runs, sim
from soarlab.errors import SoarlabError
from soarlab.scenario import load_scenario

SCENARIOS = Path(__file__).parents[1] / "scenarios"
COLUMNS = ("t_s", "x_m", "z_m")


def rows(n: int, dt_s: float = 0.05) -> np.ndarray:
    t = np.arange(n) * dt_s
    return np.column_stack([t, np.sin(t), 300.0 - t])


def test_a_durable_table_is_readable_before_it_is_closed(tmp_path: Path):
    """Rows spanning more than FLUSH_SIM_S of simulated time are on disk, as Arrow record batches, before
    close: at 20 rows per simulated second, 10 s is 200 rows, so 450 rows leave at least 400 readable."""
    writer = runs.TableWriter(tmp_path / "trajectory", COLUMNS)
    data = rows(450)
    for row in data:
        writer.append(row)
    early = runs.read_trajectory(tmp_path)
    assert list(early.columns) == list(COLUMNS)
    assert 400 <= len(early) <= 450
    assert np.array_equal(early.to_numpy(), data[: len(early)])
    writer.close()
    assert not (tmp_path / "trajectory.partial.arrows").exists()
    assert np.array_equal(runs.read_trajectory(tmp_path).to_numpy(), data)


def test_a_table_holds_its_columns_from_the_start(tmp_path: Path):
    runs.TableWriter(tmp_path / "trajectory", COLUMNS)
    early = runs.read_trajectory(tmp_path)
    assert (list(early.columns), len(early)) == (list(COLUMNS), 0)


def test_the_final_file_does_not_depend_on_when_flushes_happened(tmp_path: Path, monkeypatch):
    """Flushed at every row (a wall-clock period of 0 s) or only every chunk_rows rows (scratch logs),
    the closed file is the same bytes: row groups of chunk_rows rows."""
    data = rows(9000)  # two row groups: 8192 rows and 808
    monkeypatch.setattr(runs, "FLUSH_WALL_S", 0.0)
    eager = runs.TableWriter(tmp_path / "eager", COLUMNS)
    for row in data[:300]:  # 300 record batches: one per row
        eager.append(row)
    monkeypatch.setattr(runs, "FLUSH_WALL_S", 1.0)
    for row in data[300:]:
        eager.append(row)
    with runs.scratch_logs():
        lazy = runs.TableWriter(tmp_path / "lazy", COLUMNS)
        for row in data:
            lazy.append(row)
    assert eager.close().read_bytes() == lazy.close().read_bytes()


def test_a_partial_csv_is_read_up_to_its_last_whole_line(tmp_path: Path):
    writer = runs.TableWriter(tmp_path / "trajectory", COLUMNS, fmt="csv")
    data = rows(450)
    for row in data:
        writer.append(row)
    partial = tmp_path / "trajectory.partial.csv"
    with open(partial, "a", encoding="utf-8") as handle:
        handle.write("99.0,1")  # a line cut by the kill
    early = runs.read_trajectory(tmp_path)
    assert 400 <= len(early) <= 450
    assert np.allclose(early.to_numpy(), data[: len(early)], rtol=0.0, atol=0.0)


@pytest.mark.parametrize("damage", ["truncated", "foreign bytes", "empty", "a directory", "bad csv bytes"])
def test_a_damaged_finished_table_is_an_error_naming_the_file(tmp_path: Path, damage: str):
    """A finished table that its reader cannot read is soarlab's error, naming the file and what was
    expected, not the reader's own exception."""
    fmt = "csv" if damage == "bad csv bytes" else "parquet"
    writer = runs.TableWriter(tmp_path / "trajectory", COLUMNS, fmt=fmt)
    for row in rows(50):
        writer.append(row)
    writer.close()
    path = tmp_path / f"trajectory.{fmt}"
    whole = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(whole[: len(whole) // 3])
    elif damage == "foreign bytes":
        path.write_bytes(bytes(range(256)) * 8)
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "a directory":
        path.unlink()
        path.mkdir()
    else:
        path.write_bytes(b"\xff\xfe\x00garbage\n\x80\x81")
    expected = "found a directory" if damage == "a directory" else f"not a readable {fmt} table"
    with pytest.raises(SoarlabError, match=f"{re.escape(str(path))}: .*{expected}") as raised:
        runs.read_trajectory(tmp_path)
    assert len(str(raised.value)) < 500


KILLED = """
import os, signal, sys
from pathlib import Path
from soarlab import runs

run_dir = Path(sys.argv[1])
with runs.manifest_watchdog(run_dir) if sys.argv[2] == "watchdog" else open(os.devnull) as _:
    runs.atomic_write_json(run_dir / runs.MANIFEST, runs.manifest({"id": "k"}, status="incomplete",
                                                                  reason=runs.RUNNING))
    writer = runs.TableWriter(run_dir / "trajectory", ("t_s", "z_m"))
    for i in range(1000):
        writer.append((0.05 * i, 300.0))
    os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("watchdog", ["watchdog", "none"])
def test_a_run_killed_outright_reads_as_killed(tmp_path: Path, watchdog: str):
    """SIGKILL leaves no chance to write: with the watchdog the manifest on disk says killed within a
    few seconds; without it, reading it finds the writer's pid gone and says so (and rewrites it)."""
    script = tmp_path / "killed.py"
    script.write_text(textwrap.dedent(KILLED))
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    done = subprocess.run(
        [sys.executable, str(script), str(run_dir), watchdog], capture_output=True, timeout=120
    )
    assert done.returncode == -9, done.stderr.decode()[-2000:]
    path = run_dir / runs.MANIFEST
    if watchdog == "watchdog":
        deadline = time.monotonic() + 10.0
        while json.loads(path.read_text())["reason"] == runs.RUNNING and time.monotonic() < deadline:
            time.sleep(0.05)
    else:
        assert json.loads(path.read_text())["reason"] == runs.RUNNING  # nobody was left to say otherwise
    for document in (runs.read_manifest(run_dir), json.loads(path.read_text())):
        assert document["status"] == "incomplete"
        assert document["reason"].startswith(
            "killed (SIGKILL, out of memory or a crash): the process writing"
        )
    traj = runs.read_trajectory(run_dir)  # 1000 rows of 0.05 s: at least all but the last 10 s
    assert 1000 - 200 <= len(traj) <= 1000
    assert np.array_equal(traj["t_s"].to_numpy(), 0.05 * np.arange(len(traj)))


def test_a_running_manifest_of_a_live_process_stays_running(tmp_path: Path):
    runs.atomic_write_json(
        tmp_path / runs.MANIFEST, runs.manifest({}, status="incomplete", reason=runs.RUNNING)
    )
    manifest = runs.read_manifest(tmp_path)
    assert (manifest["reason"], manifest["process"]["pid"]) == (runs.RUNNING, os.getpid())


def short_scenario():
    return load_scenario(SCENARIOS / "thermal_birth.yaml", ["duration_s=0.2", "logging.figures=false"])


@pytest.mark.parametrize(
    ("error", "reason"),
    [
        (RuntimeError("trim diverged"), "error: RuntimeError: trim diverged"),
        (SoarlabError("no trim"), "error: no trim"),
    ],
)
def test_an_error_in_aircraft_reset_marks_the_run_incomplete(tmp_path: Path, error, reason):
    flight = sim.build(short_scenario())

    def reset(initial):
        raise error

    flight.aircraft.reset = reset
    with pytest.raises(type(error)):
        sim.run(flight.scenario, tmp_path, progress=False, flight=flight)
    manifest = runs.read_manifest(tmp_path)
    assert (manifest["status"], manifest["reason"]) == ("incomplete", reason)


def test_a_non_finite_state_in_the_log_is_an_error_not_a_complete_run(tmp_path: Path):
    """A backend that returns a NaN altitude while still flying: the log holds it, so the run is refused
    as complete, naming the column and the time."""
    flight = sim.build(short_scenario())
    step = flight.aircraft.step
    calls = [0]

    def broken_step(command, dt_s):
        state = step(command, dt_s)
        calls[0] += 1
        return state._replace(z_m=math.nan) if calls[0] == 100 else state

    flight.aircraft.step = broken_step
    with pytest.raises(SoarlabError, match=r"non-finite state: z_m = nan at t = 0\.1 s"):
        sim.run(flight.scenario, tmp_path, progress=False, flight=flight)
    manifest = runs.read_manifest(tmp_path)
    assert manifest["status"] == "incomplete"
    assert manifest["reason"].startswith("error: the flight produced a non-finite state: z_m = nan")
