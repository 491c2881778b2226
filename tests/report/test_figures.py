"""soarlab.report.figures: the derived quantities against hand-derived values, and the figures' content."""

from __future__ import annotations

import math
import warnings

import matplotlib.figure
import matplotlib.image
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, Rectangle

from soarlab.control.features import FEATURE_NAMES, READINGS
from soarlab.errors import ParameterError
from soarlab.report import figures
from soarlab.report.figures import (
    RADIUS_CLIP_M,
    dominant_thermal,
    normalise,
    true_intervals,
    turn_radius_m,
)

DPI = 40.0
"""Small images keep the rendering tests fast; the pixel size is still figsize * dpi exactly."""


def circle_log(radius_m: float, V_mps: float, gamma_rad: float, t_s: np.ndarray) -> pd.DataFrame:
    """A turn of constant radius: x = R sin(w t), y = R (1 - cos(w t)), w = V cos(gamma) / R.

    The course is that of the velocity (R w cos(w t), R w sin(w t)), i.e. atan2 of it, wrapped to (-pi, pi].
    """
    omega_radps = V_mps * math.cos(gamma_rad) / radius_m
    xdot, ydot = (
        radius_m * omega_radps * np.cos(omega_radps * t_s),
        radius_m * omega_radps * np.sin(omega_radps * t_s),
    )
    return pd.DataFrame(
        {
            "t_s": t_s,
            "x_m": radius_m * np.sin(omega_radps * t_s),
            "y_m": radius_m * (1.0 - np.cos(omega_radps * t_s)),
            "V_mps": np.full_like(t_s, V_mps),
            "gamma_rad": np.full_like(t_s, gamma_rad),
            "chi_rad": np.arctan2(ydot, xdot),
        }
    )


# ---------------------------------------------------------------------------------------------------
# turn_radius_m
# ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("radius_m", "V_mps", "gamma_rad"),
    [(25.0, 15.0, 0.0), (40.0, 12.0, 0.0), (-30.0, 15.0, 0.0), (20.0, 14.0, 0.1)],
    ids=["R25", "R40", "left-turn", "climbing-helix"],
)
def test_turn_radius_of_a_circle_is_its_radius(radius_m: float, V_mps: float, gamma_rad: float) -> None:
    """A negative radius in the construction flies the circle the other way (chidot < 0): R is |R|."""
    t_s = np.arange(0.0, 60.0, 0.02)
    log = circle_log(radius_m, V_mps, gamma_rad, t_s)
    assert np.ptp(np.unwrap(log["chi_rad"])) > 4.0 * math.pi  # several wraps of chi are exercised
    estimate_m = turn_radius_m(log)
    interior = slice(5, -5)
    np.testing.assert_allclose(estimate_m[interior], abs(radius_m), rtol=0.01)


def test_turn_radius_on_uneven_sampling() -> None:
    rng = np.random.default_rng(3)
    t_s = np.cumsum(rng.uniform(0.01, 0.03, 3000))
    estimate_m = turn_radius_m(circle_log(35.0, 15.0, 0.0, t_s))
    np.testing.assert_allclose(estimate_m[5:-5], 35.0, rtol=0.01)


def test_turn_radius_of_a_tightening_turn_is_second_order_inside() -> None:
    """chi = a t^2 gives chidot = 2 a t, so R = V / (2 a t); np.gradient is exact for a quadratic inside
    the log, and only first order at its two ends."""
    a_radps2, V_mps = 0.01, 15.0
    t_s = np.arange(1.0, 30.0, 0.05)
    log = pd.DataFrame(
        {
            "t_s": t_s,
            "V_mps": V_mps,
            "gamma_rad": 0.0,
            "chi_rad": np.angle(np.exp(1j * a_radps2 * t_s**2)),
        }
    )
    expected_m = V_mps / (2.0 * a_radps2 * t_s)
    estimate_m = turn_radius_m(log)
    np.testing.assert_allclose(estimate_m[1:-1], expected_m[1:-1], rtol=1e-9)
    assert abs(estimate_m[0] / expected_m[0] - 1.0) > 1e-4  # the one-sided end really is less accurate


def test_straight_flight_has_infinite_radius_or_the_clip() -> None:
    """With binary-exact time steps chidot is exactly 0 (R = inf); with 0.02 s steps the gradient's
    rounding leaves |chidot| ~ 1e-16 rad/s, i.e. R ~ 1e16 m, far beyond any clip."""
    exact = pd.DataFrame({"t_s": np.arange(400) * 0.25, "V_mps": 15.0, "gamma_rad": -0.05, "chi_rad": 2.0})
    assert np.all(np.isinf(turn_radius_m(exact)))
    rounded = exact.assign(t_s=np.arange(400) * 0.02)
    assert np.all(turn_radius_m(rounded) > 1e12)
    for log in (exact, rounded):
        np.testing.assert_array_equal(turn_radius_m(log, max_radius_m=RADIUS_CLIP_M), RADIUS_CLIP_M)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda df: df.drop(columns="chi_rad"), "chi_rad"),
        (lambda df: df.assign(t_s=df["t_s"][::-1].to_numpy()), "strictly increasing"),
        (lambda df: df.iloc[:1], "at least 2 rows"),
    ],
    ids=["missing-column", "time-reversed", "one-row"],
)
def test_turn_radius_rejects_bad_logs(change, message: str) -> None:
    log = circle_log(30.0, 15.0, 0.0, np.arange(0.0, 2.0, 0.1))
    with pytest.raises(ParameterError, match=message):
        turn_radius_m(change(log))


# ---------------------------------------------------------------------------------------------------
# normalise, true_intervals, dominant_thermal
# ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [0.3, 1.0, 2.5, math.radians(25.0)])
def test_normalise_maps_the_scale_to_098(scale: float) -> None:
    """n(+-s) = +-(2 / (1 + 1/99) - 1) = +-98/100 (MODELS.md §4)."""
    np.testing.assert_allclose(normalise([scale, -scale], scale), [0.98, -0.98], rtol=0.0, atol=1e-12)


def test_normalise_is_the_spec_logistic() -> None:
    x = np.linspace(-5.0, 5.0, 101)
    scale = 1.7
    spec = 2.0 / (1.0 + np.exp(-x * math.log(99.0) / scale)) - 1.0
    np.testing.assert_allclose(normalise(x, scale), spec, rtol=0.0, atol=1e-14)
    assert normalise(0.0, scale) == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # exp(-x ln 99 / s) would overflow here; the tanh form must not
        np.testing.assert_array_equal(normalise([1e6, -1e6], scale), [1.0, -1.0])


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan")])
def test_normalise_rejects_bad_scales(scale: float) -> None:
    with pytest.raises(ParameterError, match="scale"):
        normalise(1.0, scale)


def test_true_intervals_run_until_the_next_sample() -> None:
    t_s = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert true_intervals(t_s, [0, 1, 1, 0, 0, 1]) == [(1.0, 3.0), (5.0, 5.0)]
    assert true_intervals(t_s, [1, 0, 0, 0, 0, 0]) == [(0.0, 1.0)]
    assert true_intervals(t_s, np.zeros(6)) == []
    with pytest.raises(ParameterError, match="mask"):
        true_intervals(t_s, [1, 0])


def two_thermal_case(c_a: np.ndarray | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The glider sits at (0, 0) for t = 0..5 s and at (100, 0) for t = 6..9 s. Thermal 7 (r2 = 50 m)
    is centred at (0, 0), thermal 2 (r2 = 50 m) at (100, 0), both logged at t = 0..9 s."""
    t_s = np.arange(10.0)
    traj = pd.DataFrame({"t_s": t_s, "x_m": np.where(t_s < 6.0, 0.0, 100.0), "y_m": 0.0})
    rows = [(t, 7, 0.0, 0.0, 1.0 if c_a is None else c_a[int(t)], 50.0) for t in t_s]
    rows += [(t, 2, 100.0, 0.0, 1.0, 50.0) for t in t_s]
    thermals = pd.DataFrame(rows, columns=["t_s", "thermal_id", "x_m", "y_m", "c", "r2_m"])
    return traj, thermals


def test_dominant_thermal_counts_samples_inside_r2() -> None:
    traj, thermals = two_thermal_case()
    assert dominant_thermal(traj, thermals) == 7  # 6 samples against 4


def test_dominant_thermal_ignores_a_thermal_with_zero_c() -> None:
    """c of thermal 7 is 0 up to t = 3 s: it then holds the glider at t = 4, 5 s only, 2 < 4."""
    traj, thermals = two_thermal_case(c_a=np.array([0, 0, 0, 0, 1, 1, 1, 1, 1, 1], dtype=float))
    assert dominant_thermal(traj, thermals) == 2


def test_dominant_thermal_none_when_far_or_absent(traj: pd.DataFrame, thermals: pd.DataFrame) -> None:
    assert dominant_thermal(traj, thermals) == 3  # the synthetic flight climbs in thermal 3
    far = thermals.assign(x_m=thermals["x_m"] + 1e5)
    assert dominant_thermal(traj, far) is None
    assert dominant_thermal(traj, thermals.iloc[:0]) is None
    assert dominant_thermal(traj, None) is None


# ---------------------------------------------------------------------------------------------------
# The PNG writers: size, content, atomicity
# ---------------------------------------------------------------------------------------------------


def writers(traj: pd.DataFrame, thermals: pd.DataFrame, theta_log: pd.DataFrame):
    return {
        "timeseries": (
            figures.TIMESERIES_SIZE_IN,
            lambda p: figures.flight_timeseries(traj, p, zdot_scale_mps=2.0, mu_scale_rad=0.5, dpi=DPI),
        ),
        "trajectory_3d": (
            figures.TRAJECTORY_3D_SIZE_IN,
            lambda p: figures.trajectory_3d(traj, thermals, p, t_window_s=(10.0, 210.0), dpi=DPI),
        ),
        "ground_track": (
            figures.GROUND_TRACK_SIZE_IN,
            lambda p: figures.ground_track(traj, thermals, p, arena_radius_m=550.0, dpi=DPI),
        ),
        "theta_history": (
            figures.THETA_HISTORY_SIZE_IN,
            lambda p: figures.theta_history(theta_log, p, dpi=DPI),
        ),
    }


@pytest.mark.parametrize("name", ["timeseries", "trajectory_3d", "ground_track", "theta_history"])
def test_writer_makes_one_png_of_the_figure_size(
    name: str, tmp_path, traj: pd.DataFrame, thermals: pd.DataFrame, theta_log: pd.DataFrame
) -> None:
    size_in, write = writers(traj, thermals, theta_log)[name]
    out = tmp_path / f"{name}.png"
    assert write(out) == out
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary file left behind
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (round(size_in[1] * DPI), round(size_in[0] * DPI))
    assert image[..., :3].std() > 0.05  # something is drawn, not a blank canvas


def test_failed_render_leaves_the_old_file_and_no_temporary(
    tmp_path, traj: pd.DataFrame, monkeypatch
) -> None:
    out = tmp_path / "ground.png"
    out.write_bytes(b"previous figure")

    def broken_savefig(self, stream, **kwargs):
        stream.write(b"\x89PNG half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        figures.ground_track(traj, None, out, arena_radius_m=550.0, dpi=DPI)
    assert out.read_bytes() == b"previous figure"
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_writer_rejects_bad_paths(tmp_path, theta_log: pd.DataFrame) -> None:
    with pytest.raises(ParameterError, match="does not exist"):
        figures.theta_history(theta_log, tmp_path / "missing" / "theta.png", dpi=DPI)
    with pytest.raises(ParameterError, match=r"\.png"):
        figures.theta_history(theta_log, tmp_path / "theta.pdf", dpi=DPI)


# ---------------------------------------------------------------------------------------------------
# What the figures show
# ---------------------------------------------------------------------------------------------------


def test_timeseries_panels_hold_the_derived_series(traj: pd.DataFrame) -> None:
    figure = figures.flight_timeseries_figure(traj, zdot_scale_mps=2.0, mu_scale_rad=0.5, dpi=DPI)
    ax_z, ax_r, ax_w, ax_n, ax_R = figure.axes
    np.testing.assert_array_equal(ax_z.lines[0].get_ydata(), traj["z_m"])
    zdot_line, mu_line = ax_n.lines[:2]
    np.testing.assert_allclose(zdot_line.get_ydata(), normalise(traj["zdot_mps"], 2.0))
    np.testing.assert_allclose(mu_line.get_ydata(), normalise(traj["mu_rad"], 0.5))
    radius = np.asarray(ax_R.lines[0].get_ydata())
    assert radius.max() == RADIUS_CLIP_M  # the straight legs, clipped
    circling = (traj["t_s"] > 35.0) & (traj["t_s"] < 185.0)
    np.testing.assert_allclose(radius[circling], 30.0, rtol=0.01)  # the synthetic circle's radius
    assert ax_r.get_ylabel().startswith("reward")
    assert "clipped at 1000 m" in ax_R.get_ylabel()
    guard_spans = [p for p in ax_w.patches if isinstance(p, Rectangle)]
    assert len(guard_spans) == 1  # one guard interval, 215 to 240 s
    np.testing.assert_allclose(guard_spans[0].get_x(), 215.0, atol=0.1)
    np.testing.assert_allclose(guard_spans[0].get_width(), 25.0, atol=0.2)


def test_timeseries_falls_back_to_the_energy_rate(traj: pd.DataFrame) -> None:
    bare = traj.drop(columns=["reward_mps", "guard_active"])
    figure = figures.flight_timeseries_figure(bare, zdot_scale_mps=2.0, mu_scale_rad=0.5, dpi=DPI)
    ax_r = figure.axes[1]
    assert "energy rate" in ax_r.get_ylabel()
    assert not [p for p in figure.axes[0].patches if isinstance(p, Rectangle)]
    with pytest.raises(ParameterError, match="energy_rate_mps"):
        figures.flight_timeseries_figure(
            bare.drop(columns="energy_rate_mps"), zdot_scale_mps=2.0, mu_scale_rad=0.5, dpi=DPI
        )


def test_ground_track_limits_hold_arena_track_and_thermals(
    traj: pd.DataFrame, thermals: pd.DataFrame
) -> None:
    far = thermals.loc[thermals["thermal_id"] == 1].assign(thermal_id=9, x_m=lambda d: d["x_m"] + 1500.0)
    centre_n, centre_e, radius_m = 50.0, -20.0, 550.0
    figure = figures.ground_track_figure(
        traj,
        pd.concat([thermals, far]),
        arena_radius_m=radius_m,
        arena_centre_m=(centre_n, centre_e),
        dpi=DPI,
    )
    ax = figure.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= centre_e - radius_m and x1 >= centre_e + radius_m
    assert y0 <= centre_n - radius_m and y1 >= centre_n + radius_m
    r2_far = far["r2_m"].iloc[len(far) // 2]
    assert y1 >= far["x_m"].max() + 0.9 * r2_far  # the far thermal's r2 circle is in view too
    assert ax.get_aspect() == 1.0 and math.isclose(x1 - x0, y1 - y0)
    arena = [p for p in ax.patches if isinstance(p, Circle) and p.get_radius() == radius_m]
    assert len(arena) == 1 and arena[0].center == (centre_e, centre_n)  # east right, north up
    track = next(c for c in ax.collections if isinstance(c, LineCollection))
    first_segment = track.get_segments()[0]
    np.testing.assert_array_equal(first_segment[0], [traj["y_m"].iloc[0], traj["x_m"].iloc[0]])


def test_ground_track_peak_circle_is_at_the_plateau_middle(
    traj: pd.DataFrame, thermals: pd.DataFrame
) -> None:
    """Thermal 1 has c = min(1, 1.5 sin(pi phase)) over 0..270 s: c = 1 for sin >= 2/3, i.e. for
    phase in [0.2323, 0.7677], whose middle is t = 135 s."""
    rows = thermals.loc[thermals["thermal_id"] == 1]
    figure = figures.ground_track_figure(traj, rows, arena_radius_m=550.0, dpi=DPI)
    circles = [p for p in figure.axes[0].patches if isinstance(p, Circle) and p.get_radius() != 550.0]
    assert len(circles) == 1
    at_135 = rows.loc[rows["t_s"] == 135.0].iloc[0]
    np.testing.assert_allclose(circles[0].center, (at_135["y_m"], at_135["x_m"]), atol=0.5)
    np.testing.assert_allclose(circles[0].get_radius(), at_135["r2_m"], rtol=0.01)


def test_trajectory_3d_draws_the_window_and_its_thermal(traj: pd.DataFrame, thermals: pd.DataFrame) -> None:
    figure = figures.trajectory_3d_figure(traj, thermals, t_window_s=(10.0, 210.0), dpi=DPI)
    ax = figure.axes[0]
    n_window = int(((traj["t_s"] >= 10.0) & (traj["t_s"] <= 210.0)).sum())
    path = ax.collections[0]
    assert len(path.get_array()) == n_window - 1  # one coloured segment between consecutive samples
    labels = [line.get_label() for line in ax.lines]
    assert "thermal 3 centre" in labels
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert math.isclose(x1 - x0, y1 - y0)  # equal horizontal scale
    without = figures.trajectory_3d_figure(traj, None, colour_by="t_s", dpi=DPI)
    assert not any(
        label.startswith("thermal") for label in (line.get_label() for line in without.axes[0].lines)
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"t_window_s": (500.0, 600.0)}, "holds 0 samples"),
        ({"t_window_s": (20.0, 10.0)}, "start < end"),
        ({"colour_by": "airspeed"}, "colour_by"),
    ],
)
def test_trajectory_3d_rejects_bad_options(traj: pd.DataFrame, kwargs, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        figures.trajectory_3d_figure(traj, None, dpi=DPI, **kwargs)


def test_theta_history_orders_components_and_draws_the_norm(theta_log: pd.DataFrame) -> None:
    shuffled = theta_log[["t_s", *reversed([c for c in theta_log.columns if c != "t_s"])]]
    figure = figures.theta_history_figure(shuffled, dpi=DPI)
    ax_c, ax_norm = figure.axes
    np.testing.assert_array_equal(ax_c.lines[10].get_ydata(), theta_log["theta_10"])
    expected = np.sqrt((theta_log.drop(columns="t_s") ** 2).sum(axis=1))
    np.testing.assert_allclose(ax_norm.lines[0].get_ydata(), expected, rtol=1e-12)
    with pytest.raises(ParameterError, match=r"missing \[1\]"):
        figures.theta_history_figure(theta_log.drop(columns="theta_1"), dpi=DPI)
    with pytest.raises(ParameterError, match="component_labels"):
        figures.theta_history_figure(theta_log, component_labels=["a", "b"], dpi=DPI)


# ---------------------------------------------------------------------------------------------------
# What was flown, on every figure; what each theta component is
# ---------------------------------------------------------------------------------------------------


def theta_of(n: int) -> pd.DataFrame:
    """n components theta_i(t) = (i + 1) t / 60 s - 1 at 1 Hz over 60 s: each one its own line."""
    t_s = np.arange(61.0)
    return pd.DataFrame({"t_s": t_s, **{f"theta_{i}": (i + 1) * t_s / 60.0 - 1.0 for i in range(n)}})


def test_run_title_says_what_was_flown() -> None:
    assert figures.run_title("thermal_birth", "pointmass", "qlearning", 2) == (
        "thermal_birth on pointmass, controller qlearning, seed 2"
    )
    assert figures.run_title("still_air", "jsbsim", "climb_rule", np.int64(7)).endswith("seed 7")
    with pytest.raises(ParameterError, match="backend"):
        figures.run_title("still_air", "", "qlearning", 1)
    with pytest.raises(ParameterError, match="seed"):
        figures.run_title("still_air", "pointmass", "qlearning", 1.5)


def test_every_run_figure_carries_the_same_title(
    traj: pd.DataFrame, thermals: pd.DataFrame, theta_log: pd.DataFrame
) -> None:
    title = figures.run_title("thermal_birth", "pointmass", "qlearning", 2)
    built = [
        figures.flight_timeseries_figure(traj, zdot_scale_mps=2.0, mu_scale_rad=0.5, title=title, dpi=DPI),
        figures.trajectory_3d_figure(traj, thermals, title=title, dpi=DPI),
        figures.ground_track_figure(traj, thermals, arena_radius_m=550.0, title=title, dpi=DPI),
        figures.theta_history_figure(theta_log, reading="post_action", title=title, dpi=DPI),
        figures.theta_history_figure(theta_of(135), title=title, dpi=DPI),
    ]
    assert [f.get_suptitle() for f in built] == [title] * len(built)
    assert figures.ground_track_figure(traj, None, arena_radius_m=550.0, dpi=DPI).get_suptitle() == ""


def test_feature_labels_are_the_learners_basis_in_its_order() -> None:
    """features.FEATURE_NAMES spells x_p x_q as 'x1*x2' and x_p^2 as 'x1^2': the same 15 monomials."""
    spelled = [
        name.replace("*", " ")
        .replace("x1", "x_1")
        .replace("x2", "x_2")
        .replace("x3", "x_3")
        .replace("x4", "x_4")
        for name in FEATURE_NAMES
    ]
    assert [label.strip("$") for label in figures.feature_labels()] == spelled
    assert set(figures.THETA_VARIABLES) == set(READINGS)


def legend_of(figure: matplotlib.figure.Figure):
    return figure.legends[0] if figure.legends else figure.axes[0].get_legend()


@pytest.mark.parametrize(
    ("reading", "x4"),
    [
        ("post_action", "$x_4 = n(\\beta + \\Delta\\beta_a)$"),
        ("increment", "$x_4 = \\Delta\\mu_a / \\delta\\mu$"),
    ],
)
def test_theta_of_15_is_labelled_by_feature_and_its_variables(
    theta_log: pd.DataFrame, reading: str, x4: str
) -> None:
    figure = figures.theta_history_figure(theta_log, reading=reading, dpi=DPI)
    legend = legend_of(figure)
    labels = [text.get_text() for text in legend.get_texts()]
    assert labels[0] == "$\\theta_{0}$: $1$"
    assert labels[7] == "$\\theta_{7}$: $x_1 x_3$"  # PAIRS_P[7], PAIRS_Q[7] = 1, 3
    assert labels[14] == "$\\theta_{14}$: $x_4^2$"
    key = legend.get_title().get_text()
    assert reading in key and x4 in key and "$x_1 = n(\\dot z)$" in key
    unknown = legend_of(figures.theta_history_figure(theta_log, dpi=DPI))
    assert [t.get_text() for t in unknown.get_texts()] == labels  # the basis does not depend on the reading
    assert "not given" in unknown.get_title().get_text()


def test_per_action_theta_is_one_panel_per_action(theta_log: pd.DataFrame) -> None:
    """Logged raveled from theta[a, k] (soarlab.sim): column theta_{15 a + k}. Action a = 3 i + j steps the
    bank by STEPS[i] and the sideslip by STEPS[j] (features.STEPS)."""
    log = theta_of(135)
    figure = figures.theta_history_figure(log, reading="per_action", dpi=DPI)
    *panels, ax_norm = figure.axes
    assert len(panels) == 9
    for action, ax in enumerate(panels):
        assert len(ax.lines) == 15 + 1  # 15 weights and the zero line
        for k in (0, 6, 14):
            np.testing.assert_array_equal(ax.lines[k].get_ydata(), log[f"theta_{15 * action + k}"])
    assert panels[0].get_title() == "a = 0: bank $-\\delta\\mu$, sideslip $-\\delta\\beta$"
    assert panels[5].get_title() == "a = 5: bank 0, sideslip $+\\delta\\beta$"
    assert panels[7].get_title() == "a = 7: bank $+\\delta\\mu$, sideslip 0"
    expected = np.sqrt((log.drop(columns="t_s") ** 2).sum(axis=1))
    np.testing.assert_allclose(ax_norm.lines[0].get_ydata(), expected, rtol=1e-12)
    legend = legend_of(figure)
    assert [t.get_text() for t in legend.get_texts()] == list(figures.feature_labels())
    assert "$x_3 = n(\\mu)$" in legend.get_title().get_text()
    assert figure.get_size_inches().tolist() == list(figures.THETA_PER_ACTION_SIZE_IN)
    with pytest.raises(ParameterError, match=r"reading 'post_action' has a theta of shape \(15,\)"):
        figures.theta_history_figure(log, reading="post_action", dpi=DPI)
    with pytest.raises(ParameterError, match="reading: expected one of"):
        figures.theta_history_figure(theta_log, reading="nope", dpi=DPI)
    with pytest.raises(ParameterError, match=r"expected 15 labels \(one per feature\)"):
        figures.theta_history_figure(log, component_labels=["a"] * 135, dpi=DPI)


def test_theta_of_another_length_keeps_index_labels() -> None:
    figure = figures.theta_history_figure(theta_of(4), dpi=DPI)
    legend = legend_of(figure)
    assert [t.get_text() for t in legend.get_texts()] == [f"$\\theta_{{{i}}}$" for i in range(4)]
    assert legend.get_title().get_text() == ""
