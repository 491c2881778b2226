"""``soarlab figures``: figures that need no flight (the paper's Figures 1 and 2)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "figures",
        help="draw figures that need no flight (soarlab figures models)",
        description="Draw figures that need no flight. 'models': the paper's Figures 1 and 2.",
    )
    kinds = parser.add_subparsers(dest="kind", required=True, metavar="KIND")
    models = kinds.add_parser(
        "models",
        help="the atmosphere model: updraft profiles (Fig. 1) and the thermal life cycle (Fig. 2)",
        description=(
            "Write updraft_profiles.png (Figure 1: one Allen (2006) thermal's updraft against the distance "
            "from its centre at z/zi = 0.1, 0.2, 0.4, 0.6, 0.8 for w* = 2.56 m/s, zi = 1401 m, and the "
            "peak and mean updraft against height) and life_cycle.png (Figure 2: the life coefficient "
            "c_xi(t) for xi = 0.1, 0.5, 1 with its latency, growth, maturity and fade-off phases)."
        ),
    )
    models.add_argument(
        "--out", default="runs/figures", metavar="DIR", help="output directory (runs/figures)"
    )
    models.add_argument("--dpi", type=float, default=150.0, help="resolution (150)")
    models.set_defaults(handler=handle_models)


def handle_models(args: argparse.Namespace) -> int:
    from soarlab.report.model_figures import write_model_figures

    for path in write_model_figures(args.out, dpi=args.dpi):
        print(path)
    return 0
