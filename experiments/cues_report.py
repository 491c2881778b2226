"""The cue study's table and figure from the roll-out rows ``cues_study.py evaluate`` wrote.

    python experiments/cues_report.py runs/cues/eval.csv [more.csv ...] --figure docs/img/cues_altitude.png

Each CSV is one backend's evaluation (its ``backend`` is taken from the file name: ``*jsbsim*`` or the
point mass). Prints one Markdown table (median altitude change with its interquartile range, mean |mu|,
the still-air sink and |mu| after the death, per controller and condition) and the five criteria per
learner (``soarlab.study.criteria.evaluate``), and draws every roll-out's altitude change per controller,
condition and backend side by side.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from soarlab.study.criteria import evaluate

ORDER = ("cue_sarsa", "paper_qlearning", "baseline_climb_rule", "baseline_straight")
CONDITIONS = ("still_air", "young_thermal", "thermal_death")


def backend_of(path: Path) -> str:
    return "jsbsim" if "jsbsim" in path.name else "pointmass"


def table(frame: pd.DataFrame) -> str:
    lines = [
        "| backend | condition | controller | n | median dz (m) | IQR (m) | mean abs mu (deg) | "
        "sink (m/s) | abs mu after death (deg) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (backend, condition, variant), rows in frame.groupby(["backend", "condition", "variant"], sort=False):
        dz = rows["altitude_change_m"]
        after = rows["mean_abs_mu_after_death_deg"].mean()
        lines.append(
            f"| {backend} | {condition} | {variant} | {len(rows)} | {dz.median():+.0f} | "
            f"{dz.quantile(0.25):+.0f} .. {dz.quantile(0.75):+.0f} | {rows['mean_abs_mu_deg'].mean():.1f} | "
            f"{rows['mean_sink_mps'].mean():.3f} | {'' if pd.isna(after) else f'{after:.1f}'} |"
        )
    return "\n".join(lines)


def figure(frame: pd.DataFrame, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    backends = list(dict.fromkeys(frame["backend"]))
    fig, axes = plt.subplots(
        len(backends), len(CONDITIONS), figsize=(4 * len(CONDITIONS), 3.2 * len(backends)), squeeze=False
    )
    for i, backend in enumerate(backends):
        for j, condition in enumerate(CONDITIONS):
            ax = axes[i][j]
            cell = frame[(frame["backend"] == backend) & (frame["condition"] == condition)]
            names = [name for name in ORDER if name in set(cell["variant"])]
            data = [cell[cell["variant"] == name]["altitude_change_m"].dropna() for name in names]
            if names:
                ax.boxplot(data, showfliers=False)
                for k, values in enumerate(data, start=1):
                    ax.plot([k] * len(values), values, ".", color="k", alpha=0.4)
                ax.set_xticks(
                    range(1, len(names) + 1), [n.replace("baseline_", "") for n in names], rotation=20
                )
                ax.axhline(0.0, color="grey", linewidth=0.8)
            else:
                ax.text(0.5, 0.5, "not flown", ha="center", va="center", transform=ax.transAxes)
                ax.set_xticks([])
                ax.set_yticks([])
            ax.set_title(f"{condition} ({backend})")
            ax.set_ylabel("altitude change (m)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("csv", nargs="+")
    parser.add_argument("--figure", default=None)
    args = parser.parse_args(argv)
    frames = []
    for name in args.csv:
        frame = pd.read_csv(name)
        frame["backend"] = backend_of(Path(name))
        frames.append(frame)
    frame = pd.concat(frames, ignore_index=True)
    print(table(frame))
    for backend, rows in frame.groupby("backend", sort=False):
        print(f"\ncriteria, {backend}:")
        print(evaluate(rows).to_string(index=False))
    if args.figure:
        figure(frame, Path(args.figure))
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
