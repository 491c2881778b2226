"""Train and judge the cue learner (``cue_sarsa``) in the learner study's three conditions.

    python experiments/cues_study.py train --out runs/cues/table.json [--episodes 180] [--set K=V]
    python experiments/cues_study.py evaluate --table runs/cues/table.json --seeds eval \
        --out runs/cues/eval.csv
    python experiments/cues_study.py long --table runs/cues/table.json --out runs/cues/long.csv
    python experiments/cues_study.py death-probe --table runs/cues/table.json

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

``long`` flies ``long_flight_cues``; ``death-probe`` prints what the climb cue reads after the thermal's
death on the development roll-outs (``death_probe``).

Engine and timing: the compiled engine (``--engine fast``, default) flies the roll-outs at the
scenarios' own 1 ms control period, on the point mass all of a cell in lockstep, on the JSBSim twin
(``--backend jsbsim``, its gradient moment included) through its compiled loop one after the other;
``--engine reference`` uses the readable loop (the same run directories; needed for noisy cues), and
``--timing coarse`` a 0.01 s control period with RK4 over 0.01 s. The cue learner decides once a second
either way. ``--set`` applies to the cue learner and the baselines (controller parameters to the learner
only). The paper's learner (``paper_qlearning``) is flown from the learner study's own scenario files
(``scenarios/learner_*.yaml``, ``long_flight.yaml``) at their timing, from the same roll-out seeds,
without ``--set``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from soarlab import fast, runs, sim
from soarlab.scenario.load import load_scenario
from soarlab.scenario.rollouts import rollout_scenario
from soarlab.study.conditions import CONDITIONS, condition_metrics, death_time_s
from soarlab.study.criteria import evaluate as criteria

CUE_FILES = {
    name: f"scenarios/{c.scenario_file.removesuffix('.yaml')}_cues.yaml" for name, c in CONDITIONS.items()
}
TRAIN_BATCH_SEED = 7001
DEV_BATCH_SEED = 7002
COARSE_TIMING = ("timing.control_dt_s=0.01", "timing.physics_substeps=1")


def seeded(scenario, seeds: str):
    """The batch scenario of a seed set: training, development, or the scenario's own (evaluation)."""
    batch_seed = {"train": TRAIN_BATCH_SEED, "dev": DEV_BATCH_SEED}.get(seeds)
    return scenario if batch_seed is None else scenario.model_copy(update={"seed": batch_seed})


def scenario_for(
    condition: str, controller: str, seeds: str, index: int, timing: str, extra=(), backend=None
):
    overrides = list(COARSE_TIMING if timing == "coarse" else ()) + list(extra)
    if controller != "cue_sarsa":
        overrides += [f"controller.type={controller}", "controller.params={}"]
    s = load_scenario(CUE_FILES[condition], overrides, backend=backend)
    return rollout_scenario(seeded(s, seeds), index)


def fly(scenario, *, table: Path | None = None):
    """Fly one scenario through the readable loop (the cue learner warm-started from ``table``); the
    trajectory and the flight."""
    flight = sim.build(scenario)
    if table is not None:
        flight.learner.load_theta(table)
    with tempfile.TemporaryDirectory() as tmp:
        sim.run(scenario, Path(tmp), progress=False, flight=flight)
        traj = runs.read_trajectory(Path(tmp))
    return traj, getattr(flight.learner, "theta", np.empty(0))


def fly_many(scenarios, engine: str):
    """Each scenario's trajectory and final table (empty for a baseline): on the compiled engine, all in
    lockstep, or one after the other through the readable loop."""
    if engine == "fast" and all(fast.unsupported_reason(s) is None for s in scenarios):
        results = fast.fly(scenarios, keep_trajectory=True)
        return [(r.trajectory, r.theta_final, r.error) for r in results]
    out = []
    for s in scenarios:
        try:
            traj, theta = fly(
                s, table=None if s.controller.warm_start is None else Path(s.controller.warm_start)
            )
            out.append((traj, theta, ""))
        except Exception as exc:  # a failed roll-out is a row, reported
            out.append((None, None, str(exc)))
    return out


def with_table(scenario, table: Path | None):
    if table is None:
        return scenario
    return scenario.model_copy(
        update={"controller": scenario.controller.model_copy(update={"warm_start": str(table)})}
    )


def train(args) -> None:
    """Pooled episodes, the table carried from each to the next (``controller.warm_start``)."""
    from soarlab.control.cue_sarsa import save_table

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table = None
    curve = []
    names = list(CONDITIONS)
    for episode in range(args.episodes):
        condition = names[episode % len(names)]
        s = scenario_for(condition, "cue_sarsa", "train", episode // len(names), args.timing, args.set)
        s = with_table(s, table)
        [(traj, theta, error)] = fly_many([s], args.engine)
        if error:
            raise SystemExit(f"episode {episode}: {error}")
        config = sim.build(s).learner.config
        save_table(out, theta, config)  # the table so far: the next episode's warm start
        table = out
        m = condition_metrics(traj, t_death_s=death_time_s(s))
        curve.append({"episode": episode, "condition": condition, **m})
        print(
            f"{episode:4d} {condition:14s} dz {m['altitude_change_m']:+8.1f} m  "
            f"|mu| {m['mean_abs_mu_deg']:5.1f}",
            flush=True,
        )
    pd.DataFrame(curve).to_csv(out.with_suffix(".curve.csv"), index=False)
    print(f"wrote {out} and {out.with_suffix('.curve.csv')}")


def evaluate(args) -> None:
    rows = []
    variants = [
        ("cue_sarsa", "cue_sarsa"),
        ("paper_qlearning", "qlearning"),
        ("baseline_climb_rule", "climb_rule"),
        ("baseline_straight", "straight"),
    ]
    if args.only:
        variants = [v for v in variants if v[0] in args.only]
    table = Path(args.table) if args.table else None
    for condition in args.condition or list(CONDITIONS):
        for variant, controller in variants:
            if variant == "baseline_straight" and condition != "still_air":
                continue
            if variant == "paper_qlearning":  # the paper's learner as the learner study flies it
                base = load_scenario(f"scenarios/{CONDITIONS[condition].scenario_file}", backend=args.backend)
                scenarios = [rollout_scenario(seeded(base, args.seeds), i) for i in range(args.n)]
            else:
                scenarios = [
                    scenario_for(condition, controller, args.seeds, i, args.timing, args.set, args.backend)
                    for i in range(args.n)
                ]
                if controller == "cue_sarsa":
                    scenarios = [with_table(s, table) for s in scenarios]
            for index, (s, (traj, _, error)) in enumerate(
                zip(scenarios, fly_many(scenarios, args.engine), strict=True)
            ):
                m = {} if traj is None else condition_metrics(traj, t_death_s=death_time_s(s))
                rows.append(
                    {"variant": variant, "condition": condition, "rollout": index, "error": error, **m}
                )
            done = [
                r.get("altitude_change_m", np.nan)
                for r in rows
                if r["variant"] == variant and r["condition"] == condition
            ]
            print(variant, condition, f"median dz {np.nanmedian(done):+.1f} m", flush=True)
    frame = pd.DataFrame(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out, index=False)
    result = criteria(frame)
    print(result.to_string())
    result.to_csv(out.with_suffix(".criteria.csv"), index=False)


def long_flight(args) -> None:
    """``long_flight_cues.yaml``'s 20 roll-outs (its own seeds) per controller: the median altitude
    change of the cue learner (warm-started from ``--table``, learning online), ``climb_rule`` and the
    paper's learner (``long_flight.yaml``, as the learner study flies it). ``--set`` applies to the cue
    learner and ``climb_rule`` (their controller parameters to the learner only), as in ``evaluate``."""
    table = Path(args.table) if args.table else None
    base = load_scenario("scenarios/long_flight_cues.yaml", args.set, backend=args.backend)
    paper = load_scenario("scenarios/long_flight.yaml", backend=args.backend)
    rule = load_scenario(
        "scenarios/long_flight_cues.yaml",
        [*args.set, "controller.type=climb_rule", "controller.params={}"],
        backend=args.backend,
    )
    rows = []
    for variant, scenario in (
        ("cue_sarsa", with_table(base, table)),
        ("paper_qlearning", paper),
        ("baseline_climb_rule", rule),
    ):
        if args.only and variant not in args.only:
            continue
        scenarios = [rollout_scenario(scenario, i) for i in range(args.n)]
        for index, (traj, _, error) in enumerate(fly_many(scenarios, args.engine)):
            m = {} if traj is None else condition_metrics(traj)
            rows.append(
                {"variant": variant, "condition": "long_flight", "rollout": index, "error": error, **m}
            )
        done = [r.get("altitude_change_m", np.nan) for r in rows if r["variant"] == variant]
        print(variant, "long_flight", f"median dz {np.nanmedian(done):+.1f} m", flush=True)
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(rows).to_csv(out, index=False)  # after each controller: the flown ones are kept


def death_probe(args) -> None:
    """The climb cue in the ``--window`` s after the thermal's death, on the development roll-outs of
    the thermal-death condition: the cue learner (warm-started from ``--table``) and ``straight`` from the
    same starts, on the compiled engine (``--backend``, ``--set`` as in ``evaluate``). The cue is the
    energy rate over each second minus the reward baseline (the learner's reward,
    ``cue_sarsa.CueSarsaController._decide``); printed are the shares of seconds above, below and within
    the middle level (``+-climb_width / 2``), the cue's standard deviation, the peak-to-peak altitude
    about a straight-line trend, and the mean |mu|."""
    table = Path(args.table) if args.table else None
    for controller in ("cue_sarsa", "straight"):
        scenarios = [
            scenario_for("thermal_death", controller, "dev", i, "native", args.set, args.backend)
            for i in range(args.n)
        ]
        if controller == "cue_sarsa":
            scenarios = [with_table(s, table) for s in scenarios]
        learner = scenario_for("thermal_death", "cue_sarsa", "dev", 0, "native", args.set, args.backend)
        config = sim.build(learner).learner.config
        half = config.climb_width_mps / 2.0
        high = low = total = 0
        spread, peak, mu = [], [], []
        for s, (traj, _, error) in zip(scenarios, fly_many(scenarios, "fast"), strict=True):
            if error:
                raise SystemExit(f"{controller}: {error}")
            t0 = death_time_s(s)
            t, z = traj["t_s"].to_numpy(), traj["z_m"].to_numpy()
            grid = np.arange(t0, t0 + args.window + 1e-9, config.decision_s)
            cue = np.diff(np.interp(grid, t, traj["energy_height_m"].to_numpy())) / config.decision_s
            cue -= config.reward_baseline_mps
            high += int((cue > half).sum())
            low += int((cue < -half).sum())
            total += len(cue)
            spread.append(float(np.std(cue)))
            window = (t >= t0) & (t <= t0 + args.window)
            tw, zw = t[window], z[window]
            peak.append(float(np.ptp(zw - np.polyval(np.polyfit(tw, zw, 1), tw))))
            mu.append(float(np.degrees(np.abs(traj["mu_rad"].to_numpy()[window])).mean()))
        print(
            f"{controller}: climb cue high {high / total:.2f}, low {low / total:.2f}, "
            f"middle {1 - (high + low) / total:.2f}; std {np.mean(spread):.2f} m/s; "
            f"detrended altitude peak-to-peak (median) {np.median(peak):.1f} m; "
            f"mean |mu| {np.mean(mu):.1f} deg"
        )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train")
    p.add_argument("--out", required=True)
    p.add_argument("--episodes", type=int, default=180)
    p.add_argument("--timing", choices=("native", "coarse"), default="native")
    p.add_argument("--engine", choices=("fast", "reference"), default="fast")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(handler=train)
    p = sub.add_parser("evaluate")
    p.add_argument("--table", default=None)
    p.add_argument("--seeds", choices=("dev", "eval"), required=True)
    p.add_argument("--n", type=int, default=20)
    p.add_argument("--out", required=True)
    p.add_argument("--backend", default=None)
    p.add_argument("--only", action="append", default=[], metavar="VARIANT", help="fly only these variants")
    p.add_argument("--condition", action="append", default=[], choices=list(CONDITIONS), help="only these")
    p.add_argument("--timing", choices=("native", "coarse"), default="native")
    p.add_argument("--engine", choices=("fast", "reference"), default="fast")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(handler=evaluate)
    p = sub.add_parser("long")
    p.add_argument("--table", default=None)
    p.add_argument("--n", type=int, default=20)
    p.add_argument("--out", required=True)
    p.add_argument("--backend", default=None)
    p.add_argument("--engine", choices=("fast", "reference"), default="fast")
    p.add_argument("--only", action="append", default=[], metavar="VARIANT", help="fly only these variants")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(handler=long_flight)
    p = sub.add_parser("death-probe")
    p.add_argument("--table", default=None)
    p.add_argument("--n", type=int, default=20)
    p.add_argument("--window", type=float, default=60.0)
    p.add_argument("--backend", default=None)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(handler=death_probe)
    args = parser.parse_args(argv)
    np.seterr(all="ignore")
    args.handler(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
