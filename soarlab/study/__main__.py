"""``python -m soarlab.study SWEEP.yaml [...]``: fly a sweep's missing cells (and the baselines) and
write its tables ``docs/results/learner/<id>_cells.csv`` and ``<id>_criteria.csv``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from soarlab.study.criteria import BASELINES, cells, evaluate
from soarlab.study.sweep import Sweep, load_sweep, run_sweep

RESULTS_DIR = Path(__file__).resolve().parents[2] / "docs" / "results" / "learner"
BASELINE_HZ = 100


def baseline_names(sweep: Sweep) -> dict[str, str]:
    """Condition -> the name of its baseline variant; on another platform than the point mass's
    default, suffixed with the platform's values (``baseline_climb_rule_jsbsim``), so that its cached
    cells do not replace the point-mass ones."""
    suffix = "".join(f"_{value}" for value in sweep.platform.values())
    return {cond: f"{name}{suffix}" for cond, name in BASELINES.items()}


def baselines(sweep: Sweep) -> Sweep:
    """The baselines flown from the same starts on the sweep's platform (at 100 Hz; their bank-rate
    limit is in deg/s)."""
    names = baseline_names(sweep)
    variants = {}
    if "still_air" in sweep.conditions:
        variants[names["still_air"]] = {
            **sweep.platform,
            "controller.type": "straight",
            "control_hz": BASELINE_HZ,
        }
    if {"young_thermal", "thermal_death"} & set(sweep.conditions):
        variants[names["young_thermal"]] = {
            **sweep.platform,
            "controller.type": "climb_rule",
            "control_hz": BASELINE_HZ,
        }
    return Sweep(f"{sweep.id}_baselines", sweep.rollouts, sweep.conditions, variants)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m soarlab.study")
    parser.add_argument("sweeps", nargs="+", type=Path)
    parser.add_argument("--work-dir", type=Path, default=Path("runs/study"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="*", default=(), help="fly only these variants")
    parser.add_argument("--results-dir", type=Path, default=RESULTS_DIR)
    args = parser.parse_args(argv)
    started = time.perf_counter()

    def log(text: str) -> None:
        print(f"[{time.perf_counter() - started:7.1f} s] {text}", flush=True)

    import pandas as pd

    for path in args.sweeps:
        sweep = load_sweep(path)
        table = run_sweep(sweep, args.work_dir, workers=args.workers, only=args.only, log=log)
        base = run_sweep(baselines(sweep), args.work_dir, workers=args.workers, log=log)
        full = pd.concat([table, base], ignore_index=True)
        args.results_dir.mkdir(parents=True, exist_ok=True)
        cells(full).round(3).to_csv(args.results_dir / f"{sweep.id}_cells.csv", index=False)
        criteria = evaluate(full, baseline_names(sweep))
        criteria.to_csv(args.results_dir / f"{sweep.id}_criteria.csv", index=False)
        log(f"{sweep.id}: written to {args.results_dir}")
        print(criteria.to_string(index=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
