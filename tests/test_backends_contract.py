"""One contract over every backend: the same scenario file flies on each, deterministically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from soarlab import runs
from soarlab.aircraft.base import AircraftState, FlightStatus
from soarlab.aircraft.registry import backend_names
from soarlab.cli import main

SCENARIOS = Path(__file__).parents[1] / "scenarios"
STATE_FIELDS = [name for name in AircraftState._fields if name != "status"]


def run_cli(out: Path, backend: str, *settings: str) -> Path:
    args = ["run", str(SCENARIOS / "thermal_birth.yaml"), "--backend", backend, "--out", str(out)]
    args += ["--no-figures", "--no-progress", "--set", "duration_s=2"]
    for setting in settings:
        args += ["--set", setting]
    assert main(args) == 0
    return out


def test_both_backends_are_registered():
    assert {"pointmass", "jsbsim"} <= set(backend_names())


@pytest.mark.parametrize("backend", ["pointmass", "jsbsim"])
def test_same_scenario_file_flies_on_each_backend(tmp_path: Path, backend: str):
    out = run_cli(tmp_path / "a", backend)
    manifest, summary = runs.read_manifest(out), runs.read_summary(out)
    assert manifest["status"] == "complete" and manifest["backend"] == backend
    assert summary["flight_status"] == FlightStatus.FLYING.value
    assert summary["t_end_s"] == pytest.approx(2.0, abs=1e-9)
    assert summary["control_steps"] == 2000
    traj = runs.read_trajectory(out)
    assert set(STATE_FIELDS) <= set(traj.columns)
    assert np.isfinite(traj[STATE_FIELDS].to_numpy()).all()
    # Both start at the scenario's state: 300 m, 15 m/s, heading north, 150 m south of the thermal.
    first = traj.iloc[0]
    assert (first["x_m"], first["y_m"], first["z_m"]) == pytest.approx((-150.0, 0.0, 300.0), abs=1e-6)
    assert first["V_mps"] == pytest.approx(15.0, abs=1e-6)
    # The position integrates the logged velocity: north V cos(gamma) cos(chi), east V cos(gamma) sin(chi).
    # The trapezoid over the 50 Hz rows is within 1e-4 m of the 1 kHz path here; 0.01 m leaves margin.
    t, V = traj["t_s"].to_numpy(), traj["V_mps"].to_numpy()
    gamma, chi = traj["gamma_rad"].to_numpy(), traj["chi_rad"].to_numpy()
    horizontal = V * np.cos(gamma)
    for column, start, rate in (
        ("x_m", -150.0, horizontal * np.cos(chi)),
        ("y_m", 0.0, horizontal * np.sin(chi)),
    ):
        integral = np.concatenate([[0.0], np.cumsum(np.diff(t) * (rate[1:] + rate[:-1]) / 2)])
        assert np.max(np.abs(traj[column].to_numpy() - (start + integral))) < 0.01, column
    assert abs(traj["y_m"].iloc[-1]) < 1.0  # heading north, it stays on its line


@pytest.mark.parametrize("backend", ["pointmass", "jsbsim"])
def test_each_backend_is_deterministic(tmp_path: Path, backend: str):
    a = run_cli(tmp_path / "a", backend, "logging.format=csv")
    b = run_cli(tmp_path / "b", backend, "logging.format=csv")
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
