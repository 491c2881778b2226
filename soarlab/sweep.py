"""Sweeps: a grid of scenario keys x seeded roll-outs, flown by a process pool or a Dask cluster.

A sweep file names a scenario, a ``grid`` (dotted scenario keys -> lists of values), the number of
roll-outs per grid point (``seeds``) and optional ``overrides`` (``KEY=VALUE``) applied to every cell.
Cell ``c`` is the ``c``-th point of the Cartesian product of the grid, in file order (last key
fastest). Roll-out ``i`` of a cell is ``soarlab.batch.rollout_scenario(cell, i)``, so its row equals
``soarlab.batch.run_rollout(cell, i, dir)``'s whatever the executor, worker count or retries.

The result is one tidy table: a row per roll-out, sorted by ``(cell, rollout)``, with columns ``cell``,
each swept key (named by its dotted key), ``rollout``, ``seed`` and the rest of the batch row. Neither a
wall-clock value nor how the executor fared enters the table, so it is reproducible bytewise. The
retries (how many times a roll-out was started again because its worker died, once per failed attempt)
go to the sweep manifest next to the table, ``<table stem>.manifest.json``.
"""

from __future__ import annotations

import copy
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import re
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

from soarlab.batch import RolloutFn, default_rollout_fn, rollout_scenario
from soarlab.errors import ParameterError, ScenarioError, SoarlabError, short, short_text
from soarlab.scenario.load import apply_overrides, format_validation_error, read_yaml, validate_mapping
from soarlab.scenario.schema import Scenario

EXECUTORS: Final = ("process", "dask")
FIXED_COLUMNS: Final = ("cell", "rollout", "seed")
MAX_SEEDS: Final = 100_000
MAX_CELLS: Final = 10_000
MAX_TASKS: Final = 1_000_000
"""Bounds of a sweep: roll-outs per cell, grid points, and roll-outs in all (each one a row in memory)."""
MANIFEST_SUFFIX: Final = ".manifest.json"
DASK_CONNECT_TIMEOUT_S: Final = 10.0
TABLE_SUFFIX: Final = ".parquet"
TABLE_METADATA_KEY: Final = "soarlab.sweep"

Task = tuple[int, int]
"""``(cell, roll-out index)``."""


class SweepFile(BaseModel):
    """The sweep file's schema; unknown keys are rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scenario: str = Field(min_length=1)
    grid: dict[str, list[int | float | str | bool]] = Field(min_length=1)
    seeds: StrictInt = Field(ge=1, le=MAX_SEEDS)
    overrides: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _bounded(self) -> SweepFile:
        cells = math.prod(len(values) for values in self.grid.values())
        if cells * self.seeds > MAX_TASKS:
            raise ValueError(
                f"seeds: {cells} grid point(s) x {self.seeds} seeds = {cells * self.seeds} roll-outs, "
                f"expected at most {MAX_TASKS}"
            )
        return self

    @field_validator("grid", mode="before")
    @classmethod
    def _grid_shape(cls, grid: Any) -> Any:
        """The grid's shape, before pydantic's own messages (``expected 1 items``, ``valid list``) would
        describe it in its terms instead of the sweep file's."""
        if not isinstance(grid, dict):
            raise ValueError(
                f"expected a mapping of dotted scenario keys to lists of values, got {short(grid)}"
            )
        if not grid:
            raise ValueError(
                "expected at least one dotted scenario key with a list of values, got an empty grid"
            )
        for key, values in grid.items():
            if not isinstance(values, list):
                raise ValueError(f"grid key {short(key)}: expected a list of values, got {short(values)}")
        return grid

    @field_validator("grid")
    @classmethod
    def _check_grid(cls, grid: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in grid.items():
            if not values:
                raise ValueError(f"grid key {key!r}: expected a non-empty list of values")
            if key in (*FIXED_COLUMNS, "retries") or not all(key.split(".")):
                raise ValueError(f"grid key {short(key)}: expected a dotted scenario key")
        cells = math.prod(len(values) for values in grid.values())
        if cells > MAX_CELLS:
            raise ValueError(
                f"{cells} grid points ({' x '.join(str(len(v)) for v in grid.values())}), expected at most "
                f"{MAX_CELLS}"
            )
        return grid


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the swept keys, each cell's values and scenario, and the roll-outs per cell."""

    source: Path
    scenario_path: Path
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]
    cells: tuple[Scenario, ...]
    seeds: int

    def tasks(self) -> list[Task]:
        return [(cell, i) for cell in range(len(self.cells)) for i in range(self.seeds)]


def _set_key(raw: dict[str, Any], key: str, value: Any) -> None:
    node = raw
    parts = key.split(".")
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ScenarioError(f"grid key {key}: {'.'.join(parts[: depth + 1])} is {child!r}, not a mapping")
        node = child
    node[parts[-1]] = value


def _resolve_scenario_path(source: Path, name: str) -> Path:
    for candidate in (source.parent / name, Path(name)):
        try:
            if candidate.exists():
                return candidate
        except (OSError, ValueError):  # a name too long, or holding a NUL
            break
    raise ScenarioError(f"{source}: scenario: {short(name)} found neither next to the sweep file nor here")


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file and build (and check) every cell's scenario, before any flight.

    A bad grid key or value raises ScenarioError naming the key (the scenario schema rejects unknown
    keys; ``soarlab.sim.build`` checks controller and aircraft parameters).
    """
    from soarlab.batch import build_flight

    source = Path(path)
    try:
        spec = SweepFile.model_validate(read_yaml(source, "sweep file"))
    except ValidationError as error:
        message = format_validation_error(error, short_text(source), model=SweepFile)
        raise ScenarioError(message.replace(": invalid scenario", ": invalid sweep file", 1)) from None
    scenario_path = _resolve_scenario_path(source, spec.scenario)
    base = apply_overrides(read_yaml(scenario_path), spec.overrides, origin=f"{source}: overrides")
    keys = tuple(spec.grid)
    values = tuple(itertools.product(*(spec.grid[key] for key in keys)))
    cells = []
    for index, point in enumerate(values):
        raw = copy.deepcopy(base)
        for key, value in zip(keys, point, strict=True):
            _set_key(raw, key, value)
        where = short_text(", ".join(f"{key}={value!r}" for key, value in zip(keys, point, strict=True)))
        try:
            cell = validate_mapping(raw, f"{source} grid cell {index} ({where})")
            build_flight(rollout_scenario(cell, 0))
        except SoarlabError as error:
            if isinstance(error, ScenarioError) and str(error).startswith(str(source)):
                raise
            raise ScenarioError(f"{source} grid cell {index} ({where}): {error}") from None
        cells.append(cell)
    return Sweep(source, scenario_path, keys, values, tuple(cells), spec.seeds)


# -- one roll-out (what runs in a worker) ---------------------------------------------------------------


def fly_task(
    rollout_fn: RolloutFn,
    scenario: Scenario,
    index: int,
    logs_dir: str | None,
    started: tuple[str, Task] | None = None,
) -> dict[str, Any]:
    """Fly roll-out ``index`` of ``scenario`` into a fresh temporary directory and return its row; the
    directory is deleted unless ``logs_dir`` is given, to which it is then moved as ``NNN/``.

    ``started`` (on a Dask worker): the name of a Dask queue and the task, put on the queue as the
    attempt starts and again as it ends, so the client counts the attempts that failed (``_run_dask``)."""
    from soarlab import runs

    if started is not None:
        _report(*started, "start")
    tmp = Path(tempfile.mkdtemp(prefix="soarlab-sweep-"))
    try:
        with runs.scratch_logs():  # a failed roll-out is flown again, not read
            row = rollout_fn(scenario, index, tmp)
        if logs_dir is not None:
            target = Path(logs_dir) / f"{index:03d}"
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(target, ignore_errors=True)
            shutil.move(str(tmp), target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if started is not None:
        _report(*started, "end")
    return row


# -- executors ---------------------------------------------------------------------------------------------


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return value


def _report(queue_name: str, task: Task, event: str) -> None:
    """Put ``(task, event)`` on the Dask queue ``queue_name``; a worker that cannot only loses the count."""
    try:
        from distributed import Queue

        Queue(queue_name).put([*task, event])
    except Exception:  # the count is only lost, not the roll-out
        return


def _give_up(task: Task, retries: int, error: BaseException) -> SoarlabError:
    return SoarlabError(
        f"cell {task[0]} roll-out {task[1]}: failed after {retries} retries ({type(error).__name__}: {error})"
    )


def _run_process_pool(
    call: Callable[[Task], Any],
    tasks: Sequence[Task],
    workers: int,
    max_retries: int,
    on_done: Callable[[Task], None] | None = None,
) -> tuple[dict[Task, dict[str, Any]], dict[Task, int]]:
    """Fly ``tasks`` in a pool of ``workers`` spawned processes, at most ``workers`` in flight, so a
    task in flight when the pool breaks (a worker died) was really running: it is retried, the pool
    recreated and the unfinished tasks resubmitted."""
    rows: dict[Task, dict[str, Any]] = {}
    retries = dict.fromkeys(tasks, 0)
    queue = list(tasks)
    context = multiprocessing.get_context("spawn")
    while queue:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
        in_flight: dict[Any, Task] = {}
        broken = False
        try:
            while (queue or in_flight) and not broken:
                while queue and len(in_flight) < workers:
                    task = queue.pop(0)
                    in_flight[pool.submit(*call(task))] = task
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in done:
                    task = in_flight.pop(future)
                    try:
                        rows[task] = future.result()
                        if on_done is not None:
                            on_done(task)
                    except BrokenProcessPool as error:
                        broken = True
                        _retry(task, retries, max_retries, error)
                        queue.append(task)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        for future, task in in_flight.items():
            if future.done() and not future.cancelled() and future.exception() is None:
                rows[task] = future.result()
                if on_done is not None:
                    on_done(task)
                continue
            _retry(task, retries, max_retries, BrokenProcessPool("a worker process died"))
            queue.append(task)
        queue.sort()
    return rows, retries


def _retry(task: Task, retries: dict[Task, int], max_retries: int, error: BaseException) -> None:
    if retries[task] >= max_retries:
        raise _give_up(task, retries[task], error) from None
    retries[task] += 1


def connect_scheduler(scheduler: Any, option: str = "--scheduler") -> tuple[Any, bool]:
    """``(client, owned)``: ``scheduler`` itself if it is a ``distributed.Client``, else a new client of
    the address ``tcp://HOST:PORT`` (or ``tls://``, ``inproc://``, ``ucx://``), connected within
    ``DASK_CONNECT_TIMEOUT_S``. A malformed or unreachable address is a ParameterError naming ``option``."""
    try:
        from distributed import Client
    except ImportError:
        raise SoarlabError(
            "--executor dask: the 'distributed' package is not installed; "
            "pip install 'dask[distributed]' (or soarlab's test extra)"
        ) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    expected = "expected tcp://HOST:PORT (a Dask scheduler's address)"
    if not isinstance(scheduler, str):
        raise ParameterError(f"{option}: {expected}, got {short(scheduler)}")
    match = re.fullmatch(
        r"(tcp|tls|ucx)://(?P<host>[A-Za-z0-9_.\-]+|\[[0-9A-Fa-f:]+\]):(?P<port>\d{1,5})", scheduler
    )
    if not match or not 0 < int(match["port"]) < 65536:
        raise ParameterError(f"{option}: {expected}, got {short(scheduler)}")
    try:
        client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
    except Exception as error:  # refused, timed out, or something else answering (a garbled handshake)
        raise ParameterError(
            f"{option} {short_text(scheduler)}: cannot connect within {DASK_CONNECT_TIMEOUT_S:g} s "
            f"({type(error).__name__}: {short_text(str(error), 200)}); is a Dask scheduler running there?"
        ) from None
    return client, True


def _run_dask(
    call: Callable[[Task], Any],
    tasks: Sequence[Task],
    scheduler: Any,
    max_retries: int,
    on_done: Callable[[Task], None] | None = None,
) -> tuple[dict[Task, dict[str, Any]], dict[Task, int]]:
    """Fly ``tasks`` on a Dask cluster (``scheduler``: an address or a ``distributed.Client``).

    A task's retries are its attempts that started and never ended, each counted once: every attempt
    puts the task on a Dask queue as it starts and as it ends (``fly_task``). So a task re-run after
    its worker died under it counts once per death, whether the scheduler re-ran it by itself
    (``distributed.scheduler.allowed-failures``, the client seeing no error) or the client resubmitted
    it; a task merely queued on the dead worker, or finished there with its result lost with the
    worker, failed in nothing and counts nothing, though it is flown again. A future that errors for
    a reason other than a SoarlabError (a KilledWorker, a closed connection) is resubmitted here, at
    most ``max_retries`` times. Where the queue is not available, the count falls back to the
    resubmissions here plus the scheduler's record of the deaths (``_scheduler_reruns``)."""
    import uuid

    from distributed import Queue, as_completed

    client, owned = connect_scheduler(scheduler)
    rows: dict[Task, dict[str, Any]] = {}
    retries = dict.fromkeys(tasks, 0)  # resubmissions here, which max_retries bounds
    by_scheduler = dict.fromkeys(tasks, 0)
    queue_name = f"soarlab-sweep-starts-{uuid.uuid4().hex}"
    try:
        try:
            starts_queue = Queue(queue_name, client=client)
        except Exception:  # a scheduler without queues: the fallback count
            starts_queue = None

        def submit(task: Task) -> Any:
            fn, *args = call(task)
            started = (queue_name, task) if starts_queue is not None else None
            return client.submit(fn, *args, started, pure=False)

        futures = {submit(task): task for task in tasks}
        pending = as_completed(list(futures))
        done = {}
        for future in pending:
            task = futures.pop(future)
            try:
                rows[task] = future.result()
                if on_done is not None:
                    on_done(task)
                done[task] = future
            except SoarlabError:
                raise
            except Exception as error:
                _retry(task, retries, max_retries, error)
                # A KilledWorker follows allowed-failures + 1 deaths: all but the last were re-run.
                deaths = _scheduler_reruns(client, [future.key]).get(future.key, 0)
                by_scheduler[task] += max(deaths - 1, 0)
                again = submit(task)
                futures[again] = task
                pending.add(again)
        reruns = _scheduler_reruns(client, [future.key for future in done.values()])
        for task, future in done.items():
            by_scheduler[task] += reruns.get(future.key, 0)
        starts = _drain_starts(starts_queue)
    finally:
        if owned:
            client.close()
    if starts is not None and all(starts.get(task, (0, 0))[1] >= 1 for task in tasks):
        return rows, {task: max(starts[task][0] - starts[task][1], 0) for task in tasks}
    return rows, {task: retries[task] + by_scheduler[task] for task in tasks}


def _drain_starts(queue: Any) -> dict[Task, tuple[int, int]] | None:
    """How many attempts of each task started and ended, from the Dask queue; None if it cannot be read."""
    if queue is None:
        return None
    counts: dict[Task, tuple[int, int]] = {}
    try:
        size = queue.qsize()
        items = queue.get(batch=size) if size else []
    except Exception:
        return None
    for cell, index, event in items:
        task = (int(cell), int(index))
        started, ended = counts.get(task, (0, 0))
        counts[task] = (started + (event == "start"), ended + (event == "end"))
    return counts


def _scheduler_reruns(client: Any, keys: list[Any]) -> dict[Any, int]:
    """How many workers died running each task (the scheduler's ``TaskState.suspicious``), for tasks
    still held by the client; nothing where the scheduler does not answer (``run_on_scheduler``
    refused, or a scheduler without that count), so those retries then go uncounted."""

    def count(dask_scheduler: Any, keys: list[Any]) -> dict[Any, int]:
        tasks = dask_scheduler.tasks
        return {key: int(getattr(tasks.get(key), "suspicious", 0)) for key in keys if key in tasks}

    try:
        return client.run_on_scheduler(count, keys=keys)
    except Exception:  # a secured or older scheduler: the count is only lost, not the sweep
        return {}


# -- the sweep ---------------------------------------------------------------------------------------------


def run_sweep(
    sweep: Sweep,
    *,
    executor: str = "process",
    workers: int = 1,
    scheduler: Any = None,
    max_retries: int = 2,
    keep_logs: str | Path | None = None,
    rollout_fn: RolloutFn | None = None,
):
    """Fly every ``(cell, roll-out)`` of ``sweep`` and return the tidy table (a pyarrow Table).

    ``executor`` "process" uses ``workers`` spawned processes; "dask" uses the cluster at
    ``scheduler`` (``tcp://HOST:8786`` or a ``distributed.Client``). ``rollout_fn`` (picklable, the
    signature of ``soarlab.batch.run_rollout``) defaults to ``default_rollout_fn`` of each cell.
    ``keep_logs``: a directory (shared with the workers) that keeps every roll-out's run directory
    as ``cellCCC/NNN/``.
    """
    return fly_sweep(
        sweep,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        max_retries=max_retries,
        keep_logs=keep_logs,
        rollout_fn=rollout_fn,
    ).table


@dataclass(frozen=True)
class SweepRun:
    """A flown sweep: its table and, kept out of the table, each roll-out's retries."""

    table: Any
    retries: dict[Task, int]
    executor: str

    def manifest(self, sweep: Sweep) -> dict[str, Any]:
        """What the sweep manifest records: the sweep's identity, the executor and the retries (only the
        roll-outs retried, as ``{"cell", "rollout", "retries"}``) and their total."""
        retried = [
            {"cell": cell, "rollout": index, "retries": count}
            for (cell, index), count in sorted(self.retries.items())
            if count
        ]
        return {
            **_identity(sweep),
            "executor": self.executor,
            "rollouts": len(self.retries),
            "rollouts_retried": len(retried),
            "retries_total": sum(self.retries.values()),
            "retried": retried,
        }


def fly_sweep(
    sweep: Sweep,
    *,
    executor: str = "process",
    workers: int = 1,
    scheduler: Any = None,
    max_retries: int = 2,
    keep_logs: str | Path | None = None,
    rollout_fn: RolloutFn | None = None,
    on_done: Callable[[Task], None] | None = None,
) -> SweepRun:
    """``run_sweep``, returning the table with the retries (``SweepRun``); ``on_done(task)`` is called as
    each ``(cell, roll-out)`` finishes (a progress bar's tick)."""
    if executor not in EXECUTORS:
        raise ParameterError(f"executor: expected one of {EXECUTORS}, got {short(executor)}")
    _check_count("max_retries", max_retries, 0)
    logs_dir = None if keep_logs is None else str(Path(keep_logs).resolve())
    fns = [rollout_fn or default_rollout_fn(cell) for cell in sweep.cells]

    def call(task: Task) -> tuple[Any, ...]:
        cell, index = task
        cell_logs = None if logs_dir is None else f"{logs_dir}/cell{cell:03d}"
        return (fly_task, fns[cell], sweep.cells[cell], index, cell_logs)

    tasks = sweep.tasks()
    if executor == "process":
        rows, retries = _run_process_pool(
            call, tasks, _check_count("workers", workers, 1), max_retries, on_done
        )
    else:
        if scheduler is None:
            raise ParameterError("--scheduler: the dask executor needs a scheduler address, got none")
        rows, retries = _run_dask(call, tasks, scheduler, max_retries, on_done)
    return SweepRun(sweep_table(sweep, rows), dict(retries), executor)


def sweep_table(sweep: Sweep, rows: Mapping[Task, dict[str, Any]]):
    """The tidy table of finished rows, sorted by ``(cell, rollout)``. Column types follow the first
    row (int, str, float) as in ``soarlab.batch``; swept columns are inferred from their values."""
    import pyarrow as pa

    order = sorted(rows)
    first = rows[order[0]]
    columns = ["cell", *sweep.keys, "rollout", "seed"]
    columns += [key for key in first if key not in columns]
    for task in order[1:]:
        columns += [key for key in rows[task] if key not in columns]
    arrays = {"cell": pa.array([task[0] for task in order], type=pa.int64())}
    for position, key in enumerate(sweep.keys):
        arrays[key] = pa.array([sweep.values[task[0]][position] for task in order])
    arrays["rollout"] = pa.array([task[1] for task in order], type=pa.int64())
    arrays["seed"] = pa.array([int(rows[task]["seed"]) for task in order], type=pa.int64())
    for key in columns[len(arrays) :]:
        sample = first.get(key)
        kind = (
            pa.string()
            if isinstance(sample, str)
            else pa.int64()
            if isinstance(sample, int) and not isinstance(sample, bool)
            else pa.float64()
        )
        arrays[key] = pa.array([rows[task].get(key, math.nan) for task in order], type=kind)
    return pa.table(arrays)


def sweep_digest(sweep: Sweep) -> str:
    """The sha256 of what determines a sweep's table: the swept keys and values, every cell's resolved
    scenario and the roll-outs per cell (not the sweep file's path)."""
    from soarlab.scenario.load import scenario_to_dict

    document = {
        "keys": list(sweep.keys),
        "values": [list(point) for point in sweep.values],
        "seeds": sweep.seeds,
        "cells": [scenario_to_dict(cell) for cell in sweep.cells],
    }
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode("utf-8")).hexdigest()


def _identity(sweep: Sweep) -> dict[str, Any]:
    digest = sweep_digest(sweep)
    return {"sweep_sha256": digest, "keys": list(sweep.keys), "cells": len(sweep.cells), "seeds": sweep.seeds}


def _describe(identity: Mapping[str, Any]) -> str:
    keys = ", ".join(map(str, identity.get("keys", [])))
    return f"grid {keys}: {identity.get('cells')} cell(s) x {identity.get('seeds')} roll-out(s)"


def check_table_path(path: str | Path, sweep: Sweep | None = None, option: str = "--out") -> Path:
    """Refuse, before anything flies, a table path that cannot take the table: a directory, a suffix
    other than ``.parquet``, a parent that is a file or not writable, or (given ``sweep``) an existing
    file that is not the table of this very sweep, which would be lost. ParameterError names ``option``,
    the path and what was expected."""
    from soarlab import runs

    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{option} {path}: is a directory, expected a {TABLE_SUFFIX} file path")
    if path.suffix != TABLE_SUFFIX:
        raise ParameterError(
            f"{option} {path}: suffix {path.suffix or '(none)'!r}, expected a {TABLE_SUFFIX} file path "
            "(the sweep table is written as Parquet only)"
        )
    runs.check_out_dir(path.parent, option, shown=path)
    if sweep is None:
        return path
    if not path.exists():
        _refuse_foreign_companions(path, sweep, option)
        return path
    stored = _stored_identity(path)
    if stored is not None and stored.get("sweep_sha256") == sweep_digest(sweep):
        return path  # this sweep's own table: flying it again gives the same rows
    if stored is None:
        what = "does not record which sweep wrote it (not a soarlab sweep table, or an older one)"
    elif _describe(stored) == _describe(_identity(sweep)):
        before = str(stored.get("sweep_sha256"))[:12]
        what = (
            f"holds the table of a different sweep of the same shape ({_describe(stored)}: another "
            f"scenario, overrides or grid values; sweep_sha256 {before} stored, "
            f"{sweep_digest(sweep)[:12]} now)"
        )
    else:
        what = f"holds the table of a different sweep ({_describe(stored)})"
    raise ParameterError(
        f"{option} {path}: {what}; expected a new path or this sweep's own table "
        f"({_describe(_identity(sweep))}): choose another {option} or delete the file"
    )


def _refuse_foreign_companions(path: Path, sweep: Sweep, option: str) -> None:
    """A new table's manifest and figure (``<stem>.manifest.json``, ``<stem>.png``) are written beside
    it: refuse when either already exists and is not this sweep's (its manifest names another sweep, or
    there is none), since it would be replaced."""
    manifest = manifest_path(path)
    try:
        recorded = json.loads(manifest.read_text(encoding="utf-8")).get("sweep_sha256")
    except (OSError, ValueError, AttributeError):
        recorded = None
    if recorded == sweep_digest(sweep):
        return  # this sweep's own, left by a run stopped before its table
    for companion in (manifest, figure_path(path)):
        if companion.exists():
            raise ParameterError(
                f"{option} {path}: {companion.name} already exists beside it and is not this sweep's "
                f"(it would be replaced); choose another {option} or move that file"
            )


def _stored_identity(path: Path) -> dict[str, Any] | None:
    """The sweep identity a table written by ``write_table`` carries, or None for any other file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        metadata = pq.read_schema(path).metadata or {}
        stored = json.loads(metadata[TABLE_METADATA_KEY.encode()])
    except (OSError, pa.ArrowException, KeyError, ValueError):
        return None
    return stored if isinstance(stored, dict) else None


def manifest_path(table_path: str | Path) -> Path:
    """The sweep manifest next to the table: ``<stem>.manifest.json``."""
    table_path = Path(table_path)
    return table_path.with_name(f"{table_path.stem}{MANIFEST_SUFFIX}")


def figure_path(table_path: str | Path) -> Path:
    """The sweep figure next to the table: ``<stem>.png``."""
    return Path(table_path).with_suffix(".png")


def write_manifest(run: SweepRun, table_path: str | Path, sweep: Sweep) -> Path:
    """Write the sweep manifest (``SweepRun.manifest``) next to the table, atomically."""
    from soarlab.runs import atomic_write_json

    return atomic_write_json(manifest_path(table_path), run.manifest(sweep))


def write_table(table: Any, path: str | Path, sweep: Sweep | None = None) -> Path:
    """Write the table as Parquet (zstd), atomically, after ``check_table_path``; the same table gives
    the same bytes. Given ``sweep``, the table's schema metadata records which sweep it holds
    (``sweep_digest``, keys, cells, seeds), so a later sweep refuses to replace it unless it is the same."""
    import pyarrow.parquet as pq

    from soarlab.runs import atomic_write_bytes, make_out_dir

    path = check_table_path(path, sweep)
    make_out_dir(path.parent)
    if sweep is not None:
        identity = json.dumps(_identity(sweep), sort_keys=True)
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), TABLE_METADATA_KEY: identity})
    buffer = io.BytesIO()
    pq.write_table(table, buffer, compression="zstd")
    return atomic_write_bytes(path, buffer.getvalue())


__all__ = [
    "EXECUTORS",
    "Sweep",
    "SweepFile",
    "check_table_path",
    "fly_sweep",
    "fly_task",
    "load_sweep",
    "run_sweep",
    "sweep_digest",
    "sweep_table",
    "write_manifest",
    "write_table",
]
