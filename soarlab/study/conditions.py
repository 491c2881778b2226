"""The three conditions a learner variant is judged in, and the metrics each criterion reads.

A condition is a scenario file (``scenarios/learner_*.yaml``) plus the baseline controller it is
compared with, flown from the same starts (the same roll-out seeds, so the same initial states,
noise and thermals). The metrics are read off the decimated trajectory of one roll-out:

- ``altitude_change_m``, ``mean_sink_mps``, ``mean_abs_mu_deg``: over the whole flight;
- ``mean_abs_mu_in_lift_deg``: over the rows where the vertical wind exceeds ``LIFT_MPS``;
- ``mean_abs_mu_after_death_deg``: over the ``DEATH_WINDOW_S`` after the death of the scenario's
  scripted thermal (``t_birth + t_off + t_life``, MODELS.md §2), NaN if it does not die in flight;
- ``fraction_guard``: the share of rows flown by the arena guard, not the learner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from soarlab.errors import ParameterError
from soarlab.scenario.schema import Scenario

LIFT_MPS: Final = 0.3
"""Vertical wind counted as lift: three standard deviations of the scenarios' 0.1 m/s noise."""
DEATH_WINDOW_S: Final = 60.0
SCENARIO_DIR: Final = Path(__file__).resolve().parents[2] / "scenarios"


@dataclass(frozen=True)
class Condition:
    """A named condition: its scenario file and the baseline controller it is compared with."""

    name: str
    scenario_file: str
    baseline: str


CONDITIONS: Final = {
    c.name: c
    for c in (
        Condition("still_air", "learner_still_air.yaml", "straight"),
        Condition("young_thermal", "learner_young_thermal.yaml", "climb_rule"),
        Condition("thermal_death", "learner_thermal_death.yaml", "climb_rule"),
    )
}


def condition(name: str) -> Condition:
    try:
        return CONDITIONS[name]
    except KeyError:
        raise ParameterError(f"condition: expected one of {sorted(CONDITIONS)}, got {name!r}") from None


def death_time_s(scenario: Scenario) -> float:
    """When the last scripted thermal dies (MODELS.md §2), or NaN if none dies within the flight."""
    deaths = [th.t_birth_s + th.t_off_s + th.t_life_s for th in scenario.atmosphere.thermals.scripted]
    if not deaths or max(deaths) >= scenario.duration_s:
        return math.nan
    return float(max(deaths))


def condition_metrics(traj: Any, *, t_death_s: float = math.nan) -> dict[str, float]:
    """The criteria's metrics of one trajectory DataFrame (columns as ``soarlab.sim`` logs them)."""
    t = traj["t_s"].to_numpy()
    z = traj["z_m"].to_numpy()
    mu_deg = np.degrees(np.abs(traj["mu_rad"].to_numpy()))
    lift = traj["wind_up_mps"].to_numpy() > LIFT_MPS
    guard = traj["guard_active"].to_numpy() > 0.5 if "guard_active" in traj else np.zeros(len(t), bool)
    after = (t >= t_death_s) & (t <= t_death_s + DEATH_WINDOW_S) if math.isfinite(t_death_s) else None
    duration = float(t[-1] - t[0])

    def mean(values: np.ndarray) -> float:
        return float(values.mean()) if values.size else math.nan

    return {
        "t_end_s": float(t[-1]),
        "altitude_change_m": float(z[-1] - z[0]),
        "mean_sink_mps": float(-(z[-1] - z[0]) / duration) if duration > 0 else math.nan,
        "mean_abs_mu_deg": mean(mu_deg),
        "mean_abs_mu_in_lift_deg": mean(mu_deg[lift]),
        "fraction_in_lift": mean(lift.astype(float)),
        "mean_abs_mu_after_death_deg": math.nan if after is None else mean(mu_deg[after]),
        "fraction_guard": mean(guard.astype(float)),
    }
