"""Checks and broadcasting for the atmosphere's public array functions: each argument converted to a
float array, refused with its name and first bad value when it is not finite (or not positive)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from soarlab.errors import ParameterError


def flat_broadcast(*arrays: ArrayLike) -> tuple[tuple[int, ...], list[NDArray[np.float64]]]:
    """The broadcast shape and each argument broadcast to it, flattened and contiguous."""
    broadcast = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    return broadcast[0].shape, [np.ascontiguousarray(a).ravel() for a in broadcast]


def first_bad(values: NDArray, bad: NDArray) -> float:
    return float(values[bad].flat[0]) if np.ndim(values) else float(values)


def finite_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected finite numbers, got {value!r}") from None
    bad = ~np.isfinite(array)
    if np.any(bad):
        raise ParameterError(f"{name}: expected finite numbers, got {first_bad(array, bad)!r}")
    return array


def positive_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    array = finite_array(name, value)
    bad = array <= 0.0
    if np.any(bad):
        raise ParameterError(f"{name}: must be > 0, got {first_bad(array, bad)!r}")
    return array


def non_negative_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    array = finite_array(name, value)
    bad = array < 0.0
    if np.any(bad):
        raise ParameterError(f"{name}: must be >= 0, got {first_bad(array, bad)!r}")
    return array
