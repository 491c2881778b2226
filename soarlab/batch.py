"""Batches of seeded roll-outs of one scenario: parallel, resumable, assembled into one tidy table.

Roll-out ``i`` of a scenario with seed ``s`` is the same scenario flown with the seed
``rollout_seed(s, i)`` (see there); everything random in it (noise, exploration, initial state,
thermals) is spawned from that seed as in a single run, so roll-outs are independent of each other and
of the order, process and worker count they are flown in.

A batch directory holds

- ``batch_manifest.json``: the resolved base scenario, the seed rule, the roll-out count, the status
  and the wall-clock timing (kept here, never in the table, so the table is reproducible bytewise);
- ``batch.parquet`` (or ``batch.csv``): one row per roll-out in index order: ``rollout``, ``seed``,
  ``flight_status``, ``t_end_s``, ``control_steps``, every metric of ``soarlab.metrics.summarise`` and
  ``theta_norm_final`` (NaN for controllers without theta);
- ``rollouts/NNN/``: roll-out NNN's run directory, which exists only once the roll-out has finished:
  ``result.json`` (its table row), ``theta.*`` (theta at ``logging.theta_rate_hz``, for the convergence
  analysis), ``theta_final.json``, ``summary.json``, ``manifest.json``; with ``keep_logs`` also the
  decimated ``trajectory.*`` and ``thermals.*``.

A roll-out is flown into a hidden temporary directory and renamed to ``rollouts/NNN`` when complete,
so after an interruption (Ctrl-C, a killed process) re-running the same batch flies only the missing
roll-outs; the table is always assembled from the persisted results, so a resumed batch gives the same
bytes as an uninterrupted one. A directory holding a batch of a different resolved scenario is refused.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import io
import json
import math
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from soarlab.errors import ParameterError, ScenarioError, SoarlabError, short_text
from soarlab.scenario.rollouts import rollout_scenario, rollout_seed
from soarlab.scenario.schema import Scenario

BATCH_MANIFEST: Final = "batch_manifest.json"
TABLE_NAME: Final = "batch"
ROLLOUTS: Final = "rollouts"
RESULT: Final = "result.json"
LOCK: Final = ".batch.lock"
TABLE_FORMATS: Final = ("parquet", "csv")
BULKY_TABLES: Final = ("trajectory", "thermals")
MAX_ROLLOUTS: Final = 100_000
"""Roll-outs in one batch at most (as in one sweep cell): each is a directory and a table row, and a
batch plans them all before its first flight."""
"""Per-roll-out logs removed unless ``keep_logs``; the theta log is always kept."""
SEED_RULE: Final = (
    "roll-out i flies the scenario with seed = SeedSequence(seed, spawn_key=(k, i)).generate_state(1, "
    "uint64)[0] >> 1, where k is the index of the 'rollouts' purpose in soarlab.seeding.PURPOSES"
)

RolloutFn = Callable[[Scenario, int, Path], dict[str, Any]]

__all__ = ["rollout_scenario", "rollout_seed"]  # re-exported: a batch's roll-outs are defined there


def run_rollout(scenario: Scenario, index: int, out_dir: Path) -> dict[str, Any]:
    """Fly roll-out ``index`` of ``scenario`` into the (existing, empty) run directory ``out_dir``.

    The single function batch workers call (another implementation with the same signature can be
    passed to ``run_batch``). It must write the run directory of ``soarlab.sim.run`` (at least
    ``theta.*`` and ``theta_final.json`` for a learner) and return the roll-out's table row, free of
    wall-clock values: ``rollout``, ``seed``, ``flight_status``, ``t_end_s``, ``control_steps``, the
    metrics of ``soarlab.metrics.summarise`` and ``theta_norm_final``.
    """
    from soarlab import sim

    flown = rollout_scenario(scenario, index)
    result = sim.run(flown, Path(out_dir), progress=False)
    row: dict[str, Any] = {"rollout": int(index), "seed": flown.seed}
    row.update((k, v) for k, v in result.summary.items() if k not in ("wall_time_s", "steps_per_s"))
    row["theta_norm_final"] = _final_theta_norm(Path(out_dir))
    return row


def _final_theta_norm(run_dir: Path) -> float:
    path = run_dir / "theta_final.json"
    if not path.exists():
        return math.nan
    from soarlab.control.features import norm

    return norm(np.ascontiguousarray(json.loads(path.read_text())["theta"], dtype=float).reshape(-1))


# -- building a flight, the same way for every command --------------------------------------------------


def _first_step(scenario: Scenario) -> None:
    """Reset a throwaway copy of the flight and fly its first control step: whatever fails there (a
    trim, a backend's step) fails now, before anything is written. The copy has its own random
    generators, so the flight that is flown afterwards is untouched."""
    from soarlab import sim
    from soarlab.aircraft.base import FlightStatus

    trial = sim.build(scenario)
    state = trial.aircraft.reset(trial.initial)
    command = trial.controller.reset(state)
    if state.status is not FlightStatus.FLYING:
        return  # a start that has already ended is a normal (zero-step) flight end
    physics_dt_s = scenario.timing.control_dt_s / scenario.timing.physics_substeps
    state = trial.aircraft.step(command, physics_dt_s)
    if state.status is FlightStatus.FLYING:
        trial.controller.act(state)
    trial.aircraft.close()


def build_flight(scenario: Scenario, origins: Mapping[str, str] | None = None, *, trial: bool = True):
    """Build ``scenario``'s flight as ``soarlab validate``, ``run``, ``batch`` and ``sweep`` all do:
    ``soarlab.sim.build`` between the checks of ``soarlab.scenario.flyable`` (the warm-start file, the
    JSBSim step multiple), then (``trial``) a first control step of a throwaway copy, so that a scenario
    that validates starts to fly. Errors name the scenario key, or the command-line option that set it
    (``origins``: key -> option). Returns the ``soarlab.sim.Flight``."""
    from soarlab import sim
    from soarlab.scenario.flyable import check_physics_step, check_warm_start, name_option

    try:
        check_warm_start(scenario)
        flight = sim.build(scenario)
        check_physics_step(scenario, flight.aircraft)
        if trial:
            _first_step(scenario)
    except SoarlabError as error:
        raise type(error)(name_option(str(error), origins or {}, scenario.aircraft.options)) from None
    except (OSError, ValueError, ArithmeticError) as error:
        # not soarlab's own error: a library refusing a value the checks above let through
        raise ScenarioError(
            f"scenario {scenario.id!r}: cannot be built: {type(error).__name__}: {short_text(str(error))}"
        ) from None
    return flight


# -- the batch directory ------------------------------------------------------------------------------


def rollout_dir(batch_dir: str | Path, index: int) -> Path:
    return Path(batch_dir) / ROLLOUTS / f"{index:03d}"


def is_finished(batch_dir: str | Path, index: int) -> bool:
    return (rollout_dir(batch_dir, index) / RESULT).exists()


def finished_rollouts(batch_dir: str | Path) -> list[int]:
    """Indices of the persisted (finished) roll-outs, ascending."""
    root = Path(batch_dir) / ROLLOUTS
    if not root.is_dir():
        return []
    return sorted(int(p.name) for p in root.iterdir() if p.name.isdigit() and (p / RESULT).exists())


def read_rollout_table(batch_dir: str | Path, index: int, name: str = "theta"):
    """One table (``theta``, or ``trajectory`` with keep_logs) of a finished roll-out, as a DataFrame."""
    from soarlab import runs

    return runs.read_table(rollout_dir(batch_dir, index), name)


def read_batch(batch_dir: str | Path):
    """The batch table (one row per roll-out) as a pandas DataFrame."""
    from soarlab import runs

    return runs.read_table(batch_dir, TABLE_NAME)


def read_batch_manifest(batch_dir: str | Path) -> dict[str, Any]:
    """The batch manifest; one left "running" by a process that is gone reads as ``incomplete``
    (``soarlab.runs.check_alive``)."""
    from soarlab import runs

    path = Path(batch_dir) / BATCH_MANIFEST
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SoarlabError(f"{batch_dir}: not a soarlab batch directory (no {BATCH_MANIFEST})") from None
    except (OSError, ValueError) as error:
        raise SoarlabError(f"{path}: cannot read the batch manifest ({str(error)[:200]})") from None
    return runs.check_alive(document, path)


# -- running a batch ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchResult:
    """A finished batch: its directory, table (DataFrame) and which roll-outs this call flew."""

    out_dir: Path
    scenario: Scenario
    table: Any
    table_path: Path
    computed: tuple[int, ...]
    reused: tuple[int, ...]
    workers: int
    wall_s: float
    rollout_wall_s: dict[int, float]


def default_rollout_fn(scenario: Scenario) -> RolloutFn:
    """The compiled engine's roll-out (``soarlab.fast``, bit-identical to the reference) when it
    covers the scenario, else the reference ``run_rollout``."""
    try:
        from soarlab import fast
    except ImportError:
        return run_rollout
    return fast.run_rollout if fast.unsupported_reason(scenario) is None else run_rollout


def _compiled(rollout_fn: RolloutFn) -> bool:
    """Whether ``rollout_fn`` is the fast engine's (which compiles kernels on first use)."""
    module = getattr(rollout_fn, "__module__", "") or ""
    return module.startswith("soarlab.fast")


def run_batch(
    scenario: Scenario,
    out_dir: str | Path,
    n_rollouts: int,
    *,
    workers: int | None = None,
    fmt: str = "parquet",
    keep_logs: bool = False,
    progress: bool = False,
    rollout_fn: RolloutFn | None = None,
) -> BatchResult:
    """Fly roll-outs ``0 .. n_rollouts-1`` of ``scenario`` into ``out_dir`` (resuming what is there)
    and write the batch table.

    ``workers`` processes (default ``os.cpu_count()``; 1 flies in this process) share the missing
    roll-outs; the results do not depend on their number. ``rollout_fn`` must be a module-level
    function (it is pickled to the workers); None picks ``default_rollout_fn(scenario)``. Raises
    SoarlabError if ``out_dir`` holds another scenario's batch, and re-raises KeyboardInterrupt after
    marking the batch incomplete.
    """
    from soarlab import runs
    from soarlab.scenario.load import scenario_to_dict

    if isinstance(n_rollouts, bool) or not isinstance(n_rollouts, int) or not 1 <= n_rollouts <= MAX_ROLLOUTS:
        raise ParameterError(
            f"rollouts: expected a positive integer up to {MAX_ROLLOUTS}, got {n_rollouts!r}"
        )
    if rollout_fn is None:
        rollout_fn = default_rollout_fn(scenario)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"workers: expected a positive integer, got {workers!r}")
    if fmt not in TABLE_FORMATS:
        raise ParameterError(f"format: expected one of {TABLE_FORMATS}, got {fmt!r}")
    build_flight(rollout_scenario(scenario, 0))  # every check validate makes, before anything is written

    out_dir = Path(out_dir)
    resolved = json.loads(json.dumps(scenario_to_dict(scenario)))
    warm_digest = _warm_start_digest(scenario)
    runs.make_out_dir(out_dir)
    _check_resumable(out_dir, resolved, warm_digest)
    started = time.perf_counter()
    with _lock(out_dir):
        (out_dir / ROLLOUTS).mkdir(exist_ok=True)
        _remove_unfinished(out_dir)
        reused = tuple(i for i in range(n_rollouts) if is_finished(out_dir, i))
        todo = sorted(set(range(n_rollouts)) - set(reused))
        used_workers = max(1, min(workers, len(todo)))

        def write_manifest(status: str, reason: str = "", **extra: Any) -> None:
            runs.atomic_write_json(
                out_dir / BATCH_MANIFEST,
                runs.manifest(
                    resolved,
                    status=status,
                    reason=reason,
                    rollouts=n_rollouts,
                    seed_rule=SEED_RULE,
                    warm_start_sha256=warm_digest,
                    keep_logs=keep_logs,
                    workers=used_workers,
                    **extra,
                ),
            )

        write_manifest("incomplete", "running")
        walls: dict[int, float] = {}
        if used_workers > 1 and _compiled(rollout_fn):
            # Each spawned worker would otherwise compile the kernels itself, all at once, on a fresh
            # checkout (about a minute each); compiled here first, they load them from numba's cache.
            if progress:
                print(
                    "soarlab: loading the fast engine (compiled once per checkout: about a minute)",
                    file=sys.stderr,
                )
            from soarlab.fast import engine

            engine.prepare(scenario)
        bar = _progress_bar(n_rollouts, len(reused), scenario.id, enabled=progress)
        try:
            for index, wall_s in _fly_all(rollout_fn, scenario, out_dir, todo, used_workers, keep_logs):
                walls[index] = wall_s
                if bar is not None:
                    bar.update(1)
        except KeyboardInterrupt:
            write_manifest("incomplete", f"interrupted after {len(reused) + len(walls)} of {n_rollouts}")
            raise
        except BaseException as error:
            write_manifest("incomplete", runs.end_reason(error))
            raise
        finally:
            if bar is not None:
                bar.close()
        table_path = _write_table(out_dir, n_rollouts, fmt)
        wall_s = time.perf_counter() - started
        write_manifest(
            "complete",
            table=table_path.name,
            timing={
                "wall_s_this_call": wall_s,
                "rollouts_flown_this_call": len(walls),
                "rollout_wall_s": {
                    str(i): _read_document(out_dir, i).get("wall_s") for i in range(n_rollouts)
                },
            },
        )
    return BatchResult(
        out_dir=out_dir,
        scenario=scenario,
        table=read_batch(out_dir),
        table_path=table_path,
        computed=tuple(sorted(walls)),
        reused=reused,
        workers=used_workers,
        wall_s=wall_s,
        rollout_wall_s=dict(sorted(walls.items())),
    )


def fly_and_persist(
    rollout_fn: RolloutFn, scenario: Scenario, batch_dir: Path, index: int, keep_logs: bool
) -> tuple[int, float]:
    """Fly one roll-out into a temporary directory, write its ``result.json`` and rename the directory
    to ``rollouts/NNN`` (what runs in a worker). Returns ``(index, wall seconds)``."""
    from soarlab import runs

    root = Path(batch_dir) / ROLLOUTS
    final = rollout_dir(batch_dir, index)
    tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{final.name}.", suffix=".tmp"))
    started = time.perf_counter()
    try:
        with runs.scratch_logs():  # a roll-out that does not finish is flown again, not read
            row = rollout_fn(scenario, index, tmp)
        if not keep_logs:
            for name in BULKY_TABLES:
                for path in tmp.glob(f"{name}.*"):
                    path.unlink()
        wall_s = time.perf_counter() - started
        document = {"rollout": index, "row": row, "wall_s": wall_s}
        (tmp / RESULT).write_text(json.dumps(document, indent=1, allow_nan=True) + "\n")
        os.chmod(tmp, 0o755)
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return index, wall_s


def _fly_all(
    rollout_fn: RolloutFn,
    scenario: Scenario,
    batch_dir: Path,
    todo: Sequence[int],
    workers: int,
    keep_logs: bool,
) -> Iterator[tuple[int, float]]:
    """Yield ``(index, wall_s)`` as roll-outs finish: in this process for one worker, else in a pool of
    fresh (spawned) processes, which do not inherit this process's threads."""
    if not todo:
        return
    if workers == 1:
        for index in todo:
            try:
                yield fly_and_persist(rollout_fn, scenario, batch_dir, index, keep_logs)
            except SoarlabError as error:
                raise SoarlabError(_describe(scenario, index, error)) from None
        return
    shared = _SHARED_POOL.get()
    own = shared is None or shared[0] != workers
    pool = _new_pool(workers) if own else shared[1]
    futures = {pool.submit(fly_and_persist, rollout_fn, scenario, batch_dir, i, keep_logs): i for i in todo}
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=futures.__getitem__):
                try:
                    yield future.result()
                except BrokenProcessPool:
                    raise SoarlabError(
                        f"roll-out {futures[future]}: a worker process died; re-run to resume"
                    ) from None
                except SoarlabError as error:
                    raise SoarlabError(_describe(scenario, futures[future], error)) from None
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
        else:
            for future in futures:
                future.cancel()


def _new_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


_SHARED_POOL: contextvars.ContextVar[tuple[int, ProcessPoolExecutor] | None] = contextvars.ContextVar(
    "soarlab_batch_shared_pool", default=None
)


@contextlib.contextmanager
def shared_workers(workers: int | None = None) -> Iterator[None]:
    """Within, batches of ``workers`` processes (default ``os.cpu_count()``) share one pool of worker
    processes, started once: each fresh worker imports soarlab and loads the compiled kernels (about 2 s),
    which costs more than flying a short batch. A worker that dies breaks the pool for the rest of the
    block (the batch says so; re-running resumes)."""
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers <= 1 or _SHARED_POOL.get() is not None:
        yield
        return
    pool = _new_pool(workers)
    token = _SHARED_POOL.set((workers, pool))
    try:
        yield
    finally:
        _SHARED_POOL.reset(token)
        pool.shutdown(wait=True, cancel_futures=True)


def _describe(scenario: Scenario, index: int, error: Exception) -> str:
    return (
        f"roll-out {index} (seed {rollout_seed(scenario.seed, index)}) failed: {error}; "
        f"the finished roll-outs are kept (reproduce it with soarlab run --seed ...)"
    )


def _write_table(batch_dir: Path, n_rollouts: int, fmt: str) -> Path:
    """Assemble the table from the persisted ``result.json`` files, in roll-out order, and write it
    atomically. Column types follow roll-out 0's row (int, str, float)."""
    from soarlab import runs

    rows = [_read_result(batch_dir, i) for i in range(n_rollouts)]
    columns = list(rows[0])
    for row in rows[1:]:
        columns += [key for key in row if key not in columns]
    path = batch_dir / f"{TABLE_NAME}{runs.TABLE_SUFFIX[fmt]}"
    if fmt == "csv":
        import pandas as pd

        frame = pd.DataFrame({key: [row.get(key, math.nan) for row in rows] for key in columns})
        data = frame.to_csv(index=False, lineterminator="\n").encode("utf-8")
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        arrays = {}
        for key in columns:
            values = [row.get(key, math.nan) for row in rows]
            first = rows[0].get(key)
            kind = (
                pa.string()
                if isinstance(first, str)
                else pa.int64()
                if isinstance(first, int) and not isinstance(first, bool)
                else pa.float64()
            )
            arrays[key] = pa.array(values, type=kind)
        buffer = io.BytesIO()
        pq.write_table(pa.table(arrays), buffer, compression="zstd")
        data = buffer.getvalue()
    for other in TABLE_FORMATS:
        stale = batch_dir / f"{TABLE_NAME}{runs.TABLE_SUFFIX[other]}"
        if other != fmt and stale.exists():
            stale.unlink()
    return runs.atomic_write_bytes(path, data)


def _read_result(batch_dir: Path, index: int) -> dict[str, Any]:
    return _read_document(batch_dir, index)["row"]


def _read_document(batch_dir: Path, index: int) -> dict[str, Any]:
    """A finished roll-out's ``result.json``: its table ``row`` and its ``wall_s`` (kept out of the row)."""
    path = rollout_dir(batch_dir, index) / RESULT
    document = json.loads(path.read_text(encoding="utf-8"))
    if document.get("rollout") != index:
        raise SoarlabError(f"{path}: holds roll-out {document.get('rollout')!r}, expected {index}")
    return document


def _warm_start_digest(scenario: Scenario) -> str | None:
    path = scenario.controller.warm_start
    if path is None:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as error:
        raise SoarlabError(f"controller.warm_start: cannot read {path!r} ({error.strerror})") from None


def _empty_dir(path: Path) -> bool:
    return path.name == ROLLOUTS and path.is_dir() and not any(path.iterdir())


def _check_resumable(out_dir: Path, resolved: dict[str, Any], warm_digest: str | None) -> None:
    """Refuse a directory that holds something else than a batch of this very scenario."""
    from soarlab import runs

    manifest_path = out_dir / BATCH_MANIFEST
    if not manifest_path.exists():
        # what a batch stopped before its first manifest leaves (its lock, an empty rollouts/) is its own
        runs.refuse_foreign_contents(
            out_dir,
            BATCH_MANIFEST,
            "soarlab batch directory",
            ignored=lambda p: p.name == LOCK or _empty_dir(p),
        )
        return
    stored = read_batch_manifest(out_dir)
    differences = _differences(stored.get("scenario", {}), resolved)
    if differences:
        shown = "; ".join(f"{key}: {old!r} stored, {new!r} now" for key, old, new in differences[:5])
        more = f" (and {len(differences) - 5} more)" if len(differences) > 5 else ""
        raise SoarlabError(
            f"--out {out_dir}: holds a batch of a different resolved scenario ({shown}{more}); "
            "cannot resume into it: choose another directory, or delete this one to start afresh"
        )
    if stored.get("warm_start_sha256") != warm_digest:
        raise SoarlabError(
            f"--out {out_dir}: the warm-start file controller.warm_start changed since this batch "
            "began (sha256 differs); cannot resume into it"
        )


def _differences(old: Any, new: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """Key paths where two JSON-like values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        found = []
        for key in list(old) + [k for k in new if k not in old]:
            found += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return found
    return [] if old == new else [(prefix.rstrip(".") or "(top level)", old, new)]


def _remove_unfinished(batch_dir: Path) -> None:
    """Remove the temporary directories of roll-outs that never finished, and roll-out directories
    that lost their ``result.json``: both are flown again."""
    root = batch_dir / ROLLOUTS
    for path in root.iterdir():
        if path.name.startswith(".") and path.name.endswith(".tmp"):
            shutil.rmtree(path, ignore_errors=True)
        elif path.is_dir() and path.name.isdigit() and not (path / RESULT).exists():
            shutil.rmtree(path)


@contextlib.contextmanager
def _lock(batch_dir: Path) -> Iterator[None]:
    """One batch process per directory: a lock file holding the owner's pid (a dead owner's is taken)."""
    path = batch_dir / LOCK
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            owner = _lock_owner(path)
            if owner is not None and owner != os.getpid() and _alive(owner):
                raise SoarlabError(
                    f"--out {batch_dir}: another soarlab batch (pid {owner}) is writing into it"
                ) from None
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
            continue
        with os.fdopen(fd, "w") as handle:
            handle.write(f"{os.getpid()}\n")
        break
    else:
        raise SoarlabError(f"--out {batch_dir}: cannot take the lock {path}")
    try:
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def _lock_owner(path: Path) -> int | None:
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _progress_bar(total: int, initial: int, name: str, *, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="roll-out", desc=name, file=sys.stderr, leave=True)


# -- the one-screen summary ---------------------------------------------------------------------------

SUMMARY_METRICS: Final = (
    ("altitude_change_m", "altitude change", "m", "{:+.1f}"),
    ("energy_change_m", "energy change", "m", "{:+.1f}"),
    ("z_max_m", "max altitude", "m", "{:.1f}"),
    ("t_end_s", "flight time", "s", "{:.1f}"),
    ("time_circling_s", "time circling", "s", "{:.1f}"),
    ("climb_rate_circling_mps", "climb circling", "m/s", "{:+.2f}"),
    ("mean_abs_mu_deg", "mean |bank|", "deg", "{:.2f}"),
    ("mean_abs_beta_deg", "mean |sideslip|", "deg", "{:.2f}"),
    ("fraction_in_lift", "time in lift", "frac", "{:.2f}"),
    ("fraction_guard", "arena guard", "frac", "{:.2f}"),
    ("mean_reward_mps", "mean reward", "m/s", "{:+.4f}"),
    ("theta_norm_final", "final |theta|", "", "{:.3g}"),
)


def quartiles(values: Iterable[float]) -> tuple[float, float, float, int]:
    """``(median, 25th, 75th percentile, count)`` of the finite values (NaN if none)."""
    array = np.asarray(list(values), dtype=float)
    array = array[np.isfinite(array)]
    if array.size == 0:
        return math.nan, math.nan, math.nan, 0
    q25, q50, q75 = np.percentile(array, [25.0, 50.0, 75.0])
    return float(q50), float(q25), float(q75), int(array.size)


def format_summary(result: BatchResult) -> str:
    """Median and interquartile range of the main metrics over the roll-outs, on one screen."""
    table, scenario = result.table, result.scenario
    n = len(table)
    statuses = table["flight_status"].value_counts(sort=False)
    flown = len(result.computed)
    walls = list(result.rollout_wall_s.values())
    per = f", {sum(walls) / len(walls):.1f} s per roll-out" if walls else ""
    lines = [
        f"soarlab batch: {scenario.id} on {scenario.backend}, controller {scenario.controller.type}, "
        f"{n} roll-outs of {scenario.duration_s:g} s (seeds derived from {scenario.seed})",
        f"  flown now {flown}, reused {len(result.reused)}; {result.workers} worker(s), "
        f"{result.wall_s:.1f} s wall{per}",
        "  flight status   " + ", ".join(f"{name} {count}" for name, count in statuses.items()),
        f"  {'':26}{'median':>10}  {'IQR (25 % .. 75 %)':>22}",
    ]
    for key, label, unit, spec in SUMMARY_METRICS:
        if key not in table:
            continue
        median, q25, q75, count = quartiles(table[key])
        if count == 0:
            lines.append(f"  {label:<18}{unit:>6}  {'n/a':>10}")
            continue
        iqr = f"{spec.format(q25)} .. {spec.format(q75)}"
        note = f"  ({count} of {n})" if count < n else ""
        lines.append(f"  {label:<18}{unit:>6}  {spec.format(median):>10}  {iqr:>22}{note}")
    lines.append(f"  table           {result.table_path}")
    return "\n".join(lines)
