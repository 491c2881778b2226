"""Synthetic run logs for the figure tests: a glide, a climb circling one thermal, a guard turn, a glide."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from soarlab.seeding import generator
from soarlab.units import G_MPS2

CIRCLE_RADIUS_M = 30.0
V_MPS = 15.0


def synthetic_traj(*, rate_hz: float = 10.0, duration_s: float = 270.0, seed: int = 7) -> pd.DataFrame:
    """Kinematically consistent positions (integrated from V, gamma, chi); the rest is plausible."""
    rng = generator(seed, "noise")
    dt_s = 1.0 / rate_hz
    t_s = np.arange(0.0, duration_s + 0.5 * dt_s, dt_s)
    circling = (t_s >= 30.0) & (t_s < 190.0)
    guard = (t_s >= 215.0) & (t_s < 240.0)
    gamma_rad = np.where(circling, math.asin(1.5 / V_MPS), -0.06)
    horizontal_mps = V_MPS * np.cos(gamma_rad)
    chidot_radps = np.where(circling, horizontal_mps / CIRCLE_RADIUS_M, 0.0) + np.where(guard, 0.12, 0.0)
    chi_rad = 0.4 + np.concatenate(([0.0], np.cumsum(chidot_radps[:-1]) * dt_s))
    north_m = -300.0 + np.concatenate(([0.0], np.cumsum((horizontal_mps * np.cos(chi_rad))[:-1]) * dt_s))
    east_m = -200.0 + np.concatenate(([0.0], np.cumsum((horizontal_mps * np.sin(chi_rad))[:-1]) * dt_s))
    zdot_mps = V_MPS * np.sin(gamma_rad)
    z_m = 300.0 + np.concatenate(([0.0], np.cumsum(zdot_mps[:-1]) * dt_s))
    mu_rad = np.arctan(horizontal_mps * chidot_radps / G_MPS2)
    wind_up_mps = np.where(circling, 2.4, -0.3) + 0.15 * rng.standard_normal(t_s.size)
    energy_rate_mps = zdot_mps + 0.3 * rng.standard_normal(t_s.size)
    energy_height_m = z_m + V_MPS**2 / (2.0 * G_MPS2)
    zeros = np.zeros_like(t_s)
    return pd.DataFrame(
        {
            "t_s": t_s,
            "x_m": north_m,
            "y_m": east_m,
            "z_m": z_m,
            "V_mps": np.full_like(t_s, V_MPS),
            "gamma_rad": gamma_rad,
            "chi_rad": np.angle(np.exp(1j * chi_rad)),
            "alpha_rad": np.full_like(t_s, 0.05),
            "beta_rad": zeros,
            "mu_rad": mu_rad,
            "zdot_mps": zdot_mps,
            "gammadot_radps": zeros,
            "energy_height_m": energy_height_m,
            "energy_rate_mps": energy_rate_mps,
            "airspeed_mps": np.full_like(t_s, V_MPS),
            "wind_north_mps": zeros,
            "wind_east_mps": zeros,
            "wind_up_mps": wind_up_mps,
            "cmd_alpha_rad": np.full_like(t_s, 0.05),
            "cmd_beta_rad": zeros,
            "cmd_mu_rad": mu_rad,
            "guard_active": guard.astype(np.int8),
            "reward_mps": energy_rate_mps + 0.05 * rng.standard_normal(t_s.size),
        }
    )


def circle_centre_m(traj: pd.DataFrame) -> tuple[float, float]:
    """Centre (north, east) of the climbing circle: the mean position over whole turns of it."""
    period_s = 2.0 * math.pi * CIRCLE_RADIUS_M / (V_MPS * math.cos(math.asin(1.5 / V_MPS)))
    t = traj["t_s"].to_numpy()
    turns = (t >= 30.0) & (t < 30.0 + 4.0 * period_s)
    return float(traj["x_m"][turns].mean()), float(traj["y_m"][turns].mean())


def synthetic_thermals(traj: pd.DataFrame) -> pd.DataFrame:
    """Three thermals at 1 Hz: id 3 under the circle (drifting slowly), id 1 far off, id 5 born late."""
    centre_n, centre_e = circle_centre_m(traj)
    t_traj = traj["t_s"].to_numpy()
    z_traj = traj["z_m"].to_numpy()
    rows = []
    specs = {
        3: (centre_n - 10.0, centre_e - 5.0, 0.06, 0.03, 0.0, 220.0),
        1: (250.0, 300.0, -0.6, 0.4, 0.0, 270.0),
        5: (-300.0, 150.0, 0.5, -0.8, 120.0, 270.0),
    }
    for thermal_id, (n0, e0, vn, ve, born_s, dies_s) in specs.items():
        for t in np.arange(born_s, dies_s + 0.5, 1.0):
            phase = (t - born_s) / (dies_s - born_s)
            c = float(np.clip(1.5 * math.sin(math.pi * phase), 0.0, 1.0))
            h = float(np.interp(t, t_traj, z_traj)) / 1401.0
            r2 = max(10.0, 0.102 * h ** (1.0 / 3.0) * (1.0 - 0.25 * h) * 1401.0)
            rows.append((t, thermal_id, n0 + vn * (t - born_s), e0 + ve * (t - born_s), 2.56, 1401.0, c, r2))
    return pd.DataFrame(rows, columns=["t_s", "thermal_id", "x_m", "y_m", "w_star_mps", "zi_m", "c", "r2_m"])


def synthetic_theta(n: int = 15, duration_s: float = 120.0) -> pd.DataFrame:
    """theta_i(t) = a_i (1 - exp(-t / 12 s)) with a_i spread over [-2, 2]."""
    t_s = np.arange(0.0, duration_s + 0.5, 1.0)
    amplitudes = np.linspace(-2.0, 2.0, n)
    data = {"t_s": t_s}
    for i, a in enumerate(amplitudes):
        data[f"theta_{i}"] = a * (1.0 - np.exp(-t_s / 12.0))
    return pd.DataFrame(data)


@pytest.fixture(scope="module")
def traj() -> pd.DataFrame:
    return synthetic_traj()


@pytest.fixture(scope="module")
def thermals(traj: pd.DataFrame) -> pd.DataFrame:
    return synthetic_thermals(traj)


@pytest.fixture(scope="module")
def theta_log() -> pd.DataFrame:
    return synthetic_theta()
