"""Sweeps: a grid of scenario keys x seeded roll-outs, flown by a process pool or a Dask cluster.

A sweep file names a scenario, a ``grid`` (dotted scenario keys -> lists of values), the number of
roll-outs per grid point (``seeds``) and optional ``overrides`` (``KEY=VALUE``) applied to every cell.
Cell ``c`` is the ``c``-th point of the Cartesian product of the grid, in file order (last key
fastest). Roll-out ``i`` of a cell is ``soarlab.batch.rollout_scenario(cell, i)``, so its row equals
``soarlab.batch.run_rollout(cell, i, dir)``'s whatever the executor, worker count or retries.

The result is one tidy table: a row per roll-out, sorted by ``(cell, rollout)``, with columns ``cell``,
each swept key (named by its dotted key), ``rollout``, ``seed``, ``retries`` (how many times the
roll-out was resubmitted because its worker died) and the rest of the batch row. No wall-clock value
enters the table, so it is reproducible bytewise.
"""

from __future__ import annotations

import copy
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from soarlab.batch import RolloutFn, default_rollout_fn, rollout_scenario
from soarlab.errors import ParameterError, ScenarioError, SoarlabError
from soarlab.scenario.load import apply_overrides, format_validation_error, read_yaml, validate_mapping
from soarlab.scenario.schema import Scenario

EXECUTORS: Final = ("process", "dask")
FIXED_COLUMNS: Final = ("cell", "rollout", "seed", "retries")
TABLE_SUFFIX: Final = ".parquet"
TABLE_METADATA_KEY: Final = "soarlab.sweep"

Task = tuple[int, int]
"""``(cell, roll-out index)``."""


class SweepFile(BaseModel):
    """The sweep file's schema; unknown keys are rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scenario: str = Field(min_length=1)
    grid: dict[str, list[int | float | str | bool]] = Field(min_length=1)
    seeds: int = Field(ge=1)
    overrides: list[str] = Field(default_factory=list)

    @field_validator("grid")
    @classmethod
    def _check_grid(cls, grid: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in grid.items():
            if not values:
                raise ValueError(f"grid key {key!r}: expected a non-empty list of values")
            if key in FIXED_COLUMNS or not all(key.split(".")):
                raise ValueError(f"grid key {key!r}: expected a dotted scenario key")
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
        if candidate.exists():
            return candidate
    raise ScenarioError(f"{source}: scenario: {name!r} found neither next to the sweep file nor here")


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file and build (and check) every cell's scenario, before any flight.

    A bad grid key or value raises ScenarioError naming the key (the scenario schema rejects unknown
    keys; ``soarlab.sim.build`` checks controller and aircraft parameters).
    """
    from soarlab import sim

    source = Path(path)
    try:
        spec = SweepFile.model_validate(read_yaml(source))
    except ValidationError as error:
        message = format_validation_error(error, str(source))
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
        where = ", ".join(f"{key}={value!r}" for key, value in zip(keys, point, strict=True))
        try:
            cell = validate_mapping(raw, f"{source} grid cell {index} ({where})")
            sim.build(rollout_scenario(cell, 0))
        except SoarlabError as error:
            if isinstance(error, ScenarioError) and str(error).startswith(str(source)):
                raise
            raise ScenarioError(f"{source} grid cell {index} ({where}): {error}") from None
        cells.append(cell)
    return Sweep(source, scenario_path, keys, values, tuple(cells), spec.seeds)


# -- one roll-out (what runs in a worker) ---------------------------------------------------------------


def fly_task(rollout_fn: RolloutFn, scenario: Scenario, index: int, logs_dir: str | None) -> dict[str, Any]:
    """Fly roll-out ``index`` of ``scenario`` into a fresh temporary directory and return its row; the
    directory is deleted unless ``logs_dir`` is given, to which it is then moved as ``NNN/``."""
    tmp = Path(tempfile.mkdtemp(prefix="soarlab-sweep-"))
    try:
        row = rollout_fn(scenario, index, tmp)
        if logs_dir is not None:
            target = Path(logs_dir) / f"{index:03d}"
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(target, ignore_errors=True)
            shutil.move(str(tmp), target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return row


# -- executors ---------------------------------------------------------------------------------------------


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return value


def _give_up(task: Task, retries: int, error: BaseException) -> SoarlabError:
    return SoarlabError(
        f"cell {task[0]} roll-out {task[1]}: failed after {retries} retries ({type(error).__name__}: {error})"
    )


def _run_process_pool(
    call: Callable[[Task], Any], tasks: Sequence[Task], workers: int, max_retries: int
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
                    except BrokenProcessPool as error:
                        broken = True
                        _retry(task, retries, max_retries, error)
                        queue.append(task)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        for future, task in in_flight.items():
            if future.done() and not future.cancelled() and future.exception() is None:
                rows[task] = future.result()
                continue
            _retry(task, retries, max_retries, BrokenProcessPool("a worker process died"))
            queue.append(task)
        queue.sort()
    return rows, retries


def _retry(task: Task, retries: dict[Task, int], max_retries: int, error: BaseException) -> None:
    if retries[task] >= max_retries:
        raise _give_up(task, retries[task], error) from None
    retries[task] += 1


def _run_dask(
    call: Callable[[Task], Any], tasks: Sequence[Task], scheduler: Any, max_retries: int
) -> tuple[dict[Task, dict[str, Any]], dict[Task, int]]:
    """Fly ``tasks`` on a Dask cluster (``scheduler``: an address or a ``distributed.Client``).

    A task's retries count every time it started again: after a worker died under it, the scheduler
    re-runs it by itself, without the client seeing an error, up to
    ``distributed.scheduler.allowed-failures`` times (3 by default; its count of those deaths,
    ``_scheduler_reruns``, is added); a future that errors for a reason other than a SoarlabError (then
    a KilledWorker, or a closed connection) is resubmitted here, at most ``max_retries`` times."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SoarlabError(
            "--executor dask: the 'distributed' package is not installed; "
            "pip install 'dask[distributed]' (or soarlab's test extra)"
        ) from None

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    rows: dict[Task, dict[str, Any]] = {}
    retries = dict.fromkeys(tasks, 0)  # resubmissions here, which max_retries bounds
    by_scheduler = dict.fromkeys(tasks, 0)
    try:
        futures = {}
        for task in tasks:
            fn, *args = call(task)
            futures[client.submit(fn, *args, pure=False)] = task
        pending = as_completed(list(futures))
        done = {}
        for future in pending:
            task = futures.pop(future)
            try:
                rows[task] = future.result()
                done[task] = future
            except SoarlabError:
                raise
            except Exception as error:
                _retry(task, retries, max_retries, error)
                # A KilledWorker follows allowed-failures + 1 deaths: all but the last were re-run.
                deaths = _scheduler_reruns(client, [future.key]).get(future.key, 0)
                by_scheduler[task] += max(deaths - 1, 0)
                fn, *args = call(task)
                again = client.submit(fn, *args, pure=False)
                futures[again] = task
                pending.add(again)
        reruns = _scheduler_reruns(client, [future.key for future in done.values()])
        for task, future in done.items():
            by_scheduler[task] += reruns.get(future.key, 0)
    finally:
        if client is not scheduler:
            client.close()
    return rows, {task: retries[task] + by_scheduler[task] for task in tasks}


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
    if executor not in EXECUTORS:
        raise ParameterError(f"executor: expected one of {EXECUTORS}, got {executor!r}")
    _check_count("max_retries", max_retries, 0)
    logs_dir = None if keep_logs is None else str(Path(keep_logs).resolve())
    fns = [rollout_fn or default_rollout_fn(cell) for cell in sweep.cells]

    def call(task: Task) -> tuple[Any, ...]:
        cell, index = task
        cell_logs = None if logs_dir is None else f"{logs_dir}/cell{cell:03d}"
        return (fly_task, fns[cell], sweep.cells[cell], index, cell_logs)

    tasks = sweep.tasks()
    if executor == "process":
        rows, retries = _run_process_pool(call, tasks, _check_count("workers", workers, 1), max_retries)
    else:
        if scheduler is None:
            raise ParameterError("scheduler: the dask executor needs a scheduler address, got None")
        rows, retries = _run_dask(call, tasks, scheduler, max_retries)
    return sweep_table(sweep, rows, retries)


def sweep_table(sweep: Sweep, rows: Mapping[Task, dict[str, Any]], retries: Mapping[Task, int]):
    """The tidy table of finished rows, sorted by ``(cell, rollout)``. Column types follow the first
    row (int, str, float) as in ``soarlab.batch``; swept columns are inferred from their values."""
    import pyarrow as pa

    order = sorted(rows)
    first = rows[order[0]]
    columns = ["cell", *sweep.keys, "rollout", "seed", "retries"]
    columns += [key for key in first if key not in columns]
    for task in order[1:]:
        columns += [key for key in rows[task] if key not in columns]
    arrays = {"cell": pa.array([task[0] for task in order], type=pa.int64())}
    for position, key in enumerate(sweep.keys):
        arrays[key] = pa.array([sweep.values[task[0]][position] for task in order])
    arrays["rollout"] = pa.array([task[1] for task in order], type=pa.int64())
    arrays["seed"] = pa.array([int(rows[task]["seed"]) for task in order], type=pa.int64())
    arrays["retries"] = pa.array([retries[task] for task in order], type=pa.int64())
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
    if sweep is None or not path.exists():
        return path
    stored = _stored_identity(path)
    if stored is not None and stored.get("sweep_sha256") == sweep_digest(sweep):
        return path  # this sweep's own table: flying it again gives the same rows
    what = (
        "does not record which sweep wrote it (not a soarlab sweep table, or an older one)"
        if stored is None
        else f"holds the table of a different sweep ({_describe(stored)})"
    )
    raise ParameterError(
        f"{option} {path}: {what}; expected a new path or this sweep's own table "
        f"({_describe(_identity(sweep))}): choose another {option} or delete the file"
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
    "fly_task",
    "load_sweep",
    "run_sweep",
    "sweep_digest",
    "sweep_table",
    "write_table",
]
