"""The table and the altitude-trace figure of docs/baselines.md, from ``experiments/baselines_table.py``'s
output directories (``rows.csv``, ``traces.npz``).

    .venv/bin/python experiments/baselines_report.py runs/baselines/long_flight_pointmass \
        runs/baselines/long_flight_jsbsim --figure docs/img/baselines_long_flight.png

prints a Markdown table (medians over the roll-outs, with how many flew the whole flight) and draws,
per backend, every roll-out's altitude against time, one panel per controller.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

ORDER = ("straight", "climb_rule", "ekf_thermal", "oracle", "qlearning")
LABELS = {
    "straight": "straight",
    "climb_rule": "climb_rule",
    "ekf_thermal": "ekf_thermal",
    "oracle": "oracle (reads the field: upper bound)",
    "qlearning": "the paper's learner (qlearning)",
}


def table(rows: pd.DataFrame, duration_s: float) -> str:
    lines = [
        "| controller | backend | n | median altitude change (m) | median flight time (s) | whole flight | "
        "median max altitude (m) | median time circling | median climb while circling (m/s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for backend in ("pointmass", "jsbsim"):
        for controller in ORDER:
            mine = rows[(rows.controller == controller) & (rows.backend == backend)]
            if mine.empty:
                continue
            whole = int((mine.t_end_s >= duration_s - 1e-6).sum())
            lines.append(
                f"| {LABELS[controller]} | {backend} | {len(mine)} | {mine.dz_m.median():+.0f} | "
                f"{mine.t_end_s.median():.0f} | {whole}/{len(mine)} | {mine.z_max_m.median():.0f} | "
                f"{mine.circling_frac.median():.0%} | {mine.climb_circling_mps.median():+.2f} |"
            )
    return "\n".join(lines)


def figure(traces: dict[str, np.ndarray], rows: pd.DataFrame, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    backends = [b for b in ("pointmass", "jsbsim") if (rows.backend == b).any()]
    controllers = [c for c in ORDER if (rows.controller == c).any()]
    fig, axes = plt.subplots(
        len(backends), len(controllers), figsize=(3.2 * len(controllers), 2.8 * len(backends)),
        sharex=True, sharey=True, squeeze=False,
    )  # fmt: skip
    for i, backend in enumerate(backends):
        for j, controller in enumerate(controllers):
            ax = axes[i, j]
            for key, trace in traces.items():
                c, b, _ = key.split("/")
                if c == controller and b == backend:
                    ax.plot(trace[:, 0], trace[:, 1], lw=0.7, alpha=0.7)
            ax.set_title(f"{controller} ({backend})", fontsize=9)
            ax.grid(alpha=0.3)
            if i == len(backends) - 1:
                ax.set_xlabel("t (s)")
            if j == 0:
                ax.set_ylabel("altitude (m)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", type=Path)
    parser.add_argument("--duration-s", type=float, default=1200.0)
    parser.add_argument("--figure", type=Path, default=None)
    parser.add_argument("--title", default="long_flight: altitude of every roll-out")
    args = parser.parse_args()
    rows = pd.concat([pd.read_csv(d / "rows.csv") for d in args.dirs], ignore_index=True)
    print(table(rows, args.duration_s))
    if args.figure is not None:
        traces: dict[str, np.ndarray] = {}
        for d in args.dirs:
            with np.load(d / "traces.npz") as data:
                traces.update({key: data[key] for key in data.files})
        figure(traces, rows, args.figure, args.title)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
