"""The simulation loop and run directories: determinism, seeds per purpose, faults, logging."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soarlab import runs, sim
from soarlab.cli import main
from soarlab.errors import SoarlabError
from soarlab.metrics import summarise
from soarlab.scenario import load_scenario

SCENARIOS = Path(__file__).parents[1] / "scenarios"


def scenario(name: str = "thermal_birth", *overrides: str, **shortcuts):
    return load_scenario(SCENARIOS / f"{name}.yaml", ["logging.figures=false", *overrides], **shortcuts)


def fly_to(tmp_path: Path, name: str, *overrides: str, sub: str = "run", **shortcuts) -> Path:
    out = tmp_path / sub
    out.mkdir()
    sim.run(scenario(name, *overrides, **shortcuts), out, progress=False)
    return out


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_same_seed_gives_byte_identical_logs(tmp_path: Path, fmt: str):
    settings = ("duration_s=3", f"logging.format={fmt}")
    a = fly_to(tmp_path, "thermal_birth", *settings, sub="a")
    b = fly_to(tmp_path, "thermal_birth", *settings, sub="b")
    for table in ("trajectory", "thermals", "theta"):
        name = f"{table}.{fmt}"
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_another_seed_changes_the_flight(tmp_path: Path):
    a = runs.read_trajectory(fly_to(tmp_path, "long_flight", "duration_s=2", sub="a"))
    b = runs.read_trajectory(fly_to(tmp_path, "long_flight", "duration_s=2", sub="b", seed=99))
    assert not np.array_equal(a["wind_up_mps"], b["wind_up_mps"])


def test_controller_seed_leaves_the_thermals_unchanged(tmp_path: Path):
    a = fly_to(
        tmp_path, "long_flight", "duration_s=3", "controller.seed=1", "controller.params.epsilon=0.5", sub="a"
    )
    b = fly_to(
        tmp_path, "long_flight", "duration_s=3", "controller.seed=2", "controller.params.epsilon=0.5", sub="b"
    )
    # The thermal log's r2_m is taken at the glider's height, which the controller changes.
    thermals_a = runs.read_table(a, "thermals").drop(columns="r2_m")
    thermals_b = runs.read_table(b, "thermals").drop(columns="r2_m")
    pd.testing.assert_frame_equal(thermals_a, thermals_b, check_exact=True)
    ta, tb = runs.read_trajectory(a), runs.read_trajectory(b)
    assert not np.array_equal(ta["action"], tb["action"])  # the exploration did change

    # The wind field itself, queried at fixed points, is the same object whatever the controller seed.
    fa = sim.build(scenario("long_flight", "controller.seed=1")).field
    fb = sim.build(scenario("long_flight", "controller.seed=2")).field
    points = np.array([[0.0, 0.0, 300.0], [120.0, -80.0, 500.0], [-300.0, 200.0, 150.0]])
    for t_s in (0.0, 10.0, 400.0):
        assert np.array_equal(fa.wind_at(points, t_s), fb.wind_at(points, t_s))


def test_log_is_decimated_at_the_configured_rate(tmp_path: Path):
    traj = runs.read_trajectory(fly_to(tmp_path, "still_air", "duration_s=2", "logging.rate_hz=25"))
    # 2 s at 25 Hz: rows at t = 0, 0.04, ..., 2.0.
    assert len(traj) == 2 * 25 + 1
    assert np.allclose(np.diff(traj["t_s"]), 0.04, atol=1e-9)
    assert traj["t_s"].iloc[-1] == pytest.approx(2.0, abs=1e-9)


def test_manifest_describes_the_run(tmp_path: Path):
    out = fly_to(tmp_path, "still_air", "duration_s=1", seed=5)
    manifest = runs.read_manifest(out)
    assert manifest["status"] == "complete" and manifest["reason"] == ""
    assert manifest["seed"] == 5 and manifest["scenario"]["seed"] == 5
    assert manifest["soarlab_version"] and manifest["git_revision"]
    assert manifest["scenario"]["duration_s"] == 1.0
    assert manifest["flight_status"] == "flying"


def test_summary_matches_the_log(tmp_path: Path):
    out = fly_to(tmp_path, "thermal_death", "duration_s=4")
    summary = runs.read_summary(out)
    traj = runs.read_trajectory(out)
    assert summary["altitude_change_m"] == pytest.approx(traj["z_m"].iloc[-1] - 300.0, abs=1e-9)
    # The glider starts banked at 25 deg: it circles from the first row.
    assert summary["fraction_circling"] == pytest.approx(1.0)
    assert summary["control_steps"] == 4000


def test_ground_contact_ends_the_flight_with_a_status(tmp_path: Path):
    out = fly_to(tmp_path, "still_air", "initial.z_m=0.5", "initial.gamma_deg=-10", "duration_s=5")
    summary = runs.read_summary(out)
    traj = runs.read_trajectory(out)
    assert summary["flight_status"] == "ground_contact"
    # Descending at about V sin(10 deg) = 2.6 m/s from 0.5 m: contact within 0.3 s.
    assert summary["t_end_s"] < 0.3
    assert traj.notna().all().all() or not traj[list(sim.STATE_COLUMNS)].isna().any().any()
    assert runs.read_manifest(out)["status"] == "complete"


class _Interrupt:
    """Wraps a controller so that its n-th act raises ``error``."""

    def __init__(self, inner, n: int, error: BaseException):
        self.inner, self.n, self.error, self.calls = inner, n, error, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def act(self, state):
        self.calls += 1
        if self.calls == self.n:
            raise self.error
        return self.inner.act(state)


@pytest.mark.parametrize(
    ("error", "expected", "reason"),
    [
        (KeyboardInterrupt(), KeyboardInterrupt, "interrupted by the user"),
        (SoarlabError("sensor failed"), SoarlabError, "error: sensor failed"),
    ],
)
def test_interrupted_run_leaves_a_readable_log(tmp_path: Path, monkeypatch, error, expected, reason):
    real_build = sim.build

    def build(scn):
        flight = real_build(scn)
        return sim.Flight(
            flight.scenario,
            flight.field,
            flight.aircraft,
            _Interrupt(flight.controller, 1500, error),
            flight.initial,
        )

    monkeypatch.setattr(sim, "build", build)
    with pytest.raises(expected):
        sim.run(scenario("still_air", "duration_s=5", "logging.rate_hz=100"), tmp_path, progress=False)
    manifest = runs.read_manifest(tmp_path)
    assert manifest["status"] == "incomplete"
    assert reason in manifest["reason"]
    traj = runs.read_trajectory(tmp_path)
    # The 1500th step's physics ran before its act() raised: rows every 10 steps from t = 0 up to
    # 1.49 s (150), plus the last state at 1.5 s.
    assert len(traj) == 150 + 1
    assert traj["t_s"].iloc[-1] == pytest.approx(1.5, abs=1e-9)
    assert not list(tmp_path.glob(".*.tmp"))


def test_invalid_scenario_writes_nothing(tmp_path: Path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("id: bad\nseed: 1\nduration_s: 10\natmosphere: {thermals: {count: -1}}\n")
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out), "--no-progress"]) == 2
    assert "atmosphere.thermals.count: must be >= 0, got -1" in capsys.readouterr().err
    assert not out.exists()


def test_bad_controller_parameter_is_caught_before_writing(tmp_path: Path, capsys):
    out = tmp_path / "out"
    code = main(
        [
            "run",
            str(SCENARIOS / "still_air.yaml"),
            "--out",
            str(out),
            "--set",
            "controller.params.epsilom=0.1",
        ]
    )
    assert code == 2
    assert "epsilom" in capsys.readouterr().err
    assert not out.exists()


def test_an_existing_run_is_never_overwritten(tmp_path: Path, capsys):
    out = fly_to(tmp_path, "still_air", "duration_s=0.5")
    before = (out / "trajectory.parquet").read_bytes()
    assert main(["run", str(SCENARIOS / "still_air.yaml"), "--out", str(out), "--set", "duration_s=0.5"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert (out / "trajectory.parquet").read_bytes() == before


def test_cli_run_prints_the_summary_and_writes_figures(tmp_path: Path, capsys):
    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / "thermal_death.yaml"), "--out", str(out), "--set", "duration_s=2"])
    assert code == 0
    printed = capsys.readouterr().out
    summary = runs.read_summary(out)
    assert f"change {summary['altitude_change_m']:+.1f} m" in printed
    assert sorted(p.name for p in (out / "figures").glob("*.png")) == [
        "ground_track.png", "theta.png", "timeseries.png", "trajectory_3d.png",
    ]  # fmt: skip
    # The learner's final parameters are saved for warm starts: the theta log's last row, at the end.
    saved = json.loads((out / "theta_final.json").read_text())
    log = runs.read_table(out, "theta")
    assert saved["shape"] == [15] and log.columns.tolist() == ["t_s", *(f"theta_{i}" for i in range(15))]
    assert log["t_s"].iloc[-1] == summary["t_end_s"]
    history = log.drop(columns="t_s").to_numpy()
    assert np.array_equal(np.array(saved["theta"]), history[-1])
    assert not np.array_equal(history[0], history[-1])  # it learned: the first row would not do


@pytest.mark.parametrize("engine", ["reference", "fast"])
def test_a_flight_ended_at_its_first_step_gets_its_status_and_no_figures(tmp_path: Path, capsys, engine):
    """At 0.1 m/s the point mass is below its minimum speed at once: the flight ends at t = 0 with one
    logged row, too few for a time series. The run still succeeds, says so, and prints its summary."""
    out = tmp_path / "run"
    argv = ["run", str(SCENARIOS / "still_air.yaml"), "--out", str(out), "--engine", engine]
    assert main([*argv, "--set", "initial.V_mps=0.1"]) == 0
    printed = capsys.readouterr().out
    assert "figures: none drawn: the flight logged fewer than 2 trajectory rows" in printed
    assert "ended at t = 0.0 s of 100 s: zero speed" in printed
    assert len(runs.read_trajectory(out)) == 1
    assert not (out / "figures").exists()


def test_validate_builds_without_writing(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["validate", str(SCENARIOS / "long_flight.yaml")]) == 0
    assert "valid scenario 'long_flight'" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_summarise_on_a_hand_made_log():
    t = np.arange(0.0, 10.0 + 1e-9, 0.5)
    circling = t >= 5.0
    traj = pd.DataFrame(
        {
            "t_s": t,
            "z_m": 300.0 - t,
            "energy_height_m": 311.0 - 0.5 * t,
            "mu_rad": np.where(circling, math.radians(30.0), 0.0),
            "beta_rad": np.full_like(t, math.radians(2.0)),
            "zdot_mps": np.where(circling, 0.5, -1.0),
            "wind_up_mps": np.where(t < 2.0, 1.0, -0.1),
            "guard_active": np.zeros_like(t),
        }
    )
    s = summarise(traj)
    assert s["altitude_change_m"] == pytest.approx(-10.0)
    assert s["energy_change_m"] == pytest.approx(-5.0)
    assert s["mean_sink_mps"] == pytest.approx(1.0)
    assert s["fraction_circling"] == pytest.approx(11 / 21)
    assert s["time_circling_s"] == pytest.approx(11 * 0.5)
    assert s["mean_abs_mu_deg"] == pytest.approx(30.0 * 11 / 21)
    assert s["mean_abs_beta_deg"] == pytest.approx(2.0)
    assert s["climb_rate_circling_mps"] == pytest.approx(0.5)
    assert s["fraction_in_lift"] == pytest.approx(4 / 21)
