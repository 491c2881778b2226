"""The steady-glide polar: the analytic oracle, the flown measurement, and ``soarlab polar``."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from soarlab.aircraft.airframes import AIRFRAMES, BeelerAirframe
from soarlab.aircraft.base import AircraftState, CalmAir, Command, FlightStatus, InitialState
from soarlab.aircraft.point_mass import PointMassGlider, derivatives
from soarlab.cli import main
from soarlab.errors import ParameterError
from soarlab.polar import (
    FlightSettings,
    analytic_polar,
    fly_steady,
    measure_polar,
    steady_glide,
)
from soarlab.units import G_MPS2, RAD_PER_DEG

AIRFRAME = BeelerAirframe()


# --- the oracle ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
@pytest.mark.parametrize("alpha_deg", [-0.5, 2.0, 4.0, 7.0, 11.0])
@pytest.mark.parametrize("bank_deg", [0.0, 15.0, 30.0, 45.0, 60.0])
def test_analytic_steady_glide_is_an_equilibrium_of_the_equations(name, alpha_deg, bank_deg):
    """Vdot = gammadot = 0 and chidot = g tan(mu) / V at the solved (V, gamma), on the whole grid."""
    airframe = AIRFRAMES[name]
    glide = steady_glide(airframe, alpha_deg * RAD_PER_DEG, bank_deg * RAD_PER_DEG)
    x = [0.0, 0.0, 500.0, glide.V_mps, glide.gamma_rad, 0.0]
    rates = derivatives(x, (glide.alpha_rad, 0.0, glide.mu_rad), [0.0, 0.0, 0.0], airframe)
    assert abs(rates[3]) < 1e-12 * G_MPS2
    assert abs(rates[4]) < 1e-12 * G_MPS2 / glide.V_mps
    assert rates[5] == pytest.approx(G_MPS2 * math.tan(glide.mu_rad) / glide.V_mps, rel=1e-12, abs=1e-15)
    assert glide.sink_mps == pytest.approx(-rates[2], rel=1e-12)
    assert glide.glide_ratio == pytest.approx(math.hypot(rates[0], rates[1]) / glide.sink_mps, rel=1e-12)
    if bank_deg:
        assert glide.turn_radius_m == pytest.approx(math.hypot(rates[0], rates[1]) / rates[5], rel=1e-12)


def test_analytic_extrema_match_a_brute_force_search():
    """The closed-form best-glide CL and the golden-section minimum sink against a 0.001-deg alpha
    grid: the grid can only do worse, by at most curvature * (0.0005 deg)^2 / 2, ~1e-8 relative."""
    alphas = np.linspace(-1.0, 12.0, 13_001) * RAD_PER_DEG
    glides = [steady_glide(AIRFRAME, a) for a in alphas]
    polar = analytic_polar(AIRFRAME, [])
    best = max(glides, key=lambda g: g.glide_ratio)
    assert 0.0 <= polar.best_glide.glide_ratio - best.glide_ratio < 1e-8 * best.glide_ratio
    assert polar.best_glide.alpha_rad == pytest.approx(best.alpha_rad, abs=1e-3 * RAD_PER_DEG)
    lowest = min(glides, key=lambda g: g.sink_mps)
    assert 0.0 <= lowest.sink_mps - polar.min_sink.sink_mps < 1e-8 * lowest.sink_mps
    assert polar.min_sink.alpha_rad == pytest.approx(lowest.alpha_rad, abs=1e-3 * RAD_PER_DEG)
    # Min sink sits near the classical max CL^1.5/CD (exact for gamma -> 0): within 0.1 deg.
    classical = max(alphas, key=lambda a: AIRFRAME.lift_coefficient(a) ** 1.5 /
                    AIRFRAME.drag_coefficient(AIRFRAME.lift_coefficient(a), 0.0))  # fmt: skip
    assert polar.min_sink.alpha_rad == pytest.approx(classical, abs=0.1 * RAD_PER_DEG)


def test_analytic_speed_is_close_to_the_small_angle_formula():
    """V^2 = 2 W cos(gamma) / (rho S CL): below the L = W formula by a factor sqrt(cos(gamma))."""
    glide = steady_glide(AIRFRAME, AIRFRAME.best_glide_alpha_rad())
    small_angle = AIRFRAME.steady_airspeed_mps(AIRFRAME.best_glide_CL())
    assert glide.V_mps == pytest.approx(small_angle * math.sqrt(math.cos(glide.gamma_rad)), rel=1e-12)


def test_steady_glide_rejects_no_lift():
    with pytest.raises(ParameterError, match="CL"):
        steady_glide(AIRFRAME, AIRFRAME.alpha0_rad - 0.01)


# --- measuring ------------------------------------------------------------------------------------------


class ConstantHelix:
    """A stand-in backend flying a fixed helix: airspeed 10 m/s, gamma -0.1 rad, turning at 0.2 rad/s.
    Checks that the measurement only uses the Aircraft protocol and does its arithmetic right."""

    def reset(self, initial: InitialState) -> AircraftState:
        self.t = 0.0
        return self._state()

    def step(self, command: Command, dt_s: float) -> AircraftState:
        self.t += dt_s
        return self._state()

    def _state(self) -> AircraftState:
        V, gamma = 10.0, -0.1
        return AircraftState(
            t_s=self.t, x_m=0.0, y_m=0.0, z_m=1000.0, V_mps=V, gamma_rad=gamma,
            chi_rad=math.remainder(0.2 * self.t, 2 * math.pi), alpha_rad=0.05, beta_rad=0.0, mu_rad=0.3,
            zdot_mps=V * math.sin(gamma), gammadot_radps=0.0, energy_height_m=1000.0, energy_rate_mps=0.0,
            airspeed_mps=V, wind_north_mps=0.0, wind_east_mps=0.0, wind_up_mps=0.0,
        )  # fmt: skip


def test_fly_steady_measures_through_the_protocol_only():
    point = fly_steady(ConstantHelix(), 0.05, 0.3, settings=FlightSettings(settle_s=30.0))
    assert point.converged and point.flown_s == pytest.approx(40.0)
    assert point.sink_mps == pytest.approx(10.0 * math.sin(0.1), rel=1e-12)
    assert point.glide_ratio == pytest.approx(1.0 / math.tan(0.1), rel=1e-12)
    assert point.turn_radius_m == pytest.approx(10.0 * math.cos(0.1) / 0.2, rel=1e-9)


def test_an_unsettled_point_reports_its_spread():
    """Started level at 15 m/s (the best glide is 15.9 m/s at gamma -2.5 deg), the point mass's phugoid
    (decay time near 40 s) is still swinging after 60 s: not steady to 1e-5, and ``spread`` is the
    larger relative peak-to-peak of airspeed and sink over the last 20 s window, recomputed here from the
    same steps."""
    settings = FlightSettings(settle_s=0.0, max_s=60.0)
    point = fly_steady(
        PointMassGlider(AIRFRAME, CalmAir()), AIRFRAME.best_glide_alpha_rad(), settings=settings
    )
    assert not point.converged and point.flown_s == pytest.approx(60.0)
    glider = PointMassGlider(AIRFRAME, CalmAir())
    state = glider.reset(InitialState(z_m=3000.0, V_mps=15.0, alpha_rad=AIRFRAME.best_glide_alpha_rad()))
    command = Command(alpha_rad=AIRFRAME.best_glide_alpha_rad(), beta_rad=0.0, mu_rad=0.0)
    window = []
    for step in range(600):
        state = glider.step(command, 0.1)
        if step >= 400:
            window.append((state.airspeed_mps, -state.zdot_mps))
    airspeed, sink = (np.array(column) for column in zip(*window, strict=True))
    expected = max(np.ptp(airspeed) / airspeed.mean(), np.ptp(sink) / abs(sink.mean()))
    assert point.spread == pytest.approx(expected, rel=1e-12) and point.spread > 1e-5


def test_fly_steady_reports_an_ended_flight():
    glider = PointMassGlider(AIRFRAME, CalmAir())
    point = fly_steady(glider, 0.05, settings=FlightSettings(start_z_m=5.0))
    assert (point.converged, point.status) == (False, FlightStatus.GROUND_CONTACT)
    assert math.isnan(point.sink_mps)


def test_settings_are_validated():
    with pytest.raises(ParameterError, match=r"polar\.dt_s"):
        FlightSettings(dt_s=0.0)
    with pytest.raises(ParameterError, match=r"polar\.settle_s"):
        FlightSettings(settle_s=1000.0)
    with pytest.raises(ParameterError, match="alphas_rad"):
        measure_polar(lambda wind: PointMassGlider(AIRFRAME, wind), [0.05, 0.06])


def test_flown_polar_matches_the_oracle():
    """The point mass flown on a 1-deg grid: every grid point, the refined best glide and minimum sink,
    and the turns agree with the exact steady balance. Steady to rel_tol 1e-5 (FlightSettings), so
    flown values carry ~1e-5 relative error; the refined extremum's alpha is off by the parabola
    refinement's error (second fit at 0.2 deg spacing), which moves L/D only at second order."""
    alphas = [a * RAD_PER_DEG for a in range(0, 12)]
    flown = measure_polar(lambda wind: PointMassGlider(AIRFRAME, wind), alphas)
    exact = analytic_polar(AIRFRAME, alphas)
    for p, q in zip(flown.points, exact.points, strict=True):
        assert p.converged
        assert p.airspeed_mps == pytest.approx(q.airspeed_mps, rel=2e-5)
        assert p.sink_mps == pytest.approx(q.sink_mps, rel=2e-5)
        assert p.glide_ratio == pytest.approx(q.glide_ratio, rel=2e-5)

    b, eb = flown.best_glide, exact.best_glide
    assert b.glide_ratio == pytest.approx(eb.glide_ratio, rel=2e-5)
    assert b.alpha_rad == pytest.approx(eb.alpha_rad, abs=0.01 * RAD_PER_DEG)
    assert b.airspeed_mps == pytest.approx(steady_glide(AIRFRAME, b.alpha_rad).airspeed_mps, rel=2e-5)
    assert b.airspeed_mps == pytest.approx(eb.airspeed_mps, rel=1e-3)

    m, em = flown.min_sink, exact.min_sink
    assert m.sink_mps == pytest.approx(em.sink_mps, rel=2e-5)
    assert m.alpha_rad == pytest.approx(em.alpha_rad, abs=0.02 * RAD_PER_DEG)
    assert m.airspeed_mps == pytest.approx(em.airspeed_mps, rel=2e-3)

    assert [round(t.mu_rad / RAD_PER_DEG, 9) for t in flown.turns] == [15.0, 30.0, 45.0]
    for t in flown.turns:
        oracle = steady_glide(AIRFRAME, b.alpha_rad, t.mu_rad)
        assert t.alpha_rad == b.alpha_rad
        assert t.turn_radius_m == pytest.approx(oracle.turn_radius_m, rel=1e-4)
        assert t.sink_mps == pytest.approx(oracle.sink_mps, rel=2e-5)


# --- the command ------------------------------------------------------------------------------------------


def _number(pattern: str, text: str) -> list[float]:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in output:\n{text}"
    return [float(g) for g in match.groups()]


def test_polar_command_prints_and_writes_the_oracle_numbers(tmp_path, capsys):
    out = tmp_path / "polar"
    assert main(["polar", "--out", str(out), "--alpha-min-deg", "0", "--alpha-step-deg", "1"]) == 0
    text = capsys.readouterr().out
    exact = analytic_polar(AIRFRAME, [])

    ld, v, alpha, _ = _number(r"best L/D\s+([\d.]+) at ([\d.]+) m/s, alpha ([\d.]+) deg, sink ([\d.]+)", text)
    assert ld == pytest.approx(exact.best_glide.glide_ratio, abs=1.5e-3)
    assert v == pytest.approx(exact.best_glide.airspeed_mps, rel=1e-3)
    assert alpha == pytest.approx(exact.best_glide.alpha_rad / RAD_PER_DEG, abs=0.011)
    sink, v, alpha = _number(r"minimum sink\s+([\d.]+) m/s at ([\d.]+) m/s, alpha ([\d.]+) deg", text)
    assert sink == pytest.approx(exact.min_sink.sink_mps, abs=1.5e-4)
    assert v == pytest.approx(exact.min_sink.airspeed_mps, rel=2e-3)
    assert alpha == pytest.approx(exact.min_sink.alpha_rad / RAD_PER_DEG, abs=0.021)
    for turn in exact.turns:
        bank = turn.mu_rad / RAD_PER_DEG
        radius, sink = _number(rf"bank\s+{bank:.1f} deg: radius ([\d.]+) m, sink ([\d.]+) m/s", text)
        assert radius == pytest.approx(turn.turn_radius_m, rel=2e-3)
        assert sink == pytest.approx(turn.sink_mps, abs=1.5e-4)
    # The table: one row per alpha, 0 to 11 deg.
    rows = re.findall(r"^\s+(\d+\.\d\d)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(-[\d.]+)\s+yes$", text, re.M)
    assert [float(r[0]) for r in rows] == [float(a) for a in range(12)]
    for r in rows:
        oracle = steady_glide(AIRFRAME, float(r[0]) * RAD_PER_DEG)
        assert float(r[1]) == pytest.approx(oracle.airspeed_mps, abs=1e-3)
        assert float(r[2]) == pytest.approx(oracle.sink_mps, abs=1e-4)

    assert sorted(p.name for p in out.iterdir()) == ["polar.csv", "polar.png", "summary.json"]
    assert (out / "polar.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(out / "polar.csv", newline="") as file:
        records = list(csv.DictReader(file))
    grid = [r for r in records if r["kind"] == "grid"]
    assert len(grid) == 12 and {r["kind"] for r in records} == {"grid", "best_glide", "min_sink", "turn"}
    for r in grid:
        oracle = steady_glide(AIRFRAME, float(r["alpha_deg"]) * RAD_PER_DEG)
        assert float(r["sink_mps"]) == pytest.approx(oracle.sink_mps, rel=2e-5)
        assert float(r["glide_ratio"]) == pytest.approx(oracle.glide_ratio, rel=2e-5)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_glide_ratio"] == pytest.approx(exact.best_glide.glide_ratio, rel=2e-5)
    assert (summary["backend"], summary["airframe"]) == ("pointmass", "beeler_glider")


def test_polar_command_rejects_bad_arguments(tmp_path, capsys):
    assert main(["polar", "--out", str(tmp_path), "--alpha-step-deg", "0"]) == 2
    assert "--alpha-step-deg" in capsys.readouterr().err
    assert main(["polar", "--out", str(tmp_path), "--airframe", "nope"]) == 2
    assert "airframe" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_polar_plot_limits_hold_every_plotted_point(monkeypatch):
    """The command's default grid (-1 to 11.5 deg) reaches about 33 m/s at a sink over 3x the minimum,
    past where the plot used to stop: every line's points (flown polar, tangent, markers, turns) must lie
    inside its axes' limits, with a margin of at least 2 % of the span beyond the outermost point."""
    import io

    import matplotlib.figure

    from soarlab.commands import polar as polar_command

    alphas = [math.radians(-1.0 + 0.5 * i) for i in range(26)]
    polar = analytic_polar(
        AIRFRAME, alphas, banks_rad=[math.radians(b) for b in polar_command.PLOT_BANKS_DEG]
    )
    fastest = max(polar.points, key=lambda p: p.airspeed_mps)
    assert fastest.airspeed_mps > 30.0 and fastest.sink_mps > 3.0 * polar.min_sink.sink_mps

    drawn = []
    original = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(
        matplotlib.figure.Figure,
        "savefig",
        lambda self, *a, **k: (drawn.append(self), original(self, *a, **k)),
    )
    polar_command._plot(polar, io.BytesIO(), "pointmass / beeler_glider")
    (figure,) = drawn
    checked = 0
    for ax in figure.axes:
        for line in ax.get_lines():
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            for values, limits in ((x, ax.get_xlim()), (y, ax.get_ylim())):
                low, high = sorted(limits)
                margin = 0.02 * (high - low)
                assert values.min() >= low and values.max() <= high, (line.get_label(), limits)
                # a margin beyond the outermost points; only the origin, where the axes start, may sit on one
                assert values.min() - low >= margin or values.min() == low == 0.0, (line.get_label(), limits)
                assert high - values.max() >= margin, (line.get_label(), limits)
            checked += 1
    assert checked >= 6  # flown polar, tangent, two markers, turn sink, turn radius
