"""The cross-model comparison (``soarlab compare``), flown: one scenario flown by several controllers on
several aircraft backends, as batches of seeded roll-outs, and each backend's polar.

``run_compare`` flies, resumably, one batch (``soarlab.batch.run_batch``) per (backend, controller) into
``DIR/batches/<backend>-<controller>/`` and measures each backend's steady-glide polar
(``soarlab.polar.measure_polar``) into ``DIR/polars/<backend>/polar.json``; ``DIR/compare.json`` records
the plan. ``soarlab.report.compare`` then reads only those files (their names and forms are in
``soarlab.studies.compare_files``) and writes the report.

**Time series.** Every roll-out of a comparison batch also writes ``compare_series.*``
(``write_series``): its trajectory at ``SERIES_RATE_HZ`` (plus the last row) with the position
relative to the thermal it used most, so the report draws every roll-out without keeping the full
logs (``keep_logs`` keeps those too).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import pandas as pd

from soarlab import __version__, runs
from soarlab.aircraft.registry import backend_names, build_aircraft, default_airframe
from soarlab.batch import MAX_ROLLOUTS, default_rollout_fn, run_batch, shared_workers
from soarlab.control.registry import controller_names
from soarlab.errors import ParameterError, SoarlabError
from soarlab.flight_analysis import dominant_thermal
from soarlab.polar import FlightSettings, measure_polar
from soarlab.scenario.load import scenario_to_dict, validate_mapping
from soarlab.scenario.schema import Scenario
from soarlab.studies.compare_files import (
    BATCHES,
    PLAN,
    POLAR_FILE,
    POLARS,
    SERIES,
    SERIES_COLUMNS,
    SERIES_RATE_HZ,
    PolarRecord,
    check_names,
    polar_from_json,
    polar_to_json,
)
from soarlab.units import RAD_PER_DEG

DEFAULT_CONTROLLERS: Final = ("qlearning", "climb_rule", "fixed_bank", "straight")
_NAME: Final = re.compile(r"^[A-Za-z0-9_.]+$")


# ---------------------------------------------------------------------------------------------------
# The plan: which backends, controllers and scenarios
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BackendSpec:
    """One ``--backends`` entry: ``NAME`` (the scenario's airframe, else the backend's default) or
    ``NAME:AIRFRAME``."""

    backend: str
    airframe: str | None = None

    @property
    def label(self) -> str:
        return self.backend if self.airframe is None else f"{self.backend}_{self.airframe}"


def parse_backends(text: str | Sequence[str]) -> tuple[BackendSpec, ...]:
    """``"pointmass,jsbsim:sgs126"`` -> specs; unknown backends, empty lists and repeats are errors."""
    items = text.split(",") if isinstance(text, str) else list(text)
    specs: list[BackendSpec] = []
    for item in (i.strip() for i in items):
        if not item:
            continue
        name, colon, airframe = item.partition(":")
        if name not in backend_names():
            raise ParameterError(
                f"--backends: unknown backend {name!r} in {text!r}; expected NAME or NAME:AIRFRAME with "
                f"NAME one of {backend_names()}"
            )
        if colon and not _NAME.match(airframe):
            raise ParameterError(f"--backends: expected an airframe name after '{name}:', got {airframe!r}")
        specs.append(BackendSpec(name, airframe if colon else None))
    check_names("--backends", [s.label for s in specs], text)
    return tuple(specs)


def parse_controllers(text: str | Sequence[str]) -> tuple[str, ...]:
    """``"qlearning,straight"`` -> names, each one of ``soarlab.control.registry.controller_names()``."""
    items = text.split(",") if isinstance(text, str) else list(text)
    names = [i.strip() for i in items if i.strip()]
    for name in names:
        if name not in controller_names():
            raise ParameterError(
                f"--controllers: unknown controller {name!r} in {text!r}; "
                f"expected some of {controller_names()}"
            )
    check_names("--controllers", names, text)
    return tuple(names)


def derive_scenario(
    scenario: Scenario,
    *,
    backend: str | None = None,
    airframe: str | None = None,
    controller: str | None = None,
) -> Scenario:
    """The scenario flown by another backend, airframe or controller type, re-validated.

    A different controller type starts from its own defaults: ``controller.params`` becomes ``{}``
    (each controller rejects parameters it does not know) and ``controller.warm_start`` is dropped (only
    the learner has a theta); the alpha policy and everything else is kept, so every controller flies
    the same airframe, thermal and seeds. ``aircraft.options`` are kept: a backend that rejects them
    says which key.
    """
    raw = scenario_to_dict(scenario)
    if backend is not None:
        raw["backend"] = backend
    if airframe is not None:
        raw["aircraft"]["airframe"] = airframe
    if controller is not None and controller != raw["controller"]["type"]:
        if controller not in controller_names():
            raise ParameterError(
                f"controller: unknown controller {controller!r}; expected one of {controller_names()}"
            )
        raw["controller"].update(type=controller, params={}, warm_start=None)
    return validate_mapping(raw, f"{scenario.id} on {raw['backend']} with {raw['controller']['type']}")


def batch_name(spec: BackendSpec, controller: str) -> str:
    return f"{spec.label}-{controller}"


# ---------------------------------------------------------------------------------------------------
# One roll-out, with the decimated series the report draws
# ---------------------------------------------------------------------------------------------------


def compare_rollout(scenario: Scenario, index: int, out_dir: Path) -> dict[str, Any]:
    """The batch's roll-out (``soarlab.batch.default_rollout_fn``: the compiled engine wherever it flies
    the scenario, the same run directory) followed by ``write_series`` (the ``rollout_fn`` of the
    batches)."""
    row = default_rollout_fn(scenario)(scenario, index, out_dir)
    write_series(Path(out_dir), scenario.logging.format)
    return row


def write_series(run_dir: Path, fmt: str = "parquet") -> Path:
    """Write ``compare_series.*``: every ``round(1 / (SERIES_RATE_HZ dt_log))``-th trajectory row and the
    last one, with the position relative to the reference thermal (``SERIES_COLUMNS``)."""
    traj = runs.read_trajectory(run_dir)
    try:
        thermals = runs.read_table(run_dir, "thermals")
    except SoarlabError:
        thermals = None
    t_s = traj["t_s"].to_numpy(dtype=float)
    step_s = float(np.median(np.diff(t_s))) if t_s.size > 1 else 1.0
    every = max(1, round(1.0 / (SERIES_RATE_HZ * step_s)))
    picked = traj.iloc[np.unique(np.r_[np.arange(0, t_s.size, every), t_s.size - 1])]
    t = picked["t_s"].to_numpy(dtype=float)
    columns = {name: picked[name].to_numpy(dtype=float) for name in SERIES_COLUMNS[:8]}
    columns["guard_active"] = (
        picked["guard_active"].to_numpy(dtype=float) if "guard_active" in picked else np.zeros(t.size)
    )
    dx = dy = r2 = np.full(t.size, math.nan)
    thermal_id = reference_thermal(traj, thermals) if t_s.size > 1 else None
    if thermal_id is not None:
        rows = thermals[thermals["thermal_id"] == thermal_id].sort_values("t_s", kind="stable")
        dx, dy, r2 = _relative_to(rows, t, columns["x_m"], columns["y_m"])
    columns.update(thermal_dx_m=dx, thermal_dy_m=dy, thermal_r2_m=r2)
    writer = runs.TableWriter(Path(run_dir) / SERIES, SERIES_COLUMNS, fmt)
    try:
        for row in np.column_stack([columns[name] for name in SERIES_COLUMNS]):
            writer.append(row)
    finally:
        path = writer.close()
    return path


def reference_thermal(traj: pd.DataFrame, thermals: pd.DataFrame | None) -> int | None:
    """The thermal the glider spent most samples in (``soarlab.flight_analysis.dominant_thermal``), else
    the one whose centre it stayed nearest to on average over that thermal's logged life; None without
    thermals."""
    if thermals is None or thermals.empty:
        return None
    found = dominant_thermal(traj, thermals)
    if found is not None:
        return found
    t_s = traj["t_s"].to_numpy(dtype=float)
    x_m, y_m = traj["x_m"].to_numpy(dtype=float), traj["y_m"].to_numpy(dtype=float)
    best_id, best_m = None, math.inf
    for thermal_id, rows in thermals.groupby("thermal_id", sort=True):
        dx, dy, _ = _relative_to(rows.sort_values("t_s", kind="stable"), t_s, x_m, y_m)
        distance = np.hypot(dx, dy)
        if np.isfinite(distance).any() and float(np.nanmean(distance)) < best_m:
            best_id, best_m = int(thermal_id), float(np.nanmean(distance))
    return best_id


def _relative_to(rows: pd.DataFrame, t_s: np.ndarray, x_m: np.ndarray, y_m: np.ndarray):
    """(north, east) offsets from a thermal's centre and its r2, interpolated in time; NaN outside its
    logged life."""
    tt = rows["t_s"].to_numpy(dtype=float)
    alive = (t_s >= tt[0]) & (t_s <= tt[-1])
    out = [np.full(t_s.size, math.nan) for _ in range(3)]
    for values, source, own in zip(out, ("x_m", "y_m", "r2_m"), (x_m, y_m, None), strict=True):
        centre = np.interp(t_s[alive], tt, rows[source].to_numpy(dtype=float))
        values[alive] = centre if own is None else own[alive] - centre
    return out[0], out[1], out[2]


# ---------------------------------------------------------------------------------------------------
# Polars
# ---------------------------------------------------------------------------------------------------


def alpha_grid_deg(first_deg: float, last_deg: float, step_deg: float) -> tuple[float, ...]:
    count = math.floor((last_deg - first_deg) / step_deg + 1e-9) + 1
    return tuple(round(first_deg + i * step_deg, 9) for i in range(count))


@dataclass(frozen=True)
class PolarPlan:
    """How a backend's polar is flown: the alpha grid, the turn banks, the flight settings and backend
    options laid over the scenario's ``aircraft.options``."""

    alphas_deg: tuple[float, ...]
    banks_deg: tuple[float, ...] = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0)
    settings: FlightSettings = field(default_factory=FlightSettings)
    options: Mapping[str, Any] = field(default_factory=dict)
    note: str = ""


POLAR_PLANS: dict[str, PolarPlan] = {
    "pointmass": PolarPlan(alphas_deg=alpha_grid_deg(-1.0, 11.5, 0.5)),
    "jsbsim": PolarPlan(
        alphas_deg=alpha_grid_deg(-1.0, 11.0, 1.0),
        options={"dt_s": 0.005},
        note="a 5 ms JSBSim step, not the roll-outs' 1 ms: a polar at 1 kHz takes minutes",
    ),
}
"""The polar flown for each backend; the extrema are refined around the grid (``measure_polar``)."""


def polar_request(scenario: Scenario, plan: PolarPlan) -> dict[str, Any]:
    """What identifies a polar: backend, airframe, options and how it is flown (the cache key)."""
    return {
        "backend": scenario.backend,
        "airframe": scenario.aircraft.airframe or default_airframe(scenario.backend),
        "options": {**scenario.aircraft.options, **plan.options},
        "alphas_deg": list(plan.alphas_deg),
        "banks_deg": list(plan.banks_deg),
        "settings": dataclasses.asdict(plan.settings),
    }


def measure_or_load_polar(
    scenario: Scenario, path: Path, plan: PolarPlan, label: str
) -> tuple[PolarRecord, bool]:
    """Read the polar at ``path`` if it was flown for this very request, else fly it and write it; the
    flag says whether it was flown now."""
    request = json.loads(json.dumps(polar_request(scenario, plan)))
    if path.exists():
        document = json.loads(path.read_text(encoding="utf-8"))
        if document.get("request") == request:
            return PolarRecord(label, path, polar_from_json(document["polar"]), document), False
    started = time.perf_counter()
    polar = measure_polar(
        lambda wind: build_aircraft(request["backend"], wind, request["airframe"], request["options"]),
        [a * RAD_PER_DEG for a in plan.alphas_deg],
        banks_rad=[b * RAD_PER_DEG for b in plan.banks_deg],
        settings=plan.settings,
    )
    document = {
        "request": request,
        "note": plan.note,
        "soarlab_version": __version__,
        "git_revision": runs.git_revision(),
        "wall_s": time.perf_counter() - started,
        "polar": polar_to_json(polar),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    runs.atomic_write_json(path, document)
    return PolarRecord(label, path, polar, json.loads(json.dumps(document))), True


# ---------------------------------------------------------------------------------------------------
# Flying the comparison
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CompareRun:
    out_dir: Path
    plan_path: Path
    batches: tuple[Any, ...]
    """``soarlab.batch.BatchResult`` of each (backend, controller), in plan order."""
    polars: tuple[PolarRecord, ...]


def _check_output_dir(out_dir: Path) -> None:
    """Refuse a directory that holds something else than a comparison (its ``compare.json``): a run, a
    batch or a person's files would otherwise get batches, polars and a report written in among them."""
    runs.check_out_dir(out_dir)  # a file at or above it, or a directory that is not writable
    if not (out_dir / PLAN).exists():
        runs.refuse_foreign_contents(out_dir, PLAN, "soarlab comparison")


def run_compare(
    scenario: Scenario,
    out_dir: str | Path,
    *,
    backends: Sequence[BackendSpec],
    controllers: Sequence[str],
    n_rollouts: int,
    workers: int | None = None,
    keep_logs: bool = False,
    progress: bool = False,
    scenario_path: str | None = None,
    overrides: Sequence[str] = (),
    polar_plans: Mapping[str, PolarPlan] | None = None,
    on_batch: Callable[[Any], None] | None = None,
    on_polar: Callable[[PolarRecord, bool], None] | None = None,
) -> CompareRun:
    """Fly one batch per (backend, controller) and measure each backend's polar into ``out_dir``
    (resuming what is there), recording the plan in ``out_dir/compare.json``. Every scenario is derived
    and checked (``derive_scenario``, ``soarlab.sim.build``) before anything is flown.

    ``on_batch(result)`` is called after each batch and ``on_polar(record, flown_now)`` after each
    polar, so that a caller can say what was done while the rest is still flying."""
    from soarlab import sim

    if isinstance(n_rollouts, bool) or not isinstance(n_rollouts, int) or not 1 <= n_rollouts <= MAX_ROLLOUTS:
        raise ParameterError(
            f"rollouts: expected a positive integer up to {MAX_ROLLOUTS}, got {n_rollouts!r}"
        )
    if not backends or not controllers:
        raise ParameterError(
            f"backends, controllers: expected at least one of each, got {backends}, {controllers}"
        )
    plans = POLAR_PLANS if polar_plans is None else polar_plans
    out_dir = Path(out_dir)
    variants = {
        (spec, controller): derive_scenario(
            scenario, backend=spec.backend, airframe=spec.airframe, controller=controller
        )
        for spec in backends
        for controller in controllers
    }
    for derived in variants.values():
        sim.build(derived)
    for spec in backends:
        if spec.backend not in plans:
            raise ParameterError(f"polar_plans: no polar plan for backend {spec.backend!r}")
    _check_output_dir(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = {
        "soarlab_version": __version__,
        "scenario_path": scenario_path,
        "overrides": list(overrides),
        "scenario": scenario_to_dict(scenario),
        "rollouts": n_rollouts,
        "keep_logs": keep_logs,
        "backends": [
            {
                "label": s.label,
                "backend": s.backend,
                "airframe": variants[(s, controllers[0])].aircraft.airframe or default_airframe(s.backend),
            }
            for s in backends
        ],
        "controllers": list(controllers),
        "batches": [
            {
                "id": f"B{i + 1}",
                "backend": spec.label,
                "controller": controller,
                "dir": f"{BATCHES}/{batch_name(spec, controller)}",
            }
            for i, (spec, controller) in enumerate(variants)
        ],
        "polars": [
            {"id": f"P{i + 1}", "backend": s.label, "path": f"{POLARS}/{s.label}/{POLAR_FILE}"}
            for i, s in enumerate(backends)
        ],
    }
    plan_path = runs.atomic_write_json(out_dir / PLAN, plan)
    bar = _progress(len(variants) + len(backends), enabled=progress)
    results = []
    records = []
    try:
        with shared_workers(workers):  # one pool of worker processes for every batch
            results = _fly_batches(variants, out_dir, n_rollouts, workers, keep_logs, bar, on_batch)
        for spec in backends:
            if bar is not None:
                bar.set_postfix_str(f"polar {spec.label}")
            derived = variants[(spec, controllers[0])]
            path = out_dir / POLARS / spec.label / POLAR_FILE
            record, flown_now = measure_or_load_polar(derived, path, plans[spec.backend], spec.label)
            records.append(record)
            if on_polar is not None:
                with bar.external_write_mode() if bar is not None else contextlib.nullcontext():
                    on_polar(record, flown_now)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return CompareRun(out_dir, plan_path, tuple(results), tuple(records))


def _fly_batches(variants, out_dir: Path, n_rollouts: int, workers, keep_logs: bool, bar, on_batch) -> list:
    """Every (backend, controller) batch of the comparison, in the plan's order."""
    results = []
    for (spec, controller), derived in variants.items():
        if bar is not None:
            bar.set_postfix_str(f"batch {batch_name(spec, controller)}")
        result = run_batch(
            derived,
            out_dir / BATCHES / batch_name(spec, controller),
            n_rollouts,
            workers=workers,
            fmt=derived.logging.format,
            keep_logs=keep_logs,
            rollout_fn=compare_rollout,
        )
        results.append(result)
        if on_batch is not None:
            with bar.external_write_mode() if bar is not None else contextlib.nullcontext():
                on_batch(result)
        if bar is not None:
            bar.update(1)
    return results


def _progress(total: int, *, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total, unit="task", desc="soarlab compare (batches, polars)", file=sys.stderr, leave=True
    )
