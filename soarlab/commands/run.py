"""``soarlab run``: fly one scenario and write its run directory."""

from __future__ import annotations

import argparse
import math
import sys

from soarlab.commands._common import add_scenario_arguments, build_from_args, guarded

ENGINES = ("auto", "fast", "reference")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run",
        help="fly one scenario and write a run directory",
        description=(
            "Fly one scenario and write a run directory: manifest.json (resolved scenario, version, git "
            "revision, seed, completion status), trajectory (Parquet or CSV, SI units in the column "
            "names; read it back with soarlab.runs.read_trajectory), thermals, theta, summary.json and "
            "figures/ (the paper's Figures 4-6 and theta over time). The scenario is validated first: an "
            "invalid file writes nothing. Ctrl-C, an error or a kill (even SIGKILL) leaves readable logs "
            "(on disk at least every 10 simulated or 1 wall-clock second) and a manifest marked "
            "incomplete with the reason."
        ),
    )
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default="auto",
        help="auto (default): the compiled engine when it can fly the scenario, else the reference loop; "
        "fast: the compiled engine that batch, sweep and compare use (every built-in backend, controller "
        "and thermal model; 30-80x faster after a one-off compilation of about 1 min); reference: the "
        "readable loop over the interfaces (soarlab.sim), which also flies plug-ins. Both write the "
        "same run directory bit for bit.",
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help=(
            "run directory (default: runs/<id>-<backend>-<controller>-seed<seed>, then each --set "
            "KEY=VALUE, so that sibling runs say how they differ)"
        ),
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=guarded(handle))


def handle(args: argparse.Namespace) -> int:
    from soarlab import fast, kernel_cache, runs, sim
    from soarlab.errors import ParameterError

    scenario, flight = build_from_args(args)  # every check validate makes, before any file is written
    unsupported = fast.unsupported_reason(scenario)
    if args.engine == "fast" and unsupported is not None:
        raise ParameterError(
            f"--engine fast: cannot fly scenario {scenario.id!r}: {unsupported}; use --engine reference"
        )
    engine = ("fast" if unsupported is None else "reference") if args.engine == "auto" else args.engine
    name = runs.run_dir_name(
        scenario.id, scenario.backend, scenario.controller.type, scenario.seed, args.overrides or ()
    )
    run_dir = runs.prepare_run_dir(args.out, name)
    progress = not args.no_progress and sys.stderr.isatty()
    figures = scenario.logging.figures and not args.no_figures
    if engine == "fast":
        kernel_cache.prepare_fast_engine("soarlab run", [scenario])
    else:
        kernel_cache.announce("soarlab run", kernel_cache.modules_for(scenario.backend, fast=False))
    with runs.manifest_watchdog(run_dir):
        try:
            if engine == "fast":
                summary = fast.run(scenario, run_dir, progress=progress)
            else:
                summary = sim.run(scenario, run_dir, progress=progress, flight=flight).summary
        except BaseException as error:
            runs.mark_ended(run_dir, runs.end_reason(error))  # for an engine that did not say so itself
            raise
    if figures:
        draw_run_figures(run_dir, scenario, flight.learner)
    print(format_summary(scenario, summary, run_dir))
    return 0


def draw_run_figures(run_dir, scenario, learner) -> None:
    """The run's figures (``report.run_figures``), normalised by the learner's own observation scales,
    or a line saying why there are none."""
    from soarlab.control.q_learning import QLearningController
    from soarlab.report.run_figures import MIN_ROWS, write_run_figures

    if isinstance(learner, QLearningController):
        drawn = write_run_figures(run_dir, scenario, scales=learner.config.scales(), reading=learner.reading)
    else:
        drawn = write_run_figures(run_dir, scenario)
    if not drawn:
        print(f"figures: none drawn: the flight logged fewer than {MIN_ROWS} trajectory rows")


def format_summary(scenario, s: dict, run_dir) -> str:
    """The summary a person reads after ``soarlab run``: flight, altitude, energy, circling, attitude."""
    lines = [
        f"soarlab run: {scenario.id} on {scenario.backend}, controller {scenario.controller.type}, "
        f"seed {scenario.seed}",
        f"  flight        {_flight_line(s, scenario.duration_s)}",
        f"  altitude      {s['z_start_m']:.1f} -> {s['z_end_m']:.1f} m  "
        f"(change {s['altitude_change_m']:+.1f} m, max {s['z_max_m']:.1f} m, mean sink "
        f"{_fmt(s['mean_sink_mps'], '.3f')} m/s)",
        f"  energy        change {s['energy_change_m']:+.1f} m (energy height: altitude + V^2 / 2g)",
        f"  circling      {s['time_circling_s']:.1f} s ({100 * s['fraction_circling']:.0f} %), climb while "
        f"circling {_fmt(s['climb_rate_circling_mps'])} m/s",
        f"  attitude      mean |mu| {s['mean_abs_mu_deg']:.2f} deg, "
        f"mean |beta| {s['mean_abs_beta_deg']:.2f} deg",
        f"  lift          {100 * s['fraction_in_lift']:.0f} % of the time in lift; arena guard flying "
        f"{100 * s['fraction_guard']:.0f} %",
    ]
    if "mean_reward_mps" in s:
        reward = s["mean_reward_mps"]
        lines.append(f"  reward        mean {_fmt(reward, '+.4f')} m/s")
    lines.append(f"  speed         {s['steps_per_s']:.0f} control steps/s ({s['wall_time_s']:.1f} s wall)")
    lines.append(f"  run directory {run_dir}")
    return "\n".join(lines)


def _flight_line(s: dict, duration_s: float) -> str:
    if s["flight_status"] == "flying":
        return f"flew the whole {duration_s:g} s"
    return f"ended at t = {s['t_end_s']:.1f} s of {duration_s:g} s: {s['flight_status'].replace('_', ' ')}"


def _fmt(value: float, spec: str = "+.2f") -> str:
    return "n/a" if math.isnan(value) else format(value, spec)
