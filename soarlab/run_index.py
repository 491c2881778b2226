"""Finding past runs: the run and batch directories under a root (``runs/``), described from their files.

A **run** is a directory holding ``manifest.json`` (``soarlab run``, or a sweep's kept roll-out); a
**batch** one holding ``batch_manifest.json`` (``soarlab batch``, and the batches that ``compare`` and
``convergence`` fly). Everything is read from those files, defensively: a manifest that is unreadable,
or lacks a field, or has fields this module does not know, still gives an entry, with ``?`` where a
value is missing, and never stops the listing. Nothing is written.

Each entry gives the kind, the path, the scenario, backend, controller, seed, status, the altitude
change (a run's ``summary.json``; for a batch, the median over its finished roll-outs' ``result.json``),
the roll-out count of a batch, and the date the manifest was last written (UTC). A batch's roll-outs
(``rollouts/NNN``) are its own and are not listed as runs.

An incomplete manifest whose reason is ``running`` is shown as running, unless the process it records
(``soarlab.runs.check_alive``: pid, host and start time) has ended: then it is shown as
``incomplete (killed ...)``. Listing never rewrites a manifest.
"""

from __future__ import annotations

import datetime as dt
import fnmatch
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from soarlab.runs import check_alive

RUN_MANIFEST: Final = "manifest.json"
BATCH_MANIFEST: Final = "batch_manifest.json"
SUMMARY: Final = "summary.json"
ROLLOUTS: Final = "rollouts"
RESULT: Final = "result.json"
MAX_DEPTH: Final = 4
"""How deep below the root directories are searched (compare: DIR/batches/<batch>, depth 3)."""
KINDS: Final = ("run", "batch")
UNKNOWN: Final = "?"


@dataclass(frozen=True)
class Entry:
    """One run or batch directory, as the listing shows it."""

    kind: str
    path: Path
    scenario: str
    backend: str
    controller: str
    seed: str
    status: str
    altitude_change_m: float
    written: dt.datetime | None
    rollouts: str = ""
    flight_status: str = ""
    manifest: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def complete(self) -> bool:
        return self.status == "complete"


def iter_dirs(root: Path, depth: int = MAX_DEPTH) -> Iterator[tuple[str, Path]]:
    """``(kind, directory)`` for every run and batch directory under ``root`` (itself included), in
    sorted order; the inside of a run or batch directory is not searched."""
    root = Path(root)
    if (root / BATCH_MANIFEST).is_file():
        yield "batch", root
        return
    if (root / RUN_MANIFEST).is_file():
        yield "run", root
        return
    if depth <= 0:
        return
    try:
        children = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    except OSError:
        return
    for child in children:
        yield from iter_dirs(child, depth - 1)


def describe(kind: str, directory: Path) -> Entry:
    """The entry of one run or batch directory (missing or unreadable values as ``?`` / NaN)."""
    manifest_path = directory / (BATCH_MANIFEST if kind == "batch" else RUN_MANIFEST)
    manifest = check_alive(_read_json(manifest_path))
    scenario = _mapping(manifest.get("scenario"))
    controller = _mapping(scenario.get("controller"))
    if kind == "batch":
        altitude, finished = _batch_altitude(directory)
        planned = manifest.get("rollouts")
        rollouts = f"{finished}/{planned}" if isinstance(planned, int) else f"{finished}/?"
        flight_status = ""
    else:
        altitude = _number(_read_json(directory / SUMMARY).get("altitude_change_m"))
        rollouts = ""
        flight_status = _text(manifest.get("flight_status"), "")
    return Entry(
        kind=kind,
        path=directory,
        scenario=_text(manifest.get("scenario_id", scenario.get("id"))),
        backend=_text(manifest.get("backend", scenario.get("backend"))),
        controller=_text(controller.get("type")),
        seed=_text(manifest.get("seed", scenario.get("seed"))),
        status=status_of(manifest),
        altitude_change_m=altitude,
        written=_mtime(manifest_path),
        rollouts=rollouts,
        flight_status=flight_status,
        manifest=manifest,
    )


def status_of(manifest: Mapping[str, Any]) -> str:
    """``complete``, ``running``, ``incomplete (<reason>)``, or ``?`` for a manifest without a status."""
    status = manifest.get("status")
    if not isinstance(status, str):
        return UNKNOWN
    reason = manifest.get("reason")
    if status == "incomplete" and reason == "running":
        return "running"
    if status != "complete" and isinstance(reason, str) and reason:
        return f"{status} ({' '.join(reason.split())[:60]})"
    return status


def index(root: str | Path = "runs") -> list[Entry]:
    """Every run and batch under ``root``, oldest first (by the date its manifest was written)."""
    entries = [describe(kind, directory) for kind, directory in iter_dirs(Path(root))]
    return sorted(entries, key=lambda e: (e.written or dt.datetime.min.replace(tzinfo=dt.UTC), str(e.path)))


def select(
    entries: Sequence[Entry],
    *,
    kind: str | None = None,
    backend: str | None = None,
    controller: str | None = None,
    status: str | None = None,
    scenario: str | None = None,
) -> list[Entry]:
    """The entries matching every filter given: ``kind``, ``backend`` and ``controller`` exactly,
    ``status`` by its first word (complete, incomplete, running), ``scenario`` as a shell pattern
    (``thermal_*``) on the scenario id."""
    chosen = []
    for entry in entries:
        if kind is not None and entry.kind != kind:
            continue
        if backend is not None and entry.backend != backend:
            continue
        if controller is not None and entry.controller != controller:
            continue
        if status is not None and entry.status.split(" ")[0] != status:
            continue
        if scenario is not None and not fnmatch.fnmatchcase(entry.scenario, scenario):
            continue
        chosen.append(entry)
    return chosen


COLUMNS: Final = (
    "date (UTC)",
    "kind",
    "scenario",
    "backend",
    "controller",
    "seed",
    "status",
    "dz (m)",
    "path",
)


def format_table(entries: Sequence[Entry]) -> str:
    """The listing: one line per entry, columns aligned, the path last."""
    rows = [list(COLUMNS)]
    for e in entries:
        kind = f"batch {e.rollouts}" if e.kind == "batch" else "run"
        rows.append(
            [
                e.written.strftime("%Y-%m-%d %H:%M") if e.written else UNKNOWN,
                kind,
                e.scenario,
                e.backend,
                e.controller,
                e.seed,
                e.status
                if not e.flight_status or e.flight_status == "flying"
                else f"{e.status}, {e.flight_status}",
                UNKNOWN if math.isnan(e.altitude_change_m) else f"{e.altitude_change_m:+.1f}",
                str(e.path),
            ]
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS) - 1)]
    return "\n".join(
        "  ".join(cell.ljust(width) for cell, width in zip(row[:-1], widths, strict=True)) + "  " + row[-1]
        for row in rows
    )


def format_detail(entry: Entry) -> str:
    """One run's or batch's summary: what was flown, its status and its metrics (a batch: the median
    and interquartile range of each over the finished roll-outs), and the files it holds."""
    m = entry.manifest
    scenario = _mapping(m.get("scenario"))
    lines = [
        f"{entry.kind} {entry.path}",
        f"  scenario      {entry.scenario} on {entry.backend}, controller {entry.controller}, "
        f"seed {entry.seed}, {_text(scenario.get('duration_s'))} s",
        f"  status        {entry.status}"
        + (f", flight {entry.flight_status}" if entry.flight_status else ""),
        f"  written       {entry.written:%Y-%m-%d %H:%M:%S} UTC" if entry.written else "  written       ?",
        f"  soarlab       {_text(m.get('soarlab_version'))}, git {_text(m.get('git_revision'))}",
    ]
    if not m:
        name = BATCH_MANIFEST if entry.kind == "batch" else RUN_MANIFEST
        lines.append(
            f"  manifest      {name} is unreadable or not a JSON object: the fields above are unknown"
        )
    if entry.kind == "batch":
        lines.append(f"  roll-outs     {entry.rollouts} finished")
        lines += _batch_metrics(entry.path)
    else:
        summary = _read_json(entry.path / SUMMARY)
        for key, value in summary.items():
            if isinstance(value, int | float) and not isinstance(value, bool):
                lines.append(f"  {key:<26}{value:.6g}")
            elif isinstance(value, str):
                lines.append(f"  {key:<26}{value}")
    try:
        held = sorted(p.name + ("/" if p.is_dir() else "") for p in entry.path.iterdir())
    except OSError:
        held = []
    lines.append(f"  files         {', '.join(held[:12])}{', ...' if len(held) > 12 else ''}")
    return "\n".join(lines)


# -- reading, defensively -----------------------------------------------------------------------------


def _read_json(path: Path) -> dict[str, Any]:
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return document if isinstance(document, dict) else {}


def _mapping(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, Mapping) else {}


def _text(value: Any, missing: str = UNKNOWN) -> str:
    if value is None or isinstance(value, dict | list):
        return missing
    return " ".join(str(value).split()) or missing


def _number(value: Any) -> float:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return math.nan


def _mtime(path: Path) -> dt.datetime | None:
    try:
        return dt.datetime.fromtimestamp(path.stat().st_mtime, dt.UTC)
    except OSError:
        return None


def _rollout_rows(batch_dir: Path) -> list[Mapping[str, Any]]:
    root = batch_dir / ROLLOUTS
    try:
        names = sorted(p.name for p in root.iterdir() if p.name.isdigit())
    except OSError:
        return []
    rows = []
    for name in names:
        row = _mapping(_read_json(root / name / RESULT).get("row"))
        if row:
            rows.append(row)
    return rows


def _median(values: Sequence[float]) -> float:
    finite = sorted(v for v in values if math.isfinite(v))
    if not finite:
        return math.nan
    middle = len(finite) // 2
    return finite[middle] if len(finite) % 2 else 0.5 * (finite[middle - 1] + finite[middle])


def _batch_altitude(batch_dir: Path) -> tuple[float, int]:
    """The median altitude change over a batch's finished roll-outs, and how many there are."""
    rows = _rollout_rows(batch_dir)
    return _median([_number(row.get("altitude_change_m")) for row in rows]), len(rows)


def _batch_metrics(batch_dir: Path) -> list[str]:
    from soarlab.batch import SUMMARY_METRICS, quartiles

    rows = _rollout_rows(batch_dir)
    lines = [f"  {'':26}{'median':>10}  {'IQR (25 % .. 75 %)':>22}"] if rows else []
    for key, label, unit, spec in SUMMARY_METRICS:
        values = [_number(row.get(key)) for row in rows]
        if not rows or all(math.isnan(v) for v in values):
            continue
        median, q25, q75, count = quartiles(values)
        note = f"  ({count} of {len(rows)})" if count < len(rows) else ""
        iqr = f"{spec.format(q25)} .. {spec.format(q75)}"
        lines.append(f"  {label:<18}{unit:>6}  {spec.format(median):>10}  {iqr:>22}{note}")
    return lines
