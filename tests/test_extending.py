"""docs/EXTENDING.md, run as written: every file of the guide is copied into an empty directory, each
script marked *run* is run there with ``python``, and the numbers it produces are checked against
what the recipe's model implies, worked out here."""

from __future__ import annotations

import cmath
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from soarlab import runs
from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.polar import analytic_polar
from soarlab.units import G_MPS2

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "EXTENDING.md"
BLOCK = re.compile(r"<!-- file: (?P<name>\S+)(?P<run> \(run\))? -->\n```\w*\n(?P<body>.*?)\n```", re.DOTALL)


@pytest.fixture(scope="module")
def guide(tmp_path_factory) -> tuple[Path, list[str]]:
    """The guide's files written into an empty directory, and the scripts to run, in order."""
    directory = tmp_path_factory.mktemp("extending")
    scripts = []
    for match in BLOCK.finditer(GUIDE.read_text(encoding="utf-8")):
        (directory / match["name"]).write_text(match["body"] + "\n", encoding="utf-8")
        if match["run"]:
            scripts.append(match["name"])
    return directory, scripts


def run_python(directory: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=directory, capture_output=True, text=True, timeout=600)


def run_script(guide, name: str) -> subprocess.CompletedProcess:
    directory, scripts = guide
    assert name in scripts
    done = run_python(directory, name)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


def test_the_guide_holds_the_recipes_files(guide):
    _, scripts = guide
    assert scripts == ["polar_beeler_2m.py", "fly_kinematic.py", "fly_weave.py"]
    text = GUIDE.read_text(encoding="utf-8")
    assert "## Add a thermal model" in text and "RECIPE:" not in text


def test_the_new_airframe_flies_its_exact_polar(guide):
    done = run_script(guide, "polar_beeler_2m.py")
    directory = guide[0]
    flown = json.loads((directory / "polar-beeler_2m" / "summary.json").read_text())
    airframe = BeelerAirframe(name="beeler_2m", mass_kg=2.0, span_m=2.0, aspect_ratio=12.0)
    exact = analytic_polar(airframe, [math.radians(a) for a in range(-1, 12)]).best_glide
    # steady to rel_tol 1e-5 (FlightSettings), as tests/test_polar.py holds the default airframe
    assert flown["airframe"] == "beeler_2m"
    assert flown["best_glide_ratio"] == pytest.approx(exact.glide_ratio, rel=2e-5)
    assert f"exact {exact.glide_ratio:.4f}" in done.stdout


def test_the_new_backend_flies_the_discrete_circle_it_integrates(guide):
    """Heading advanced by phi = g tan(mu) / V dt before each position step: the positions are
    P_n = V dt sum_{k=1..n} exp(i k phi) (x + i y), on the circle of centre V dt e^{i phi} / (1 - e^{i phi})
    and radius V dt / (2 sin(phi / 2)); the height falls by the sink every second."""
    run_script(guide, "fly_kinematic.py")
    run = guide[0] / "run-kinematic"
    trajectory = runs.read_trajectory(run)
    v, dt, mu = 12.0, 0.01, math.radians(20.0)
    phi = G_MPS2 * math.tan(mu) / v * dt
    centre = v * dt * cmath.exp(1j * phi) / (1.0 - cmath.exp(1j * phi))
    radius = v * dt / (2.0 * math.sin(phi / 2.0))
    distance = [
        abs(complex(x, y) - centre) for x, y in zip(trajectory["x_m"], trajectory["y_m"], strict=True)
    ]
    assert max(abs(d - radius) for d in distance) < 1e-6
    assert trajectory["z_m"].to_numpy() == pytest.approx(300.0 - 0.8 * trajectory["t_s"].to_numpy(), abs=1e-9)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["altitude_change_m"] == pytest.approx(-48.0, abs=1e-9)
    # every logged row banks 20 deg but the first (the reset state, wings level)
    rows = len(trajectory)
    assert summary["mean_abs_mu_deg"] == pytest.approx(20.0 * (rows - 1) / rows, abs=1e-9)
    assert runs.read_manifest(run)["backend"] == "kinematic"


def test_the_new_controller_weaves_on_its_schedule(guide):
    """The command of control step k (at t = k dt) is +15 deg while (k // 500) is even; the point mass
    holds it exactly, so the state logged at t = (k + 1) dt banks by it."""
    run_script(guide, "fly_weave.py")
    trajectory = runs.read_trajectory(guide[0] / "run-weave")
    flown = trajectory[trajectory["t_s"] > 0]
    steps = (flown["t_s"].to_numpy() / 0.01).round().astype(int) - 1
    expected = [math.radians(15.0) if (k // 500) % 2 == 0 else -math.radians(15.0) for k in steps]
    assert flown["mu_rad"].to_numpy() == pytest.approx(expected, abs=1e-12)
    assert set(flown["weave_mu_cmd_rad"].round(12)) == {
        round(math.radians(15.0), 12),
        round(-math.radians(15.0), 12),
    }


def test_a_misspelt_controller_parameter_is_named_as_the_guide_says(guide):
    directory = guide[0]
    code = (
        "import register_weave\nfrom soarlab.cli import main\n"
        "raise SystemExit(main(['validate', 'weave.yaml', '--set', 'controller.params.bank=15']))"
    )
    done = run_python(directory, "-c", code)
    assert done.returncode == 2
    assert (
        "controller 'weave': unknown parameter 'bank'; expected one of ['bank_deg', 'half_period_s']"
        in done.stderr
    )
