"""``soarlab.metrics.summarise`` written with numpy's own ``mean``, ``nanmean`` and ``median``: the oracle
the summary's cheaper reductions are tested against, bit for bit (``tests/test_metrics.py``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from soarlab.metrics import CIRCLING_BANK_DEG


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
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    guard = traj["guard_active"].to_numpy() > 0.5 if "guard_active" in traj else np.zeros(len(t), bool)

    def mean_or_nan(values: np.ndarray) -> float:
        return float(values.mean()) if values.size else math.nan

    summary = {
        "duration_s": float(t[-1] - t[0]),
        "z_start_m": float(z[0]),
        "z_end_m": float(z[-1]),
        "z_max_m": float(z.max()),
        "altitude_change_m": float(z[-1] - z[0]),
        "energy_change_m": float(energy[-1] - energy[0]),
        "mean_sink_mps": float(-(z[-1] - z[0]) / (t[-1] - t[0])) if t[-1] > t[0] else math.nan,
        "time_circling_s": float(circling.sum() * dt),
        "fraction_circling": float(circling.mean()),
        "mean_abs_mu_deg": math.degrees(float(mu.mean())),
        "mean_abs_beta_deg": math.degrees(float(beta.mean())),
        "climb_rate_circling_mps": mean_or_nan(zdot[circling]),
        "fraction_in_lift": float((traj["wind_up_mps"].to_numpy() > 0.0).mean()),
        "fraction_guard": float(guard.mean()),
    }
    if "reward_mps" in traj:
        rewards = traj["reward_mps"].to_numpy()  # NaN before the first reward (a flight of 0-1 steps)
        summary["mean_reward_mps"] = math.nan if np.isnan(rewards).all() else float(np.nanmean(rewards))
    return summary
