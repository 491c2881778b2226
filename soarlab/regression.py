"""Regression cases on the point-mass backend: short seeded runs of each paper scenario.

The stored values in ``tests/regression/expected.json`` are regenerated, never edited by hand, with

    .venv/bin/python -m soarlab.regression --write

which records the git revision it ran on. ``tests/regression/test_regression.py`` compares against them.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
EXPECTED = REPO / "tests" / "regression" / "expected.json"

# (scenario, simulated seconds): long enough for thermal_birth to reach its thermal (9.4 s) and for
# thermal_death's thermal to fade (8-30 s).
CASES: dict[str, float] = {
    "still_air": 10.0,
    "thermal_birth": 15.0,
    "thermal_death": 15.0,
    "long_flight": 10.0,
}
METRICS = (
    "altitude_change_m",
    "energy_change_m",
    "z_max_m",
    "mean_abs_mu_deg",
    "mean_abs_beta_deg",
    "fraction_circling",
    "fraction_in_lift",
    "mean_reward_mps",
    "t_end_s",
)


def run_case(name: str, duration_s: float) -> dict[str, Any]:
    """Fly one case and return its summary metrics (and the final theta norm)."""
    import numpy as np

    from soarlab import sim
    from soarlab.scenario import load_scenario

    scenario = load_scenario(
        REPO / "scenarios" / f"{name}.yaml", [f"duration_s={duration_s}", "logging.figures=false"]
    )
    with tempfile.TemporaryDirectory() as tmp:
        result = sim.run(scenario, Path(tmp), progress=False)
        theta = json.loads((Path(tmp) / "theta_final.json").read_text())
    values = {key: result.summary[key] for key in METRICS}
    values["flight_status"] = result.summary["flight_status"]
    values["theta_norm"] = float(np.linalg.norm(np.asarray(theta["theta"], dtype=float)))
    return values


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m soarlab.regression",
        description="Compute the point-mass regression values; with --write, store them.",
    )
    parser.add_argument("--write", action="store_true", help=f"write {EXPECTED.relative_to(REPO)}")
    args = parser.parse_args(argv)
    from soarlab.runs import atomic_write_json, git_revision

    cases = {name: {"duration_s": duration, **run_case(name, duration)} for name, duration in CASES.items()}
    payload = {
        "generated_by": "python -m soarlab.regression --write",
        "git_revision": git_revision(),
        "cases": cases,
    }
    print(json.dumps(payload, indent=2))
    if args.write:
        atomic_write_json(EXPECTED, payload)
        print(f"wrote {EXPECTED}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
