"""The paper's life-cycle coefficient c_xi(t) (MODELS.md §2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from soarlab.atmosphere.lifecycle import life_coefficient
from soarlab.errors import ParameterError

T0, T_OFF, T_LIFE = 10.0, 20.0, 100.0


def phases(xi: float) -> tuple[float, float, float]:
    """(start of life, mid-life, D) from MODELS.md §2."""
    t_prime = (1 + xi) / T_LIFE
    return T0 + T_OFF, T0 + T_OFF + T_LIFE / 2, (1 - xi) / (2 * t_prime)


@pytest.mark.parametrize("xi", [0.1, 0.5, 1.0])
def test_phases_and_continuity(xi: float) -> None:
    dt = 1e-3
    t = np.arange(0.0, 200.0, dt)
    c = life_coefficient(t, T0, T_OFF, T_LIFE, xi)
    start, mid, d = phases(xi)
    death = start + T_LIFE
    assert np.all(c[t <= start] == 0.0)  # before birth and during latency
    assert np.all(c[np.abs(t - mid) <= d] == 1.0)  # maturity
    assert np.all(c[t >= death] == 0.0)
    assert np.all((c >= 0.0) & (c <= 1.0))
    assert np.all(c[(t > start) & (t < death)] > 0.0)
    # |dc/dt| = (pi T' / (2 xi)) |sin(.)| at most: no step of the grid may change c by more.
    max_slope = math.pi * (1 + xi) / T_LIFE / (2 * xi)
    assert np.max(np.abs(np.diff(c))) <= max_slope * dt * (1 + 1e-9)
    grow = (t > start) & (t < mid)
    assert np.all(np.diff(c[grow]) >= 0.0)
    assert np.all(np.diff(c[(t > mid) & (t < death)]) <= 0.0)


@pytest.mark.parametrize("xi", [0.1, 0.5, 1.0])
def test_half_way_through_growth_and_fade(xi: float) -> None:
    """Growth lasts t_life/2 - D = xi / T'; half-way through it the cosine is at pi/2, so c = 1/2."""
    start, mid, d = phases(xi)
    growth = xi * T_LIFE / (1 + xi)
    assert growth == pytest.approx(T_LIFE / 2 - d, rel=1e-12)
    c = life_coefficient(np.array([start + growth / 2, mid + d + growth / 2]), T0, T_OFF, T_LIFE, xi)
    assert c == pytest.approx([0.5, 0.5], abs=1e-12)


def test_xi_one_is_a_raised_cosine_over_the_life() -> None:
    t = np.linspace(T0 + T_OFF, T0 + T_OFF + T_LIFE, 1001)
    expected = np.sin(math.pi * (t - T0 - T_OFF) / T_LIFE) ** 2
    assert life_coefficient(t, T0, T_OFF, T_LIFE, 1.0) == pytest.approx(expected, abs=1e-12)


def test_broadcasts_over_thermals() -> None:
    xi = np.array([0.1, 0.5, 1.0])
    t = np.array([[25.0], [40.0], [60.0], [90.0]])
    c = life_coefficient(t, T0, T_OFF, T_LIFE, xi)
    assert c.shape == (4, 3)
    for j, x in enumerate(xi):
        assert c[:, j] == pytest.approx(life_coefficient(t.ravel(), T0, T_OFF, T_LIFE, float(x)), abs=0.0)


# No deadline: a wall-clock limit per example fails under load; derandomised: the same examples every run.
@settings(deadline=None, derandomize=True)
@given(
    t0=st.floats(-100.0, 100.0),
    t_off=st.floats(0.0, 500.0),
    t_life=st.floats(0.1, 1e3),
    xi=st.floats(0.01, 1.0),
    s=st.floats(0.0, 1.2),
    s2=st.floats(0.0, 1.2),
)
def test_bounded_symmetric_and_falling_away_from_mid_life(
    t0: float, t_off: float, t_life: float, xi: float, s: float, s2: float
) -> None:
    mid = t0 + t_off + t_life / 2
    near, far = sorted((s, s2))
    c_near, c_far, c_mirror = life_coefficient(
        np.array([mid + near * t_life / 2, mid + far * t_life / 2, mid - near * t_life / 2]),
        t0,
        t_off,
        t_life,
        xi,
    )
    # Rounding of t (~1e-13 s here) times the steepest slope (< 1e4 /s) bounds the tolerance.
    assert 0.0 <= c_far <= c_near + 1e-8
    assert c_near <= 1.0
    assert c_mirror == pytest.approx(c_near, abs=1e-8)
    if far > 1.0 + 1e-9:
        assert c_far == 0.0


@pytest.mark.parametrize(
    ("kwargs", "name", "value"),
    [
        ({"xi": 0.0}, "xi", "0.0"),
        ({"xi": 1.5}, "xi", "1.5"),
        ({"xi": -0.2}, "xi", "-0.2"),
        ({"xi": math.nan}, "xi", "nan"),
        ({"t_life_s": 0.0}, "t_life_s", "0.0"),
        ({"t_life_s": -5.0}, "t_life_s", "-5"),
        ({"t_off_s": -1.0}, "t_off_s", "-1"),
        ({"t_birth_s": math.inf}, "t_birth_s", "inf"),
    ],
)
def test_bad_input_names_parameter_and_value(kwargs: dict, name: str, value: str) -> None:
    args = {"t_s": 5.0, "t_birth_s": 0.0, "t_off_s": 1.0, "t_life_s": 10.0, "xi": 0.5} | kwargs
    with pytest.raises(ParameterError) as info:
        life_coefficient(**args)
    assert name in str(info.value)
    assert value in str(info.value)
