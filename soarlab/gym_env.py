"""A Gymnasium environment over soarlab's flight loop (``sim.fly_period``), the agent in the learner's seat.

Construction. ``SoaringEnv(scenario)`` flies exactly what ``soarlab run`` builds from the scenario
(``soarlab.sim.build``): the same thermal field, backend, airframe, initial state and arena guard, with
the agent in the seat of the scenario's controller. Of that controller the environment keeps two things:
its alpha policy (alpha is not an action, MODELS.md §4) and, when it is ``qlearning``, its
``QLearningConfig`` (increments, limits, observation scales, reward scale and baseline), so the agent and
the Q-learner agree. For any other controller type the paper's defaults (``QLearningConfig()``) are used.

Actions, ``Discrete(9)`` (MODELS.md §4, paper section 5). Action ``a = 3 i + j`` adds
``(STEPS[i] dmu, STEPS[j] dbeta)`` with ``STEPS = (-1, 0, +1)`` to the commanded ``(mu, beta)``, each
clipped to ``+-mu_max``, ``+-beta_max``; the ordering is ``soarlab.control.q_learning.ACTION_STEPS``. The
increment is applied once per ``step``, at the first control period of the decision, and the commanded
pair is then held for the rest of the ``decision_steps`` periods (with ``decision_steps = 1`` this is the
Q-learner's loop; a larger value lowers the commanded rate of bank to ``dmu`` per decision). As for the
Q-learner, the commanded pair starts from the state's measured ``(mu, beta)`` (clipped) at the first
step and again whenever the pilot takes back control from the arena guard.

Observation, ``Box(-1, 1, (4,), float64)``: ``(n(zdot), n(gammadot), n(mu), n(beta))`` of the newest
state, with ``n(x) = 2 / (1 + exp(-x ln(99) / s)) - 1`` (MODELS.md §4; ``+-s`` maps to ``+-0.98``) and the
Q-learner's scales ``s`` (``QLearningConfig.scales()``); ``mu`` and ``beta`` are the state's measured
angles. The open interval (-1, 1) becomes closed only where ``tanh`` rounds to 1 in float64.

Reward: the measured total-energy rate over the decision period, as the Q-learner computes it,
``reward_scale * ((E' - E) / (t' - t) - reward_baseline_mps)`` with ``E = z + V^2 / (2 g)``
(``AircraftState.energy_height_m``) of the states that open and close the period (defaults: scale 1,
baseline 0, so the plain rate in m/s).

Episode end: ``terminated`` on ground contact or any failure status (``info["status"]`` is the
``FlightStatus`` value); ``truncated`` at the step that completes the scenario's
``round(duration_s / control_dt_s)`` control periods (the last step may be shorter). Stepping after
either, or before ``reset``, raises ``EpisodeOverError``.

The arena guard runs every control period as in ``sim.fly``. While it flies, the agent's action is
ignored (``info["action_applied"]`` is False) and ``info["guard_active"]`` is True; a decision in which the
guard flew any period reports ``guard_active``.

Seeding. ``reset(seed=s)`` checks ``s`` with Gymnasium's seeding (a non-negative int) and flies the
scenario with ``seed = s``: thermals, noise and the random initial state are redrawn from it. The first
``reset()`` without a seed flies the scenario's own seed (the ``soarlab run`` flight); later ones draw a
fresh episode seed from ``np_random``, so a sequence of episodes is reproducible from its first seed.
``info["seed"]`` (at reset) is the episode's seed.

Info: ``state`` (the raw ``AircraftState``), ``status``, ``t_s``, ``guard_active``, ``arena_distance_m``;
at reset ``seed``; at each step also ``action``, ``action_applied``, ``cmd_alpha_rad``, ``cmd_beta_rad``,
``cmd_mu_rad`` (the command flown in the last period), ``energy_rate_mps`` (the unscaled rate) and
``control_steps`` (periods flown in the episode).

A second environment, ``CueSoaringEnv`` (``soarlab/CueSoaring-v0``), flies on the compiled engine's
arrays with one-second decisions among bank targets and the wing-span cues in the observation (its class
docstring); ``make_cue_vector_env`` makes a Gymnasium vector environment of it.

Registration: importing this module registers ``soarlab/Soaring-v0`` (``register_envs``, idempotent); its
default ``scenario`` is ``scenarios/thermal_birth.yaml`` of the source checkout (``DEFAULT_SCENARIO``); in
an installation without the checkout, pass ``scenario=`` to ``gymnasium.make``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any, ClassVar, Final

import gymnasium
import numpy as np
from gymnasium import spaces
from numba import njit

from soarlab import sim
from soarlab.aircraft.base import STATUS_BY_CODE, AircraftState, Command, FlightStatus
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.cue_sarsa import bank_toward
from soarlab.control.cues import decision_steps, wing_tips_m
from soarlab.control.features import ObservationScales, clip, squash
from soarlab.control.ppo_policy import (
    CUE_OBSERVATION_LIMIT,
    bank_target_rad,
    cue_observation,
    decision_climb_mps,
)
from soarlab.control.ppo_policy import CUE_OBSERVATION_SCALES as CUE_OBSERVATION_SCALES
from soarlab.control.q_learning import ACTION_STEPS, QLearningConfig, QLearningController
from soarlab.errors import ParameterError, SoarlabError, check_positive
from soarlab.fast import kernels as fk
from soarlab.fast.layout import ERRORS
from soarlab.numerics import distance_m
from soarlab.scenario.load import apply_overrides, load_scenario, scenario_to_dict, validate_mapping
from soarlab.scenario.schema import Scenario
from soarlab.units import RAD_PER_DEG

ENV_ID: Final = "soarlab/Soaring-v0"
ENTRY_POINT: Final = "soarlab.gym_env:SoaringEnv"
DEFAULT_SCENARIO: Final = Path(__file__).resolve().parents[1] / "scenarios" / "thermal_birth.yaml"
N_ACTIONS: Final = len(ACTION_STEPS)
RENDER_MODES: Final = ("ansi",)
_SEED_LIMIT: Final = np.iinfo(np.int64).max
_NAN: Final = math.nan


class EpisodeOverError(SoarlabError, RuntimeError):
    """``step`` was called before ``reset`` or after the episode terminated or was truncated."""


def normalised_observation(state: AircraftState, scales: ObservationScales) -> np.ndarray:
    """``(n(zdot), n(gammadot), n(mu), n(beta))`` of ``state`` (MODELS.md §4); the learner's scales are
    ``QLearningConfig.scales()``."""
    return np.array(
        [
            squash(state.zdot_mps, scales.zdot_mps),
            squash(state.gammadot_radps, scales.gammadot_radps),
            squash(state.mu_rad, scales.mu_rad),
            squash(state.beta_rad, scales.beta_rad),
        ],
        dtype=np.float64,
    )


def measured_energy_rate_mps(before: AircraftState, after: AircraftState) -> float:
    """``(E' - E) / (t' - t)``, the total-energy rate between two states (paper eq. for ``r_t``)."""
    return (after.energy_height_m - before.energy_height_m) / (after.t_s - before.t_s)


def learner_config(flight: sim.Flight) -> QLearningConfig:
    """The scenario's ``QLearningConfig`` when its controller is ``qlearning``; else the paper's defaults."""
    learner = flight.learner
    return learner.config if isinstance(learner, QLearningController) else QLearningConfig()


class _AgentPilot:
    """The agent on the controller seam (``soarlab.control.base``), inside the arena guard.

    ``take(a)`` queues action ``a``; the next ``reset``/``act`` applies its increment once (MODELS.md §4),
    later ones hold the commanded pair. ``pause`` (the guard took over) makes the next ``act`` restart
    the commanded pair from the state, as the Q-learner does.
    """

    def __init__(self, config: QLearningConfig, alpha_policy: AlphaPolicy) -> None:
        self._alpha_policy = alpha_policy
        self._dmu_rad = config.dmu_deg * RAD_PER_DEG
        self._dbeta_rad = config.dbeta_deg * RAD_PER_DEG
        self._mu_max_rad = config.mu_max_deg * RAD_PER_DEG
        self._beta_max_rad = config.beta_max_deg * RAD_PER_DEG
        self._resync = True
        self._pending = -1
        self._applied = False
        self.mu_cmd_rad = 0.0
        self.beta_cmd_rad = 0.0

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def take(self, action: int) -> None:
        self._pending = action
        self._applied = False

    def finish_decision(self) -> bool:
        """Drop an action the guard left unused; return whether it was applied."""
        applied = self._applied
        self._pending = -1
        self._applied = False
        return applied

    def reset(self, state: AircraftState) -> Command:
        self._resync = True
        return self.act(state)

    def act(self, state: AircraftState) -> Command:
        if self._resync:
            self.mu_cmd_rad = clip(state.mu_rad, self._mu_max_rad)
            self.beta_cmd_rad = clip(state.beta_rad, self._beta_max_rad)
            self._resync = False
        if self._pending >= 0:
            sign_mu, sign_beta = ACTION_STEPS[self._pending]
            self.mu_cmd_rad = clip(self.mu_cmd_rad + sign_mu * self._dmu_rad, self._mu_max_rad)
            self.beta_cmd_rad = clip(self.beta_cmd_rad + sign_beta * self._dbeta_rad, self._beta_max_rad)
            self._pending = -1
            self._applied = True
        return Command(
            alpha_rad=self._alpha_policy.alpha_rad(state), beta_rad=self.beta_cmd_rad, mu_rad=self.mu_cmd_rad
        )

    def pause(self) -> None:
        self._resync = True

    def log_fields(self) -> dict[str, float]:
        return {"mu_cmd_rad": self.mu_cmd_rad, "beta_cmd_rad": self.beta_cmd_rad}


class SoaringEnv(gymnasium.Env[np.ndarray, np.int64]):
    """One scenario as a Gymnasium environment (see the module docstring for every convention).

    ``scenario`` is a validated ``Scenario`` or the path of a scenario file; ``overrides`` are
    ``KEY.PATH=VALUE`` strings as for ``soarlab run --set``; ``decision_steps`` control periods
    (each of the scenario's physics substeps) pass per ``step``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": None}

    def __init__(
        self,
        scenario: Scenario | str | Path,
        *,
        overrides: Iterable[str] = (),
        decision_steps: int = 1,
        render_mode: str | None = None,
    ) -> None:
        if isinstance(decision_steps, bool) or not isinstance(decision_steps, int | np.integer):
            raise ParameterError(f"decision_steps: expected a positive integer, got {decision_steps!r}")
        if decision_steps < 1:
            raise ParameterError(f"decision_steps: must be >= 1, got {decision_steps!r}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ParameterError(
                f"render_mode: expected None or one of {list(RENDER_MODES)}, got {render_mode!r}"
            )
        self._base = _resolve_scenario(scenario, overrides)
        timing = self._base.timing
        self.decision_steps = int(decision_steps)
        self.render_mode = render_mode
        self._substeps = timing.physics_substeps
        self._physics_dt_s = timing.control_dt_s / timing.physics_substeps
        self._n_periods = max(1, round(self._base.duration_s / timing.control_dt_s))
        self.metadata = {
            **self.metadata,
            "render_fps": 1.0 / (timing.control_dt_s * self.decision_steps),
        }
        # Building once validates backend, airframe and controller parameters at construction.
        self.config = learner_config(sim.build(self._base))
        self._scales = self.config.scales()
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = spaces.Box(low=-1.0, high=1.0, shape=(4,), dtype=np.float64)
        self._scenario = self._base
        self._flight: sim.Flight | None = None
        self._pilot: _AgentPilot | None = None
        self._state: AircraftState | None = None
        self._periods = 0
        self._fresh = True
        self._over = "call reset() before step()"
        self._guard_active = False
        self._seeded = False

    # -- what the episode flies --------------------------------------------------------------------

    @property
    def base_scenario(self) -> Scenario:
        """The scenario as given (with its own seed and the overrides applied)."""
        return self._base

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (``seed`` replaced by the episode's seed)."""
        return self._scenario

    @property
    def flight(self) -> sim.Flight:
        """The current episode's field, aircraft, guard and initial state (for analysis and tests)."""
        if self._flight is None:
            raise EpisodeOverError("SoaringEnv.flight: no episode yet; call reset() first")
        return self._flight

    @property
    def decision_dt_s(self) -> float:
        return self._base.timing.control_dt_s * self.decision_steps

    # -- the Gymnasium API -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ParameterError(f"options: SoaringEnv.reset takes none, got {options!r}")
        if seed is None and not self._seeded:
            seed = self._base.seed
        super().reset(seed=seed)
        self._seeded = True
        episode_seed = seed if seed is not None else int(self.np_random.integers(_SEED_LIMIT))
        self._scenario = self._base.model_copy(update={"seed": episode_seed})
        flight = sim.build(self._scenario)
        pilot = _AgentPilot(self.config, flight.learner.alpha_policy)
        # The guard built by sim.build keeps its alpha policy and arena; only who flies inside changes.
        flight.controller.inner = pilot
        self._flight, self._pilot = flight, pilot
        self._state = flight.aircraft.reset(flight.initial)
        self._periods = 0
        self._fresh = True
        self._guard_active = False
        self._over = ""
        info = self._info(self._state)
        info["seed"] = episode_seed
        return normalised_observation(self._state, self._scales), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        index = _check_action(action)
        if self._over:
            raise EpisodeOverError(f"SoaringEnv.step: {self._over}")
        flight, pilot, before = self._flight, self._pilot, self._state
        aircraft, guard = flight.aircraft, flight.controller
        substeps, physics_dt = self._substeps, self._physics_dt_s
        pilot.take(index)
        state = before
        command = None
        guarded = False
        for _ in range(min(self.decision_steps, self._n_periods - self._periods)):
            command = guard.reset(state) if self._fresh else guard.act(state)
            self._fresh = False
            guarded = guarded or guard.active
            state = sim.fly_period(aircraft, command, substeps, physics_dt)
            self._periods += 1
            if state.status is not FlightStatus.FLYING:
                break
        applied = pilot.finish_decision()
        self._state = state
        self._guard_active = guarded
        terminated = state.status is not FlightStatus.FLYING
        truncated = not terminated and self._periods >= self._n_periods
        if terminated:
            self._over = (
                f"the episode terminated ({state.status.value} at t = {state.t_s:.6g} s); call reset()"
            )
        elif truncated:
            self._over = (
                f"the episode was truncated at t = {state.t_s:.6g} s (duration reached); call reset()"
            )
        rate = measured_energy_rate_mps(before, state)
        reward = self.config.reward_scale * (rate - self.config.reward_baseline_mps)
        info = self._info(state)
        info.update(
            action=index,
            action_applied=applied,
            cmd_alpha_rad=command.alpha_rad,
            cmd_beta_rad=command.beta_rad,
            cmd_mu_rad=command.mu_rad,
            energy_rate_mps=rate,
            control_steps=self._periods,
        )
        return normalised_observation(state, self._scales), float(reward), terminated, truncated, info

    def render(self) -> str | None:
        if self.render_mode != "ansi" or self._state is None:
            return None
        s = self._state
        flag = " guard" if self._guard_active else ""
        return (
            f"t={s.t_s:.3f} s x={s.x_m:.1f} m y={s.y_m:.1f} m z={s.z_m:.2f} m V={s.V_mps:.2f} m/s "
            f"mu={math.degrees(s.mu_rad):.3f} deg beta={math.degrees(s.beta_rad):.3f} deg "
            f"zdot={s.zdot_mps:.3f} m/s {s.status.value}{flag}"
        )

    def _info(self, state: AircraftState) -> dict[str, Any]:
        guard = self._flight.controller
        return {
            "state": state,
            "status": state.status.value,
            "t_s": state.t_s,
            "guard_active": self._guard_active,
            "arena_distance_m": distance_m(state.x_m - guard.centre_x_m, state.y_m - guard.centre_y_m),
        }


# -- The cue environment: one-second decisions on the compiled engine ----------------------------------

CUE_ENV_ID: Final = "soarlab/CueSoaring-v0"
CUE_ENTRY_POINT: Final = "soarlab.gym_env:CueSoaringEnv"
CUE_DEFAULT_SCENARIO: Final = (
    Path(__file__).resolve().parents[1] / "scenarios" / "env_young_thermal_cues.yaml"
)
REWARDS: Final = ("energy_above_glide", "energy")


@njit(cache=True, error_model="numpy")
def _env_start(params, st, lanes, gen, noise, noise_k0, acting) -> bool:
    """``sim.fly``'s start on the engine's arrays (``kernels._advance``'s first call): the initial state
    entered, the bank command taken from it. False if the start already ended the flight."""
    p, s = params[0], st[0]
    s.started = 1
    s.step = 0
    s.t_s = 0.0
    s.k_valid = 0
    s.x_m, s.y_m, s.z_m = p.init_x_m, p.init_y_m, p.init_z_m
    s.V_mps, s.gamma_rad, s.chi_rad = p.init_V_mps, p.init_gamma_rad, p.init_chi_rad
    s.cmd_alpha_rad, s.cmd_beta_rad, s.cmd_mu_rad = p.init_alpha_rad, p.init_beta_rad, p.init_mu_rad
    if not fk._physics_step(p, s, lanes[0], gen[0], noise[0], noise_k0[0], acting[0], False):
        return False
    s.guard_active = 0
    s.mu_cmd_rad = s.mu_rad
    s.cmd_alpha_rad = fk._alpha(p, s)
    s.cmd_beta_rad = 0.0
    s.cmd_mu_rad = s.mu_cmd_rad
    return s.status == 0 and s.error == 0


@njit(cache=True, error_model="numpy")
def _env_advance(
    params, st, lanes, gen, noise, noise_k0, acting, n: int, target_rad: float, max_step_rad: float
):
    """Up to ``n`` control periods with the bank command moving towards ``target_rad`` at ``max_step_rad``
    a period (``cue_sarsa.bank_toward``) under the arena guard (``kernels._steer``, handing back at the
    re-entry radius, the bank then resumed from the aircraft's); then the wing-tip updraft difference
    (``cues.wing_tips_m`` and ``kernels._wind``). Returns ``(mean updraft over the periods, tip
    difference, periods flown)``."""
    p, s = params[0], st[0]
    la, ge, no, k0, ac = lanes[0], gen[0], noise[0], noise_k0[0], acting[0]
    total = 0.0
    flown = 0
    for _ in range(n):
        for _sub in range(p.substeps):
            fk._physics_step(p, s, la, ge, no, k0, ac, True)
            if s.status != 0 or s.error:
                break
        if s.status != 0 or s.error:
            break
        s.step += 1
        flown += 1
        total += s.wind_up_mps
        r = fk._distance(p, s)
        if p.guard_enabled and s.guard_active and r >= p.enter_radius_m:
            fk._steer(p, s)
        elif p.guard_enabled and not s.guard_active and r > p.arena_radius_m:
            s.guard_active = 1
            s.turn_sign = 0
            s.guard_mu_cmd_rad = s.mu_rad
            fk._steer(p, s)
        else:
            if s.guard_active:
                s.guard_active = 0
                s.mu_cmd_rad = s.mu_rad
            s.mu_cmd_rad = bank_toward(s.mu_cmd_rad, target_rad, max_step_rad)
            s.cmd_alpha_rad = fk._alpha(p, s)
            s.cmd_beta_rad = 0.0
            s.cmd_mu_rad = s.mu_cmd_rad
        if s.step >= p.n_steps:
            break
    dw = _NAN
    if s.status == 0 and not s.error:
        xr, yr, zr, xl, yl, zl = wing_tips_m(
            s.x_m, s.y_m, s.z_m, s.chi_rad, s.gamma_rad, s.beta_rad, s.mu_rad, p.cue_span_m
        )
        dw = (
            fk._wind(p, s, la, ge, no, k0, xr, yr, zr, s.t_s, ac)[2]
            - fk._wind(p, s, la, ge, no, k0, xl, yl, zl, s.t_s, ac)[2]
        )
    return (total / flown if flown else _NAN), dw, flown


class CueSoaringEnv(gymnasium.Env[np.ndarray, np.int64]):
    """A glider that decides once a ``decision_s`` (1 s) on the wing-span cues, on the compiled engine.

    The scenario (default ``scenarios/env_young_thermal_cues.yaml``) supplies the field, the point mass,
    the start, the arena guard and the alpha policy (its controller's; its controller must be one the
    compiled engine flies without noise, e.g. ``cue_sarsa``). The agent replaces that controller.

    - Actions, ``Discrete(2 k + 1)``: a bank target, level ``a - k`` of ``bank_step_deg`` (default 15 deg,
      ``k = bank_max_deg / bank_step_deg``, so 7 targets within +-45 deg); the commanded bank moves
      towards it at ``bank_rate_dps`` (30 deg/s: a 30 deg change within a one-second decision).
    - Observation, five floats, each divided by ``CUE_OBSERVATION_SCALES`` (clipped to +-100):
      ``a_z`` (the change of the decision's mean updraft at the centre of gravity from the previous
      decision's, per second; 0 at the first), ``dw`` (the updraft difference between the right and
      left wing tips at the decision's end), the total-energy climb rate over the decision, the bank
      and the bank target.
      Both are ``soarlab.control.ppo_policy``'s kernels (``bank_target_rad``, ``cue_observation``),
      which its ``PolicyController`` calls too, so a trained policy flies the readable loop on what it
      saw here.
    - Reward, ``reward="energy_above_glide"`` (default): the climb rate ``(E' - E) / T`` plus the
      airframe's best-glide sink (Notter et al.: zero for a straight glide in still air, negative for a
      circle there), or ``"energy"``: the climb rate alone.
    - ``terminated`` on ground contact or a failure status, ``truncated`` when the scenario's duration is
      flown (``duration_s / decision_s`` decisions). ``info``: ``altitude_m``, ``climb_mps`` (the decision's
      energy climb rate), ``t_s``, ``status``, ``guard_active`` (floats, a string, a bool).

    Seeding as ``SoaringEnv``: ``reset(seed=s)`` flies the scenario with seed ``s``; the first
    unseeded reset the scenario's own seed, later ones a seed drawn from ``np_random``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "render_fps": None}

    def __init__(
        self,
        scenario: Scenario | str | Path = CUE_DEFAULT_SCENARIO,
        *,
        overrides: Iterable[str] = (),
        decision_s: float = 1.0,
        reward: str = "energy_above_glide",
        bank_step_deg: float = 15.0,
        bank_max_deg: float = 45.0,
        bank_rate_dps: float = 30.0,
    ) -> None:
        from soarlab import fast

        if reward not in REWARDS:
            raise ParameterError(f"reward: expected one of {list(REWARDS)}, got {reward!r}")
        self._base = _resolve_scenario(scenario, overrides)
        reason = fast.unsupported_reason(self._base)
        if reason is not None:
            raise ParameterError(
                f"scenario: the cue environment runs on the compiled engine, not for {reason}"
            )
        dt = self._base.timing.control_dt_s
        self.decision_steps = decision_steps(decision_s, dt)
        self.decision_dt_s = self.decision_steps * dt
        levels = check_positive("bank_max_deg", bank_max_deg) / check_positive("bank_step_deg", bank_step_deg)
        if abs(levels - round(levels)) > 1e-9 or bank_max_deg >= 80.0:
            raise ParameterError(
                f"bank_max_deg: must be below 80 deg and a whole number of bank_step_deg, "
                f"got {bank_max_deg!r}"
            )
        self._half = round(levels)
        self._step_rad = bank_step_deg * RAD_PER_DEG
        self._max_step_rad = check_positive("bank_rate_dps", bank_rate_dps) * RAD_PER_DEG * dt
        self._reward = reward
        self.action_space = spaces.Discrete(2 * self._half + 1)
        self.observation_space = spaces.Box(
            low=-CUE_OBSERVATION_LIMIT, high=CUE_OBSERVATION_LIMIT, shape=(5,), dtype=np.float64
        )
        self._seeded = False
        self._batch: Any = None
        self._over = "call reset() before step()"
        self._episode(self._base)  # builds once: validates everything at construction
        self._over = "call reset() before step()"

    def _episode(self, scenario: Scenario) -> None:
        from soarlab.fast import engine

        rollout = engine._Rollout(scenario, keep_trajectory=False, keep_thermals=False, out_dir=None)
        self._rollout = rollout
        self._batch = engine._Batch([rollout], self.decision_steps)
        config = rollout.learner.config
        self._sink_mps = -config.reward_baseline_mps if hasattr(config, "reward_baseline_mps") else 0.0
        self._arrays = (self._batch.params, self._batch.st, self._batch.lanes, self._batch.gen,
                        self._batch.noise, self._batch.noise_k0, self._batch.acting)  # fmt: skip

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ParameterError(f"options: CueSoaringEnv.reset takes none, got {options!r}")
        if seed is None and not self._seeded:
            seed = self._base.seed
        super().reset(seed=seed)
        self._seeded = True
        episode_seed = seed if seed is not None else int(self.np_random.integers(_SEED_LIMIT))
        self._episode(self._base.model_copy(update={"seed": episode_seed}))
        self._feed_noise()
        if not _env_start(*self._arrays):
            raise SoarlabError(f"cue environment: the flight ended at its start (seed {episode_seed})")
        s = self._batch.st[0]
        self._mean_prev = math.nan
        self._target_rad = 0.0
        self._over = ""
        obs = self._observation(math.nan, math.nan, math.nan, 0.0, float(s["mu_rad"]))
        info = self._cue_info(0.0)
        info["seed"] = episode_seed
        return obs, info

    def step(self, action: Any):
        if isinstance(action, np.ndarray) and action.ndim == 0:
            action = action.item()
        n = self.action_space.n
        if isinstance(action, bool) or not isinstance(action, int | np.integer) or not 0 <= action < n:
            raise ParameterError(f"action: expected an integer in [0, {n - 1}], got {action!r}")
        if self._over:
            raise EpisodeOverError(f"CueSoaringEnv.step: {self._over}")
        st = self._batch.st
        E_before, t_before = float(st[0]["energy_height_m"]), float(st[0]["t_s"])
        self._target_rad = bank_target_rad(int(action), self._half, self._step_rad)
        self._feed_noise()
        mean_up, dw, _ = _env_advance(
            *self._arrays, self.decision_steps, self._target_rad, self._max_step_rad
        )
        s = st[0]
        if int(s["error"]):
            raise SoarlabError(f"cue environment: {ERRORS[int(s['error'])]}")
        status = STATUS_BY_CODE[int(s["status"])]
        t = float(s["t_s"])
        climb = decision_climb_mps(E_before, float(s["energy_height_m"]), t_before, t)
        obs = self._observation(mean_up, self._mean_prev, dw, climb, float(s["mu_rad"]))
        self._mean_prev = mean_up
        terminated = status is not FlightStatus.FLYING
        truncated = not terminated and int(s["step"]) >= int(self._batch.params[0]["n_steps"])
        if terminated or truncated:
            self._over = f"the episode ended ({status.value} at t = {t:.6g} s); call reset()"
        reward = climb + self._sink_mps if self._reward == "energy_above_glide" else climb
        return obs, float(reward), terminated, truncated, self._cue_info(climb)

    def _feed_noise(self) -> None:
        batch, p, s = self._batch, self._batch.params[0], self._batch.st[0]
        if p["has_noise"]:
            batch.noise_k0[0] = max(math.floor(float(s["t_s"]) * float(p["inv_noise_dt"])) - 2, 0)
            self._rollout.noise_rows(int(batch.noise_k0[0]), batch.noise[0])

    def _observation(
        self, mean_up: float, mean_prev: float, dw: float, climb: float, mu: float
    ) -> np.ndarray:
        return np.array(
            cue_observation(mean_up, mean_prev, self.decision_dt_s, dw, climb, mu, self._target_rad)
        )

    def _cue_info(self, climb: float) -> dict[str, Any]:
        s = self._batch.st[0]
        return {
            "altitude_m": float(s["z_m"]),
            "climb_mps": float(climb),
            "t_s": float(s["t_s"]),
            "status": STATUS_BY_CODE[int(s["status"])].value,
            "guard_active": bool(s["guard_active"]),
        }


def make_cue_vector_env(n_envs: int, **kwargs: Any) -> gymnasium.vector.SyncVectorEnv:
    """``n_envs`` ``CueSoaringEnv`` (same keyword arguments) as one Gymnasium vector environment;
    ``reset(seed=s)`` seeds them ``s, s + 1, ...``."""
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ParameterError(f"n_envs: expected a positive integer, got {n_envs!r}")
    return gymnasium.vector.SyncVectorEnv([lambda: CueSoaringEnv(**kwargs) for _ in range(n_envs)])


def register_envs() -> None:
    """Register ``soarlab/Soaring-v0`` and ``soarlab/CueSoaring-v0`` with Gymnasium once (later calls
    do nothing)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point=ENTRY_POINT,
            kwargs={"scenario": str(DEFAULT_SCENARIO)},
            nondeterministic=False,
        )
    if CUE_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=CUE_ENV_ID,
            entry_point=CUE_ENTRY_POINT,
            kwargs={"scenario": str(CUE_DEFAULT_SCENARIO)},
            nondeterministic=False,
        )


def _resolve_scenario(scenario: Scenario | str | Path, overrides: Iterable[str]) -> Scenario:
    overrides = list(overrides)
    if isinstance(scenario, Scenario):
        if not overrides:
            return scenario
        return validate_mapping(apply_overrides(scenario_to_dict(scenario), overrides), scenario.id)
    if isinstance(scenario, str | Path):
        return load_scenario(scenario, overrides)
    raise ParameterError(
        f"scenario: expected a Scenario or a scenario file path, got {type(scenario).__name__}"
    )


def _check_action(action: Any) -> int:
    if isinstance(action, np.ndarray) and action.ndim == 0:
        action = action.item()
    if isinstance(action, bool) or not isinstance(action, int | np.integer) or not 0 <= action < N_ACTIONS:
        raise ParameterError(f"action: expected an integer in [0, {N_ACTIONS - 1}], got {action!r}")
    return int(action)


register_envs()
