"""Aircraft backends found by name (never by a dotted import path in YAML).

A backend factory takes the airframe name, the wind field and backend-specific options, and returns an
object implementing ``soarlab.aircraft.base.Aircraft``. Factories import their module lazily so that
choosing ``pointmass`` never imports JSBSim.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

from soarlab.aircraft.base import Aircraft, WindField, missing_members
from soarlab.errors import ParameterError

# name -> ("module:function", default airframe). The function has the signature
# factory(airframe: str, wind: WindField, options: Mapping[str, Any]) -> Aircraft.
BACKENDS: dict[str, tuple[str, str]] = {
    "pointmass": ("soarlab.aircraft.point_mass:build", "beeler_glider"),
    "jsbsim": ("soarlab.aircraft.jsbsim.glider:build", "beeler_glider"),
}


def backend_names() -> list[str]:
    return sorted(BACKENDS)


def default_airframe(backend: str) -> str:
    return _entry(backend)[1]


def build_aircraft(
    backend: str,
    wind: WindField,
    airframe: str | None = None,
    options: Mapping[str, Any] | None = None,
) -> Aircraft:
    """Build the named backend flying ``airframe`` (its default when None) in ``wind``."""
    target, default = _entry(backend)
    module_name, function_name = target.split(":")
    factory: Callable[..., Aircraft] = getattr(importlib.import_module(module_name), function_name)
    aircraft = factory(airframe or default, wind, dict(options or {}))
    missing = missing_members(aircraft, Aircraft)
    if missing:
        raise ParameterError(
            f"backend {backend!r}: {type(aircraft).__name__} lacks {', '.join(missing)} of the Aircraft "
            "interface (soarlab.aircraft.base)"
        )
    return aircraft


def _entry(backend: str) -> tuple[str, str]:
    try:
        return BACKENDS[backend]
    except KeyError:
        raise ParameterError(
            f"backend: unknown backend {backend!r}; expected one of {backend_names()}"
        ) from None
