"""Thermal models by name: what a scenario's ``atmosphere.model`` selects.

A model is one module with its blend as a kernel over thermal lanes (``soarlab.atmosphere.lanes``) and
its options, plus one entry here: its record in ``THERMAL_MODELS`` and its branch in ``vertical_lanes``,
the compiled dispatch that the readable field and the compiled engine both call. Everything else, the
thermals' drift, life cycle, respawn, noise and ambient wind, is the field's and is shared.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from soarlab.atmosphere import allen, bell
from soarlab.errors import ParameterError
from soarlab.numerics import kernel

MODEL_OPTIONS: Final = 4
"""Floats a model's options take in the field's option array (``ThermalModel.option_values``)."""


@dataclass(frozen=True)
class AllenOptions:
    """Allen's profile has no options of its own: the thermals' w* and zi say everything."""

    def values(self) -> tuple[float, ...]:
        return ()


@dataclass(frozen=True)
class ThermalModel:
    """One thermal model: its name in YAML, its code in ``vertical_lanes``, its options' type, and how
    the field reports a thermal's outer radius at a height (``r2_m`` of the thermal log) and the sink
    between thermals. ``mass_balance`` models take their sink from the arena's uncovered area, which the
    thermals must leave positive (``ThermalField`` checks it)."""

    name: str
    code: int
    options: type
    summary: str
    outer_radius_m: Callable[[NDArray[np.float64], float, Any], NDArray[np.float64]]
    environment_sink_mps: Callable[..., NDArray[np.float64]]
    mass_balance: bool

    def build_options(self, values: dict[str, Any]) -> Any:
        """The model's options from a mapping, with a clear error for an unknown key."""
        known = [f.name for f in dataclasses.fields(self.options)]
        for key in values:
            if key not in known:
                expected = ", ".join(known) if known else "none"
                raise ParameterError(
                    f"{key}: not an option of thermal model {self.name!r} (expected: {expected})"
                )
        return self.options(**values)

    def option_values(self, options: Any) -> NDArray[np.float64]:
        out = np.zeros(MODEL_OPTIONS)
        values = options.values()
        out[: len(values)] = values
        return out


def _allen_radius(zi: NDArray, z_m: float, options: Any) -> NDArray[np.float64]:
    """Eq. 12 with its floor, 0 above the ceiling."""
    h = max(z_m, 0.0) / zi
    r2bar = np.array(
        [allen.height_terms(hk, 1.0, zk)[1] for hk, zk in zip(h.tolist(), zi.tolist(), strict=True)]
    )
    return np.maximum(allen.R2_FLOOR_M, r2bar) * (h <= allen.CEILING_H)


def _allen_sink(
    h: NDArray, w_star: NDArray, zi: NDArray, life: NDArray, area_m2: float, options: Any
) -> NDArray:
    """Eq. 21 at the height ratios ``h`` (rows) of the thermals (columns)."""
    out = np.empty(h.shape[0])
    allen.sink_at_heights(h, w_star, zi, life, area_m2, out)
    return out


def _bell_radius(zi: NDArray, z_m: float, options: Any) -> NDArray[np.float64]:
    """R below the thermal's top, 0 above it."""
    return np.where(z_m <= zi, options.radius_m, 0.0)


def _bell_sink(
    h: NDArray, w_star: NDArray, zi: NDArray, life: NDArray, area_m2: float, options: Any
) -> NDArray:
    """The uniform sink ``-S`` at heights a present thermal reaches (``0 < h <= 1``), 0 above."""
    reached = np.any((h > 0.0) & (h <= 1.0), axis=1)
    return np.where(reached, -options.sink_mps, 0.0)


ALLEN, BELL = 0, 1
THERMAL_MODELS: Final[dict[str, ThermalModel]] = {
    "allen": ThermalModel(
        "allen",
        ALLEN,
        AllenOptions,
        "Allen (2006) updraft and environment sink",
        _allen_radius,
        _allen_sink,
        True,
    ),
    "bell": ThermalModel(
        "bell",
        BELL,
        bell.BellOptions,
        "Gaussian bell W exp(-(r/R)^2), uniform sink",
        _bell_radius,
        _bell_sink,
        False,
    ),
}


def thermal_model(name: str) -> ThermalModel:
    """The registered model called ``name``."""
    model = THERMAL_MODELS.get(name)
    if model is None:
        raise ParameterError(
            f"model: unknown thermal model {name!r}; expected one of {sorted(THERMAL_MODELS)}"
        )
    return model


@kernel(inline=True)
def vertical_lanes(
    code: int, acting: NDArray, n: int, x: float, y: float, z: float, area_m2: float, options: NDArray
) -> float:
    """The vertical wind of thermal model ``code`` at a point, over the ``n`` lanes of ``acting``."""
    if code == BELL:
        return bell.lanes_vertical(acting, n, x, y, z, options)
    if code == ALLEN:
        return allen.lanes_vertical(acting, n, x, y, z, area_m2)
    return math.nan
