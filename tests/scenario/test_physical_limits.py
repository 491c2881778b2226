"""Values outside what the simulation can honour are refused before anything is written, naming the key.

The flyable alpha range (a start or held alpha that would stall at once), booleans given for numbers,
duplicate YAML keys and log rates above the control rate; and a flight whose start is already ended
(stalled by the wind there) is reported like any other flight end.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from soarlab import kernel_cache, runs, sim
from soarlab.aircraft.airframes import AIRFRAMES
from soarlab.aircraft.base import FlightStatus
from soarlab.aircraft.jsbsim.glider import load_airframe
from soarlab.cli import main
from soarlab.errors import SoarlabError
from soarlab.scenario import load_scenario
from soarlab.scenario.load import read_yaml

SCENARIOS = Path(__file__).parents[2] / "scenarios"
THERMAL_BIRTH = SCENARIOS / "thermal_birth.yaml"
SHORT = ("--set", "duration_s=0.05", "--no-figures", "--no-progress")


def degrees_range(airframe) -> tuple[float, float]:
    return math.degrees(airframe.alpha_min_rad), math.degrees(airframe.alpha_max_rad)


def alpha_message(key: str, value_deg: float, airframe, backend: str) -> str:
    low, high = degrees_range(airframe)
    return (
        f"{key}: must be within the flyable range of airframe {airframe.name!r} on {backend}, "
        f"[{low:g}, {high:g}] deg (outside it the flight stalls at once), got {value_deg:g} deg"
    )


def validate(capsys, scenario: Path, *args: str) -> tuple[int, str, str]:
    code = main(["validate", str(scenario), *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run(capsys, scenario: Path, out: Path, *args: str) -> tuple[int, str, str]:
    """``soarlab run``'s exit code, stdout and stderr, less the first-use notice of a cold kernel cache
    (``kernel_cache``: whether it shows depends on which test compiled the kernels first)."""
    code = main(["run", str(scenario), "--out", str(out), *SHORT, *args])
    captured = capsys.readouterr()
    lines = captured.err.splitlines(keepends=True)
    notice = (f": {kernel_cache.NOTICE}", f": {kernel_cache.NOTICE_UNKNOWN}", ": kernels ready after ")
    return code, captured.out, "".join(line for line in lines if not any(n in line for n in notice))


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch) -> Path:
    """An empty working directory, so that a run's default ``runs/`` would show up in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


# -- the airframe's flyable alpha range ---------------------------------------------------------------

BEELER = AIRFRAMES["beeler_glider"]
LOW_DEG, HIGH_DEG = degrees_range(BEELER)
# The ends as the message prints them (degrees(radians(12)) is 12.000000000000002, a hair outside).
LOW_END_DEG, HIGH_END_DEG = float(f"{LOW_DEG:g}"), float(f"{HIGH_DEG:g}")


@pytest.mark.parametrize(
    ("key", "value_deg"),
    [
        ("initial.alpha_deg", 14.0),
        ("initial.alpha_deg", 80.0),
        ("initial.alpha_deg", LOW_DEG - 1.0),
        ("controller.alpha.alpha_deg", 20.0),
        ("controller.alpha.alpha_deg", -30.0),
        ("controller.alpha.alpha_deg", HIGH_DEG + 0.001),
    ],
)
def test_an_alpha_outside_the_flyable_range_is_refused_by_validate_and_run(
    workdir: Path, capsys, key: str, value_deg: float
):
    message = "--set " + alpha_message(key, value_deg, BEELER, "pointmass")  # the option set the key
    setting = ("--set", f"{key}={value_deg!r}")
    assert validate(capsys, THERMAL_BIRTH, *setting) == (2, "", f"soarlab validate: error: {message}\n")
    out = workdir / "run"
    assert run(capsys, THERMAL_BIRTH, out, *setting) == (2, "", f"soarlab run: error: {message}\n")
    assert list(workdir.iterdir()) == []


@pytest.mark.parametrize("key", ["initial.alpha_deg", "controller.alpha.alpha_deg"])
@pytest.mark.parametrize("value_deg", [LOW_END_DEG, HIGH_END_DEG])
def test_the_range_ends_are_flyable(capsys, key: str, value_deg: float):
    """The backends stall only outside ``alpha_min <= alpha_w <= alpha_max``: both ends are valid."""
    assert BEELER.alpha_min_rad <= math.radians(value_deg) <= BEELER.alpha_max_rad
    code, out, err = validate(capsys, THERMAL_BIRTH, "--set", f"{key}={value_deg!r}")
    assert (code, err) == (0, "") and "valid scenario 'thermal_birth'" in out


def test_the_jsbsim_airframe_brings_its_own_alpha_range(capsys):
    """sgs126 flies down to its own alpha_min, below the Beeler glider's: the check reads the airframe
    the backend built, not the point mass's."""
    sgs126 = load_airframe("sgs126")
    low, _ = degrees_range(sgs126)
    assert low < LOW_DEG
    inside, outside = (low + LOW_DEG) / 2.0, low - 1.0
    scenario = SCENARIOS / "sgs126_thermal_birth.yaml"
    code, out, _ = validate(capsys, scenario, "--set", f"initial.alpha_deg={inside!r}")
    assert code == 0 and "valid scenario" in out
    message = "--set " + alpha_message("initial.alpha_deg", outside, sgs126, "jsbsim")
    code, out, err = validate(capsys, scenario, "--set", f"initial.alpha_deg={outside!r}")
    assert (code, out, err) == (2, "", f"soarlab validate: error: {message}\n")


# -- a flight whose start has already ended -----------------------------------------------------------


def test_a_start_stalled_by_the_wind_ends_at_t0_like_any_stall(workdir: Path, capsys):
    """11.5 deg is inside the range, but a 1 m/s updraft adds atan(1 / 15) = 3.8 deg at a level start
    (MODELS.md §3; ``wind_angle_of_attack_rad`` with gamma = mu = 0), so the air-relative alpha is
    15.3 deg and the backend reports STALL at t = 0. No step is flown; the run completes with that
    status, as a stall mid-flight does, instead of failing on a step after the end."""
    alpha_deg, w_mps, V_mps = 11.5, 1.0, 15.0
    alpha_w_deg = alpha_deg + math.degrees(math.atan2(w_mps, V_mps))
    assert alpha_deg < HIGH_DEG < alpha_w_deg
    out = workdir / "run"
    settings = [
        f"initial.alpha_deg={alpha_deg}",
        f"atmosphere.wind_mps.up_mps={w_mps}",
        "atmosphere.noise.vertical_std_mps=0",
        "atmosphere.thermals.scripted=[]",
    ]
    code, printed, err = run(capsys, THERMAL_BIRTH, out, *(arg for s in settings for arg in ("--set", s)))
    assert (code, err) == (0, "")
    assert "  flight        ended at t = 0.0 s of 0.05 s: stall\n" in printed
    manifest, summary = runs.read_manifest(out), runs.read_summary(out)
    assert (manifest["status"], manifest["reason"], manifest["flight_status"]) == ("complete", "", "stall")
    assert (summary["flight_status"], summary["t_end_s"], summary["control_steps"]) == ("stall", 0.0, 0)
    traj = runs.read_trajectory(out)
    assert len(traj) == 1 and traj["t_s"].iloc[0] == 0.0 and traj["wind_up_mps"].iloc[0] == w_mps
    assert math.degrees(traj["alpha_air_rad"].iloc[0]) == pytest.approx(alpha_w_deg, abs=1e-9)


def test_sim_fly_returns_the_ended_start_without_stepping():
    scenario = load_scenario(THERMAL_BIRTH, ["initial.alpha_deg=11.5", "atmosphere.wind_mps.up_mps=1"])
    flight = sim.build(scenario)
    outcome = sim.fly(flight, sim.Recorder(flight, None))
    assert (outcome.status, outcome.t_end_s, outcome.steps, outcome.interrupted) == (
        FlightStatus.STALL,
        0.0,
        0,
        "",
    )


class _FailingController:
    """The guarded controller, raising a SoarlabError at its ``n``-th act()."""

    def __init__(self, inner, n: int) -> None:
        self.inner, self.n, self.calls = inner, n, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def act(self, state):
        self.calls += 1
        if self.calls == self.n:
            raise SoarlabError("sensor failed")
        return self.inner.act(state)


def test_an_error_mid_flight_is_reported_once_on_the_command_line(workdir: Path, capsys, monkeypatch):
    real_build = sim.build

    def build(scenario):
        flight = real_build(scenario)
        failing = _FailingController(flight.controller, 10)
        return sim.Flight(flight.scenario, flight.field, flight.aircraft, failing, flight.initial)

    monkeypatch.setattr(sim, "build", build)
    out = workdir / "run"
    expected = (2, "", "soarlab run: error: sensor failed\n")  # the readable loop over the interfaces
    assert run(capsys, THERMAL_BIRTH, out, "--engine", "reference") == expected
    manifest = runs.read_manifest(out)
    assert (manifest["status"], manifest["reason"]) == ("incomplete", "error: sensor failed")


# -- booleans are not numbers ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("setting", "problem"),
    [
        ("controller.params.epsilon=true",
         "controller.params.epsilon: expected a number or a string, got True: no controller parameter is a "
         "boolean"),
        ("initial.z_m=true", "initial.z_m: expected a number, got True (a boolean)"),
        ("initial.alpha_deg=false", "initial.alpha_deg: expected a number, got False (a boolean)"),
        ("seed=yes", "seed: expected an integer, got True (a boolean)"),  # YAML 1.1: yes is true
        ("timing.physics_substeps=on", "timing.physics_substeps: expected an integer, got True (a boolean)"),
        ("atmosphere.thermals.ranges.xi=[true, 0.5]",
         "atmosphere.thermals.ranges.xi.0: expected a number, got True (a boolean)"),
        ("version=true", "version: expected 1, got True (a boolean)"),
    ],
)  # fmt: skip
def test_a_boolean_for_a_number_names_the_key(workdir: Path, capsys, setting: str, problem: str):
    """The key was set on the command line, so the message names the option that set it."""
    expected = f"{THERMAL_BIRTH}: invalid scenario (1 problem(s))\n  --set {problem}\n"
    assert validate(capsys, THERMAL_BIRTH, "--set", setting) == (
        2,
        "",
        f"soarlab validate: error: {expected}",
    )
    assert run(capsys, THERMAL_BIRTH, workdir / "run", "--set", setting) == (
        2,
        "",
        f"soarlab run: error: {expected}",
    )
    assert list(workdir.iterdir()) == []


def test_integers_are_still_numbers():
    scenario = load_scenario(THERMAL_BIRTH, ["initial.z_m=250", "controller.params.epsilon=0"])
    assert type(scenario.initial.z_m) is float and scenario.initial.z_m == 250.0
    assert sim.build(scenario).learner.config.epsilon == 0.0


# -- duplicate keys -------------------------------------------------------------------------------------

DUPLICATES = """\
id: dup
seed: 1
duration_s: 1
seed: 2
initial: {z_m: 200, z_m: 250}
atmosphere:
  thermals:
    scripted:
      - {x_m: 0, y_m: 0}
      - x_m: 50
        y_m: 0
        "x_m": 60
"""


def test_duplicate_keys_are_refused_with_their_paths_and_lines(workdir: Path, capsys, tmp_path_factory):
    path = tmp_path_factory.mktemp("input") / "dup.yaml"
    path.write_text(DUPLICATES)
    lines = DUPLICATES.splitlines()
    assert (lines[1], lines[3], lines[9].split()[1], lines[11].split()[0]) == (
        "seed: 1",
        "seed: 2",
        "x_m:",
        '"x_m":',
    )
    z_columns = [i + 1 for i in range(len(lines[4])) if lines[4].startswith("z_m", i)]
    expected = (
        f"{path}: 3 key(s) given twice in one mapping\n"
        "  seed: duplicate key (lines 2 and 4)\n"
        f"  initial.z_m: duplicate key (line 5, columns {z_columns[0]} and {z_columns[1]})\n"
        "  atmosphere.thermals.scripted.1.x_m: duplicate key (lines 10 and 12)\n"
    )
    assert validate(capsys, path) == (2, "", f"soarlab validate: error: {expected}")
    assert run(capsys, path, workdir / "run") == (2, "", f"soarlab run: error: {expected}")
    assert list(workdir.iterdir()) == []


def test_a_merge_key_override_is_not_a_duplicate(tmp_path: Path):
    path = tmp_path / "merge.yaml"
    path.write_text("defaults: &d {a: 1, b: 2}\nuse:\n  <<: *d\n  a: 3\n")
    assert read_yaml(path) == {"defaults": {"a": 1, "b": 2}, "use": {"a": 3, "b": 2}}


# -- log rates ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("settings", "problem"),
    [
        (["logging.rate_hz=1e6"], "--set logging.rate_hz: must be <= the control rate, 1000 Hz "
         "(1 / timing.control_dt_s = 1 / 0.001 s), got 1000000.0"),
        (["timing.control_dt_s=0.01", "logging.theta_rate_hz=101"], "--set logging.theta_rate_hz: must be <= "
         "the control rate, 100 Hz (1 / timing.control_dt_s = 1 / 0.01 s), got 101.0"),
        (["timing.control_dt_s=0.05", "logging.rate_hz=50"], "--set logging.rate_hz: must be <= the control "
         "rate, 20 Hz (1 / timing.control_dt_s = 1 / 0.05 s), got 50.0"),
    ],
)  # fmt: skip
def test_a_log_rate_above_the_control_rate_is_refused(workdir: Path, capsys, settings, problem):
    args = [arg for setting in settings for arg in ("--set", setting)]
    expected = f"{THERMAL_BIRTH}: invalid scenario (1 problem(s))\n  {problem}\n"
    assert validate(capsys, THERMAL_BIRTH, *args) == (2, "", f"soarlab validate: error: {expected}")
    assert run(capsys, THERMAL_BIRTH, workdir / "run", *args) == (2, "", f"soarlab run: error: {expected}")
    assert list(workdir.iterdir()) == []


def test_a_log_at_the_control_rate_logs_every_step(workdir: Path, capsys):
    """rate_hz = 1 / control_dt_s: every control step is a row, t = 0 .. 0.05 s, 0.05 / 0.001 + 1 rows;
    the manifest's rate is the rate logged."""
    out = workdir / "run"
    code, _, err = run(capsys, THERMAL_BIRTH, out, "--set", "logging.rate_hz=1000")
    assert (code, err) == (0, "")
    traj = runs.read_trajectory(out)
    assert len(traj) == round(0.05 / 0.001) + 1
    assert runs.read_manifest(out)["scenario"]["logging"]["rate_hz"] == 1000.0
