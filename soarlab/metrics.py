"""Summary metrics of one flight, computed from its logged trajectory.

The log is decimated at a uniform rate, so time fractions and means are plain row means. "Circling"
means a bank of at least ``CIRCLING_BANK_DEG``: a glider holding that bank turns through a full circle
in under 2 pi V / (g tan 10 deg) = 55 s at 15 m/s, which no straight-flight policy does.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

CIRCLING_BANK_DEG = 10.0


def _mean(values: np.ndarray) -> float:
    """``float(values.mean())`` of a non-empty array: the same float64 sum (``np.add.reduce``, numpy's
    pairwise summation) divided by the same count, without ``mean``'s Python wrapper, which costs more
    than the sum on a short log."""
    return float(np.add.reduce(values, dtype=np.float64)) / values.size


def _nanmean(values: np.ndarray) -> float:
    """``float(np.nanmean(values))`` of a float array, by numpy's own recipe: the sum of the values with
    each NaN replaced by 0, divided by how many are not NaN; NaN when none is a number."""
    nan = np.isnan(values)
    count = values.size - int(np.count_nonzero(nan))
    return float(np.add.reduce(np.where(nan, 0.0, values))) / count if count else math.nan


def _median_step(steps: np.ndarray) -> float:
    """``float(np.median(steps))`` of a non-empty array of positive time steps, as numpy takes it: one
    partition that places the middle one or two and the last, then the middle step, or ``(a + b) / 2``
    of the two middle ones (numpy's ``mean`` of two); NaN if any step is NaN (a NaN goes last)."""
    half = steps.size // 2
    odd = steps.size % 2 == 1
    part = np.partition(steps, [half, -1] if odd else [half - 1, half, -1])
    if math.isnan(part[-1]):
        return math.nan
    return float(part[half]) if odd else float((part[half - 1] + part[half]) / 2.0)


def summarise(traj: Any, *, circling_bank_deg: float = CIRCLING_BANK_DEG) -> dict[str, float]:
    """Summary metrics of a trajectory DataFrame (columns as written by ``soarlab.sim``)."""
    if len(traj) == 0:
        return {"duration_s": 0.0}
    t = traj["t_s"].to_numpy()
    z = traj["z_m"].to_numpy()
    energy = traj["energy_height_m"].to_numpy()
    mu = np.abs(traj["mu_rad"].to_numpy())
    beta = np.abs(traj["beta_rad"].to_numpy())
    zdot = traj["zdot_mps"].to_numpy()
    circling = mu >= math.radians(circling_bank_deg)
    dt = _median_step(np.diff(t)) if len(t) > 1 else 0.0
    guard = traj["guard_active"].to_numpy() > 0.5 if "guard_active" in traj else np.zeros(len(t), bool)

    def mean_or_nan(values: np.ndarray) -> float:
        return _mean(values) if values.size else math.nan

    summary = {
        "duration_s": float(t[-1] - t[0]),
        "z_start_m": float(z[0]),
        "z_end_m": float(z[-1]),
        "z_max_m": float(z.max()),
        "altitude_change_m": float(z[-1] - z[0]),
        "energy_change_m": float(energy[-1] - energy[0]),
        "mean_sink_mps": float(-(z[-1] - z[0]) / (t[-1] - t[0])) if t[-1] > t[0] else math.nan,
        "time_circling_s": float(circling.sum() * dt),
        "fraction_circling": _mean(circling),
        "mean_abs_mu_deg": math.degrees(_mean(mu)),
        "mean_abs_beta_deg": math.degrees(_mean(beta)),
        "climb_rate_circling_mps": mean_or_nan(zdot[circling]),
        "fraction_in_lift": _mean(traj["wind_up_mps"].to_numpy() > 0.0),
        "fraction_guard": _mean(guard),
    }
    if "reward_mps" in traj:
        rewards = traj["reward_mps"].to_numpy()  # NaN before the first reward (a flight of 0-1 steps)
        summary["mean_reward_mps"] = _nanmean(rewards)
    return summary
