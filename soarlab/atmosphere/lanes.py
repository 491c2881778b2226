"""Thermals as *lanes*: the per-thermal constants every thermal model shares, and the scratch array a
model's blend works in.

A thermal is one row of ``LANE_COLUMNS``: where its drifted centre is (``xa + vx t``, ``ya + vy t``),
its strength and depth (``w_star``, ``zi``; each model says what they mean), its life-cycle constants
(``lifecycle.point_life``) and when it is present. The readable field (``field.ThermalField``) keeps
the thermals present over a time window as such rows; the compiled engine keeps, per lane, the chain
of generations a random slot goes through.

Both fill the same scratch array, ``ACTING_ROWS`` x lanes, with ``refresh_lanes`` and ``life_all``
and hand it to the model's blend (``registry.vertical_lanes``): the blend at a point is written once,
and both paths give the same bits. Rows ``A_LIFE .. A_PRESENT`` are the lane's state at the instant asked; the
other rows are the model's scratch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Final

import numpy as np
from numpy.typing import NDArray

from soarlab.atmosphere.lifecycle import life_constants, point_life
from soarlab.numerics import kernel

if TYPE_CHECKING:
    from soarlab.atmosphere.field import Thermal

LANE_COLUMNS: Final = (
    "xa", "ya", "vx", "vy", "w_star", "zi", "inv_zi", "t_mid", "half_life", "d", "rate", "t_birth", "t_death",
)  # fmt: skip
"""One thermal: its centre at ``t = 0`` had it always drifted, its drift, strength and depth, its
life-cycle constants, then when it is present."""
XA, YA, VX, VY, WSTAR, ZI, INV_ZI, TMID, HALF_LIFE, D, RATE, T_BIRTH, T_DEATH = range(len(LANE_COLUMNS))

ACTING_ROWS: Final = (
    "c", "r", "w_bar", "r2bar", "swd", "life", "x", "y", "inv_zi", "zi", "w_star", "present", "h_w_bar",
    "h_r2bar", "h_swd", "h_flag", "h_cover", "h_numerator", "h_near",
)  # fmt: skip
"""Rows of the blend's scratch array (rows x lanes): per lane, its life coefficient and centre at the
instant asked, its strength and depth, and whether it is present (``A_LIFE .. A_PRESENT``); the rest is
the model's own (``allen.lanes_vertical`` compacts the thermals acting at the point into ``A_C ..
A_SWD``, one per column, and keeps per-lane values at the point in the ``H_`` rows)."""
A_C, A_R, A_WBAR, A_R2BAR, A_SWD, A_LIFE, A_X, A_Y, A_INV_ZI, A_ZI, A_WSTAR, A_PRESENT = range(12)
H_WBAR, H_R2BAR, H_SWD, H_FLAG, H_COVER, H_NUMER, H_NEAR = range(12, len(ACTING_ROWS))
N_ACTING: Final = len(ACTING_ROWS)


DRAWN: Final = (
    "x0_m", "y0_m", "vx_mps", "vy_mps", "w_star_mps", "zi_m", "t_off_s", "t_life_s", "xi", "t_birth_s",
)  # fmt: skip
"""A thermal's own parameters (``field.Thermal``'s fields), in the order ``lane_row`` takes them."""


@kernel(inline=True)
def lane_row(drawn: NDArray, row: NDArray) -> None:
    """The ``LANE_COLUMNS`` row of one thermal from its ``DRAWN`` parameters, into ``row``: the centre
    it would have had at ``t = 0``, its life-cycle constants (``lifecycle.life_constants``), its birth
    and its death ``t_birth + t_off + t_life`` (``Thermal.t_death_s``)."""
    x0, y0, vx, vy, w_star, zi, t_off, t_life, xi, t_birth = (
        drawn[0], drawn[1], drawn[2], drawn[3], drawn[4], drawn[5], drawn[6], drawn[7], drawn[8], drawn[9],
    )  # fmt: skip
    half_life, d, rate = life_constants(t_life, xi)
    row[XA] = x0 - vx * t_birth
    row[YA] = y0 - vy * t_birth
    row[VX] = vx
    row[VY] = vy
    row[WSTAR] = w_star
    row[ZI] = zi
    row[INV_ZI] = 1.0 / zi
    row[TMID] = t_birth + t_off + 0.5 * t_life
    row[HALF_LIFE] = half_life
    row[D] = d
    row[RATE] = rate
    row[T_BIRTH] = t_birth
    row[T_DEATH] = t_birth + t_off + t_life


@kernel
def lane_rows_of(drawn: NDArray, rows: NDArray) -> None:
    """``lane_row`` of each row of ``drawn`` (thermals x ``DRAWN``) into the rows of ``rows``."""
    for i in range(drawn.shape[0]):
        lane_row(drawn[i], rows[i])


def lane_rows(thermals: Sequence[Thermal]) -> NDArray[np.float64]:
    """The ``LANE_COLUMNS`` rows of ``thermals``, shape ``(n, len(LANE_COLUMNS))``."""
    rows = np.empty((len(thermals), len(LANE_COLUMNS)))
    if thermals:
        drawn = np.array([[getattr(th, name) for name in DRAWN] for th in thermals], dtype=float)
        lane_rows_of(drawn, rows)
    return rows


@kernel(inline=True)
def refresh_lanes(lanes: NDArray, gen: NDArray, t: float, acting: NDArray) -> tuple[float, bool]:
    """Move every lane's pointer ``gen`` to its generation at ``t`` (``lanes`` is lanes x generations x
    ``LANE_COLUMNS``; times only grow, so pointers only move forward) and copy a present generation's
    strength and depth into ``acting``. Returns the next birth or death, before which no lane changes,
    and whether any lane is present."""
    next_t = math.inf
    present = False
    for lane in range(lanes.shape[0]):
        g = gen[lane]
        while lanes[lane, g, T_DEATH] <= t:
            g += 1
        gen[lane] = g
        if lanes[lane, g, T_BIRTH] > t:
            acting[A_PRESENT, lane] = 0.0
            next_t = min(next_t, lanes[lane, g, T_BIRTH])
            continue
        present = True
        acting[A_PRESENT, lane] = 1.0
        acting[A_INV_ZI, lane] = lanes[lane, g, INV_ZI]
        acting[A_ZI, lane] = lanes[lane, g, ZI]
        acting[A_WSTAR, lane] = lanes[lane, g, WSTAR]
        next_t = min(next_t, lanes[lane, g, T_DEATH])
    return next_t, present


@kernel(inline=True)
def life_all(lanes: NDArray, gen: NDArray, t: float, acting: NDArray) -> None:
    """``lifecycle.point_life`` and the drifted centre of every present lane at ``t`` (``A_LIFE``,
    ``A_X``, ``A_Y``): an RK4 step's stages at one instant share them."""
    for lane in range(lanes.shape[0]):
        if acting[A_PRESENT, lane] == 0.0:
            continue
        g = gen[lane]
        acting[A_LIFE, lane] = point_life(
            t, lanes[lane, g, TMID], lanes[lane, g, HALF_LIFE], lanes[lane, g, D], lanes[lane, g, RATE]
        )
        acting[A_X, lane] = lanes[lane, g, XA] + lanes[lane, g, VX] * t
        acting[A_Y, lane] = lanes[lane, g, YA] + lanes[lane, g, VY] * t
