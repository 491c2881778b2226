"""Train and judge the cue learner (``cue_sarsa``) in the learner study's three conditions.

    python experiments/cues_study.py train --out runs/cues/table.json [--episodes 180] [--set K=V]
    python experiments/cues_study.py evaluate --table runs/cues/table.json --seeds eval \
        --out runs/cues/eval.csv

``train`` flies pooled episodes on training seeds, one Q table carried across them (online learning
within each flight, the table kept from one flight to the next): the conditions in turn (young thermal,
still air, thermal death), episode ``k`` of a condition being roll-out ``k`` of its scenario under the
training batch seed. It writes the table (a ``controller.warm_start`` file) and the learning curve
(``<out>.curve.csv``: episode, condition, altitude change, mean |mu|).

``evaluate`` flies, per condition, 20 roll-outs of the cue learner warm-started from the table (still
learning online within each flight, each roll-out from the same table) and of the baselines
(``climb_rule``, ``straight``) from the same starts; ``--seeds dev`` uses the development batch seed,
``--seeds eval`` the scenarios' own seeds (the roll-outs the learner study reports on), never used for
training or choosing. It writes one row per roll-out (``soarlab.study.conditions.condition_metrics``)
and prints the five criteria (``soarlab.study.criteria.evaluate``).

Timing: every flight here, baselines included, is flown with a 0.01 s control period and RK4 over a
0.01 s physics step (``--timing native`` keeps the scenarios' 1 ms), which the readable loop flies at
about 100 simulated seconds per wall second. The cue learner decides once a second either way.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from soarlab import runs, sim
from soarlab.control.cue_sarsa import bind_flight
from soarlab.scenario.load import load_scenario
from soarlab.scenario.rollouts import rollout_scenario
from soarlab.study.conditions import CONDITIONS, condition_metrics, death_time_s
from soarlab.study.criteria import evaluate as criteria

CUE_FILES = {
    name: f"scenarios/{c.scenario_file.removesuffix('.yaml')}_cues.yaml" for name, c in CONDITIONS.items()
}
TRAIN_BATCH_SEED = 7001
DEV_BATCH_SEED = 7002
FAST_TIMING = ("timing.control_dt_s=0.01", "timing.physics_substeps=1")


def scenario_for(
    condition: str, controller: str, seeds: str, index: int, timing: str, extra=(), backend=None
):
    overrides = list(FAST_TIMING if timing == "fast" else ()) + list(extra)
    if controller != "cue_sarsa":
        overrides += [f"controller.type={controller}", "controller.params={}"]
    s = load_scenario(CUE_FILES[condition], overrides, backend=backend)
    if seeds == "train":
        s = s.model_copy(update={"seed": TRAIN_BATCH_SEED})
    elif seeds == "dev":
        s = s.model_copy(update={"seed": DEV_BATCH_SEED})
    return rollout_scenario(s, index)


def fly(scenario, *, table: Path | None = None):
    """Fly one scenario through the readable loop (the cue learner warm-started from ``table``); the
    trajectory and the flight."""
    flight = sim.build(scenario)
    if table is not None:
        flight.learner.load_theta(table)
    bind_flight(flight)
    with tempfile.TemporaryDirectory() as tmp:
        sim.run(scenario, Path(tmp), progress=False, figures=False, flight=flight)
        traj = runs.read_trajectory(Path(tmp))
    return traj, flight


def train(args) -> None:
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table = None
    curve = []
    names = list(CONDITIONS)
    for episode in range(args.episodes):
        condition = names[episode % len(names)]
        s = scenario_for(condition, "cue_sarsa", "train", episode // len(names), args.timing, args.set)
        traj, flight = fly(s, table=table)
        learner = flight.learner
        learner.save_theta(out)  # the table so far: the next episode's warm start
        table = out
        m = condition_metrics(traj, t_death_s=death_time_s(s))
        curve.append({"episode": episode, "condition": condition, **m})
        print(
            f"{episode:4d} {condition:14s} dz {m['altitude_change_m']:+8.1f} m  "
            f"|mu| {m['mean_abs_mu_deg']:5.1f}",
            flush=True,
        )
    learner.save_theta(out)
    pd.DataFrame(curve).to_csv(out.with_suffix(".curve.csv"), index=False)
    print(f"wrote {out} and {out.with_suffix('.curve.csv')}")


def evaluate(args) -> None:
    rows = []
    variants = [
        ("cue_sarsa", "cue_sarsa"),
        ("baseline_climb_rule", "climb_rule"),
        ("baseline_straight", "straight"),
    ]
    for condition in CONDITIONS:
        for variant, controller in variants:
            if variant == "baseline_straight" and condition != "still_air":
                continue
            for index in range(args.n):
                s = scenario_for(
                    condition, controller, args.seeds, index, args.timing, args.set, args.backend
                )
                error = ""
                try:
                    traj, _ = fly(
                        s, table=Path(args.table) if controller == "cue_sarsa" and args.table else None
                    )
                    m = condition_metrics(traj, t_death_s=death_time_s(s))
                except Exception as exc:  # a failed roll-out is a row, reported
                    error, m = str(exc), {}
                rows.append(
                    {"variant": variant, "condition": condition, "rollout": index, "error": error, **m}
                )
                print(variant, condition, index, f"{m.get('altitude_change_m', math.nan):+.1f}", flush=True)
    table = pd.DataFrame(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(out, index=False)
    result = criteria(table)
    print(result.to_string())
    result.to_csv(out.with_suffix(".criteria.csv"), index=False)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train")
    p.add_argument("--out", required=True)
    p.add_argument("--episodes", type=int, default=180)
    p.add_argument("--timing", choices=("fast", "native"), default="fast")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(handler=train)
    p = sub.add_parser("evaluate")
    p.add_argument("--table", default=None)
    p.add_argument("--seeds", choices=("dev", "eval"), required=True)
    p.add_argument("--n", type=int, default=20)
    p.add_argument("--out", required=True)
    p.add_argument("--backend", default=None)
    p.add_argument("--timing", choices=("fast", "native"), default="fast")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(handler=evaluate)
    args = parser.parse_args(argv)
    np.seterr(all="ignore")
    args.handler(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
