"""The cue study's tables and figure from the roll-out rows ``cues_study.py evaluate`` and ``long`` wrote.

    python experiments/cues_report.py docs/results/cues/eval_pointmass.csv docs/results/cues/eval_jsbsim.csv \
        --long docs/results/cues/long_flight_pointmass.csv --long docs/results/cues/long_flight_jsbsim.csv \
        --figure docs/img/cues_altitude.png

Each CSV is one backend's rows (its backend is taken from the file name: ``*jsbsim*`` or the point
mass). Prints Markdown tables: per controller, condition and backend the median altitude change with
its interquartile range, mean |mu|, the sink and |mu| after the death; the five criteria per learner and
backend (``soarlab.study.criteria.evaluate``); and the long flight's median altitude change and flight
time. The figure puts the criteria's measures side by side, one panel each, every controller with a
box per backend and every roll-out a dot: the young thermal's altitude change, |mu| in the 60 s after
the death, still air's mean |mu| (the criteria's 5 deg drawn), and the long flight's time aloft (its
altitude change is the table's: every flight so far ends on the ground).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from soarlab.study.criteria import GAIN_FRACTION, SINK_TOLERANCE, STILL_MU_DEG, evaluate

ORDER = ("cue_sarsa", "paper_qlearning", "baseline_climb_rule", "baseline_straight")
CONDITIONS = ("still_air", "young_thermal", "thermal_death")
BACKENDS = ("pointmass", "jsbsim")
COLOURS = {"pointmass": "tab:blue", "jsbsim": "tab:orange"}
PANELS = (  # (condition, column, title, criterion line)
    ("young_thermal", "altitude_change_m", "young thermal: altitude change (m)", 0.0),
    ("thermal_death", "mean_abs_mu_after_death_deg", "thermal death: |mu| in the 60 s after (deg)",
     STILL_MU_DEG),
    ("still_air", "mean_abs_mu_deg", "still air: mean |mu| (deg)", STILL_MU_DEG),
    ("long_flight", "t_end_s", "long flight (1200 s from 300 m): time aloft (s)", None),
)  # fmt: skip


def backend_of(path: Path) -> str:
    return "jsbsim" if "jsbsim" in path.name else "pointmass"


def ordered(names) -> list[str]:
    """The known controllers in ``ORDER``, any other (a later learner) after them in first-seen order."""
    names = list(dict.fromkeys(names))
    return [n for n in ORDER if n in names] + [n for n in names if n not in ORDER]


def label(variant: str) -> str:
    return variant.removeprefix("baseline_")


def read(paths, backend_from=backend_of) -> pd.DataFrame:
    frames = []
    for name in paths:
        frame = pd.read_csv(name)
        frame["backend"] = backend_from(Path(name))
        frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def table(frame: pd.DataFrame) -> str:
    lines = [
        "| backend | condition | controller | n | median dz (m) | IQR (m) | mean abs mu (deg) | "
        "sink (m/s) | abs mu after death (deg) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for backend in BACKENDS:
        for condition in CONDITIONS:
            cell = frame[(frame["backend"] == backend) & (frame["condition"] == condition)]
            for variant in ordered(cell["variant"]):
                rows = cell[cell["variant"] == variant]
                dz = rows["altitude_change_m"]
                after = rows["mean_abs_mu_after_death_deg"].mean()
                lines.append(
                    f"| {backend} | {condition} | {label(variant)} | {len(rows)} | {dz.median():+.0f} | "
                    f"{dz.quantile(0.25):+.0f} .. {dz.quantile(0.75):+.0f} | "
                    f"{rows['mean_abs_mu_deg'].mean():.1f} | {rows['mean_sink_mps'].mean():.3f} | "
                    f"{'' if pd.isna(after) else f'{after:.1f}'} |"
                )
    return "\n".join(lines)


def criteria_table(frame: pd.DataFrame) -> str:
    """The five criteria per learner (and ``climb_rule``) and backend: the number and whether it is met."""
    lines = [
        "| backend | controller | still air: mean abs mu (deg) | still air: sink / straight's | "
        "young: median dz (m) | young: half of climb_rule's median dz (m) | "
        "after death: abs mu (deg) | met |",
        "|---|---|---|---|---|---|---|---|",
    ]
    nan = float("nan")

    def mark(value: float, ok: bool, spec: str) -> str:
        return "-" if pd.isna(value) else f"{value:{spec}} {'yes' if ok else '**no**'}"

    for backend in BACKENDS:
        rows = frame[frame["backend"] == backend]
        if not len(rows):
            continue
        # climb_rule judged as a learner too (its gain criterion then holds by construction)
        rule = rows[rows["variant"] == "baseline_climb_rule"].assign(variant="climb_rule")
        result = evaluate(pd.concat([rows, rule], ignore_index=True)).set_index("variant")
        for variant in ordered(result.index):
            r = result.loc[variant]
            still, ratio = r.get("still_mu_deg", nan), r.get("still_sink_ratio", nan)
            young, rule = r.get("young_dz_median_m", nan), r.get("climb_rule_dz_median_m", nan)
            death = r.get("death_mu_after_deg", nan)
            cells = [
                mark(still, still < STILL_MU_DEG, ".1f"),
                mark(ratio, abs(ratio - 1.0) <= SINK_TOLERANCE, ".3f"),
                mark(young, young > 0.0, "+.0f"),
                mark(GAIN_FRACTION * rule, young > 0.0 and young >= GAIN_FRACTION * rule, "+.0f"),
                mark(death, death < STILL_MU_DEG, ".1f"),
            ]
            lines.append(f"| {backend} | {label(variant)} | {' | '.join(cells)} | {r['criteria_met']} |")
    return "\n".join(lines)


def long_table(frame: pd.DataFrame) -> str:
    lines = [
        "| backend | controller | n | median dz (m) | median flight time (s) | longest flight (s) | "
        "whole flight |",
        "|---|---|---|---|---|---|---|",
    ]
    for backend in BACKENDS:
        cell = frame[frame["backend"] == backend]
        for variant in ordered(cell["variant"]):
            rows = cell[cell["variant"] == variant]
            t = rows["t_end_s"]
            whole = int((t >= 1200.0 - 1e-6).sum())
            lines.append(
                f"| {backend} | {label(variant)} | {len(rows)} | {rows['altitude_change_m'].median():+.0f} | "
                f"{t.median():.0f} | {t.max():.0f} | {whole}/{len(rows)} |"
            )
    return "\n".join(lines)


def figure(frame: pd.DataFrame, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.8), squeeze=False)
    width = 0.36
    for ax, (condition, column, title, line) in zip(axes[0], PANELS, strict=True):
        cell = frame[frame["condition"] == condition]
        names = ordered(cell["variant"])
        for k, name in enumerate(names):
            for j, backend in enumerate(BACKENDS):
                values = cell[(cell["variant"] == name) & (cell["backend"] == backend)][column].dropna()
                if not len(values):
                    continue
                x = k + (j - 0.5) * width
                box = ax.boxplot([values], positions=[x], widths=width * 0.85, showfliers=False,
                                 patch_artist=True, medianprops={"color": "k"})  # fmt: skip
                box["boxes"][0].set_facecolor(COLOURS[backend])
                box["boxes"][0].set_alpha(0.6)
                ax.plot([x] * len(values), values, ".", color="k", alpha=0.35, markersize=3)
        ax.set_xticks(range(len(names)), [label(n) for n in names], rotation=20)
        ax.set_xlim(-0.6, len(names) - 0.4)
        if line is not None:
            ax.axhline(line, color="grey", linewidth=0.8, linestyle="--" if line else "-")
        ax.set_title(title, fontsize=9)
    axes[0][0].legend(
        handles=[Patch(facecolor=COLOURS[b], alpha=0.6, label=b) for b in BACKENDS],
        loc="lower left",
        fontsize=8,
    )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("csv", nargs="+", help="evaluate's rows, one file per backend")
    parser.add_argument("--long", action="append", default=[], help="long's rows, one file per backend")
    parser.add_argument("--figure", default=None)
    args = parser.parse_args(argv)
    frame = read(args.csv)
    print(table(frame))
    print()
    print(criteria_table(frame))
    long_rows = read(args.long)
    if len(long_rows):
        print()
        print(long_table(long_rows))
    if args.figure:
        figure(pd.concat([frame, long_rows], ignore_index=True), Path(args.figure))
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
