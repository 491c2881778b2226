"""``soarlab run --engine fast`` and the fast engine's run directories: the same files as the reference
loop writes (but the wall-clock fields), progress reported chunk by chunk, refusals before anything is
written, and a Ctrl-C that leaves readable logs and an incomplete manifest."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from soarlab import fast, runs
from soarlab.cli import main
from soarlab.fast.engine import DEFAULT_CHUNK_STEPS

SCENARIOS = Path(__file__).parents[2] / "scenarios"
TABLES = ("trajectory.parquet", "thermals.parquet", "theta.parquet", "theta_final.json")


def _run(tmp_path: Path, name: str, engine: str, *overrides: str) -> tuple[int, Path]:
    out = tmp_path / engine
    args = ["run", str(SCENARIOS / f"{name}.yaml"), "--out", str(out), "--no-figures", "--no-progress"]
    for override in overrides:
        args += ["--set", override]
    return main([*args, "--engine", engine]), out


def test_the_fast_engine_writes_the_reference_run_directory(tmp_path, capsys):
    code_reference, reference = _run(tmp_path, "thermal_birth", "reference", "duration_s=2")
    code_fast, flown = _run(tmp_path, "thermal_birth", "fast", "duration_s=2")
    assert code_reference == code_fast == 0
    for name in TABLES:
        assert (flown / name).read_bytes() == (reference / name).read_bytes(), name
    expected, actual = runs.read_summary(reference), runs.read_summary(flown)
    for key in ("wall_time_s", "steps_per_s"):
        expected.pop(key), actual.pop(key)
    assert actual == expected
    manifest = json.loads((flown / runs.MANIFEST).read_text())
    assert (manifest["status"], manifest["engine"]) == ("complete", "soarlab.fast")
    printed = capsys.readouterr().out
    assert printed.count(f"change {expected['altitude_change_m']:+.1f} m") == 2  # both summaries


def test_a_scenario_the_fast_engine_cannot_fly_is_refused_before_writing(tmp_path, capsys):
    code, out = _run(tmp_path, "thermal_birth", "fast", "duration_s=1", "controller={type: qlambda}")
    assert code == 2
    assert (
        "--engine fast: cannot fly scenario 'thermal_birth': controller 'qlambda' (the fast engine "
        "flies qlearning, straight, fixed_bank, climb_rule, ekf_thermal, oracle); use --engine reference"
    ) in capsys.readouterr().err
    assert not out.exists()


def test_progress_reaches_the_end_chunk_by_chunk(lab):
    """A 3 s flight at 1 kHz is 3000 control steps: ceil(3000 / chunk) progress calls, the simulated
    time at each chunk's end, the last one the flight's end."""
    flown = lab.scenario("thermal_birth", "duration_s=3")
    reached: list[float] = []
    fast.fly([flown], on_progress=reached.append, chunk_steps=700)
    assert len(reached) == -(-3000 // 700) == 5
    assert reached == pytest.approx([0.7, 1.4, 2.1, 2.8, 3.0], abs=1e-9)
    assert DEFAULT_CHUNK_STEPS >= 700  # the default reports no more often than this test's chunks


def test_progress_of_a_jsbsim_flight(lab):
    flown = lab.scenario("thermal_birth", "duration_s=1", backend="jsbsim")
    reached: list[float] = []
    fast.fly([flown], on_progress=reached.append, chunk_steps=400)
    assert reached == pytest.approx([0.4, 0.8, 1.0], abs=1e-9)


def test_ctrl_c_leaves_readable_logs_and_an_incomplete_manifest(lab, tmp_path):
    """The interruption lands between chunks (as a SIGINT does: numba's kernels return first): the rows
    of the chunks flown stay, every 1/rate_hz s from t = 0 to the chunk's end."""
    flown = lab.scenario("thermal_birth", "duration_s=5")

    def interrupt(t_s: float) -> None:
        if t_s > 1.5:  # at the second chunk's end (t sums 1 ms steps: it need not be 2.0 exactly)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fast.fly([flown], out_dirs=[tmp_path], on_progress=interrupt, chunk_steps=1000)
    manifest = json.loads((tmp_path / runs.MANIFEST).read_text())
    assert (manifest["status"], manifest["reason"]) == ("incomplete", "interrupted by the user (Ctrl-C)")
    traj = runs.read_trajectory(tmp_path)
    rate_hz = flown.logging.rate_hz
    assert len(traj) == 2 * rate_hz + 1  # t = 0 .. 2 s inclusive, two chunks of 1 s
    assert traj["t_s"].iloc[-1] == pytest.approx(2.0, abs=1e-9)
    assert not list(tmp_path.glob(".*.tmp"))
    assert not (tmp_path / runs.SUMMARY).exists()


def test_the_progress_bar_stops_at_its_total():
    """The last step of a 100 s flight ends at 100.00000000011 s (1e5 sums of 1 ms): the bar must not
    be pushed past its total (tqdm warns and clamps), and no call means no bar at all."""
    from soarlab import sim

    class Bar:
        total = 100.0
        n = 0.0

        def update(self, delta: float) -> None:
            self.n += delta

    bar = Bar()
    advance = sim._advance(bar)
    for t_s in (40.0, 99.0, 100.00000000011):
        advance(t_s)
    assert bar.n == 100.0
    assert sim._advance(None) is None
