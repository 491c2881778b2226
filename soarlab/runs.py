"""Run directories: streamed, atomic tables plus a manifest; the same module reads them back.

A run directory holds

- ``manifest.json``: the resolved scenario, the package version, the git revision, the seed, and whether
  the run completed (``status``: ``complete`` or ``incomplete`` with a ``reason``);
- ``trajectory.parquet`` (or ``.csv``): the decimated flight log, units in the column names;
- ``thermals.*`` and ``theta.*``: the thermal field and the learner's parameters over time;
- ``summary.json``: the summary metrics, and ``figures/``.

Every file is written to a temporary name in the same directory and renamed into place, so a file
that exists under its final name is complete. A table is streamed in chunks: a 1-hour 1 kHz flight
never holds its rows in memory.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from soarlab import __version__
from soarlab.errors import ParameterError, SoarlabError

TABLE_SUFFIX = {"parquet": ".parquet", "csv": ".csv"}
MANIFEST = "manifest.json"
FILE_MODE = 0o644
SUMMARY = "summary.json"


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_json(path: Path, payload: Any) -> Path:
    text = json.dumps(payload, indent=2, sort_keys=False, allow_nan=True) + "\n"
    return atomic_write_bytes(path, text.encode("utf-8"))


class TableWriter:
    """Append rows of floats under fixed column names; flushes every ``chunk_rows`` rows.

    The table is written under a temporary name and renamed into place by ``close``, which also runs
    when the run is interrupted: what was logged up to then stays readable.
    """

    def __init__(self, path: Path, columns: Sequence[str], fmt: str = "parquet", chunk_rows: int = 8192):
        if fmt not in TABLE_SUFFIX:
            raise SoarlabError(f"logging.format: expected one of {sorted(TABLE_SUFFIX)}, got {fmt!r}")
        self.path = Path(path).with_suffix(TABLE_SUFFIX[fmt])
        self.columns = tuple(columns)
        self.fmt = fmt
        self._chunk = np.empty((chunk_rows, len(self.columns)))
        self._fill = 0
        self.rows_written = 0
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        os.close(fd)
        self._tmp = Path(tmp)
        self._writer: Any = None
        self._closed = False
        if fmt == "csv":
            self._handle = open(self._tmp, "w", encoding="utf-8", newline="\n")
            self._handle.write(",".join(self.columns) + "\n")

    def append(self, row: Sequence[float]) -> None:
        self._chunk[self._fill] = row
        self._fill += 1
        if self._fill == len(self._chunk):
            self._flush()

    def _flush(self) -> None:
        if self._fill == 0:
            return
        block = self._chunk[: self._fill]
        if self.fmt == "csv":
            np.savetxt(self._handle, block, delimiter=",", fmt="%.17g")
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.table({name: block[:, i].copy() for i, name in enumerate(self.columns)})
            if self._writer is None:
                self._writer = pq.ParquetWriter(self._tmp, table.schema, compression="zstd")
            self._writer.write_table(table)
        self.rows_written += self._fill
        self._fill = 0

    def close(self) -> Path:
        """Flush, finish the file and move it to its final name. Safe to call twice."""
        if self._closed:
            return self.path
        self._closed = True
        self._flush()
        if self.fmt == "csv":
            self._handle.close()
        else:
            if self._writer is None:
                import pyarrow as pa
                import pyarrow.parquet as pq

                empty = pa.table({name: pa.array([], pa.float64()) for name in self.columns})
                self._writer = pq.ParquetWriter(self._tmp, empty.schema, compression="zstd")
            self._writer.close()
        os.chmod(self._tmp, FILE_MODE)
        os.replace(self._tmp, self.path)
        return self.path


def read_table(run_dir: str | Path, name: str = "trajectory"):
    """Read one table of a run directory back as a pandas DataFrame (Parquet or CSV)."""
    import pandas as pd

    run_dir = Path(run_dir)
    for fmt, suffix in TABLE_SUFFIX.items():
        path = run_dir / f"{name}{suffix}"
        if path.exists():
            return pd.read_parquet(path) if fmt == "parquet" else pd.read_csv(path)
    raise SoarlabError(f"{run_dir}: no table {name!r} (looked for {name}.parquet and {name}.csv)")


def read_trajectory(run_dir: str | Path):
    """The flight log of a run, one row per logged step, SI units in the column names."""
    return read_table(run_dir, "trajectory")


def read_manifest(run_dir: str | Path) -> dict[str, Any]:
    return _read_json(Path(run_dir) / MANIFEST)


def read_summary(run_dir: str | Path) -> dict[str, Any]:
    return _read_json(Path(run_dir) / SUMMARY)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SoarlabError(f"{path}: not found (is this a soarlab run directory?)") from None


def git_revision() -> str:
    """The git revision of the soarlab source tree (``-dirty`` with local changes), else 'unknown'."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{rev}-dirty" if dirty else rev


def manifest(scenario: dict[str, Any], *, status: str, reason: str = "", **extra: Any) -> dict[str, Any]:
    return {
        "soarlab_version": __version__,
        "git_revision": git_revision(),
        "scenario_id": scenario.get("id"),
        "seed": scenario.get("seed"),
        "backend": scenario.get("backend"),
        "status": status,
        "reason": reason,
        **extra,
        "scenario": scenario,
    }


def check_out_dir(out: str | Path, option: str = "--out", *, shown: str | Path | None = None) -> Path:
    """``out`` as a Path, if it is a directory or can be made one; else ParameterError naming ``option``,
    the path (``shown``, when the directory is that of a file) and what stands in the way: a file at or
    above it, or a directory that is not writable."""
    path = Path(out)
    prefix = f"{option} {path if shown is None else shown}: "
    existing = path
    while not existing.exists():
        existing = existing.parent
    where = "" if shown is None and existing == path else f"{existing} "
    if not existing.is_dir():
        raise ParameterError(f"{prefix}{where}is a file, expected a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ParameterError(f"{prefix}{where}is not writable, expected a writable directory")
    return path


def make_out_dir(out: str | Path, option: str = "--out") -> Path:
    """Create the directory ``out`` (and its parents) after ``check_out_dir``; an OS refusal becomes a
    ParameterError naming ``option`` and the path."""
    path = check_out_dir(out, option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ParameterError(f"{option} {path}: cannot create the directory ({error.strerror})") from None
    return path


def prepare_run_dir(out: str | Path | None, default_name: str, *, root: str | Path = "runs") -> Path:
    """Create the run directory. A default name never overwrites: a numeric suffix is added. An explicit
    directory must be new or empty, so nothing already written is lost."""
    if out is not None:
        path = check_out_dir(out)
        if (path / MANIFEST).exists():
            raise SoarlabError(f"--out {path}: already holds a run (manifest.json); choose another directory")
        held = sorted(p.name for p in path.iterdir()) if path.is_dir() else []
        if held:
            raise SoarlabError(
                f"--out {path}: not empty ({', '.join(held[:5])}{', ...' if len(held) > 5 else ''}) and "
                f"not a soarlab run directory (no {MANIFEST}); choose a new or empty directory"
            )
        return make_out_dir(path)
    root = make_out_dir(root, "default run root (no --out)")
    for index in range(1, 10_000):
        path = root / (default_name if index == 1 else f"{default_name}-{index}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise SoarlabError(f"{root}: too many runs named {default_name!r}")
