"""``soarlab convergence``: the paper's convergence analysis (its Figure 3) over batches of roll-outs."""

from __future__ import annotations

import argparse
import sys

from soarlab.commands._common import add_rollout_arguments, guarded

PAPER_CHAIN = "still_air,thermal_birth,thermal_death"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "convergence",
        help="batches of a chain of scenarios, theta convergence and the paper's Figure 3",
        description=(
            "Fly a batch of roll-outs of each scenario in order (soarlab batch, resumable, into "
            "OUT/<id>/), estimate theta_opt_hat of each as the mean over roll-outs of each one's mean theta "
            "over the last --tail-s seconds, and plot ||theta_t - theta_opt_hat||_2 (mean and std over "
            "the roll-outs, log axis) against time: OUT/convergence.png. The settling time is the first "
            "time after which the mean error stays at or below --fraction of its value at t = 0 "
            "(OUT/settling_times.csv). By default each later scenario's learner starts from the previous "
            "one's theta_opt_hat (controller.warm_start), as the paper's sequence still_air -> "
            "thermal_birth -> thermal_death implies."
        ),
    )
    from soarlab.convergence import DEFAULT_FRACTION, DEFAULT_TAIL_S  # numpy: only when this command runs

    parser.add_argument(
        "--scenarios",
        default=PAPER_CHAIN,
        metavar="A,B,...",
        help=f"comma-separated scenario names (in scenarios/) or files, in chain order ({PAPER_CHAIN})",
    )
    add_rollout_arguments(parser, 50, "per scenario")
    parser.add_argument(
        "--out", default="runs/convergence", metavar="DIR", help="output directory (runs/convergence)"
    )
    parser.add_argument(
        "--tail-s",
        type=float,
        default=DEFAULT_TAIL_S,
        help=f"tail window for theta_opt_hat ({DEFAULT_TAIL_S:g} s)",
    )
    parser.add_argument(
        "--fraction", type=float, default=DEFAULT_FRACTION, help=f"settling threshold ({DEFAULT_FRACTION:g})"
    )
    parser.add_argument(
        "--no-warm-start", action="store_true", help="start every scenario from its own theta, not a chain"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a key in every scenario of the chain (repeatable)",
    )
    parser.add_argument("--seed", type=int, default=None, help="override every scenario's seed")
    parser.add_argument("--backend", default=None, help="override the aircraft backend")
    parser.add_argument("--keep-logs", action="store_true", help="keep every roll-out's trajectory")
    parser.add_argument("--progress", action="store_true", help="progress bars even without a terminal")
    parser.set_defaults(handler=guarded(handle))


def handle(args: argparse.Namespace) -> int:
    from soarlab.batch import format_summary
    from soarlab.convergence import run_chain
    from soarlab.errors import check_positive, check_range
    from soarlab.report.model_figures import convergence_plot

    check_positive("--tail-s", args.tail_s)  # named as typed; run_chain checks them again by parameter
    check_range("--fraction", args.fraction, 0.0, 1.0, low_open=True)
    names = [name.strip() for name in args.scenarios.split(",") if name.strip()]
    result = run_chain(
        names,
        args.out,
        args.rollouts,
        overrides=args.overrides,
        seed=args.seed,
        backend=args.backend,
        warm_start=not args.no_warm_start,
        workers=args.workers,
        tail_s=args.tail_s,
        fraction=args.fraction,
        keep_logs=args.keep_logs,
        progress=args.progress or sys.stderr.isatty(),
        draw=convergence_plot,
        on_batch=lambda batch: print(format_summary(batch), flush=True),
    )
    print("soarlab convergence:")
    print(result.statement)
    print(f"  figure          {result.figure_path}")
    print(f"  settling times  {result.settling_path}")
    print(f"  curves          {result.curves_path}")
    print(f"  report          {result.report_path}")
    return 0
