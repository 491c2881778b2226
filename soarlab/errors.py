"""The exception hierarchy: every input error names what was wrong, the value and what was expected."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class SoarlabError(Exception):
    """Base class of every error soarlab raises on purpose."""


class ParameterError(SoarlabError, ValueError):
    """A parameter given in code or configuration is out of its valid range."""


class ScenarioError(SoarlabError):
    """A scenario file is unreadable or fails validation."""


class BackendError(SoarlabError):
    """An aircraft backend cannot be built or run (missing model file, JSBSim failure, ...)."""


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise naming ``name`` if it is not a finite number (a boolean is
    not one, though Python would read True as 1.0)."""
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected a finite number, got {value!r} (a boolean)")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a finite number, got {value!r}") from None
    if not math.isfinite(number):
        raise ParameterError(f"{name}: expected a finite number, got {value!r}")
    return number


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise naming ``name`` unless it is finite and > 0."""
    number = check_finite(name, value)
    if number <= 0.0:
        raise ParameterError(f"{name}: must be > 0, got {value!r}")
    return number


def check_non_negative(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise naming ``name`` unless it is finite and >= 0."""
    number = check_finite(name, value)
    if number < 0.0:
        raise ParameterError(f"{name}: must be >= 0, got {value!r}")
    return number


def check_range(name: str, value: Any, low: float, high: float, *, low_open: bool = False) -> float:
    """Return ``value`` as a float, or raise unless it lies in [low, high] (or (low, high])."""
    number = check_finite(name, value)
    below = number <= low if low_open else number < low
    if below or number > high:
        bracket = "(" if low_open else "["
        raise ParameterError(f"{name}: must be in {bracket}{low}, {high}], got {value!r}")
    return number
