"""soarlab.report.model_figures: the plotted data are the model's values; the PNGs are written."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

from soarlab.atmosphere.allen import mean_updraft_mps, outer_radius_m, thermal_updraft_mps
from soarlab.atmosphere.lifecycle import life_coefficient
from soarlab.convergence import analyse
from soarlab.errors import ParameterError
from soarlab.report import model_figures
from soarlab.report.model_figures import (
    convergence_figure,
    life_cycle_figure,
    life_phases,
    updraft_profiles_figure,
)

DPI = 40.0
W_STAR, ZI = 2.56, 1401.0


def line(ax, label_prefix: str):
    matches = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith(label_prefix)]
    assert len(matches) == 1, [ln.get_label() for ln in ax.get_lines()]
    return matches[0]


# -- Figure 1 -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def updraft_figure():
    return updraft_profiles_figure(dpi=DPI)


@pytest.mark.parametrize("h", [0.1, 0.2, 0.4, 0.6, 0.8])
def test_updraft_lines_are_allen_profiles(updraft_figure, h: float):
    ax = updraft_figure.axes[0]
    x, w = (np.asarray(a, dtype=float) for a in line(ax, f"z/zi = {h:g} ").get_data())
    picks = np.linspace(0, x.size - 1, 9).astype(int)
    expected = thermal_updraft_mps(np.abs(x[picks]), h * ZI, W_STAR, ZI)
    np.testing.assert_allclose(w[picks], expected, rtol=1e-12, atol=1e-15)
    # The profile is symmetric in the signed distance and vanishes beyond 2 r2 (eq. 16-17).
    np.testing.assert_allclose(w, w[::-1], atol=1e-12)
    r2 = float(outer_radius_m(h * ZI, ZI))
    assert np.all(w[np.abs(x) >= 2.0 * r2] == 0.0)


def test_updraft_at_the_check_case_height(updraft_figure):
    """At z = 0.2 zi = 280.2 m (Allen's check case is z = 280 m: w_peak = 2.7390 m/s, MODELS.md §1) the
    centre value is ws(0) w_peak with ws(0) = 1 / (1 + (1.5265 * 0.0176)^3.6054) = 1 - 2.1e-6."""
    x, w = (np.asarray(a, dtype=float) for a in line(updraft_figure.axes[0], "z/zi = 0.2 ").get_data())
    centre = float(w[np.argmin(np.abs(x))])
    assert centre == pytest.approx(2.7390, rel=2e-4)
    heights = line(updraft_figure.axes[1], "$w_{peak}$")
    h, w_peak = heights.get_ydata(), heights.get_xdata()
    assert float(np.interp(280.0 / ZI, h, w_peak)) == pytest.approx(2.7390, rel=1e-4)
    bar = line(updraft_figure.axes[1], "$\\bar w$")
    k = 200
    assert bar.get_xdata()[k] == pytest.approx(float(mean_updraft_mps(bar.get_ydata()[k] * ZI, W_STAR, ZI)))


def test_updraft_range_covers_the_widest_thermal(updraft_figure):
    widest = 2.0 * float(outer_radius_m(0.8 * ZI, ZI))
    lo, hi = updraft_figure.axes[0].get_xlim()
    assert hi == -lo == 50.0 * math.ceil(1.1 * widest / 50.0)


def test_updraft_heights_above_the_ceiling_are_refused():
    with pytest.raises(ParameterError, match="heights"):
        updraft_profiles_figure(heights=(0.5, 0.95), dpi=DPI)


# -- Figure 2 -------------------------------------------------------------------------------------------


def test_life_phases_by_hand():
    """t_off = 60 s, t_life = 300 s: t_mid = 210 s, D = (1 - xi) 300 / (2 (1 + xi))."""
    assert life_phases(0.0, 60.0, 300.0, 0.5) == {
        "latency": (0.0, 60.0),
        "growth": (60.0, 160.0),
        "maturity": (160.0, 260.0),
        "fade-off": (260.0, 360.0),
    }
    phases = life_phases(10.0, 60.0, 300.0, 0.1)
    d = 0.9 * 300.0 / 2.2
    assert phases["growth"] == pytest.approx((70.0, 220.0 - d))
    assert phases["maturity"] == pytest.approx((220.0 - d, 220.0 + d))
    assert life_phases(0.0, 60.0, 300.0, 1.0)["maturity"] == (210.0, 210.0)


@pytest.mark.parametrize("xi", [0.1, 0.5, 1.0])
def test_life_coefficient_at_the_phase_boundaries(xi: float):
    phases = life_phases(0.0, 60.0, 300.0, xi)
    c = life_coefficient(
        [phases["latency"][0], *[phases[p][1] for p in ("latency", "growth", "maturity")]],
        0.0,
        60.0,
        300.0,
        xi,
    )
    np.testing.assert_allclose(c, [0.0, 0.0, 1.0, 1.0], atol=1e-12)
    growth = phases["growth"]
    assert float(life_coefficient(0.5 * (growth[0] + growth[1]), 0.0, 60.0, 300.0, xi)) == pytest.approx(0.5)


@pytest.fixture(scope="module")
def life_figure():
    return life_cycle_figure(dpi=DPI)


@pytest.mark.parametrize(("panel", "xi"), [(0, 0.1), (1, 0.5), (2, 1.0)])
def test_life_curves_and_shading(life_figure, panel: int, xi: float):
    ax = life_figure.axes[panel]
    t, c = (np.asarray(a, dtype=float) for a in line(ax, f"xi = {xi:g}").get_data())
    picks = np.linspace(0, t.size - 1, 11).astype(int)
    np.testing.assert_allclose(c[picks], life_coefficient(t[picks], 0.0, 60.0, 300.0, xi), atol=1e-15)
    spans = {p.get_gid(): p for p in ax.patches if p.get_gid()}
    expected = {name: span for name, span in life_phases(0.0, 60.0, 300.0, xi).items() if span[1] > span[0]}
    assert set(spans) == set(expected)
    for name, (start, end) in expected.items():
        x0, x1 = spans[name].get_x(), spans[name].get_x() + spans[name].get_width()
        assert (x0, x1) == pytest.approx((start, end))
    labels = {text.get_text() for text in ax.texts}
    assert labels == set(expected)


def test_life_shape_out_of_range_is_refused():
    with pytest.raises(ParameterError, match="xis"):
        life_cycle_figure(xis=(0.0,), dpi=DPI)


def test_model_pngs_are_written(tmp_path: Path):
    paths = model_figures.write_model_figures(tmp_path / "figs", dpi=DPI)
    assert [p.name for p in paths] == ["updraft_profiles.png", "life_cycle.png"]
    for path, size in zip(paths, (model_figures.UPDRAFT_SIZE_IN, model_figures.LIFE_SIZE_IN), strict=True):
        image = matplotlib.image.imread(path)
        assert image.shape[:2] == (round(size[1] * DPI), round(size[0] * DPI))
        assert image[..., :3].std() > 0.05  # not blank


# -- Figure 3 -------------------------------------------------------------------------------------------


def decaying(a: float, tau_s: float) -> pd.DataFrame:
    t_s = np.arange(601) * 0.1
    theta = a * np.exp(-t_s / tau_s)[:, None] * np.eye(15)[0]
    return pd.DataFrame({"t_s": t_s, **{f"theta_{i}": theta[:, i] for i in range(15)}})


def test_convergence_figure_plots_the_mean_on_a_log_axis(tmp_path: Path):
    """Roll-outs with theta_0 = +-a exp(-t/tau): theta_opt_hat = 0 and the mean error is a exp(-t/tau)."""
    curves = {
        "fast": analyse([decaying(4.0, 5.0), decaying(-4.0, 5.0)], dt_s=0.1),
        "slow": analyse([decaying(2.0, 12.0), decaying(-2.0, 12.0)], dt_s=0.1),
    }
    figure = convergence_figure(curves, dpi=DPI)
    ax = figure.axes[0]
    assert ax.get_yscale() == "log"
    for name, a, tau in (("fast", 4.0, 5.0), ("slow", 2.0, 12.0)):
        t, mean = (np.asarray(v, dtype=float) for v in line(ax, name).get_data())
        np.testing.assert_allclose(mean, a * np.exp(-t / tau), rtol=1e-12)
        assert f"settles at {tau * math.log(10):.1f} s" in line(ax, name).get_label()
    settle_lines = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert sorted(ln.get_xdata()[0] for ln in settle_lines) == pytest.approx(
        [5.0 * math.log(10), 12.0 * math.log(10)], rel=1e-9
    )
    path = model_figures.convergence_plot(curves, tmp_path / "fig3.png", dpi=DPI)
    size = model_figures.CONVERGENCE_SIZE_IN
    assert matplotlib.image.imread(path).shape[:2] == (round(size[1] * DPI), round(size[0] * DPI))


def test_convergence_legend_names_dotted_lines_only_when_one_is_drawn():
    """theta_0 = +-a for all t: theta_opt_hat = 0 and the mean error stays a, never below 10 % of its
    start, so nothing settles and no dotted line is drawn; with one decaying scenario added, one is."""
    t_s = np.arange(601) * 0.1

    def constant(a: float) -> pd.DataFrame:
        return pd.DataFrame(
            {"t_s": t_s, **{f"theta_{i}": np.full_like(t_s, a if i == 0 else 0.0) for i in range(15)}}
        )

    stuck = analyse([constant(3.0), constant(-3.0)], dt_s=0.1)
    assert math.isnan(stuck.settling_time_s)
    figure = convergence_figure({"stuck": stuck}, dpi=DPI)
    ax = figure.axes[0]
    assert not [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    note = ax.get_legend().get_title().get_text()
    assert note == "none settled within the flight (settled: the mean stays at or below 10 % of its start)"
    assert "dotted" not in note

    fast = analyse([decaying(4.0, 5.0), decaying(-4.0, 5.0)], dt_s=0.1)
    ax = convergence_figure({"stuck": stuck, "fast": fast}, dpi=DPI).axes[0]
    assert len([ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]) == 1
    assert ax.get_legend().get_title().get_text() == (
        "settled: the mean stays at or below 10 % of its start (dotted lines)"
    )
    assert "never settles" in line(ax, "stuck").get_label()
