"""The Gaussian bell thermal of ArduSoar-style work: ``w = W exp(-(r/R)^2)``, with drift and an optional
uniform sink.

ArduPilot's soaring controller (Tabor, Guilliard and Kolobov 2018) models a thermal this way, with
strength ``W`` at the core and radius ``R`` where the updraft has fallen to ``W / e``. Here each thermal
is a lane of ``soarlab.atmosphere.lanes`` like an Allen thermal, with the same drift, life cycle and
respawn (MODELS.md §2), and the lane's columns read as:

- ``w_star``: ``W``, the core updraft at full life (m/s); the life coefficient ``c`` scales it;
- ``zi``: the top of the thermal; it acts at heights ``0 < z <= zi`` and not above.

The field's options give the radius ``R`` of every thermal and a sink ``S >= 0`` that the air between
thermals sinks at, at heights that a present thermal reaches (as with Allen's environment sink, there
is none without a thermal, nor above the thermals' tops):

    w = -S + sum_k c_k W_k exp(-(r_k / R)^2).

Unlike Allen's profile the bell has no ceiling below ``zi``, no downdraft ring and no mass balance:
it is the simpler model an estimator assumes, here as an atmosphere to fly in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numpy.typing import NDArray

from soarlab.atmosphere.lanes import A_INV_ZI, A_LIFE, A_PRESENT, A_WSTAR, A_X, A_Y
from soarlab.errors import check_range
from soarlab.numerics import distance_m, kernel

RADIUS_OPTION, SINK_OPTION = 0, 1
"""Where ``BellOptions`` lie in the field's model options (``registry.MODEL_OPTIONS`` floats)."""


@dataclass(frozen=True)
class BellOptions:
    """The bell field's options: every thermal's radius ``R`` and the uniform sink ``S`` between them."""

    radius_m: float = 80.0
    sink_mps: float = 0.0

    def __post_init__(self) -> None:
        # A radius of 1 m to 10 km and a sink up to 20 m/s span every thermal measured, and keep the
        # field finite.
        object.__setattr__(self, "radius_m", check_range("radius_m", self.radius_m, 1.0, 1e4))
        object.__setattr__(self, "sink_mps", check_range("sink_mps", self.sink_mps, 0.0, 20.0))

    def values(self) -> tuple[float, ...]:
        return (self.radius_m, self.sink_mps)


@kernel(inline=True)
def bell_updraft(r: float, w: float, radius: float) -> float:
    """``W exp(-(r/R)^2)``: the updraft at distance ``r`` from the core."""
    q = r / radius
    return w * math.exp(-(q * q))


@kernel(inline=True)
def lanes_vertical(acting: NDArray, n: int, x: float, y: float, z: float, options: NDArray) -> float:
    """``-S + sum_k c_k W_k exp(-(r_k/R)^2)`` over the present lanes of ``acting`` whose thermal reaches
    the height (``0 < z / zi <= 1``); 0 where no present thermal reaches it (above every top)."""
    radius = options[RADIUS_OPTION]
    total = 0.0
    reached = False
    for lane in range(n):
        h = z * acting[A_INV_ZI, lane]
        if acting[A_PRESENT, lane] != 0.0 and 0.0 < h and h <= 1.0:
            reached = True
            c = acting[A_LIFE, lane]
            if c > 0.0:
                r = distance_m(x - acting[A_X, lane], y - acting[A_Y, lane])
                total += c * bell_updraft(r, acting[A_WSTAR, lane], radius)
    return total - options[SINK_OPTION] if reached else 0.0
