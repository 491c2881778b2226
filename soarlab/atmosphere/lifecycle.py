"""The paper's thermal life cycle: the coefficient ``c_xi(t)`` that multiplies a thermal (MODELS.md §2).

A thermal born at ``t0`` waits ``t_off`` (latency, ``c = 0``), then lives ``t_life``: it grows, holds
``c = 1`` (maturity) and fades off, with shape ``xi`` in (0, 1]. With
``tau = t - t0 - t_off - t_life/2``, ``T' = (1 + xi) / t_life`` and ``D = (1 - xi) / (2 T')``:

    c = 1                                        if |tau| <= D
    c = (1 + cos(pi T' (|tau| - D) / xi)) / 2    if D < |tau| <= t_life / 2
    c = 0                                        otherwise

At ``|tau| = t_life/2`` the cosine's argument is ``pi T' (t_life/2 - D) / xi = pi``, so ``c`` is
continuous at birth and death; ``xi = 1`` is a raised cosine over the whole life, ``xi -> 0`` a top hat.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from soarlab.atmosphere.arrays import (
    finite_array,
    first_bad,
    flat_broadcast,
    non_negative_array,
    positive_array,
)
from soarlab.errors import ParameterError
from soarlab.numerics import kernel


def life_coefficient(
    t_s: ArrayLike, t_birth_s: ArrayLike, t_off_s: ArrayLike, t_life_s: ArrayLike, xi: ArrayLike
) -> NDArray[np.float64]:
    """``c_xi(t)`` of MODELS.md §2 (formula in the module docstring); all arguments broadcast."""
    xi_array = finite_array("xi", xi)
    bad = (xi_array <= 0.0) | (xi_array > 1.0)
    if np.any(bad):
        raise ParameterError(f"xi: must be in (0, 1], got {first_bad(xi_array, bad)!r}")
    t_life = positive_array("t_life_s", t_life_s)
    t_mid = finite_array("t_birth_s", t_birth_s) + non_negative_array("t_off_s", t_off_s) + 0.5 * t_life
    t_life, xi_array = np.broadcast_arrays(t_life, xi_array)
    constants = np.empty((3, t_life.size))
    life_constants_many(np.ravel(t_life).astype(float), np.ravel(xi_array).astype(float), constants)
    constants = tuple(row.reshape(t_life.shape) for row in constants)
    shape, (t, t_mid, half_life, d, rate) = flat_broadcast(finite_array("t_s", t_s), t_mid, *constants)
    out = np.empty(t.size)
    life_many(t, t_mid, half_life, d, rate, out)
    return out.reshape(shape)


@kernel(inline=True)
def life_constants(t_life_s: float, xi: float) -> tuple[float, float, float]:
    """``(t_life/2, D, pi T'/xi)``: what :func:`point_life` needs besides the mid-life time (unchecked)."""
    t_prime = (1.0 + xi) / t_life_s
    return 0.5 * t_life_s, (1.0 - xi) / (2.0 * t_prime), math.pi * t_prime / xi


@kernel
def life_constants_many(t_life_s: NDArray, xi: NDArray, out: NDArray) -> None:
    """``life_constants`` element by element over equally long flat arrays, into the rows of ``out``."""
    for i in range(t_life_s.shape[0]):
        out[0, i], out[1, i], out[2, i] = life_constants(t_life_s[i], xi[i])


@kernel(inline=True)
def point_life(t: float, t_mid: float, half_life: float, d: float, rate: float) -> float:
    """``c`` of one thermal at ``t``, from its mid-life time and :func:`life_constants`: 0 outside its
    life, 1 through maturity (``|tau| <= D``: no cosine needed), the cosine fade between."""
    a = abs(t - t_mid)
    if a > half_life:
        return 0.0
    phase = a - d
    return 0.5 + 0.5 * math.cos(rate * phase) if phase > 0.0 else 1.0


@kernel
def life_many(
    t: NDArray, t_mid: NDArray, half_life: NDArray, d: NDArray, rate: NDArray, out: NDArray
) -> None:
    """``point_life`` element by element over equally long flat arrays, into ``out``."""
    for i in range(t.shape[0]):
        out[i] = point_life(t[i], t_mid[i], half_life[i], d[i], rate[i])
