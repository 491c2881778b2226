"""``soarlab sweep``: fly a grid of scenario keys x seeded roll-outs and write one tidy table."""

from __future__ import annotations

import argparse
from pathlib import Path

from soarlab.commands._common import guarded, non_negative_int, worker_count


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="fly a grid of scenario keys x seeds and write one table",
        description=(
            "Fly every grid point of a sweep file (scenario, grid of dotted scenario keys -> value "
            "lists, seeds per point, overrides) with SEEDS roll-outs each (roll-out i with the seed "
            "soarlab.batch.rollout_seed(scenario seed, i)), on a local process pool or a Dask cluster, "
            "and write one Parquet table: a row per roll-out sorted by (cell, rollout), with cell, "
            "every swept key, rollout, seed and the batch metrics. A roll-out whose worker dies is "
            "retried; the retries go to the sweep manifest next to the table (FILE stem + "
            ".manifest.json), never into the table, whose bytes depend only on the sweep. Every cell "
            "is validated before anything flies. See sweeps/example_sweep.yaml."
        ),
    )
    parser.add_argument("sweep", metavar="SWEEP.yaml", help="sweep file")
    parser.add_argument(
        "--out",
        default=None,
        metavar="FILE.parquet",
        help="table path (default: runs/sweep-<name>.parquet); checked before anything flies: an existing "
        "file is replaced only if it is the table of this same sweep",
    )
    parser.add_argument(
        "--executor",
        choices=("process", "dask"),
        default="process",
        help="process (default): a pool of local processes; dask: a Dask cluster's workers (--scheduler)",
    )
    parser.add_argument(
        "--workers", type=worker_count, default=None, metavar="N", help="processes (CPU count)"
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:8786", help="Dask scheduler (with --executor dask)"
    )
    parser.add_argument(
        "--max-retries",
        type=non_negative_int,
        default=2,
        metavar="N",
        help="retries per roll-out whose worker died (2)",
    )
    parser.add_argument(
        "--keep-logs",
        action="store_true",
        help="keep each roll-out's run directory under <FILE stem>-logs/ (a path shared with the workers)",
    )
    parser.set_defaults(handler=guarded(handle))


def handle(args: argparse.Namespace) -> int:
    import os
    import sys

    from soarlab import fast, kernel_cache
    from soarlab.errors import ParameterError
    from soarlab.report.study_figures import format_sweep_table, write_sweep_figure
    from soarlab.runs import check_out_dir
    from soarlab.sweep import (
        check_table_path,
        connect_scheduler,
        figure_path,
        fly_sweep,
        load_sweep,
        manifest_path,
        write_manifest,
        write_table,
    )

    if args.scheduler is not None and args.executor != "dask":
        raise ParameterError(
            f"--scheduler {args.scheduler}: only used with --executor dask (the executor is "
            f"{args.executor!r}); add --executor dask or drop --scheduler"
        )
    sweep = load_sweep(args.sweep)
    out = check_table_path(args.out or f"runs/sweep-{Path(args.sweep).stem}.parquet", sweep)
    if args.keep_logs:
        logs = check_out_dir(out.with_name(f"{out.stem}-logs"), "--keep-logs")
        # With this sweep's own table at --out the logs are its own too, and flown again the same;
        # without it they may be another sweep's, which the roll-outs would replace.
        if logs.is_dir() and any(logs.iterdir()) and not out.exists():
            raise ParameterError(
                f"--keep-logs {logs}: not empty, and {out} holds no table of this sweep to say the logs are "
                "its own; expected a new or empty logs directory: move it or choose another --out"
            )
    if args.executor == "process":  # compiled once here, not by every worker at once
        kernel_cache.prepare_fast_engine(
            "soarlab sweep", [cell for cell in sweep.cells if fast.unsupported_reason(cell) is None]
        )
    client, owned = None, False
    if args.executor == "dask":
        if args.scheduler is None:
            raise ParameterError("--scheduler: --executor dask needs a scheduler address tcp://HOST:PORT")
        client, owned = connect_scheduler(args.scheduler)
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(
            total=len(sweep.tasks()),
            unit="roll-out",
            desc=f"soarlab sweep {Path(args.sweep).stem}",
            leave=False,
        )
    try:
        run = fly_sweep(
            sweep,
            executor=args.executor,
            workers=args.workers or os.cpu_count() or 1,
            scheduler=client,
            max_retries=args.max_retries,
            keep_logs=out.with_name(f"{out.stem}-logs") if args.keep_logs else None,
            on_done=None if bar is None else (lambda task: bar.update(1)),
        )
    finally:
        if bar is not None:
            bar.close()
        if owned:
            client.close()
    path = write_table(run.table, out, sweep)
    write_manifest(run, path, sweep)
    retried = sum(1 for count in run.retries.values() if count)
    columns = run.table.to_pydict()
    print(format_sweep_table(columns, sweep.keys))
    if "altitude_change_m" in columns:
        figure = write_sweep_figure(figure_path(path), columns, sweep.keys, title=path.stem)
        print(f"figure: {figure} (altitude change against each swept key)")
    print(
        f"soarlab sweep: {len(sweep.cells)} cell(s) x {sweep.seeds} roll-out(s) = {run.table.num_rows} rows "
        f"({retried} retried, see {manifest_path(path)}) -> {path}"
    )
    return 0
