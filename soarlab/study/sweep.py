"""Sweeps of learner variants over the conditions, driven by a YAML file (``sweeps/*.yaml``).

A sweep file::

    id: horizon            # names the results table docs/results/learner/<id>.csv
    rollouts: 8            # seeded roll-outs per (variant, condition) cell
    conditions: [still_air, young_thermal, thermal_death]   # soarlab.study.conditions
    base: {control_hz: 10} # settings applied to every variant (before its own)
    variants:              # name -> settings
      faithful: {control_hz: 1000}
    grid:                  # optional: the product of the axes, appended as variants named
      axes: {horizon_s: [1, 10], controller.params.learning_rate: [0.01, 0.1]}   # h1_lr0.01, ...

The base's platform keys (``backend`` and ``aircraft.*``) also apply to the baselines the driver flies
(``Sweep.platform``), so a sweep on the JSBSim twin compares with baselines on the twin.

A setting is a dotted scenario key (``controller.params.epsilon: 0.05``, ``backend: jsbsim``) or a
shorthand, resolved after the dotted keys in this order:

- ``control_hz``: ``timing.control_dt_s = 1 / control_hz``, physics substeps so the RK4 step stays at
  most ``MAX_PHYSICS_DT_S``, and the bank and sideslip increments per step rescaled to keep the
  paper's bank-rate limit (``BANK_RATE_DPS``: 0.003 deg per 1 ms step);
- ``bank_rate_dps``: that rate limit instead of the paper's;
- ``horizon_s``: ``discount = 1 - control_dt / horizon_s``, the per-step discount whose horizon
  ``dt / (1 - eta)`` is ``horizon_s`` seconds (the paper's 0.99 at 1 kHz looks 0.1 s ahead).

Roll-out i of a cell flies the condition's scenario with the batch roll-out seed
(``soarlab.batch.rollout_scenario``), so every variant and baseline starts roll-out i from the same
initial state in the same atmosphere. Q-learners on the point mass fly on the compiled engine
(``soarlab.fast``, identical logs); everything else flies through ``soarlab.sim``. Each cell's rows are
cached in ``<work_dir>/cells/<variant>/<condition>.csv`` with the digest of the resolved scenario, so a
re-run flies only the cells whose scenario changed or that are missing.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Final

import yaml

from soarlab.errors import ParameterError, ScenarioError, SoarlabError
from soarlab.scenario.load import read_yaml, scenario_to_dict, validate_mapping
from soarlab.scenario.schema import Scenario
from soarlab.study.conditions import SCENARIO_DIR, condition, condition_metrics, death_time_s

BANK_RATE_DPS: Final = 3.0
MAX_PHYSICS_DT_S: Final = 0.01
SHORTHANDS: Final = ("control_hz", "bank_rate_dps", "horizon_s")
SWEEP_KEYS: Final = ("id", "description", "rollouts", "conditions", "base", "variants", "grid")
PLATFORM_KEYS: Final = ("backend", "aircraft.")


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file: variant name -> settings (base included), in file order."""

    id: str
    rollouts: int
    conditions: tuple[str, ...]
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    description: str = ""
    platform: dict[str, Any] = field(default_factory=dict)
    """The base's backend and aircraft settings, which the baselines share."""


def load_sweep(path: str | Path) -> Sweep:
    raw = read_yaml(path)
    for key in raw:
        if key not in SWEEP_KEYS:
            raise ScenarioError(f"{path}: unknown key {key!r}; expected one of {list(SWEEP_KEYS)}")
    rollouts = raw.get("rollouts")
    if isinstance(rollouts, bool) or not isinstance(rollouts, int) or rollouts < 1:
        raise ScenarioError(f"{path}: rollouts: expected a positive integer, got {rollouts!r}")
    conditions = tuple(raw.get("conditions", ()))
    for name in conditions:
        condition(name)
    base = dict(raw.get("base") or {})
    variants = {name: {**base, **(settings or {})} for name, settings in (raw.get("variants") or {}).items()}
    grid = raw.get("grid")
    if grid:
        axes: Mapping[str, Sequence[Any]] = grid["axes"]
        for values in itertools.product(*axes.values()):
            name = "_".join(f"{_short(key)}{value}" for key, value in zip(axes, values, strict=True))
            variants[name] = {**base, **dict(zip(axes, values, strict=True))}
    if not variants:
        raise ScenarioError(f"{path}: no variants")
    platform = {key: value for key, value in base.items() if key == "backend" or key.startswith("aircraft.")}
    return Sweep(str(raw["id"]), rollouts, conditions, variants, str(raw.get("description", "")), platform)


def _short(key: str) -> str:
    leaf = key.rsplit(".", 1)[-1]
    return {"horizon_s": "h", "control_hz": "hz", "learning_rate": "lr", "trace_decay": "lam"}.get(leaf, leaf)


def variant_scenario(condition_name: str, settings: Mapping[str, Any]) -> Scenario:
    """The condition's scenario with a variant's settings (dotted keys, then the shorthands)."""
    raw = read_yaml(SCENARIO_DIR / condition(condition_name).scenario_file)
    raw = copy.deepcopy(raw)
    for key, value in settings.items():
        if key not in SHORTHANDS:
            _set(raw, key, value)
    params = raw["controller"].setdefault("params", {})
    learner = raw["controller"]["type"] in ("qlearning", "qlambda")
    if "control_hz" in settings:
        hz = float(settings["control_hz"])
        if not hz > 0.0:
            raise ParameterError(f"control_hz: must be > 0, got {hz!r}")
        dt = 1.0 / hz
        raw["timing"] = {
            "control_dt_s": dt,
            "physics_substeps": max(1, math.ceil(dt / MAX_PHYSICS_DT_S - 1e-9)),
        }
    dt = float(raw["timing"]["control_dt_s"])
    if learner and ("control_hz" in settings or "bank_rate_dps" in settings):
        rate = float(settings.get("bank_rate_dps", BANK_RATE_DPS))
        params["dmu_deg"] = params["dbeta_deg"] = rate * dt
    if learner and "horizon_s" in settings:
        params["discount"] = 1.0 - dt / float(settings["horizon_s"])
    if not learner:
        raw["controller"]["params"] = {}
    return validate_mapping(raw, f"{condition_name} with {dict(settings)}")


def _set(raw: dict[str, Any], dotted: str, value: Any) -> None:
    node = raw
    parts = dotted.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{dotted}: {part} is not a mapping of keys")
    node[parts[-1]] = copy.deepcopy(value)


def scenario_digest(scenario: Scenario) -> str:
    text = json.dumps(scenario_to_dict(scenario), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- flying a cell ----------------------------------------------------------------------------------


def fly_cell(scenario: Scenario, n_rollouts: int, *, workers: int = 2) -> list[dict[str, Any]]:
    """Rows of roll-outs ``0 .. n-1`` of ``scenario``: seed, flight status, error, condition metrics."""
    from soarlab.batch import rollout_scenario

    return fly_rollouts([rollout_scenario(scenario, i) for i in range(n_rollouts)], workers=workers)


def fly_rollouts(flown: Sequence[Scenario], *, workers: int = 2) -> list[dict[str, Any]]:
    """``fly_cell``'s rows of the roll-out scenarios ``flown`` (``rollout`` 0 .. n-1, in their order, the
    death time the first one's): on the compiled engine when it can fly them, else through
    ``soarlab.sim``, over ``workers`` processes."""
    from soarlab.fast import engine

    t_death = death_time_s(flown[0])
    if engine.unsupported_reason(flown[0]) is None:
        results = engine.fly(flown, keep_trajectory=True, parallel=workers > 1)
        return [
            _row(i, s, r.status.value, r.error, r.trajectory, t_death)
            for i, (s, r) in enumerate(zip(flown, results, strict=True))
        ]
    if workers <= 1:
        return [_fly_reference(i, s, t_death) for i, s in enumerate(flown)]
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(_fly_reference, i, s, t_death) for i, s in enumerate(flown)]
        return [f.result() for f in futures]


def _fly_reference(index: int, scenario: Scenario, t_death_s: float) -> dict[str, Any]:
    from soarlab import runs, sim

    tmp = Path(tempfile.mkdtemp(prefix="soarlab-study-"))
    try:
        error, status = "", "flying"
        try:
            result = sim.run(scenario, tmp, progress=False)
            status = result.outcome.status.value
        except SoarlabError as failure:
            error = str(failure)
        traj = runs.read_trajectory(tmp)
        if error:
            status = "error"
        return _row(index, scenario, status, error, traj, t_death_s)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _row(index: int, scenario: Scenario, status: str, error: str, traj: Any, t_death_s: float) -> dict:
    row: dict[str, Any] = {"rollout": index, "seed": scenario.seed, "flight_status": status, "error": error}
    row.update(condition_metrics(traj, t_death_s=t_death_s))
    return row


def run_sweep(
    sweep: Sweep,
    work_dir: str | Path,
    *,
    workers: int = 2,
    only: Sequence[str] = (),
    log: Any = None,
) -> Any:
    """Fly every missing or changed cell of ``sweep`` (or only the variants in ``only``) and return
    all its rows as one DataFrame (columns ``variant``, ``condition``, ``digest`` and the rows')."""
    import pandas as pd

    frames = []
    for name, settings in sweep.variants.items():
        if only and name not in only:
            continue
        for cond in sweep.conditions:
            scenario = variant_scenario(cond, settings)
            digest = scenario_digest(scenario)
            path = Path(work_dir) / "cells" / name / f"{cond}.csv"
            cached = _read_cell(path) if path.exists() else None
            if cached is None or cached["digest"].iloc[0] != digest or len(cached) < sweep.rollouts:
                rows = fly_cell(scenario, sweep.rollouts, workers=workers)
                cached = pd.DataFrame(rows).assign(variant=name, condition=cond, digest=digest)
                path.parent.mkdir(parents=True, exist_ok=True)
                cached.to_csv(path, index=False)
                (path.parent / "settings.yaml").write_text(yaml.safe_dump(dict(settings), sort_keys=False))
                if log is not None:
                    log(f"{name} / {cond}: {summary_line(cached)}")
            frames.append(cached.iloc[: sweep.rollouts])
    return pd.concat(frames, ignore_index=True)


def _read_cell(path: Path) -> Any:
    import pandas as pd

    rows = pd.read_csv(path)
    rows["error"] = rows["error"].fillna("").astype(str)
    return rows


def summary_line(rows: Any) -> str:
    return (
        f"n={len(rows)} dz median {rows['altitude_change_m'].median():+.1f} m, "
        f"|mu| {rows['mean_abs_mu_deg'].mean():.1f} deg, "
        f"in lift {rows['mean_abs_mu_in_lift_deg'].mean():.1f}, "
        f"after death {rows['mean_abs_mu_after_death_deg'].mean():.1f}, errors {(rows['error'] != '').sum()}"
    )
