"""The thermalling baselines' table and altitude traces (docs/baselines.md): controllers x backends,
N roll-outs each, on the fast engine.

For each controller and backend, roll-outs ``0..N-1`` of the scenario (``soarlab.scenario.rollouts``:
roll-out ``i`` flies with the seed ``rollout_seed(seed, i)``, as ``soarlab batch`` does) are flown by
``soarlab.fast.fly`` with their trajectories kept, and each gives one row:

- ``dz_m``: final minus initial altitude; ``t_end_s``: flight time; ``z_max_m``: maximum altitude;
- ``circling_frac``: the fraction of logged time with ``|mu| > 15 deg`` (one definition for every
  controller, from the flown bank, not from a controller's own flag);
- ``climb_circling_mps``: the mean climb rate ``zdot`` over those circling samples (NaN if none).

The controller is swapped by ``controller.type`` (its ``params`` emptied, the scenario's alpha policy
kept); ``qlearning`` flies the scenario's own controller block unchanged. Output: ``OUT/rows.csv`` (one
row per roll-out) and ``OUT/traces.npz`` (decimated ``t, z`` of each roll-out), which
``experiments/baselines_report.py`` turns into the table and the figure.

    .venv/bin/python experiments/baselines_table.py scenarios/long_flight_soarable.yaml --rollouts 20 \
        --out runs/baselines/long_flight_soarable
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from soarlab import fast
from soarlab.scenario import load_scenario
from soarlab.scenario.rollouts import rollout_scenario

CONTROLLERS = ("straight", "climb_rule", "ekf_thermal", "oracle", "qlearning")
BACKENDS = ("pointmass", "jsbsim")
CIRCLING_BANK_RAD = math.radians(15.0)
TRACE_DT_S = 1.0


def scenario_for(path: Path, controller: str, backend: str, seed: int | None):
    overrides = [] if controller == "qlearning" else [f"controller.type={controller}", "controller.params={}"]
    return load_scenario(path, ["logging.figures=false", *overrides], seed=seed, backend=backend)


def metrics(trajectory: pd.DataFrame) -> dict[str, float]:
    t = trajectory["t_s"].to_numpy()
    z = trajectory["z_m"].to_numpy()
    circling = np.abs(trajectory["mu_rad"].to_numpy()) > CIRCLING_BANK_RAD
    zdot = trajectory["zdot_mps"].to_numpy()
    return {
        "dz_m": float(z[-1] - z[0]),
        "t_end_s": float(t[-1]),
        "z_max_m": float(np.max(z)),
        "circling_frac": float(np.mean(circling)),
        "climb_circling_mps": float(np.mean(zdot[circling])) if circling.any() else math.nan,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", type=Path)
    parser.add_argument("--rollouts", type=int, default=20)
    parser.add_argument("--seed", type=int, default=None, help="override the scenario seed")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--backends", nargs="+", default=list(BACKENDS))
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows, traces = [], {}
    for backend in args.backends:
        for controller in args.controllers:
            base = scenario_for(args.scenario, controller, backend, args.seed)
            flown = [rollout_scenario(base, i) for i in range(args.rollouts)]
            started = time.perf_counter()
            # The point mass flies its roll-outs in lockstep; JSBSim flies them one after the other
            # anyway, so each is flown (and saved) on its own: an interrupted study keeps what it flew.
            groups = [flown] if backend == "pointmass" else [[one] for one in flown]
            results = []
            for group in groups:
                results += fast.fly(group, keep_trajectory=True)
                if backend != "pointmass":
                    _save(args.out, rows + _rows(results, flown, controller, backend, traces), traces)
            wall = time.perf_counter() - started
            rows += _rows(results, flown, controller, backend, traces)
            done = pd.DataFrame(rows)
            mine = done[(done.controller == controller) & (done.backend == backend)]
            print(
                f"{backend:9s} {controller:12s} median dz {mine.dz_m.median():8.1f} m, t_end "
                f"{mine.t_end_s.median():7.1f} s, z_max {mine.z_max_m.median():7.1f} m, circling "
                f"{mine.circling_frac.median():.2f}, climb {mine.climb_circling_mps.median():6.2f} m/s "
                f"({wall:.0f} s wall)",
                flush=True,
            )
            _save(args.out, rows, traces)


def _rows(results, flown, controller: str, backend: str, traces: dict) -> list[dict]:
    """One row per flown roll-out (and its decimated altitude trace into ``traces``)."""
    rows = []
    for i, result in enumerate(results):
        row = {"controller": controller, "backend": backend, "rollout": i, "seed": flown[i].seed}
        row |= {"status": result.status.value, "error": result.error, **metrics(result.trajectory)}
        rows.append(row)
        traj = result.trajectory
        every = max(1, round(TRACE_DT_S / float(traj["t_s"].iloc[1] - traj["t_s"].iloc[0])))
        traces[f"{controller}/{backend}/{i}"] = traj[["t_s", "z_m"]].to_numpy()[::every]
    return rows


def _save(out: Path, rows: list[dict], traces: dict) -> None:
    pd.DataFrame(rows).to_csv(out / "rows.csv", index=False)
    np.savez_compressed(out / "traces.npz", **traces)


if __name__ == "__main__":
    main()
