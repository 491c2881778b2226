"""Where a logged flight was: which thermal held the glider, sample by sample (for figures and studies).

Reads the trajectory and thermal logs ``soarlab.sim`` writes; nothing here flies or draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np
import pandas as pd

from soarlab.errors import ParameterError

THERMAL_COLUMNS: Final = ("t_s", "thermal_id", "x_m", "y_m", "c", "r2_m")
"""The thermal-log columns the analysis reads."""


def dominant_thermal(traj: pd.DataFrame, thermals: pd.DataFrame | None) -> int | None:
    """The id of the thermal inside whose outer radius ``r2`` the glider spends the most samples.

    A sample counts for a thermal when the glider's horizontal distance to its centre is at most its
    ``r2`` and its life-cycle coefficient ``c`` is positive, with the thermal's centre, ``r2`` and ``c``
    interpolated linearly to the sample time within the thermal's logged life. ``None`` when no
    thermal ever holds the glider. Ties go to the lowest id.
    """
    if thermals is None or thermals.empty:
        return None
    require_columns(traj, "traj", ("t_s", "x_m", "y_m"))
    require_columns(thermals, "thermals", THERMAL_COLUMNS)
    times(traj, "traj")
    best_id, best_count = None, 0
    for thermal_id, rows in thermal_groups(thermals):
        count = int(np.count_nonzero(inside_samples(traj, rows)))
        if count > best_count:
            best_id, best_count = thermal_id, count
    return best_id


MIN_ROWS: Final = 2
"""The fewest rows a time series is analysed or drawn from: rates and steps need two instants."""


def require_columns(frame: pd.DataFrame, name: str, columns: Sequence[str]) -> None:
    if not isinstance(frame, pd.DataFrame):
        raise ParameterError(f"{name}: expected a pandas DataFrame, got {type(frame).__name__}")
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ParameterError(f"{name}: missing column(s) {missing}; it has {list(frame.columns)}")


def times(frame: pd.DataFrame, name: str) -> np.ndarray:
    """The ``t_s`` column, checked: at least two rows, finite, strictly increasing."""
    require_columns(frame, name, ("t_s",))
    t_s = frame["t_s"].to_numpy(dtype=float)
    if t_s.size < MIN_ROWS:
        raise ParameterError(f"{name}: expected at least {MIN_ROWS} rows, got {t_s.size}")
    if not np.all(np.isfinite(t_s)):
        raise ParameterError(f"{name}.t_s: expected finite times, got {t_s[~np.isfinite(t_s)][:3]}")
    steps = np.diff(t_s)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0])
        raise ParameterError(
            f"{name}.t_s: expected strictly increasing times, got {t_s[i]!r} then {t_s[i + 1]!r} "
            f"at row {i + 1}"
        )
    return t_s


def inside_samples(traj: pd.DataFrame, rows: pd.DataFrame) -> np.ndarray:
    """Per trajectory sample: is the glider within r2 of this thermal (rows sorted by time) while c > 0?
    Thermal values are interpolated linearly in time, within the thermal's logged life only."""
    t_s = traj["t_s"].to_numpy(dtype=float)
    tt = rows["t_s"].to_numpy(dtype=float)
    alive = (t_s >= tt[0]) & (t_s <= tt[-1])
    inside = np.zeros(t_s.size, dtype=bool)
    if alive.any():
        ts = t_s[alive]
        cx = np.interp(ts, tt, rows["x_m"].to_numpy(dtype=float))
        cy = np.interp(ts, tt, rows["y_m"].to_numpy(dtype=float))
        r2 = np.interp(ts, tt, rows["r2_m"].to_numpy(dtype=float))
        c = np.interp(ts, tt, rows["c"].to_numpy(dtype=float))
        x_m = traj["x_m"].to_numpy(dtype=float)[alive]
        y_m = traj["y_m"].to_numpy(dtype=float)[alive]
        inside[alive] = (np.hypot(x_m - cx, y_m - cy) <= r2) & (c > 0.0)
    return inside


def thermal_groups(thermals: pd.DataFrame):
    """(id, rows sorted by time) for every thermal, in id order."""
    for thermal_id, rows in thermals.groupby("thermal_id", sort=True):
        yield int(thermal_id), rows.sort_values("t_s", kind="stable")
