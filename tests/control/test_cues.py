"""The wing-span cue kernels against their definitions (soarlab/control/cues.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.control.cues import (
    NOISE_BLOCK,
    CueNoise,
    cue_level,
    right_wing_axis,
    updraft_acceleration_mps2,
    wing_tips_m,
)
from soarlab.errors import ParameterError

DEG = math.pi / 180.0
GRID = [
    (chi * DEG, gamma * DEG, beta * DEG, mu * DEG)
    for chi in (-170.0, -30.0, 0.0, 75.0, 180.0)
    for gamma in (-10.0, 0.0, 6.0)
    for beta in (-8.0, 0.0, 5.0)
    for mu in (-45.0, 0.0, 30.0)
]


def velocity_unit(chi: float, gamma: float) -> np.ndarray:
    """The inertial velocity direction (north, east, up) for course chi and climb angle gamma."""
    return np.array([math.cos(gamma) * math.cos(chi), math.cos(gamma) * math.sin(chi), math.sin(gamma)])


def test_level_wings_point_to_the_right_of_the_course() -> None:
    assert right_wing_axis(0.0, 0.0, 0.0, 0.0) == pytest.approx((0.0, 1.0, 0.0), abs=1e-15)
    assert right_wing_axis(0.5 * math.pi, 0.0, 0.0, 0.0) == pytest.approx((-1.0, 0.0, 0.0), abs=1e-15)
    assert right_wing_axis(math.pi, 0.0, 0.0, 0.0) == pytest.approx((0.0, -1.0, 0.0), abs=1e-15)


def test_a_right_bank_lowers_the_right_wing() -> None:
    """Heading north, banked 30 deg right: the right wing points east and down by 30 deg."""
    n, e, u = right_wing_axis(0.0, 0.0, 0.0, 30.0 * DEG)
    assert (n, e, u) == pytest.approx((0.0, math.cos(30 * DEG), -math.sin(30 * DEG)), abs=1e-15)


@pytest.mark.parametrize(("chi", "gamma", "beta", "mu"), GRID)
def test_the_axis_is_a_unit_vector_at_sin_beta_to_the_velocity(chi, gamma, beta, mu) -> None:
    """|y_b| = 1; y_b . x_v = sin(beta) (sideslip turns the wing towards the velocity); the height of
    the right tip over the flight-path frame's level is -sin(mu) cos(gamma) cos(beta) plus the part
    sin(beta) sin(gamma) that the sideslip brings from the velocity."""
    axis = np.array(right_wing_axis(chi, gamma, beta, mu))
    assert np.linalg.norm(axis) == pytest.approx(1.0, abs=1e-14)
    assert axis @ velocity_unit(chi, gamma) == pytest.approx(math.sin(beta), abs=1e-14)
    expected_up = -math.cos(beta) * math.sin(mu) * math.cos(gamma) + math.sin(beta) * math.sin(gamma)
    assert axis[2] == pytest.approx(expected_up, abs=1e-14)


@pytest.mark.parametrize(("chi", "gamma", "beta", "mu"), GRID[::7])
def test_the_tips_are_a_span_apart_about_the_centre_of_gravity(chi, gamma, beta, mu) -> None:
    xr, yr, zr, xl, yl, zl = wing_tips_m(10.0, -20.0, 300.0, chi, gamma, beta, mu, 1.524)
    right, left = np.array([xr, yr, zr]), np.array([xl, yl, zl])
    assert np.linalg.norm(right - left) == pytest.approx(1.524, rel=1e-14)
    assert (right + left) / 2 == pytest.approx([10.0, -20.0, 300.0], abs=1e-12)


def test_updraft_acceleration_is_the_interval_means_change_per_second() -> None:
    assert updraft_acceleration_mps2(1.25, 0.75, 2.0) == 0.25
    assert math.isnan(updraft_acceleration_mps2(1.0, math.nan, 1.0))


@pytest.mark.parametrize(
    ("value", "n", "level"),
    [
        (0.0, 3, 1),
        (0.049, 3, 1),
        (-0.049, 3, 1),
        (0.051, 3, 2),
        (-0.051, 3, 0),
        (5.0, 3, 2),
        (-5.0, 3, 0),
        (0.16, 5, 4),
        (0.14, 5, 3),
        (-0.14, 5, 1),
        (3.0, 1, 0),
        (math.nan, 5, 2),
    ],
)
def test_cue_levels_are_bins_of_the_width_centred_on_zero(value, n, level) -> None:
    """Width 0.1: the middle level is |v| < 0.05, the next ones 0.05 .. 0.15, the outer ones beyond."""
    assert cue_level(value, 0.1, n) == level


def test_noise_is_the_streams_standard_normals_in_order() -> None:
    noise = CueNoise(np.random.default_rng(5))
    drawn = [noise.normal() for _ in range(NOISE_BLOCK + 3)]
    reference = np.random.default_rng(5)
    expected = (
        reference.standard_normal(NOISE_BLOCK).tolist() + reference.standard_normal(NOISE_BLOCK)[:3].tolist()
    )
    assert drawn == expected


def test_noise_without_a_generator_is_refused() -> None:
    with pytest.raises(ParameterError, match="cue-noise Generator"):
        CueNoise(None).normal()
    with pytest.raises(ParameterError, match="cue_rng: expected a numpy Generator"):
        CueNoise(42)  # type: ignore[arg-type]
