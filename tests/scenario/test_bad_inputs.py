"""A table of bad inputs, each refused cleanly: exit status 2, the culprit key or option named, a short
message, nothing written. The whole class each stands for is bounded in the schema (soarlab.scenario):
denormal and huge numbers, steps and rates that do not fit together, unbounded step and respawn counts,
unreadable files and command-line options.
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import pytest

from soarlab.cli import main

SCENARIOS = Path(__file__).parents[2] / "scenarios"
THERMAL_BIRTH = SCENARIOS / "thermal_birth.yaml"
STILL_AIR = SCENARIOS / "still_air.yaml"
MINIMAL = "id: bad\nseed: 1\nduration_s: 1\n"

ALIAS_BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n" for i in range(8))
    + "id: bomb\nseed: 1\nduration_s: 1\naircraft: {options: {big: *i}}\n"
)
"""Nine levels of nine-fold aliases: 9^9 (387 million) values once expanded, in 700 bytes."""


def scenario_file(directory: Path, text: str, name: str = "s.yaml") -> Path:
    path = directory / name
    path.write_text(text)
    return path


def sweep_file(directory: Path, extra: str) -> Path:
    path = directory / "sweep.yaml"
    path.write_text(f"scenario: {STILL_AIR}\ngrid: {{controller.params.discount: [0.99]}}\n{extra}")
    return path


def at(*settings: str) -> list[str]:
    return [arg for setting in settings for arg in ("--set", setting)]


TOO_MANY_THERMALS = "atmosphere: {thermals: {scripted: [" + ", ".join(["{x_m: 0, y_m: 0}"] * 1001) + "]}}\n"

JSBSIM_RATES = ("logging.rate_hz=40", "logging.theta_rate_hz=10", "duration_s=3")
"""Log rates that divide a 400 Hz control rate, so that only the JSBSim step is at fault."""

# (case id, how to build the arguments from the input directory, what the message must name)
CASES = [
    ("count-1e9", lambda d: [scenario_file(d, MINIMAL + "atmosphere: {thermals: {count: 1.0e+9}}\n")],
     "atmosphere.thermals.count: must be <= 1000"),
    ("count-1e9-string", lambda d: [scenario_file(d, MINIMAL + "atmosphere: {thermals: {count: 1e9}}\n")],
     "atmosphere.thermals.count: expected an integer"),
    ("radius-1e-300", lambda d: [scenario_file(d, MINIMAL + "arena: {radius_m: 1.0e-300}\n")],
     "arena.radius_m: must be >= 1"),
    ("duration-below-step", lambda d: [THERMAL_BIRTH, *at("duration_s=0.0004")],
     "--set duration_s: must be at least one control step"),
    ("duration-not-multiple", lambda d: [THERMAL_BIRTH, *at("duration_s=10.0005")],
     "--set duration_s: must be a whole number of control steps"),
    ("rate-300-at-500", lambda d: [THERMAL_BIRTH, *at("timing.control_dt_s=0.002", "logging.rate_hz=300")],
     "--set logging.rate_hz: must be the control rate 500 Hz divided by a whole number"),
    ("default-rate-not-dividing", lambda d: [scenario_file(d, MINIMAL + "timing: {control_dt_s: 0.003}\n"),
                                             *at("duration_s=3")],
     "logging.rate_hz (default 50 Hz): must be the control rate"),
    ("rate-denormal", lambda d: [THERMAL_BIRTH, *at("logging.rate_hz=1.0e-320")],
     "--set logging.rate_hz: must be at least"),
    ("noise-dt-denormal", lambda d: [THERMAL_BIRTH, *at("atmosphere.noise.dt_s=1.0e-320")],
     "--set atmosphere.noise.dt_s: must be >= 1e-06"),
    ("control-dt-1e-300", lambda d: [THERMAL_BIRTH, *at("timing.control_dt_s=1.0e-300")],
     "--set timing.control_dt_s: must be >= 1e-05"),
    ("speed-1e308", lambda d: [THERMAL_BIRTH, *at("initial.V_mps=1.0e308")],
     "--set initial.V_mps: must be <= 100"),
    ("updraft-1e308", lambda d: [scenario_file(d, MINIMAL + "atmosphere: {thermals: {scripted: "
                                               "[{x_m: 0, y_m: 0, w_star_mps: 1.0e308}]}}\n")],
     "atmosphere.thermals.scripted.0.w_star_mps: must be in [0.001, 20]"),
    ("life-1e-9", lambda d: [THERMAL_BIRTH, *at("atmosphere.thermals.count=2",
                                                "atmosphere.thermals.ranges.t_life_s=[1.0e-9, 1.0e-9]",
                                                "atmosphere.thermals.ranges.t_off_s=[0, 0]")],
     "--set atmosphere.thermals.ranges.t_life_s: must be in [0.001"),
    ("respawns-unbounded", lambda d: [THERMAL_BIRTH, *at("atmosphere.thermals.count=20",
                                                         "atmosphere.thermals.ranges.t_life_s=[0.001, 1]",
                                                         "atmosphere.thermals.ranges.t_off_s=[0, 0]")],
     "atmosphere.thermals: 20 thermal(s) respawned as often as every 0.001 s"),
    ("thermals-cover-arena", lambda d: [THERMAL_BIRTH, *at("atmosphere.thermals.count=60",
                                                           "atmosphere.thermals.ranges.zi_m=[5000, 5000]")],
     "--set atmosphere.thermals.count: 60 random thermals"),
    ("jsbsim-step", lambda d: [THERMAL_BIRTH, "--backend", "jsbsim",
                               *at("timing.control_dt_s=0.0025", *JSBSIM_RATES)],
     "--set timing.control_dt_s: the jsbsim backend integrates in whole multiples of its step 0.001 s"),
    ("unknown-backend", lambda d: [THERMAL_BIRTH, "--backend", "jsbsin"], "--backend: expected one of"),
    ("unknown-key", lambda d: [THERMAL_BIRTH, *at("atmosphere.thermals.cont=3")],
     "--set atmosphere.thermals.cont: unknown key; did you mean 'count'?"),
    ("unknown-key-in-file", lambda d: [scenario_file(d, MINIMAL + "timing: {control_dts: 0.01}\n")],
     "timing.control_dts: unknown key; did you mean 'control_dt_s'?"),
    ("unknown-key-without-unit", lambda d: [scenario_file(d, MINIMAL + "initial: {V: 3}\n")],
     "initial.V: unknown key; did you mean 'V_mps'?"),
    ("unknown-controller", lambda d: [THERMAL_BIRTH, *at("controller.type=qlearnin")],
     "--set controller.type: expected one of"),
    ("unknown-controller-parameter", lambda d: [THERMAL_BIRTH, *at("controller.params.epsilonn=0.1")],
     "--set controller.params.epsilonn: controller 'qlearning': unknown parameter 'epsilonn'"),
    ("unknown-airframe", lambda d: [THERMAL_BIRTH, *at("aircraft.airframe=beeler_glidr")],
     "--set aircraft.airframe: unknown point-mass airframe"),
    ("unknown-aircraft-option", lambda d: [THERMAL_BIRTH, *at("aircraft.options.integratr=rk4")],
     "--set aircraft.options.integratr: pointmass options: unknown key 'integratr'"),
    ("jsbsim-step-option-denormal", lambda d: [THERMAL_BIRTH, "--backend", "jsbsim",
                                               *at("aircraft.options.dt_s=1.0e-300")],
     "--set aircraft.options.dt_s: must be in [0.0001"),
    ("too-many-scripted-thermals", lambda d: [scenario_file(d, MINIMAL + TOO_MANY_THERMALS)],
     "atmosphere.thermals.scripted: expected 1000 items"),
    ("negative-seed", lambda d: [THERMAL_BIRTH, "--seed", "-1"], "--seed: must be >= 0"),
    ("alias-bomb", lambda d: [scenario_file(d, ALIAS_BOMB)], "aliases expand to more than 100000 values"),
    ("latin-1", lambda d: [_write_bytes(d / "latin.yaml", b"id: caf\xe9\nseed: 1\nduration_s: 1\n")],
     "scenario file is not UTF-8 text (byte 0xe9 at offset 7)"),
    ("binary", lambda d: [_write_bytes(d / "bin.yaml", bytes(range(256)) * 4)], "bin.yaml"),
    ("huge-file", lambda d: [scenario_file(d, MINIMAL + "description: " + "x" * 2_000_000 + "\n")],
     "scenario file larger than 1000000 bytes"),
    ("huge-set-value", lambda d: [THERMAL_BIRTH, *at("initial.z_m=" + "9" * 100_000)],
     "--set initial.z_m: value"),
    ("warm-start-latin-1", lambda d: [THERMAL_BIRTH, *at(f"controller.warm_start={_latin_1_theta(d)}")],
     "--set controller.warm_start: "),
]  # fmt: skip


def _write_bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _latin_1_theta(directory: Path) -> Path:
    return _write_bytes(directory / "theta.json", '{"format": "caf\u00e9"}'.encode("latin-1"))


def _no_flight(*args, **kwargs):
    raise AssertionError("a flight started before the bad input was refused")


def check_refused(argv: list[str], expected: str, capsys, workdir: Path) -> str:
    """``main(argv)`` refuses with exit code 2 and ``expected`` in a short message on stderr, before
    anything flies (the readable loop's and the fast engine's flights raise here) or is written."""
    from soarlab import sim
    from soarlab.fast import engine

    with mock.patch.object(sim, "fly", _no_flight), mock.patch.object(engine, "_fly_rollouts", _no_flight):
        code = main(argv)
    captured = capsys.readouterr()
    assert code == 2, captured
    assert captured.out == ""
    assert expected in captured.err, captured.err[:2000]
    assert len(captured.err) < 10_000
    assert "Traceback" not in captured.err
    assert "a flight started" not in captured.err
    assert sorted(p.name for p in workdir.iterdir()) == ["input"]  # nothing written
    return captured.err


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch) -> Path:
    """An empty working directory holding only the inputs, so that anything written shows up."""
    (tmp_path / "input").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize(("case", "build", "expected"), CASES, ids=[case for case, _, _ in CASES])
@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_bad_scenario_is_refused_naming_the_culprit(workdir: Path, capsys, command, case, build, expected):
    args = [str(arg) for arg in build(workdir / "input")]
    out = ["--out", str(workdir / "out"), "--no-progress"] if command == "run" else []
    check_refused([command, *args, *out], expected, capsys, workdir)


def test_batch_out_under_proc_is_refused(workdir: Path, capsys):
    err = check_refused(
        ["batch", str(THERMAL_BIRTH), "--rollouts", "1", "--out", "/proc/soarlab-batch"],
        "--out",
        capsys,
        workdir,
    )
    assert "/proc/soarlab-batch" in err


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        ("seeds: true\n", "seeds: expected an integer, got True"),
        ("seeds: 1000000000\n", "seeds: must be <= 100000"),
        ("seeds: 2\nsedes: 1\n", "sedes: unknown key; did you mean 'seeds'?"),
    ],
)
def test_a_bad_sweep_file_is_refused(workdir: Path, capsys, extra, expected):
    path = sweep_file(workdir / "input", extra)
    check_refused(["sweep", str(path), "--out", str(workdir / "t.parquet")], expected, capsys, workdir)


@pytest.mark.parametrize(
    ("scheduler", "expected"),
    [
        ("not an address", "--scheduler: expected tcp://HOST:PORT"),
        ("tcp://127.0.0.1:99999", "--scheduler: expected tcp://HOST:PORT"),
        ("tcp://127.0.0.1:1", "--scheduler tcp://127.0.0.1:1: cannot connect within 1 s"),
    ],
)
def test_a_bad_scheduler_is_refused_naming_the_option(
    workdir: Path, capsys, monkeypatch, scheduler, expected
):
    monkeypatch.setattr("soarlab.sweep.DASK_CONNECT_TIMEOUT_S", 1.0)  # nothing listens on port 1
    path = sweep_file(workdir / "input", "seeds: 1\noverrides: [duration_s=0.1, timing.control_dt_s=0.01]\n")
    argv = [
        "sweep",
        str(path),
        "--executor",
        "dask",
        "--scheduler",
        scheduler,
        "--out",
        str(workdir / "t.parquet"),
    ]
    check_refused(argv, expected, capsys, workdir)


def test_a_message_quoting_a_huge_value_is_short(workdir: Path, capsys):
    """A 100 kB string where a number belongs: the message shows it shortened."""
    argv = ["validate", str(THERMAL_BIRTH), *at("initial.x_m=" + "a" * 100_000)]
    err = check_refused(argv, "--set initial.x_m: expected a number", capsys, workdir)
    assert len(err) < 500
