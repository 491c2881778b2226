"""The kernels' transcriptions of Python's arithmetic are bit for bit Python's.

The reference rounds as CPython and the C library do; where the compiled code would round otherwise
the kernels carry their own versions (``soarlab.fast.kernels`` module docstring). Each is checked here
against Python itself, over the ranges the loop feeds them and the edge cases (zeros, subnormals,
infinities, NaN, binade boundaries).
"""

from __future__ import annotations

import math
import sys
from fractions import Fraction

import numpy as np

from soarlab import fast
from soarlab.aircraft.base import wrap_angle_rad
from soarlab.fast import engine, kernels

RNG = np.random.default_rng(20170719)
EDGES = np.array([0.0, -0.0, 5e-324, 1e-310, 2.2250738585072014e-308, 0.5, 1.0, 2.0, 4.0, 1e300, 1.7e308])


def _same_bits(actual: np.ndarray, expected: list[float]) -> bool:
    expected_array = np.array(expected, dtype=float)
    nan = np.isnan(expected_array)
    return bool(np.array_equal(np.isnan(actual), nan) and np.array_equal(actual[~nan], expected_array[~nan]))


def test_cube_root_is_the_c_librarys():
    # Height ratios z / zi in (0, 0.9], then numbers across the whole double range.
    values = np.concatenate(
        [RNG.uniform(0.0, 0.9, 20_000), 10.0 ** RNG.uniform(-320.0, 308.0, 20_000), EDGES, [np.inf]]
    )
    port = engine._cbrt_port_exact()
    assert _same_bits(kernels.cbrt_many(values, port), [math.cbrt(v) for v in values.tolist()])


def test_square_is_pythons_power_two():
    # r2bar up to 200 m, CL - CLmin in (-2, 2), then the edges; about one in a thousand of these
    # differ from x * x in the last bit, so the check has teeth.
    values = np.concatenate(
        [RNG.uniform(0.0, 200.0, 30_000), RNG.uniform(-2.0, 2.0, 30_000), EDGES[EDGES < 1e154], [np.nan]]
    )
    expected = [v**2 for v in values.tolist()]
    assert sum(e != v * v for e, v in zip(expected, values.tolist(), strict=True)) > 10
    two = np.array([2.0])[0]  # a run-time 2.0, as the kernels get it (a literal would fold to x * x)
    assert _same_bits(kernels.square_many(values, two), expected)


def test_hypot_is_cpythons_correctly_rounded_one():
    a = np.concatenate([RNG.uniform(-600.0, 600.0, 30_000), 10.0 ** RNG.uniform(-320, 308, 5000), EDGES])
    b = np.concatenate(
        [RNG.uniform(-600.0, 600.0, 30_000), 10.0 ** RNG.uniform(-320, 308, 5000), EDGES[::-1]]
    )
    a = np.concatenate([a, [np.inf, np.nan, 3.0, -np.inf]])
    b = np.concatenate([b, [np.nan, np.inf, np.nan, 0.0]])
    expected = [math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True)]
    assert _same_bits(kernels.hypot_many(a, b), expected)


def test_angle_wrap_is_the_references():
    # Courses just integrated and heading errors: within (-3 pi, 3 pi), with the ties at +-pi.
    angles = np.concatenate(
        [RNG.uniform(-3.0 * math.pi, 3.0 * math.pi, 30_000), [math.pi, -math.pi, 0.0, -0.0, 2 * math.pi]]
    )
    assert _same_bits(kernels.wrap_many(angles), [wrap_angle_rad(a) for a in angles.tolist()])
    assert kernels.wrap_many(np.array([-math.pi]))[0] == math.pi


def test_q_values_and_theta_norms_are_numpys():
    # The reference takes Q = np.dot(F, theta) and breaks ties by exact equality; the kernels call the
    # same BLAS routine numpy calls. It rounds rows by their position: two identical rows (an action
    # blocked by a limit has the features of the zero increment) do not always give the same Q, so a
    # left-to-right sum would break ties differently.
    gemv, dot = engine._numpy_blas()
    assert gemv != 0 and dot != 0
    matrices = RNG.standard_normal((200, 9, 15)) * RNG.uniform(0.0, 2.0, (200, 9, 1))
    matrices[:, 8] = matrices[:, 2]
    theta = RNG.standard_normal(15) * 1e-3
    expected = np.array([np.dot(m, theta) for m in matrices])
    actual = kernels.gemv_many(gemv, matrices, theta)
    assert np.array_equal(actual, expected)
    assert not np.array_equal(expected[:, 8], expected[:, 2])
    flat = matrices.reshape(200, -1)
    norms = [np.linalg.norm(v) for v in flat]
    assert np.array_equal(np.sqrt(kernels.self_dot_many(dot, flat)), norms)


def test_the_lanes_heights_side_by_side_are_allens_point_heights():
    # kernels._all_lanes computes every lane's heights at once, with the cube root and the square
    # rewritten branch-free; lanes it cannot settle are flagged for _vertical_mps to redo one by one.
    from soarlab.atmosphere.allen import _point_heights
    from soarlab.fast import layout

    h = np.concatenate([RNG.uniform(0.0, 0.9, 20_000), [0.9, 0.9000000000000001, 1e-310, 0.0, -0.1, 1.5]])
    acting = np.full((len(layout.ACTING_ROWS), len(h)), np.nan)
    acting[layout.A_INV_ZI] = h  # at z = 1 m the height ratio is exactly h
    acting[layout.A_ZI] = RNG.uniform(500.0, 3000.0, len(h))
    acting[layout.A_WSTAR] = RNG.uniform(1.0, 4.0, len(h))
    acting[layout.A_PRESENT] = 1.0
    acting[layout.A_PRESENT, :10] = 0.0
    acting[layout.A_LIFE] = 1.0
    acting[layout.A_X] = acting[layout.A_Y] = 1e6
    redo = kernels._all_lanes(acting, len(h), 0.0, 0.0, 1.0, True)
    flag = acting[layout.H_FLAG]
    acts = (acting[layout.A_PRESENT] == 1.0) & (h > 0.0) & (h <= 0.9)
    assert np.array_equal(flag != 0.0, acts)
    assert redo == np.sum(flag > 1.0) and np.sum(flag == 3.0) == 1  # the subnormal height
    # Flag 2, the undecided squares (_square calls pow there): where r2bar * r2bar is not a normal
    # double above 2^-970 other than a power of two, or lies more than 0.45 ulp from the exact r2bar^2
    # (here in exact rational arithmetic). Flag 3: the subnormal height, which the port leaves alone.
    expected = np.zeros(len(h))
    for i in np.flatnonzero(acts).tolist():
        if h[i] < sys.float_info.min:
            expected[i] = 3.0
            continue
        _, r2bar, _ = _point_heights(
            float(h[i]), float(acting[layout.A_WSTAR, i]), float(acting[layout.A_ZI, i])
        )
        square = r2bar * r2bar
        decided = (
            2.0**-970 <= square < math.inf
            and math.frexp(square)[0] != 0.5
            and abs(Fraction(r2bar) ** 2 - Fraction(square)) <= Fraction(0.45) * Fraction(math.ulp(square))
        )
        expected[i] = 1.0 if decided else 2.0
    assert np.array_equal(flag, expected)
    assert np.sum(flag == 2.0) > 0  # the pow branch is exercised
    for i in np.flatnonzero(flag == 1.0).tolist():
        w_bar, r2bar, swd = _point_heights(
            float(h[i]), float(acting[layout.A_WSTAR, i]), float(acting[layout.A_ZI, i])
        )
        assert (acting[layout.H_WBAR, i], acting[layout.H_R2BAR, i], acting[layout.H_SWD, i]) == (
            w_bar,
            r2bar,
            swd,
        )
        assert acting[layout.H_COVER, i] == math.pi * r2bar**2
    assert not np.any(acting[layout.H_NEAR])  # every centre is far away


def test_lanes_without_the_cube_root_port_fly_the_same(lab, monkeypatch):
    flown = lab.scenario("long_flight", "duration_s=2", "atmosphere.thermals.count=8")
    ported = fast.fly_one(flown, keep_trajectory=True)
    monkeypatch.setattr(engine, "_cbrt_port_exact", lambda: False)
    unported = fast.fly_one(flown, keep_trajectory=True)
    assert np.array_equal(ported.trajectory.to_numpy(), unported.trajectory.to_numpy(), equal_nan=True)
