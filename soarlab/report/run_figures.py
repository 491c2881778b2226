"""The figures of one run directory: the paper's Figures 4, 5 and 6 (time series, 3-D trajectory,
ground track) and theta over time, drawn from the files the run wrote."""

from __future__ import annotations

from pathlib import Path

from soarlab import runs
from soarlab.control.features import ObservationScales
from soarlab.flight_analysis import MIN_ROWS
from soarlab.report import figures
from soarlab.scenario.schema import Scenario

PAPER_SCALES = ObservationScales()
"""The scales the time series normalise zdot and mu by when the controller observes none of its own."""


def write_run_figures(
    run_dir: Path, scenario: Scenario, *, scales: ObservationScales | None = None, reading: str | None = None
) -> list[Path]:
    """Draw the run's figures into ``run_dir/figures``. ``scales`` and ``reading`` are the learner's
    (``QLearningController.config.scales()`` and ``.reading``), for the normalised observation and the
    theta figure's labels; a baseline has neither. A flight that ended before its second logged row
    (a stall or zero speed at the start) has no time series to draw: it gets no figures, and the empty
    list says so."""
    traj = runs.read_trajectory(run_dir)
    if len(traj) < MIN_ROWS:
        return []
    thermals = runs.read_table(run_dir, "thermals")
    out = run_dir / "figures"
    out.mkdir(exist_ok=True)
    scales = PAPER_SCALES if scales is None else scales
    title = figures.run_title(scenario.id, scenario.backend, scenario.controller.type, scenario.seed)
    paths = [
        figures.flight_timeseries(
            traj,
            out / "timeseries.png",
            zdot_scale_mps=scales.zdot_mps,
            mu_scale_rad=scales.mu_rad,
            title=title,
        ),
        figures.trajectory_3d(traj, thermals, out / "trajectory_3d.png", title=title),
        figures.ground_track(
            traj, thermals, out / "ground_track.png", arena_radius_m=scenario.arena.radius_m, title=title
        ),
    ]
    if (run_dir / "theta.parquet").exists() or (run_dir / "theta.csv").exists():
        theta = runs.read_table(run_dir, "theta")
        paths.append(figures.theta_history(theta, out / "theta.png", reading=reading, title=title))
    return paths
