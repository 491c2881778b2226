"""--out of run, batch, polar and sweep: a bad path is refused before anything flies, with exit code 2
and a message naming --out, the path and what was expected, and every file already there is kept."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from soarlab import runs
from soarlab.cli import main

SCENARIOS = Path(__file__).parents[1] / "scenarios"
STILL_AIR = str(SCENARIOS / "still_air.yaml")
TINY = ["--set", "duration_s=1", "--set", "timing.control_dt_s=0.01"]
POLAR_GRID = ["--alpha-min-deg", "2", "--alpha-max-deg", "8", "--alpha-step-deg", "2"]
KEY = "controller.params.discount"


def snapshot(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()
    }


def error_of(capsys, command: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    prefix = f"soarlab {command}: error: "
    assert err.startswith(prefix), err
    return err[len(prefix) :].rstrip("\n")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "flown"
    assert main(["run", STILL_AIR, *TINY, "--no-figures", "--no-progress", "--out", str(out)]) == 0
    return out


def test_polar_refuses_a_run_directory_and_keeps_its_summary(run_dir, capsys):
    before = snapshot(run_dir)
    assert main(["polar", "--out", str(run_dir), *POLAR_GRID]) == 2
    assert error_of(capsys, "polar") == (
        f"--out {run_dir}: holds a soarlab run (manifest.json) whose summary.json polar would replace; "
        "expected a directory without a run: choose another --out"
    )
    assert snapshot(run_dir) == before


def test_polar_refuses_to_overwrite_its_own_files_but_numbers_the_default(tmp_path, capsys, monkeypatch):
    out = tmp_path / "polar"
    out.mkdir()
    (out / "polar.png").write_bytes(b"an earlier plot")
    (out / "notes.txt").write_text("mine\n")
    assert main(["polar", "--out", str(out), *POLAR_GRID]) == 2
    assert error_of(capsys, "polar") == (
        f"--out {out}: already holds polar.png, which polar would overwrite; "
        "choose another --out or delete them"
    )
    assert snapshot(out) == {"notes.txt": b"mine\n", "polar.png": b"an earlier plot"}

    monkeypatch.chdir(tmp_path)
    assert main(["polar", *POLAR_GRID]) == 0
    first = snapshot(tmp_path / "runs" / "polar-pointmass-beeler_glider")
    assert main(["polar", *POLAR_GRID]) == 0
    assert snapshot(tmp_path / "runs" / "polar-pointmass-beeler_glider") == first
    second = snapshot(tmp_path / "runs" / "polar-pointmass-beeler_glider-2")
    assert sorted(second) == ["polar.csv", "polar.png", "summary.json"]
    assert second["polar.csv"] == first["polar.csv"]


def test_run_refuses_a_non_empty_directory_without_a_manifest(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.json").write_text('{"mine": 1}\n')
    (out / "notes.txt").write_text("notes\n")
    assert main(["run", STILL_AIR, *TINY, "--no-figures", "--no-progress", "--out", str(out)]) == 2
    assert error_of(capsys, "run") == (
        f"--out {out}: not empty (notes.txt, summary.json) and not a soarlab run directory "
        "(no manifest.json); choose a new or empty directory"
    )
    assert snapshot(out) == {"notes.txt": b"notes\n", "summary.json": b'{"mine": 1}\n'}


def test_run_flies_into_an_existing_empty_directory(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["run", STILL_AIR, *TINY, "--no-figures", "--no-progress", "--out", str(out)]) == 0
    assert runs.read_manifest(out)["status"] == "complete"


@pytest.mark.parametrize(
    "command",
    [
        ["run", STILL_AIR, *TINY, "--no-figures", "--no-progress"],
        ["batch", STILL_AIR, *TINY, "--rollouts", "2", "--workers", "1"],
        ["polar", *POLAR_GRID],
    ],
    ids=["run", "batch", "polar"],
)
def test_out_at_or_below_a_file_is_refused(tmp_path, capsys, command):
    afile = tmp_path / "afile"
    afile.write_bytes(b"keep me\n")
    assert main([*command, "--out", str(afile)]) == 2
    assert error_of(capsys, command[0]) == f"--out {afile}: is a file, expected a directory"
    assert main([*command, "--out", str(afile / "x")]) == 2
    assert error_of(capsys, command[0]) == f"--out {afile / 'x'}: {afile} is a file, expected a directory"
    assert snapshot(tmp_path) == {"afile": b"keep me\n"}


# --- sweep ------------------------------------------------------------------------------------------------


def write_sweep(path: Path, discounts: str) -> Path:
    path.write_text(
        f"scenario: {STILL_AIR}\ngrid: {{{KEY}: [{discounts}]}}\nseeds: 1\n"
        "overrides: [duration_s=1, timing.control_dt_s=0.01]\n"
    )
    return path


@pytest.fixture
def no_flying(monkeypatch):
    """A sweep that flies fails the test: every check must come before the first roll-out."""

    def fly(*args, **kwargs):
        raise AssertionError("the sweep flew before its output path was checked")

    monkeypatch.setattr("soarlab.sweep.run_sweep", fly)


def test_sweep_refuses_a_bad_table_path_before_flying(tmp_path, capsys, monkeypatch, no_flying):
    sweep = str(write_sweep(tmp_path / "one.yaml", "0.99"))
    (tmp_path / "afile").write_bytes(b"keep me\n")
    before = snapshot(tmp_path)
    cases = [
        (tmp_path, f"--out {tmp_path}: is a directory, expected a .parquet file path"),
        (
            tmp_path / "t.csv",
            f"--out {tmp_path / 't.csv'}: suffix '.csv', expected a .parquet file path "
            "(the sweep table is written as Parquet only)",
        ),
        (
            tmp_path / "afile" / "t.parquet",
            f"--out {tmp_path / 'afile' / 't.parquet'}: {tmp_path / 'afile'} is a file, expected a directory",
        ),
    ]
    for out, message in cases:
        assert main(["sweep", sweep, "--out", str(out)]) == 2
        assert error_of(capsys, "sweep") == message

    # Root may write anywhere, so the unwritable directory is simulated where soarlab asks.
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(
        runs.os, "access", lambda path, mode: Path(path) != locked and real_access(path, mode)
    )
    assert main(["sweep", sweep, "--out", str(locked / "new" / "t.parquet")]) == 2
    assert error_of(capsys, "sweep") == (
        f"--out {locked / 'new' / 't.parquet'}: {locked} is not writable, expected a writable directory"
    )
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "locked", "one.yaml"]


def test_sweep_replaces_only_its_own_table(tmp_path, capsys, monkeypatch):
    first = str(write_sweep(tmp_path / "first.yaml", "0.99"))
    out = tmp_path / "out.parquet"
    assert main(["sweep", first, "--out", str(out), "--workers", "1"]) == 0
    table = out.read_bytes()
    assert main(["sweep", first, "--out", str(out), "--workers", "1"]) == 0  # the same sweep again
    assert out.read_bytes() == table

    capsys.readouterr()
    monkeypatch.setattr("soarlab.sweep.run_sweep", lambda *a, **k: pytest.fail("flew before the check"))
    changed = str(write_sweep(tmp_path / "changed.yaml", "0.99, 0.999"))
    assert main(["sweep", changed, "--out", str(out)]) == 2
    assert error_of(capsys, "sweep") == (
        f"--out {out}: holds the table of a different sweep (grid {KEY}: 1 cell(s) x 1 roll-out(s)); "
        f"expected a new path or this sweep's own table (grid {KEY}: 2 cell(s) x 1 roll-out(s)): "
        "choose another --out or delete the file"
    )
    assert out.read_bytes() == table

    # Same grid, different scenario: still a different sweep.
    overridden = tmp_path / "overridden.yaml"
    overridden.write_text(Path(first).read_text().replace("duration_s=1", "duration_s=2"))
    assert main(["sweep", str(overridden), "--out", str(out)]) == 2
    message = error_of(capsys, "sweep")
    assert (
        f"holds the table of a different sweep of the same shape (grid {KEY}: 1 cell(s) x 1 roll-out(s): "
        in message
    )
    assert "another scenario, overrides or grid values; sweep_sha256 " in message

    foreign = tmp_path / "foreign.parquet"
    foreign.write_bytes(b"not a sweep table")
    assert main(["sweep", first, "--out", str(foreign)]) == 2
    assert error_of(capsys, "sweep") == (
        f"--out {foreign}: does not record which sweep wrote it (not a soarlab sweep table, or an older "
        f"one); expected a new path or this sweep's own table (grid {KEY}: 1 cell(s) x 1 roll-out(s)): "
        "choose another --out or delete the file"
    )
    assert out.read_bytes() == table and foreign.read_bytes() == b"not a sweep table"


@pytest.mark.parametrize("companion", ["mine.manifest.json", "mine.png"])
def test_a_new_sweep_table_refuses_companions_that_are_not_its_own(tmp_path, capsys, no_flying, companion):
    """The table's manifest and figure are written beside it: a file of those names that this sweep
    did not write (no manifest naming this sweep) is refused before flying, and kept."""
    sweep = str(write_sweep(tmp_path / "one.yaml", "0.99"))
    (tmp_path / companion).write_bytes(b"a person's file\n")
    out = tmp_path / "mine.parquet"
    assert main(["sweep", sweep, "--out", str(out)]) == 2
    assert error_of(capsys, "sweep") == (
        f"--out {out}: {companion} already exists beside it and is not this sweep's (it would be "
        "replaced); choose another --out or move that file"
    )
    assert (tmp_path / companion).read_bytes() == b"a person's file\n"
    assert not out.exists()


def test_sweep_logs_of_another_sweep_are_not_replaced(tmp_path, capsys, no_flying):
    """Without this sweep's table at --out nothing says the logs directory beside it is this sweep's:
    its roll-outs would replace another sweep's run directories, so it is refused before flying."""
    sweep = str(write_sweep(tmp_path / "one.yaml", "0.99"))
    logs = tmp_path / "t-logs"
    (logs / "cell000" / "000").mkdir(parents=True)
    (logs / "cell000" / "000" / "summary.json").write_text("{}")
    before = snapshot(tmp_path)
    assert main(["sweep", sweep, "--out", str(tmp_path / "t.parquet"), "--keep-logs"]) == 2
    assert error_of(capsys, "sweep") == (
        f"--keep-logs {logs}: not empty, and {tmp_path / 't.parquet'} holds no table of this sweep to say "
        "the logs are its own; expected a new or empty logs directory: move it or choose another --out"
    )
    assert snapshot(tmp_path) == before
