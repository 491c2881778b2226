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
import io
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from soarlab import __version__
from soarlab.errors import ParameterError, SoarlabError, short_text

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


FLUSH_SIM_S = 10.0
"""A table with a ``t_s`` column is put on disk before its buffered rows span this much simulated time."""
FLUSH_WALL_S = 1.0
"""... or before this much wall time has passed since the last time, whichever comes first."""
PARTIAL_SUFFIX = {"parquet": ".partial.arrows", "csv": ".partial.csv"}
"""The in-progress file of a table, next to where the finished one will be: ``NAME.partial.arrows`` (an
Arrow IPC stream) or ``NAME.partial.csv``."""
_durable = [True]


@contextlib.contextmanager
def scratch_logs() -> Iterator[None]:
    """Tables opened inside are put on disk only every ``chunk_rows`` rows, not on the clock: for
    roll-outs flown into a scratch directory (``soarlab.batch``, ``soarlab.sweep``) that a crash
    discards anyway."""
    previous = _durable[0]
    _durable[0] = False
    try:
        yield
    finally:
        _durable[0] = previous


class TableWriter:
    """Append rows of floats under fixed column names; the finished table is moved to its final name.

    Rows are buffered and put on disk every ``chunk_rows`` rows, and also (a durable writer, the default;
    see ``scratch_logs``) whenever the buffered rows span ``FLUSH_SIM_S`` of simulated time (``t_s``,
    if a column) or ``FLUSH_WALL_S`` of wall time has passed since the last flush: a run killed outright
    (SIGKILL) loses at most that much. What is on disk is readable at every moment (``read_table``):

    - Parquet: the rows go to ``NAME.partial.arrows``, an Arrow IPC stream (a schema, then one record
      batch per flush, each readable without a footer; a batch torn by a kill is dropped when read).
      ``close`` copies the stream into ``NAME.parquet`` in row groups of ``chunk_rows`` rows, so the
      final file's bytes do not depend on when the flushes happened, and removes the stream;
    - CSV: whole lines appended to ``NAME.partial.csv``, renamed to ``NAME.csv`` by ``close``.

    A scratch Parquet writer writes ``NAME.parquet`` directly (under a temporary name until ``close``).
    ``close`` also runs when the run is interrupted: what was logged up to then stays readable.
    """

    def __init__(self, path: Path, columns: Sequence[str], fmt: str = "parquet", chunk_rows: int = 8192):
        if fmt not in TABLE_SUFFIX:
            raise SoarlabError(f"logging.format: expected one of {sorted(TABLE_SUFFIX)}, got {fmt!r}")
        self.path = Path(path).with_suffix(TABLE_SUFFIX[fmt])
        self.columns = tuple(columns)
        self.fmt = fmt
        self.chunk_rows = int(chunk_rows)
        self._chunk = np.empty((chunk_rows, len(self.columns)))
        self._fill = 0
        self.rows_written = 0
        self._durable = _durable[0] or fmt == "csv"
        self._time_column = self.columns.index("t_s") if "t_s" in self.columns else None
        self._last_flush = time.monotonic()
        self._closed = False
        self._writer: Any = None
        if self._durable:
            self._tmp = Path(path).with_name(Path(path).name + PARTIAL_SUFFIX[fmt])
        else:
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
            os.close(fd)
            self._tmp = Path(tmp)
        if fmt == "csv":
            self._handle = open(self._tmp, "w", encoding="utf-8", newline="\n")
            self._handle.write(",".join(self.columns) + "\n")
            self._handle.flush()
        elif self._durable:
            import pyarrow as pa

            schema = self._table(self._chunk[:0]).schema
            self._sink = pa.OSFile(str(self._tmp), "wb")
            self._writer = pa.ipc.new_stream(self._sink, schema)
            # An empty batch makes the writer put the schema on disk now: the columns are readable at once.
            self._writer.write_batch(
                pa.record_batch([pa.array([], pa.float64()) for _ in self.columns], schema=schema)
            )
            self._sink.flush()

    def append(self, row: Sequence[float]) -> None:
        self._chunk[self._fill] = row
        self._fill += 1
        if self._fill == len(self._chunk):
            self._flush()
        elif self._durable:
            t = self._time_column
            if (t is not None and self._chunk[self._fill - 1, t] - self._chunk[0, t] >= FLUSH_SIM_S) or (
                time.monotonic() - self._last_flush >= FLUSH_WALL_S
            ):
                self._flush()

    def _table(self, block: np.ndarray):
        import pyarrow as pa

        return pa.table(
            {name: pa.array(block[:, i].copy(), pa.float64()) for i, name in enumerate(self.columns)}
        )

    def _flush(self) -> None:
        self._last_flush = time.monotonic()
        if self._fill == 0:
            return
        block = self._chunk[: self._fill]
        if self.fmt == "csv":
            np.savetxt(self._handle, block, delimiter=",", fmt="%.17g")
            self._handle.flush()
        elif self._durable:
            self._writer.write_table(self._table(block))
            self._sink.flush()
        else:
            import pyarrow.parquet as pq

            table = self._table(block)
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
        elif self._durable:
            self._writer.close()
            self._sink.close()
            self._copy_to_parquet()
            self._tmp.unlink()
            return self.path
        else:
            import pyarrow.parquet as pq

            if self._writer is None:
                self._writer = pq.ParquetWriter(
                    self._tmp, self._table(self._chunk[:0]).schema, compression="zstd"
                )
            self._writer.close()
        os.chmod(self._tmp, FILE_MODE)
        os.replace(self._tmp, self.path)
        return self.path

    def _copy_to_parquet(self) -> None:
        """Copy the Arrow stream into the final Parquet file in row groups of ``chunk_rows`` rows."""
        import pyarrow.parquet as pq

        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        os.close(fd)
        try:
            writer = pq.ParquetWriter(tmp, self._table(self._chunk[:0]).schema, compression="zstd")
            buffer, fill = self._chunk, 0  # the row buffer is free once flushed
            for block in _stream_blocks(self._tmp, len(self.columns)):
                start = 0
                while start < len(block):
                    take = min(self.chunk_rows - fill, len(block) - start)
                    buffer[fill : fill + take] = block[start : start + take]
                    fill, start = fill + take, start + take
                    if fill == self.chunk_rows:
                        writer.write_table(self._table(buffer))
                        fill = 0
            if fill:
                writer.write_table(self._table(buffer[:fill]))
            writer.close()
            os.chmod(tmp, FILE_MODE)
            os.replace(tmp, self.path)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise


def _stream_batches(path: Path) -> tuple[Any, list[Any]]:
    """The schema and the whole record batches of an Arrow IPC stream, stopping at a torn one."""
    import pyarrow as pa

    with pa.OSFile(str(path), "rb") as source:
        reader = pa.ipc.open_stream(source)
        batches = []
        while True:
            try:
                batches.append(reader.read_next_batch())
            except StopIteration:
                break
            except (pa.ArrowInvalid, OSError):  # the last batch, cut by a kill
                break
        return reader.schema, batches


def _stream_blocks(path: Path, n_columns: int) -> Iterator[np.ndarray]:
    _, batches = _stream_batches(path)
    for batch in batches:
        yield np.column_stack([column.to_numpy() for column in batch.columns]).reshape(-1, n_columns)


def read_table(run_dir: str | Path, name: str = "trajectory"):
    """Read one table of a run directory back as a pandas DataFrame (Parquet or CSV).

    A table whose writer never finished (a run killed outright) is read from what reached the disk:
    the whole record batches of ``NAME.partial.arrows``, or the whole lines of ``NAME.partial.csv``."""
    import pandas as pd

    run_dir = Path(run_dir)
    for fmt, suffix in TABLE_SUFFIX.items():
        path = run_dir / f"{name}{suffix}"
        if path.exists():
            return _read_whole_table(path, fmt)
    stream = run_dir / f"{name}{PARTIAL_SUFFIX['parquet']}"
    if stream.exists():
        import pyarrow as pa

        try:
            schema, batches = _stream_batches(stream)
        except (pa.ArrowInvalid, OSError) as error:  # not even the schema reached the disk
            raise SoarlabError(f"{stream}: no readable rows ({error})") from None
        return pa.Table.from_batches(batches, schema=schema).to_pandas()
    partial = run_dir / f"{name}{PARTIAL_SUFFIX['csv']}"
    if partial.exists():
        text = partial.read_text(encoding="utf-8")
        return pd.read_csv(io.StringIO(text[: text.rfind("\n") + 1]))
    raise SoarlabError(f"{run_dir}: no table {name!r} (looked for {name}.parquet and {name}.csv)")


def _read_whole_table(path: Path, fmt: str):
    """A finished table file, or a SoarlabError naming it when it is not a readable table of its format
    (a directory, an empty, truncated or foreign file): its reader's own error would name neither."""
    import pandas as pd
    import pyarrow as pa

    if not path.is_file():
        raise SoarlabError(f"{path}: expected a {fmt} table file, found a directory or special file")
    try:
        return pd.read_parquet(path) if fmt == "parquet" else pd.read_csv(path)
    except (pa.ArrowException, OSError, ValueError) as error:  # pandas' parse errors are ValueErrors
        raise SoarlabError(
            f"{path}: not a readable {fmt} table, the file is damaged or not soarlab's "
            f"({type(error).__name__}: {short_text(str(error), 200)})"
        ) from None


def read_trajectory(run_dir: str | Path):
    """The flight log of a run, one row per logged step, SI units in the column names."""
    return read_table(run_dir, "trajectory")


def read_manifest(run_dir: str | Path) -> dict[str, Any]:
    """The run's manifest. One that says "running" while the process that wrote it is gone (killed
    outright: SIGKILL, out of memory, a crash) is returned, and rewritten, as ``incomplete`` with that
    reason (``check_alive``)."""
    path = Path(run_dir) / MANIFEST
    return check_alive(_read_json(path), path)


RUNNING = "running"
"""The ``reason`` of an ``incomplete`` manifest while its run is in progress."""


def _start_ticks(pid: int) -> int | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux ``/proc``), else None: with the
    pid it tells the writer from a later process that reused its pid."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return int(stat[stat.rindex(")") + 2 :].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def process_identity() -> dict[str, Any]:
    """This process, as a running manifest records it: pid, host and (Linux) start ticks."""
    return {"pid": os.getpid(), "host": socket.gethostname(), "start_ticks": _start_ticks(os.getpid())}


def process_gone(process: Any) -> bool:
    """Whether the process a running manifest records has certainly ended: on this host, and its pid is
    free or belongs to a process started at another time. A process on another host is not judged."""
    if not isinstance(process, dict) or process.get("host") != socket.gethostname():
        return False
    pid = process.get("pid")
    if isinstance(pid, bool) or not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass
    recorded, now = process.get("start_ticks"), _start_ticks(pid)
    return recorded is not None and now is not None and recorded != now


def killed_reason(process: dict[str, Any]) -> str:
    return (
        f"killed (SIGKILL, out of memory or a crash): the process writing this run, pid "
        f"{process.get('pid')} on {process.get('host')}, ended without finishing it; the logs hold what "
        "reached the disk before"
    )


def check_alive(document: dict[str, Any], path: Path | None = None) -> dict[str, Any]:
    """``document`` (a manifest), marked ``incomplete`` with the reason ``killed (...): ...`` when it says
    running and its process is gone; rewritten at ``path`` then, if given and writable."""
    if not isinstance(document, dict) or document.get("reason") != RUNNING:
        return document
    process = document.get("process")
    if not process_gone(process):
        return document
    document = {**document, "status": "incomplete", "reason": killed_reason(process)}
    if path is not None:
        with contextlib.suppress(OSError):
            atomic_write_json(path, document)
    return document


def end_reason(error: BaseException) -> str:
    """The manifest's ``reason`` for a run ended abnormally by ``error``."""
    from soarlab.errors import short_text

    if isinstance(error, KeyboardInterrupt):
        return "interrupted by the user (Ctrl-C)"
    if isinstance(error, SoarlabError):
        return f"error: {error}"
    return f"error: {type(error).__name__}: {short_text(str(error), 1000)}"


def non_finite_state(traj: Any, state_columns: Sequence[str]) -> str:
    """A description of the first non-finite value (NaN or inf) among a trajectory's state columns, or
    ``""`` if there is none."""
    columns = [name for name in state_columns if name in traj]
    values = traj[columns].to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if not bad.any():
        return ""
    row, column = (int(i[0]) for i in np.nonzero(bad))
    t_s = traj["t_s"].iloc[row] if "t_s" in traj else float("nan")
    return (
        f"the flight produced a non-finite state: {columns[column]} = {values[row, column]} at t = {t_s:g} s "
        f"(log row {row}); the scenario's values let the model overflow"
    )


def mark_ended(run_dir: str | Path, reason: str) -> None:
    """Rewrite ``run_dir``'s manifest as ``incomplete`` with ``reason`` if it still says running (a
    writer that ended abnormally without saying so); nothing if there is none or it is finished."""
    path = Path(run_dir) / MANIFEST
    with contextlib.suppress(OSError, ValueError, SoarlabError):
        document = _read_json(path)
        if isinstance(document, dict) and document.get("reason") == RUNNING:
            atomic_write_json(path, {**document, "status": "incomplete", "reason": reason})


_WATCHDOG = """
import json, os, sys
path, pid = sys.argv[1], int(sys.argv[2])
sys.stdin.buffer.read()  # returns when the watched process closes the pipe or dies
try:
    with open(path, encoding="utf-8") as handle:
        document = json.load(handle)
except (OSError, ValueError):
    sys.exit(0)
process = document.get("process") or {}
if document.get("reason") == "running" and process.get("pid") == pid:
    document.update(status="incomplete", reason=sys.argv[3])
    tmp = path + ".watchdog.tmp"
    with open(tmp, "w", encoding="utf-8") as handle:
        json.dump(document, handle, indent=2)
        handle.write("\\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
"""


@contextlib.contextmanager
def manifest_watchdog(run_dir: str | Path, name: str = MANIFEST) -> Iterator[None]:
    """While inside, a small separate process watches this one; if this one dies (SIGKILL included)
    leaving ``run_dir``'s manifest "running", the watchdog rewrites it as ``incomplete`` with the reason
    ``killed (...): ...``. It wakes when the pipe to it closes, which the kernel does for a dead process. A
    machine that goes down takes the watchdog too: ``read_manifest`` then tells from the pid. ``name``:
    the manifest's file name in ``run_dir`` (a batch's is ``batch_manifest.json``)."""
    path = Path(run_dir) / name
    try:
        watchdog = subprocess.Popen(
            [
                sys.executable,
                "-I",
                "-c",
                _WATCHDOG,
                str(path),
                str(os.getpid()),
                killed_reason(process_identity()),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            close_fds=True,
        )
    except OSError:
        watchdog = None  # no watchdog: read_manifest still recognises the dead run
    try:
        yield
    finally:
        if watchdog is not None:
            with contextlib.suppress(OSError):
                watchdog.stdin.close()
            with contextlib.suppress(subprocess.TimeoutExpired):
                watchdog.wait(timeout=10)


def read_summary(run_dir: str | Path) -> dict[str, Any]:
    return _read_json(Path(run_dir) / SUMMARY)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SoarlabError(f"{path}: not found (is this a soarlab run directory?)") from None
    except OSError as error:
        raise SoarlabError(f"{path}: cannot read ({error.strerror})") from None
    except ValueError as error:  # not UTF-8, or not JSON
        raise SoarlabError(f"{path}: not a JSON document ({str(error)[:200]})") from None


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
    """The manifest document; a running one (``reason`` ``RUNNING``) records this process
    (``process_identity``), so that a reader can tell when it died without finishing."""
    if reason == RUNNING:
        extra = {"process": process_identity(), **extra}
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
    from soarlab.errors import short_text

    path = Path(out)
    prefix = f"{option} {short_text(path if shown is None else shown)}: "
    try:
        existing = path
        while not existing.exists():
            existing = existing.parent
    except (OSError, ValueError) as error:  # a name too long, or holding a NUL byte
        reason = error.strerror if isinstance(error, OSError) else str(error)
        raise ParameterError(f"{prefix}not a usable path ({reason})") from None
    where = "" if shown is None and existing == path else f"{short_text(existing)} "
    if not existing.is_dir():
        raise ParameterError(f"{prefix}{where}is a file, expected a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ParameterError(f"{prefix}{where}is not writable, expected a writable directory")
    try:  # what the permissions do not tell: a read-only or pseudo file system (/proc), a full disk
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".soarlab-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        raise ParameterError(
            f"{prefix}{where}cannot be written ({error.strerror}); expected a writable directory"
        ) from None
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


_NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._+-=")
_NAME_LIMIT = 120


def run_dir_name(
    scenario_id: str, backend: str, controller: str, seed: int, overrides: Sequence[str] = ()
) -> str:
    """The default run directory's name: ``<id>-<backend>-<controller>-seed<seed>``, then each ``--set``
    override as ``KEY=VALUE`` (characters unsafe in a file name as ``_``), so that runs of one scenario
    that differ say how in their names. When the overrides would make the name longer than 120
    characters they are replaced by the first 8 hex digits of their SHA-256 (the manifest holds the
    resolved scenario either way). Exact repeats get ``-2``, ``-3``, ... from ``prepare_run_dir``."""
    import hashlib

    base = f"{scenario_id}-{backend}-{controller}-seed{seed}"
    if not overrides:
        return base
    spelled = "-".join("".join(c if c in _NAME_CHARS else "_" for c in text) for text in overrides)
    if len(base) + 1 + len(spelled) <= _NAME_LIMIT:
        return f"{base}-{spelled}"
    digest = hashlib.sha256("\0".join(overrides).encode("utf-8")).hexdigest()[:8]
    return f"{base}-set{digest}"


def refuse_foreign_contents(
    path: Path,
    marker: str,
    what: str,
    advice: str = "choose another directory",
    *,
    ignored: Callable[[Path], bool] = lambda entry: False,
) -> None:
    """Refuse an output directory that holds anything (but what ``ignored`` passes over) while lacking
    the ``marker`` file its owner writes first: a run's, a batch's or a comparison's files would be
    written in among someone else's. The caller has already handled a directory with its marker."""
    held = sorted(entry.name for entry in path.iterdir() if not ignored(entry)) if path.is_dir() else []
    if held:
        raise SoarlabError(
            f"--out {path}: not empty ({', '.join(held[:5])}{', ...' if len(held) > 5 else ''}) and not a "
            f"{what} (no {marker}); {advice}"
        )


def prepare_run_dir(out: str | Path | None, default_name: str, *, root: str | Path = "runs") -> Path:
    """Create the run directory. A default name never overwrites: a numeric suffix is added. An explicit
    directory must be new or empty, so nothing already written is lost."""
    if out is not None:
        path = check_out_dir(out)
        if (path / MANIFEST).exists():
            raise SoarlabError(f"--out {path}: already holds a run (manifest.json); choose another directory")
        refuse_foreign_contents(path, MANIFEST, "soarlab run directory", "choose a new or empty directory")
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
