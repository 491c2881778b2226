"""Allen (2006) updraft of one thermal, and the environment sink of many (MODELS.md §1).

Each formula is written once, as a kernel on floats (``height_terms``, ``core_ratio_of``, ``bell``,
``bar_over_peak``, ``contribution``, ``environment_sink``): the field's point query, the compiled engine
and the public array functions below all call them. The public functions are vectorised over their
arguments by numpy's broadcasting rules, so one call can evaluate many positions, many thermals
(arrays of ``w_star_mps`` and ``zi_m``), or both; they check their inputs, then run the kernels in a
compiled loop. Heights are above ground, ``h = z / zi``; heights at or below ground give no updraft.
Following the paper (not Allen's code), every velocity is zero above ``0.9 zi`` (MODELS.md §1,
"Ceiling").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from soarlab.atmosphere.arrays import (
    finite_array,
    first_bad,
    flat_broadcast,
    non_negative_array,
    positive_array,
)
from soarlab.atmosphere.lanes import (
    A_C,
    A_INV_ZI,
    A_LIFE,
    A_PRESENT,
    A_R,
    A_R2BAR,
    A_SWD,
    A_WBAR,
    A_WSTAR,
    A_X,
    A_Y,
    A_ZI,
    H_COVER,
    H_FLAG,
    H_NEAR,
    H_NUMER,
    H_R2BAR,
    H_SWD,
    H_WBAR,
)
from soarlab.errors import ParameterError
from soarlab.numerics import DBL_MIN, cbrt_below_one, cube_root, distance_m, kernel

CEILING_H: Final = 0.9
"""Above ``z = 0.9 zi`` the paper sets every velocity to zero."""
R2_FLOOR_M: Final = 10.0
"""Allen (2006) eq. 12: the outer radius used by the profile is at least 10 m."""

SHAPE_TABLE: Final = np.array(
    [
        # r1/r2,  k1,     k2,      k3,      k4      (Allen 2006, table 1; MODELS.md §1)
        [0.14, 1.5352, 2.5826, -0.0113, -0.1950],
        [0.25, 1.5265, 3.6054, -0.0176, -0.1265],
        [0.36, 1.4866, 4.8356, -0.0320, -0.0818],
        [0.47, 1.2042, 7.7904, 0.0848, -0.0445],
        [0.58, 0.8816, 13.9720, 0.3404, -0.0216],
        [0.69, 0.7067, 23.9940, 0.5689, -0.0099],
        [0.80, 0.6189, 42.7965, 0.7157, -0.0033],
    ]
)
SHAPE_TABLE.setflags(write=False)
_ROW_MIDPOINTS: Final = np.ascontiguousarray((SHAPE_TABLE[:-1, 0] + SHAPE_TABLE[1:, 0]) / 2.0)
_SHAPE_K: Final = np.ascontiguousarray(SHAPE_TABLE[:, 1:])
"""(rows, 4): k1, k2, k3, k4 of each row."""


# --- the formulas, as kernels on floats ----------------------------------------------------------


@kernel(inline=True)
def height_terms_from_cbrt(h: float, cb: float, w_star: float, zi: float) -> tuple[float, float, float]:
    """``(w_bar, r2bar, swd)`` at height ratio ``h >= 0`` given ``cb = h^(1/3)``: eqs. 11, 12 without
    its floor, and 18 (MODELS.md §1); callers apply the ceiling."""
    swd = 2.5 * (h - 0.5)
    if not swd > 0.0:
        swd = 0.0
    return w_star * cb * (1.0 - 1.1 * h), 0.102 * cb * (1.0 - 0.25 * h) * zi, swd


@kernel(inline=True)
def height_terms(h: float, w_star: float, zi: float) -> tuple[float, float, float]:
    """``height_terms_from_cbrt`` with the cube root taken here."""
    return height_terms_from_cbrt(h, cube_root(h), w_star, zi)


@kernel(inline=True)
def core_ratio_of(r2: float) -> float:
    """Eq. 13: ``r1/r2 = 0.0011 r2 + 0.14``, at most 0.8 (the line reaches 0.8 at r2 = 600 m)."""
    q = 0.0011 * r2 + 0.14
    return 0.8 if 0.8 < q else q


@kernel(inline=True)
def shape_row_of(q: float) -> int:
    """The shape-table row for ``r1/r2 = q``: the first row whose midpoint to the next exceeds ``q``."""
    row = 0
    while row < _ROW_MIDPOINTS.shape[0] and _ROW_MIDPOINTS[row] <= q:
        row += 1
    return row


@kernel(inline=True)
def bell(x: float, q: float) -> float:
    """Eq. 16 in Allen's code form, ``max(0, 1/(1 + (k1 |x + k3|)^k2) + k4 x)``, with the row of ``q``."""
    row = shape_row_of(q)
    k1 = _SHAPE_K[row, 0]
    k2 = _SHAPE_K[row, 1]
    k3 = _SHAPE_K[row, 2]
    k4 = _SHAPE_K[row, 3]
    ws = 1.0 / (1.0 + (k1 * abs(x + k3)) ** k2) + k4 * x
    return ws if ws > 0.0 else 0.0


@kernel(inline=True)
def bar_over_peak(q: float) -> float:
    """``w_bar / w_peak = (1 - q^3) / (3 (1 - q))``: eq. 15 divided by ``r2^3``, with ``q = r1/r2``
    (carrying this ratio instead of ``w_peak`` keeps the blend finite where ``w_bar = 0``)."""
    return (1.0 - q * q * q) / (3.0 * (1.0 - q))


@kernel(inline=True)
def downdraft(r: float, x: float, q: float, r2: float, swd: float) -> float:
    """Eqs. 17-18: ``wd = min(0, swd (pi/6) sin(pi x))`` outside the core ``r > r1``, else 0."""
    if not r > q * r2:
        return 0.0
    wd = swd * (math.pi / 6.0) * math.sin(math.pi * x)
    return wd if wd < 0.0 else 0.0


@kernel(inline=True)
def contribution(r: float, w_bar: float, r2bar: float, swd: float, we: float) -> float:
    """``w2 (1 - we / w_peak)`` of one thermal at distance ``r`` (without its life coefficient): eqs.
    12 (with the floor), 13, 15-18 and the blend's term of eq. 23, with ``w2 / w_peak = ws + wd w_bar /
    w_peak`` so that nothing divides by ``w_peak``. Zero beyond ``2 r2``."""
    r2 = r2bar if r2bar > R2_FLOOR_M else R2_FLOOR_M
    x = r / r2
    if x >= 2.0:
        return 0.0
    q = core_ratio_of(r2)
    ws = bell(x, q)
    wd = downdraft(r, x, q, r2, swd)
    ratio = bar_over_peak(q)
    return w_bar * (ws / ratio + wd) - we * (ws + wd * ratio)


@kernel(inline=True)
def environment_sink(numerator: float, covered_m2: float, area_m2: float) -> float:
    """Eq. 21 from its two sums: ``min(0, -numerator / (A - covered))``."""
    we = -numerator / (area_m2 - covered_m2)
    return we if we < 0.0 else 0.0


_FAR: Final = 4.0 * (1.0 + 1e-6)
"""``(r / r2)^2`` beyond which ``x = r / r2 >= 2`` holds after rounding (with a margin of 1e-6)."""


@kernel(inline=True)
def _sink_terms(c, w_bar, r2bar, swd, disc, dx, dy, alive) -> tuple[float, bool]:
    """A lane's term of the sink's numerator (0 unless ``alive``) and whether the point may lie within
    2 r2 of it (beyond that for certain, its contribution is exactly 0)."""
    numerator = c * w_bar * (1.0 - swd) * disc
    r2 = r2bar if r2bar > R2_FLOOR_M else R2_FLOOR_M
    near = alive & (not dx * dx + dy * dy > _FAR * r2 * r2)
    return (numerator if alive else 0.0), near


@kernel(inline=True)
def _all_lanes(acting: NDArray, n: int, x: float, y: float, z: float) -> int:
    """Every lane at the point, branch-free so that the compiler runs the lanes side by side in vector
    registers: ``height_terms`` with the cube root ``cbrt_below_one`` (no branch), ``pi r2bar^2`` (the
    lane's term of the covered area, 0 where it does not act), its term of the sink's numerator and
    whether the point is near it. Returns how many lanes must be redone one by one.

    ``H_FLAG`` is 0 where the lane does not act (absent, or the height is outside (0, 0.9]), 1 where
    the values stand, 3 where the height is subnormal, outside ``cbrt_below_one``'s range (redone with
    ``cube_root``).
    """
    redo = 0
    for i in range(n):
        h = z * acting[A_INV_ZI, i]
        w_bar, r2bar, swd = height_terms_from_cbrt(h, cbrt_below_one(h), acting[A_WSTAR, i], acting[A_ZI, i])
        disc = math.pi * (r2bar * r2bar)
        acts = (acting[A_PRESENT, i] != 0.0) & (0.0 < h) & (h <= CEILING_H)
        normal = h >= DBL_MIN
        c = acting[A_LIFE, i]
        numerator, near = _sink_terms(
            c, w_bar, r2bar, swd, disc, x - acting[A_X, i], y - acting[A_Y, i], acts & (c > 0.0)
        )
        acting[H_WBAR, i] = w_bar
        acting[H_R2BAR, i] = r2bar
        acting[H_SWD, i] = swd
        acting[H_COVER, i] = disc if acts else 0.0
        acting[H_NUMER, i] = numerator
        acting[H_NEAR, i] = 1.0 if near else 0.0
        acting[H_FLAG, i] = (1.0 if normal else 3.0) if acts else 0.0
        redo += acts & (not normal)
    return redo


@kernel(inline=True)
def _redo_lane(acting: NDArray, lane: int, x: float, y: float, z: float) -> None:
    """``_all_lanes`` for one lane with ``height_terms`` itself (a subnormal height)."""
    h = z * acting[A_INV_ZI, lane]
    w_bar, r2bar, swd = height_terms(h, acting[A_WSTAR, lane], acting[A_ZI, lane])
    disc = math.pi * (r2bar * r2bar)
    c = acting[A_LIFE, lane]
    numerator, near = _sink_terms(
        c, w_bar, r2bar, swd, disc, x - acting[A_X, lane], y - acting[A_Y, lane], c > 0.0
    )
    acting[H_WBAR, lane] = w_bar
    acting[H_R2BAR, lane] = r2bar
    acting[H_SWD, lane] = swd
    acting[H_COVER, lane] = disc
    acting[H_NUMER, lane] = numerator
    acting[H_NEAR, lane] = 1.0 if near else 0.0


@kernel(inline=True)
def lanes_vertical(acting: NDArray, n: int, x: float, y: float, z: float, area_m2: float) -> float:
    """The blend of MODELS.md §1 at a point, ``we + sum_k c_k w2_k (1 - we / w_peak_k)``, over the ``n``
    lanes of ``acting`` (``soarlab.atmosphere.lanes``: filled by ``refresh_lanes`` and ``life_all``).

    A lane acts below its ceiling (``0 < h <= 0.9``): it covers its ``pi r2bar^2`` of the sink's area
    (eq. 21) while present, latent or alive, and adds to the sink's numerator and to the sum only while
    alive (``c > 0``). The covered area and the numerator add their terms in lane order; a lane that
    does not act adds 0.0, which leaves those sums (never -0.0: every term is >= 0) unchanged.
    """
    if _all_lanes(acting, n, x, y, z):
        for lane in range(n):
            if acting[H_FLAG, lane] > 1.0:
                _redo_lane(acting, lane, x, y, z)
    numerator = 0.0
    covered = 0.0
    for lane in range(n):
        covered += acting[H_COVER, lane]
        numerator += acting[H_NUMER, lane]
    n_acting = 0
    for lane in range(n):
        if acting[H_NEAR, lane] != 0.0:
            acting[A_C, n_acting] = acting[A_LIFE, lane]
            acting[A_R, n_acting] = distance_m(x - acting[A_X, lane], y - acting[A_Y, lane])
            acting[A_WBAR, n_acting] = acting[H_WBAR, lane]
            acting[A_R2BAR, n_acting] = acting[H_R2BAR, lane]
            acting[A_SWD, n_acting] = acting[H_SWD, lane]
            n_acting += 1
    we = environment_sink(numerator, covered, area_m2)
    total = 0.0
    for i in range(n_acting):
        total += acting[A_C, i] * contribution(
            acting[A_R, i], acting[A_WBAR, i], acting[A_R2BAR, i], acting[A_SWD, i], we
        )
    return we + total


@kernel
def _profile_many(r: NDArray, h: NDArray, w_star: NDArray, zi: NDArray, out: NDArray) -> None:
    """``thermal_profile``'s seven fields (rows of ``out``) at flat, equally long arrays."""
    for i in range(r.shape[0]):
        w_bar, r2bar, swd = height_terms(h[i], w_star[i], zi[i])
        present = h[i] <= CEILING_H
        r2 = r2bar if r2bar > R2_FLOOR_M else R2_FLOOR_M
        q = core_ratio_of(r2)
        x = r[i] / r2
        ws = bell(x, q)
        wd = downdraft(r[i], x, q, r2, swd)
        ratio = bar_over_peak(q)
        inside = x < 2.0 and present
        out[0, i] = w_bar * (ws / ratio + wd) if inside else 0.0
        out[1, i] = w_bar / ratio
        out[2, i] = w_bar
        out[3, i] = q * r2
        out[4, i] = r2
        out[5, i] = swd if present else 0.0
        out[6, i] = ws


@kernel
def sink_at_heights(
    h: NDArray, w_star: NDArray, zi: NDArray, c: NDArray, area_m2: float, out: NDArray
) -> float:
    """Eq. 21 at each row of height ratios ``h`` (points x thermals) into ``out``, unchecked (the field
    and ``environment_sink_mps`` check first); returns the largest covered area."""
    largest = 0.0
    for i in range(h.shape[0]):
        numerator = 0.0
        covered = 0.0
        for k in range(h.shape[1]):
            if not h[i, k] <= CEILING_H:
                continue
            w_bar, r2bar, swd = height_terms(h[i, k], w_star[k], zi[k])
            disc = math.pi * (r2bar * r2bar)
            covered += disc
            numerator += c[k] * w_bar * (1.0 - swd) * disc
        largest = max(largest, covered)
        out[i] = environment_sink(numerator, covered, area_m2)
    return largest


# --- the public, vectorised functions ---------------------------------------------------------------


@dataclass(frozen=True)
class ThermalProfile:
    """One thermal's field and the intermediate quantities of MODELS.md §1, at the queried points.

    ``w2_mps`` is the thermal's own vertical velocity; ``w_peak_mps`` (eq. 15) is what the blend with
    the environment sink divides by; ``swd`` the downdraft weight (eq. 18); ``ws`` the bell shape
    (eq. 16); ``r1_m``, ``r2_m`` the radii with the 10 m floor on ``r2``.
    """

    w2_mps: NDArray[np.float64]
    w_peak_mps: NDArray[np.float64]
    w_bar_mps: NDArray[np.float64]
    r1_m: NDArray[np.float64]
    r2_m: NDArray[np.float64]
    swd: NDArray[np.float64]
    ws: NDArray[np.float64]


def thermal_profile(r_m: ArrayLike, z_m: ArrayLike, w_star_mps: ArrayLike, zi_m: ArrayLike) -> ThermalProfile:
    """The thermal's own field ``w2 = ws w_peak + wd w_bar`` at distance ``r`` and height ``z``, with the
    quantities the blend needs (MODELS.md §1, Allen 2006 eqs. 11-18).

    ``w2`` is zero beyond ``2 r2`` and above ``0.9 zi``; the other fields are the bare formulas. All
    fields have the broadcast shape of the arguments.
    """
    zi = positive_array("zi_m", zi_m)
    h = _height_ratio(z_m, zi)
    shape, (r, h, w_star, zi) = flat_broadcast(
        non_negative_array("r_m", r_m), h, positive_array("w_star_mps", w_star_mps), zi
    )
    out = np.empty((7, r.size))
    _profile_many(r, h, w_star, zi, out)
    return ThermalProfile(*(row.reshape(shape) for row in out))


def thermal_updraft_mps(
    r_m: ArrayLike, z_m: ArrayLike, w_star_mps: ArrayLike, zi_m: ArrayLike
) -> NDArray[np.float64]:
    """Just ``w2`` of :func:`thermal_profile`."""
    return thermal_profile(r_m, z_m, w_star_mps, zi_m).w2_mps


def mean_updraft_mps(z_m: ArrayLike, w_star_mps: ArrayLike, zi_m: ArrayLike) -> NDArray[np.float64]:
    """``w_bar = w* h^(1/3) (1 - 1.1 h)``, Allen (2006) eq. 11 (no ceiling applied)."""
    return thermal_profile(0.0, z_m, w_star_mps, zi_m).w_bar_mps


def outer_radius_m(z_m: ArrayLike, zi_m: ArrayLike, *, floor: bool = True) -> NDArray[np.float64]:
    """``r2 = 0.102 h^(1/3) (1 - 0.25 h) zi``, Allen (2006) eq. 12; at least 10 m if ``floor``.

    The environment sink (eq. 21) uses it without the floor (``r2bar``).
    """
    zi = positive_array("zi_m", zi_m)
    h = _height_ratio(z_m, zi)
    shape, (h, zi) = flat_broadcast(h, zi)
    r2bar = np.array([height_terms(hi, 1.0, zii)[1] for hi, zii in zip(h.tolist(), zi.tolist(), strict=True)])
    r2bar = r2bar.reshape(shape)
    return np.maximum(R2_FLOOR_M, r2bar) if floor else r2bar


def max_mean_radius_m(zi_m: ArrayLike) -> NDArray[np.float64]:
    """The largest ``r2bar`` (eq. 12 without floor) of a thermal below its ceiling: ``r2bar(0.9 zi)``.

    ``d/dh [h^(1/3) (1 - h/4)] = h^(-2/3) (1 - h) / 3 > 0`` for ``0 < h < 1``, so ``r2bar`` grows over
    the whole modelled range ``(0, 0.9]`` and peaks at its top.
    """
    zi = positive_array("zi_m", zi_m)
    return outer_radius_m(CEILING_H * zi, zi, floor=False)


def core_ratio(r2_m: ArrayLike) -> NDArray[np.float64]:
    """``r1/r2 = 0.0011 r2 + 0.14`` for ``r2 < 600 m``, else 0.8, Allen (2006) eq. 13."""
    r2 = positive_array("r2_m", r2_m)
    return np.vectorize(core_ratio_of, otypes=[float])(r2)


def shape_row(ratio: ArrayLike) -> NDArray[np.intp]:
    """Index of the shape-table row nearest to ``r1/r2``: the first row ``i`` with
    ``ratio < (R[i] + R[i+1]) / 2``, else the last (MODELS.md §1)."""
    return np.vectorize(shape_row_of, otypes=[np.intp])(finite_array("ratio", ratio))


def bell_shape(x: ArrayLike, ratio: ArrayLike) -> NDArray[np.float64]:
    """``ws = max(0, 1/(1 + (k1 |x + k3|)^k2) + k4 x)`` with ``x = r/r2``, Allen (2006) eq. 16,
    coefficients from the row nearest ``ratio`` = r1/r2."""
    return np.vectorize(bell, otypes=[float])(non_negative_array("x", x), finite_array("ratio", ratio))


def peak_updraft_mps(w_bar_mps: ArrayLike, r1_m: ArrayLike, r2_m: ArrayLike) -> NDArray[np.float64]:
    """``w_peak = 3 w_bar (r2^3 - r2^2 r1) / (r2^3 - r1^3)``, Allen (2006) eq. 15."""
    r2 = positive_array("r2_m", r2_m)
    q = non_negative_array("r1_m", r1_m) / r2
    return finite_array("w_bar_mps", w_bar_mps) / np.vectorize(bar_over_peak, otypes=[float])(q)


def downdraft_weight(z_m: ArrayLike, zi_m: ArrayLike) -> NDArray[np.float64]:
    """``swd = 2.5 (h - 0.5)`` for ``0.5 < h <= 0.9``, else 0, Allen (2006) eq. 18."""
    return thermal_profile(0.0, z_m, 1.0, zi_m).swd


def environment_sink_mps(
    z_m: ArrayLike, w_star_mps: ArrayLike, zi_m: ArrayLike, c: ArrayLike, area_m2: float
) -> NDArray[np.float64]:
    """The environment sink ``we`` of mass conservation, Allen (2006) eq. 21 with life coefficients:

        we = min(0, - sum_k c_k w_bar_k pi r2bar_k^2 (1 - swd_k) / (A - sum_k pi r2bar_k^2))

    ``w_star_mps``, ``zi_m`` and ``c`` describe the thermals (1-D, broadcast together); ``z_m`` may have
    any shape, and so has the result. A thermal above its ceiling (``z > 0.9 zi_k``) is not there: it
    counts in neither sum. Raises ParameterError if the thermals' area reaches ``A``.
    """
    zi = np.atleast_1d(positive_array("zi_m", zi_m))
    w_star = np.atleast_1d(positive_array("w_star_mps", w_star_mps))
    life = np.atleast_1d(finite_array("c", c))
    bad = (life < 0.0) | (life > 1.0)
    if np.any(bad):
        raise ParameterError(f"c: life coefficients must be in [0, 1], got {first_bad(life, bad)!r}")
    area = float(positive_array("area_m2", area_m2))
    w_star, zi, life = np.broadcast_arrays(w_star, zi, life)
    if w_star.ndim != 1:
        raise ParameterError(
            f"w_star_mps, zi_m, c: expected 1-D arrays over thermals, got shape {w_star.shape}"
        )
    z = finite_array("z_m", z_m)
    h = np.ascontiguousarray(np.maximum(z.reshape(-1, 1) / zi, 0.0))
    out = np.empty(h.shape[0])
    covered = sink_at_heights(h, np.ascontiguousarray(w_star), np.ascontiguousarray(zi),
                              np.ascontiguousarray(life, dtype=float), area, out)  # fmt: skip
    if covered >= area:
        raise ParameterError(
            f"area_m2: the thermals' area sum(pi r2bar^2) = {covered:.1f} m^2 reaches the "
            f"flight area A = {area:.1f} m^2; expected the thermals to cover less than A (eq. 21)"
        )
    return out.reshape(z.shape)


# --- input checks ----------------------------------------------------------------------------------


def _height_ratio(z_m: ArrayLike, zi: NDArray) -> NDArray[np.float64]:
    """``h = z / zi``, with heights below ground taken as the ground."""
    return np.maximum(finite_array("z_m", z_m) / zi, 0.0)
