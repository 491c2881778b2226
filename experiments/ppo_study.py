"""Judge a trained PPO policy (``ppo_policy``) by the learner study's criteria, as the cue learner is judged.

    python experiments/ppo_study.py evaluate --model docs/results/ppo/model.zip --seeds eval \
        --out docs/results/ppo/eval_pointmass.csv --baselines docs/results/cues/eval_pointmass.csv
    python experiments/ppo_study.py evaluate --model docs/results/ppo/model.zip --seeds eval \
        --backend jsbsim --set 'aircraft.options={roll_gradient: true}' \
        --variant ppo --variant baseline_straight --variant baseline_climb_rule \
        --out docs/results/ppo/eval_jsbsim.csv
    python experiments/ppo_study.py long --model docs/results/ppo/model.zip \
        --out docs/results/ppo/long_flight_pointmass.csv

The roll-outs are ``experiments/cues_study.py``'s: per condition the cue learner's scenario
(``CUE_FILES``) with the controller replaced by ``ppo_policy`` (the model's path as its one parameter),
roll-out ``i`` of the seed set (``--seeds eval``: the scenarios' own seeds, the ones the learner study
reports; ``dev``: the development batch seed), through the readable loop (``soarlab.sim``) on either
backend. Timing: the scenario's own (1 ms on the point mass), or with ``--timing coarse``
``cues_study.COARSE_TIMING`` (the 0.01 s RK4 step of the cue environment, the step the policy was
trained at; ten times cheaper). The policy decides once a second on the observation ``CueSoaringEnv``
gives (``soarlab.control.ppo_policy``), deterministically (the most probable action). ``--variant``
adds baselines flown from the same starts (``cues_study.scenario_for``), on the compiled engine where
it flies them (the same rows as the readable loop's).

``evaluate`` writes one row per roll-out in the format of ``docs/results/cues/eval_*.csv``
(``soarlab.study.conditions.condition_metrics``), rewritten after every roll-out so that a long run
leaves what it flew, and prints the five criteria (``soarlab.study.criteria.evaluate``) over its rows
plus any ``--baselines`` file's baseline rows (the same roll-outs flown by ``cues_study.py``), written
to ``<out>.criteria.csv``; ``criteria --rows A.csv --baselines B.csv --out A.csv`` recomputes that from
files; ``table --rows A.csv --label L`` prints its cells as a markdown table. ``long`` flies
``scenarios/long_flight_cues.yaml``'s 20 roll-outs (its own seeds) with the policy, and
``--variant baseline_climb_rule`` adds ``climb_rule`` from the same starts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cues_study import COARSE_TIMING, CUE_FILES, fly_many, scenario_for, seeded

from soarlab.errors import SoarlabError
from soarlab.scenario.load import load_scenario
from soarlab.scenario.rollouts import rollout_scenario
from soarlab.study.conditions import CONDITIONS, condition_metrics, death_time_s
from soarlab.study.criteria import evaluate as criteria

VARIANTS = {"ppo": "ppo_policy", "baseline_climb_rule": "climb_rule", "baseline_straight": "straight"}


def policy_overrides(model: str) -> list[str]:
    """The controller section that flies the model (the scenario keeps its alpha policy)."""
    return ["controller.type=ppo_policy", f"controller.params={{model_path: '{model}'}}"]


def timing_overrides(timing: str) -> list[str]:
    return list(COARSE_TIMING) if timing == "coarse" else []


def scenarios_of(variant: str, condition: str, args) -> list:
    if variant == "ppo":
        overrides = [*timing_overrides(args.timing), *args.set, *policy_overrides(args.model)]
        base = load_scenario(CUE_FILES[condition], overrides, backend=args.backend)
        return [rollout_scenario(seeded(base, args.seeds), i) for i in range(args.n)]
    return [
        scenario_for(condition, VARIANTS[variant], args.seeds, i, args.timing, args.set, args.backend)
        for i in range(args.n)
    ]


def fly_rows(variant: str, condition: str, scenarios, rows: list, out: Path, *, death: bool = True) -> None:
    """Fly each scenario through the readable loop, appending its row and rewriting ``out``."""
    for index, s in enumerate(scenarios):
        # A baseline flies on the compiled engine where it can (the same rows as the readable loop's).
        [(traj, _, error)] = fly_many([s], "reference" if variant == "ppo" else "fast")
        m = {} if traj is None else condition_metrics(traj, t_death_s=death_time_s(s) if death else np.nan)
        rows.append({"variant": variant, "condition": condition, "rollout": index, "error": error, **m})
        print(
            f"{variant} {condition} {index:2d}: dz {m.get('altitude_change_m', np.nan):+7.1f} m  "
            f"|mu| {m.get('mean_abs_mu_deg', np.nan):5.1f} deg  {error}",
            flush=True,
        )
        pd.DataFrame(rows).to_csv(out, index=False)
    done = [
        r.get("altitude_change_m", np.nan)
        for r in rows
        if (r["variant"], r["condition"]) == (variant, condition)
    ]
    print(variant, condition, f"median dz {np.nanmedian(done):+.1f} m", flush=True)


def evaluate(args) -> None:
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows: list = []
    for condition in args.condition or list(CONDITIONS):
        for variant in args.variant or ["ppo"]:
            if variant == "baseline_straight" and condition != "still_air":
                continue
            fly_rows(variant, condition, scenarios_of(variant, condition, args), rows, out)
    frame = pd.DataFrame(rows)
    report_criteria(frame, args.baselines, out)


def report_criteria(frame: pd.DataFrame, baselines: list[str], out: Path) -> None:
    """The criteria over ``frame`` plus the baseline rows of the ``baselines`` files."""
    parts = [frame]
    for path in baselines:
        other = pd.read_csv(path)
        parts.append(other[other["variant"].str.startswith("baseline_")])
    table = pd.concat(parts, ignore_index=True)
    result = criteria(table)
    print(result.to_string())
    result.to_csv(out.with_suffix(".criteria.csv"), index=False)


def criteria_only(args) -> None:
    """The criteria of rows already flown (``--rows``) with the baselines of ``--baselines``."""
    frames = [pd.read_csv(path) for path in args.rows]
    report_criteria(pd.concat(frames, ignore_index=True), args.baselines, Path(args.out))


def table(args) -> None:
    """A markdown table of the cells of ``--rows`` files (``soarlab.study.criteria.cells``), one label
    per file (``--label``, e.g. the backend and timing)."""
    from soarlab.study.criteria import cells

    print("| backend | condition | controller | n | median dz (m) | IQR (m) | mean abs mu (deg) | sink (m/s) "
          "| abs mu after death (deg) | guard fraction |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path, label in zip(args.rows, args.label, strict=True):
        for _, c in cells(pd.read_csv(path)).iterrows():
            death = "" if np.isnan(c["mu_after_death_deg"]) else f"{c['mu_after_death_deg']:.1f}"
            print(
                f"| {label} | {c['condition']} | {c['variant']} | {c['n']} | {c['dz_median_m']:+.0f} | "
                f"{c['dz_q25_m']:+.0f} .. {c['dz_q75_m']:+.0f} | {c['mu_mean_deg']:.1f} | "
                f"{c['sink_mean_mps']:.3f} | {death} | {c['guard_fraction']:.2f} |"
            )


def long_flight(args) -> None:
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows: list = []
    for variant in args.variant or ["ppo"]:
        extra = policy_overrides(args.model) if variant == "ppo" else [
            f"controller.type={VARIANTS[variant]}", "controller.params={}"]  # fmt: skip
        overrides = [*timing_overrides(args.timing), *args.set, *extra]
        base = load_scenario("scenarios/long_flight_cues.yaml", overrides, backend=args.backend)
        scenarios = [rollout_scenario(base, i) for i in range(args.n)]
        fly_rows(variant, "long_flight", scenarios, rows, out, death=False)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, handler in (("evaluate", evaluate), ("long", long_flight)):
        p = sub.add_parser(name)
        p.add_argument("--model", required=True, help="the PPO model (.zip) ppo_train.py wrote")
        p.add_argument("--n", type=int, default=20)
        p.add_argument("--out", required=True)
        p.add_argument("--backend", default=None)
        p.add_argument("--variant", action="append", default=[], choices=list(VARIANTS))
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
        p.add_argument("--timing", choices=("native", "coarse"), default="native")
        p.set_defaults(handler=handler)
        if name == "evaluate":
            p.add_argument("--seeds", choices=("dev", "eval"), required=True)
            p.add_argument("--condition", action="append", default=[], choices=list(CONDITIONS))
            p.add_argument("--baselines", action="append", default=[], help="CSV with baseline rows")
    p = sub.add_parser("table")
    p.add_argument("--rows", action="append", required=True, help="CSV of flown rows")
    p.add_argument("--label", action="append", required=True, help="one per --rows file")
    p.set_defaults(handler=table, variant=["none"])
    p = sub.add_parser("criteria")
    p.add_argument("--rows", action="append", required=True, help="CSV of flown rows")
    p.add_argument("--baselines", action="append", default=[], help="CSV with baseline rows")
    p.add_argument("--out", required=True, help="<out>.criteria.csv is written")
    p.set_defaults(handler=criteria_only, variant=["none"])
    args = parser.parse_args(argv)
    np.seterr(all="ignore")
    try:
        if "ppo" in (args.variant or ["ppo"]):
            from soarlab.control.ppo_policy import load_ppo

            load_ppo(args.model, 7)  # a missing extra or a bad model file: one clear error, up front
        args.handler(args)
    except SoarlabError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
