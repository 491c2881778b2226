"""``soarlab runs``: a root of run and batch directories, some whole, some broken, listed and filtered.

The directories are written here as soarlab writes them (``runs.manifest``, ``summary.json``, a batch's
``rollouts/NNN/result.json``), with known numbers, so every listed value can be checked.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from soarlab import run_index, runs
from soarlab.cli import main


def _scenario(id_: str, backend: str, controller: str, seed: int) -> dict:
    return {"id": id_, "seed": seed, "backend": backend, "duration_s": 60, "controller": {"type": controller}}


def _run(root: Path, name: str, scenario: dict, *, status="complete", reason="", dz=None, when=None, **extra):
    directory = root / name
    directory.mkdir(parents=True)
    runs.atomic_write_json(
        directory / runs.MANIFEST, runs.manifest(scenario, status=status, reason=reason, **extra)
    )
    if dz is not None:
        runs.atomic_write_json(directory / runs.SUMMARY, {"altitude_change_m": dz, "flight_status": "flying"})
    if when is not None:
        os.utime(directory / runs.MANIFEST, (when.timestamp(), when.timestamp()))
    return directory


def _batch(root: Path, name: str, scenario: dict, changes: list[float], planned: int, when: dt.datetime):
    directory = root / name
    (directory / "rollouts").mkdir(parents=True)
    for i, change in enumerate(changes):
        rollout = directory / "rollouts" / f"{i:03d}"
        rollout.mkdir()
        row = {"rollout": i, "altitude_change_m": change, "energy_change_m": change + 1.0}
        (rollout / "result.json").write_text(json.dumps({"rollout": i, "row": row, "wall_s": 1.0}))
        runs.atomic_write_json(rollout / runs.MANIFEST, runs.manifest(scenario, status="complete"))
    manifest = runs.manifest(scenario, status="complete", rollouts=planned)
    runs.atomic_write_json(directory / "batch_manifest.json", manifest)
    os.utime(directory / "batch_manifest.json", (when.timestamp(), when.timestamp()))
    return directory


def _dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid  # reaped: no process has this id now (ids are not reused at once)


DAY = dt.datetime(2026, 3, 1, 9, 0, tzinfo=dt.UTC)


@pytest.fixture
def root(tmp_path) -> Path:
    root = tmp_path / "runs"
    _run(
        root,
        "thermal_birth-pointmass-seed2",
        _scenario("thermal_birth", "pointmass", "qlearning", 2),
        dz=-62.25,
        when=DAY,
    )
    _run(
        root,
        "still_air-jsbsim-seed1",
        _scenario("still_air", "jsbsim", "straight", 1),
        status="incomplete",
        reason="interrupted at t = 12 s",
        dz=-8.0,
        when=DAY + dt.timedelta(hours=1),
    )
    _run(
        root,
        "long_flight-pointmass-seed4",
        _scenario("long_flight", "pointmass", "qlearning", 4),
        status="incomplete",
        reason="running",
        process={"pid": _dead_pid(), "host": socket.gethostname(), "start_ticks": None},
        when=DAY + dt.timedelta(hours=2),
    )
    _batch(
        root / "compare-thermal_birth" / "batches",
        "pointmass-climb_rule",
        _scenario("thermal_birth", "pointmass", "climb_rule", 2),
        [-10.0, 4.0, 30.0, -2.0],
        5,
        DAY + dt.timedelta(hours=3),
    )
    broken = root / "broken"
    broken.mkdir()
    (broken / runs.MANIFEST).write_text("{not json")
    os.utime(broken / runs.MANIFEST, ((DAY + dt.timedelta(hours=4)).timestamp(),) * 2)
    (root / "polar-pointmass-beeler_glider").mkdir()  # no manifest: not a run
    return root


def test_every_run_and_batch_is_found_with_its_values(root):
    entries = run_index.index(root)
    assert [e.path.name for e in entries] == [
        "thermal_birth-pointmass-seed2",
        "still_air-jsbsim-seed1",
        "long_flight-pointmass-seed4",
        "pointmass-climb_rule",
        "broken",
    ]
    birth, still, long_, batch, broken = entries
    assert (birth.kind, birth.scenario, birth.backend, birth.controller, birth.seed, birth.status) == (
        "run",
        "thermal_birth",
        "pointmass",
        "qlearning",
        "2",
        "complete",
    )
    assert birth.altitude_change_m == -62.25 and birth.written == DAY
    assert still.status == "incomplete (interrupted at t = 12 s)"
    assert long_.status.startswith("incomplete (killed (SIGKILL") and math.isnan(long_.altitude_change_m)
    # The batch: median of -10, -2, 4, 30 is (-2 + 4) / 2; 4 of 5 roll-outs finished; its roll-outs'
    # own manifests are not listed as runs.
    assert (batch.kind, batch.controller, batch.rollouts, batch.altitude_change_m) == (
        "batch",
        "climb_rule",
        "4/5",
        1.0,
    )
    assert (broken.scenario, broken.backend, broken.status) == ("?", "?", "?")


def test_a_running_manifest_of_a_live_process_is_running(tmp_path):
    _run(
        tmp_path,
        "r",
        _scenario("s", "pointmass", "straight", 0),
        status="incomplete",
        reason="running",
        process=runs.process_identity(),
    )
    assert run_index.index(tmp_path)[0].status == "running"


def test_filters_combine(root):
    entries = run_index.index(root)
    names = lambda chosen: [e.path.name for e in chosen]  # noqa: E731
    assert names(run_index.select(entries, backend="jsbsim")) == ["still_air-jsbsim-seed1"]
    assert names(run_index.select(entries, kind="batch")) == ["pointmass-climb_rule"]
    assert names(run_index.select(entries, scenario="thermal_*", kind="run")) == [
        "thermal_birth-pointmass-seed2"
    ]
    assert names(run_index.select(entries, status="incomplete")) == [
        "still_air-jsbsim-seed1",
        "long_flight-pointmass-seed4",
    ]
    assert names(run_index.select(entries, controller="qlearning", status="complete")) == [
        "thermal_birth-pointmass-seed2"
    ]


def test_command_lists_filters_and_shows_one(root, capsys):
    assert main(["runs", "--root", str(root)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == [
        "date",
        "(UTC)",
        "kind",
        "scenario",
        "backend",
        "controller",
        "seed",
        "status",
        "dz",
        "(m)",
        "path",
    ]
    assert lines[1].split()[:9] == [
        "2026-03-01",
        "09:00",
        "run",
        "thermal_birth",
        "pointmass",
        "qlearning",
        "2",
        "complete",
        "-62.2",
    ]
    assert "batch 4/5" in lines[4] and "+1.0" in lines[4]
    assert lines[-1] == f"soarlab runs: 4 run(s) and 1 batch(es) shown, of 5 under {root}"
    assert main(["runs", "--root", str(root), "--backend", "pointmass", "--kind", "run", "--last", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3 and "long_flight" in lines[1]
    batch = root / "compare-thermal_birth" / "batches" / "pointmass-climb_rule"
    assert main(["runs", str(batch)]) == 0
    text = capsys.readouterr().out
    assert "roll-outs     4/5 finished" in text
    altitude = next(line for line in text.splitlines() if "altitude change" in line).split()
    assert altitude[-4:] == ["+1.0", "-4.0", "..", "+10.5"]  # quartiles of -10, -2, 4, 30 (linear)
    assert main(["runs", str(root / "thermal_birth-pointmass-seed2")]) == 0
    assert "altitude_change_m         -62.25" in capsys.readouterr().out


def test_command_names_a_bad_root_or_run(tmp_path, capsys):
    assert main(["runs", "--root", str(tmp_path / "none")]) == 2
    assert "--root" in capsys.readouterr().err
    assert main(["runs", str(tmp_path)]) == 2
    assert "not a run or batch directory" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["runs", "--last", "0"])
    assert "--last: expected a positive integer, got 0" in capsys.readouterr().err


@pytest.mark.parametrize("manifest", [b"{not json", b"[1, 2]", b"\xff\xfe"])
def test_showing_a_run_with_an_unreadable_manifest_says_so(tmp_path, capsys, manifest):
    """The index tolerates a broken manifest (one bad directory must not hide the others), so the
    detail of such a run says why its fields read ``?``."""
    directory = _run(tmp_path, "broken", _scenario("s", "pointmass", "qlearning", 1), dz=-2.5)
    (directory / runs.MANIFEST).write_bytes(manifest)
    assert main(["runs", str(directory)]) == 0
    shown = capsys.readouterr().out.splitlines()
    assert shown[1] == "  scenario      ? on ?, controller ?, seed ?, ? s"
    assert (
        shown[5]
        == "  manifest      manifest.json is unreadable or not a JSON object: the fields above are unknown"
    )
    assert any(line.startswith("  altitude_change_m") and line.endswith("-2.5") for line in shown)
