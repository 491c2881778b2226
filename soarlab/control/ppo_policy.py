"""A trained policy (PPO from stable-baselines3) flying in the readable loop, on what ``CueSoaringEnv`` sees.

The cue agent's interface, written once and shared with ``soarlab.gym_env.CueSoaringEnv``:

- ``cue_observation`` is the observation: ``(a_z, dw, climb, bank, bank target)``, each divided by
  ``CUE_OBSERVATION_SCALES`` and clipped to ``+-CUE_OBSERVATION_LIMIT``. ``a_z`` is the change of the
  decision's mean updraft at the centre of gravity from the previous decision's, per second
  (``cues.updraft_acceleration_mps2``; 0 when there is no previous decision), ``dw`` the updraft
  difference between the right and the left wing tip at the decision instant (0 when unknown: at the
  start), ``climb`` the total-energy climb rate over the decision (``decision_climb_mps``).
- ``bank_target_rad`` is the action: action ``a`` of ``Discrete(2 k + 1)`` is the bank target
  ``(a - k) bank_step``; the commanded bank moves towards it at ``bank_rate`` every control period
  (``cue_sarsa.bank_toward``).

``PolicyController`` is the controller on the ``Controller`` seam: at ``reset`` and every
``decision_s`` it builds that observation from the state and the field (the wing tips sampled in the
field the aircraft flies in, as ``cue_sarsa`` does), asks ``policy.predict(obs, deterministic=True)``
(stable-baselines3's ``PolicyPredictor`` call) for the action, and moves the bank command towards the
target at every period; alpha comes from the alpha policy. With the same scenario, seed and actions
its observations are the environment's, to the bit (``tests/control/test_ppo_policy.py``), on the point
mass; on the JSBSim twin the same code reads the twin's state.

While the arena guard flies (the controller paused), the environment's agent still decides on the
guard's flight; this controller does not (it is not called): on hand-back it resumes from the
aircraft's bank with the target it had, its decision clock kept on the flight's time, its next
``a_z`` from the periods it saw. The ``fraction_guard`` metric says how much of a flight that touches.

The registry's ``ppo_policy`` loads a stable-baselines3 PPO model (``model_path``, a ``.zip``) with
torch and stable-baselines3 imported here only, when a model is loaded (the optional ``rl`` extra).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np

from soarlab.aircraft.airframes import beeler_airframe_of
from soarlab.aircraft.base import AircraftState, Command, point_wind
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.base import NoTheta
from soarlab.control.cue_sarsa import bank_toward
from soarlab.control.cues import check_bank_levels, decision_steps, updraft_acceleration_mps2, wing_tips_m
from soarlab.errors import ParameterError, SoarlabError, check_positive, check_range
from soarlab.numerics import kernel
from soarlab.units import RAD_PER_DEG

AZ_SCALE_MPS2: Final = 0.1
DW_SCALE_MPS: Final = 0.04
CLIMB_SCALE_MPS: Final = 1.0
BANK_SCALE_RAD: Final = 45.0 * RAD_PER_DEG
CUE_OBSERVATION_SCALES: Final = (AZ_SCALE_MPS2, DW_SCALE_MPS, CLIMB_SCALE_MPS, BANK_SCALE_RAD, BANK_SCALE_RAD)
"""What each observation component is divided by: a_z (m/s^2), dw (m/s), climb (m/s), bank and bank
target (rad): the cue learner's level widths and bank limit, so that ordinary values are of order 1."""
CUE_OBSERVATION_LIMIT: Final = 100.0
"""Scaled observations are clipped to +-100 (a bound for the Box; far beyond any flight's values)."""
RL_EXTRA_HINT: Final = 'pip install -e ".[rl]"'


@kernel(inline=True)
def _scaled(value: float, scale: float) -> float:
    """``value / scale`` clipped to ``+-CUE_OBSERVATION_LIMIT`` (a NaN stays NaN)."""
    v = value / scale
    if v > CUE_OBSERVATION_LIMIT:
        return CUE_OBSERVATION_LIMIT
    if v < -CUE_OBSERVATION_LIMIT:
        return -CUE_OBSERVATION_LIMIT
    return v


@kernel
def cue_observation(
    mean_up_mps: float,
    previous_mean_up_mps: float,
    interval_s: float,
    dw_mps: float,
    climb_mps: float,
    mu_rad: float,
    target_rad: float,
) -> tuple[float, float, float, float, float]:
    """The cue agent's observation (module docstring): ``previous_mean_up_mps`` NaN gives ``a_z = 0``,
    ``dw_mps`` NaN gives 0."""
    az = 0.0
    if previous_mean_up_mps == previous_mean_up_mps:
        az = updraft_acceleration_mps2(mean_up_mps, previous_mean_up_mps, interval_s)
    dw = dw_mps if dw_mps == dw_mps else 0.0
    return (
        _scaled(az, AZ_SCALE_MPS2),
        _scaled(dw, DW_SCALE_MPS),
        _scaled(climb_mps, CLIMB_SCALE_MPS),
        _scaled(mu_rad, BANK_SCALE_RAD),
        _scaled(target_rad, BANK_SCALE_RAD),
    )


@kernel(inline=True)
def decision_climb_mps(E_before_m: float, E_after_m: float, t_before_s: float, t_after_s: float) -> float:
    """The total-energy climb rate ``(E' - E) / (t' - t)`` over a decision; 0 if no time passed."""
    if t_after_s > t_before_s:
        return (E_after_m - E_before_m) / (t_after_s - t_before_s)
    return 0.0


@kernel(inline=True)
def bank_target_rad(action: int, half_levels: int, bank_step_rad: float) -> float:
    """The bank target of action ``a``: level ``a - half_levels`` of ``bank_step_rad``."""
    return (action - half_levels) * bank_step_rad


class Policy(Protocol):
    """What the controller asks of a trained policy (stable-baselines3's ``PolicyPredictor``)."""

    def predict(self, observation: np.ndarray, *args: Any, **kwargs: Any) -> tuple[Any, Any]: ...


@dataclass(frozen=True, slots=True)
class PolicyConfig:
    """The controller's parameters (the registry's names); the bank grid must be the one trained on
    (the environment's defaults). ``span_m`` (NaN) defaults to the airframe's span."""

    model_path: str = ""
    decision_s: float = 1.0
    bank_step_deg: float = 15.0
    bank_max_deg: float = 45.0
    bank_rate_dps: float = 30.0
    span_m: float = math.nan
    deterministic: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.model_path, str | Path):
            raise ParameterError(f"model_path: expected a file path, got {self.model_path!r}")
        check_positive("decision_s", self.decision_s)
        if check_range("bank_max_deg", self.bank_max_deg, 0.0, 80.0, low_open=True) == 80.0:
            raise ParameterError(f"bank_max_deg: must be below 80 deg, got {self.bank_max_deg!r}")
        check_range("bank_step_deg", self.bank_step_deg, 0.0, self.bank_max_deg, low_open=True)
        check_bank_levels(self.bank_max_deg, self.bank_step_deg)
        check_positive("bank_rate_dps", self.bank_rate_dps)
        if not math.isnan(self.span_m):
            check_positive("span_m", self.span_m)
        if not isinstance(self.deterministic, bool):
            raise ParameterError(f"deterministic: expected true or false, got {self.deterministic!r}")

    @property
    def bank_half_levels(self) -> int:
        return round(self.bank_max_deg / self.bank_step_deg)


class PolicyController(NoTheta):
    """A trained policy on the ``Controller`` seam (module docstring). ``span_m`` is the wing span the
    tips are sampled at; ``field`` the wind field the aircraft flies in."""

    def __init__(
        self,
        policy: Policy,
        config: PolicyConfig,
        *,
        alpha_policy: AlphaPolicy,
        control_dt_s: float,
        span_m: float,
        field: Any,
    ) -> None:
        if not callable(getattr(policy, "predict", None)):
            raise ParameterError(f"policy: expected an object with predict(observation), got {policy!r}")
        if not callable(getattr(field, "wind_at", None)):
            raise ParameterError(f"field: expected a wind field with wind_at(position_m, t_s), got {field!r}")
        dt = check_positive("control_dt_s", control_dt_s)
        self._n = decision_steps(config.decision_s, dt)
        self.config = config
        self._policy = policy
        self._alpha_policy = alpha_policy
        self._dt_s = dt
        self._interval_s = self._n * dt
        self._half = config.bank_half_levels
        self._step_rad = config.bank_step_deg * RAD_PER_DEG
        self._max_step_rad = config.bank_rate_dps * RAD_PER_DEG * dt
        self._span_m = check_positive("span_m", span_m)
        self._tip_wind = point_wind(field)
        self._mu_cmd = 0.0
        self._target_rad = 0.0
        self._resync = False
        self._count = 0
        self._sum_up = 0.0
        self._mean_prev = math.nan
        self._E_prev_m = 0.0
        self._t_prev_s = 0.0
        self._action = -1
        self._alpha_cmd = math.nan
        self.observations: list[np.ndarray] = []
        """Every observation the policy was given, in order (for analysis and the equality test)."""

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def reset(self, state: AircraftState) -> Command:
        self.observations = []
        self._target_rad = 0.0
        self._start(state)
        self._decide(state, math.nan, math.nan, 0.0)
        return self._command(state)

    def act(self, state: AircraftState) -> Command:
        if self._resync:
            self._start(state)
        self._count += 1
        self._sum_up += state.wind_up_mps
        self._mu_cmd = bank_toward(self._mu_cmd, self._target_rad, self._max_step_rad)
        if round(state.t_s / self._dt_s) % self._n == 0:
            mean = self._sum_up / self._count
            climb = decision_climb_mps(self._E_prev_m, state.energy_height_m, self._t_prev_s, state.t_s)
            self._decide(state, mean, self._mean_prev, climb)
            self._mean_prev = mean
            self._count = 0
            self._sum_up = 0.0
        return self._command(state)

    def pause(self) -> None:
        self._resync = True

    def log_fields(self) -> dict[str, float]:
        return {
            "action": float(self._action),
            "bank_target_rad": self._target_rad,
            "mu_cmd_rad": self._mu_cmd,
            "beta_cmd_rad": 0.0,
            "alpha_cmd_rad": self._alpha_cmd,
        }

    def _start(self, state: AircraftState) -> None:
        """Resume from the aircraft's bank with fresh interval means (at reset and after the guard)."""
        self._resync = False
        self._mu_cmd = state.mu_rad
        self._count = 0
        self._sum_up = 0.0
        self._mean_prev = math.nan
        self._E_prev_m = state.energy_height_m
        self._t_prev_s = state.t_s

    def _decide(self, state: AircraftState, mean: float, mean_prev: float, climb: float) -> None:
        dw = math.nan if math.isnan(mean) else self._tip_difference(state)
        obs = np.array(
            cue_observation(mean, mean_prev, self._interval_s, dw, climb, state.mu_rad, self._target_rad)
        )
        self.observations.append(obs)
        action, _ = self._policy.predict(obs, deterministic=self.config.deterministic)
        action = int(np.asarray(action).reshape(-1)[0])
        if not 0 <= action <= 2 * self._half:
            raise SoarlabError(f"ppo_policy: the policy chose action {action}, outside [0, {2 * self._half}]")
        self._action = action
        self._target_rad = bank_target_rad(action, self._half, self._step_rad)
        self._E_prev_m = state.energy_height_m
        self._t_prev_s = state.t_s

    def _tip_difference(self, state: AircraftState) -> float:
        xr, yr, zr, xl, yl, zl = wing_tips_m(
            state.x_m, state.y_m, state.z_m, state.chi_rad, state.gamma_rad, state.beta_rad, state.mu_rad,
            self._span_m,
        )  # fmt: skip
        return self._tip_wind(xr, yr, zr, state.t_s)[2] - self._tip_wind(xl, yl, zl, state.t_s)[2]

    def _command(self, state: AircraftState) -> Command:
        self._alpha_cmd = self._alpha_policy.alpha_rad(state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=self._mu_cmd)


def load_ppo(model_path: str | Path, n_actions: int) -> Policy:
    """A stable-baselines3 PPO model from ``model_path`` on the CPU, checked against the cue agent's
    spaces (5 observations, ``n_actions`` actions)."""
    path = Path(model_path)
    if not str(model_path):
        raise ParameterError("model_path: required (a stable-baselines3 PPO .zip)")
    if not path.is_file():
        raise ParameterError(f"model_path: no such file {str(path)!r}")
    try:
        from stable_baselines3 import PPO
    except ImportError:
        raise SoarlabError(
            f"ppo_policy needs stable-baselines3 and torch (the optional rl extra): {RL_EXTRA_HINT}"
        ) from None
    try:
        model = PPO.load(str(path), device="cpu")
    except Exception as error:  # a file that is not a model: reported, not a traceback
        raise ParameterError(f"model_path: cannot load {str(path)!r} as a PPO model ({error})") from None
    shape = getattr(model.observation_space, "shape", None)
    n = getattr(model.action_space, "n", None)
    if shape != (5,) or n != n_actions:
        raise ParameterError(
            f"model_path: {str(path)!r} was trained on observations {shape} and {n} actions; the cue "
            f"agent has (5,) and {n_actions}"
        )
    return model


def build(params: dict[str, Any], *, alpha_policy, control_dt_s, airframe, field) -> PolicyController:
    """The registry's ``ppo_policy``: ``PolicyConfig(**params)``, the model loaded from ``model_path``,
    the span from the airframe (a JSBSim twin's Beeler airframe) unless given."""
    config = PolicyConfig(**params)
    if field is None:
        raise ParameterError("ppo_policy: needs the wind field for the wing-tip cue (sim.build passes it)")
    span = config.span_m
    if math.isnan(span):
        span = getattr(beeler_airframe_of(airframe), "span_m", None)
        if span is None:
            raise ParameterError("span_m: required for an airframe without a span")
    policy = load_ppo(config.model_path, 2 * config.bank_half_levels + 1)
    return PolicyController(
        policy, config, alpha_policy=alpha_policy, control_dt_s=control_dt_s, span_m=float(span), field=field
    )
