"""Online Q-learning with a linear quadratic Q-function (paper section 5, MODELS.md §4).

Per control period the controller sees the newest state ``s_{t+1}`` and, in ``act``:

1. computes the reward of the last transition from the two states, as an on-board sensor would:
   ``r = reward_scale * ((E(s_{t+1}) - E(s_t)) / (t_{t+1} - t_t) - reward_baseline_mps)`` with the
   energy height ``E = z + V^2 / (2 g)`` of each state (paper eq. for ``r_t``; not the model's own
   derivative ``energy_rate_mps``);
2. updates ``theta <- theta + alpha delta phi(s_t, a_t)`` with
   ``delta = r + eta max_a' Q(s_{t+1}, a') - Q(s_t, a_t)`` (paper Algorithm 1, constant alpha and eta);
3. picks ``a_{t+1}`` epsilon-greedily under the updated theta (random action with probability epsilon,
   drawn uniformly over all actions, the greedy one included; ties among greedy actions broken uniformly
   at random), from its own Generator;
4. adds the action's increment to the commanded ``(mu, beta)``, clipped to ``+-mu_max``, ``+-beta_max``.

The controller holds the commanded ``(mu, beta)`` it increments; the observation uses the state's
measured ``mu``, ``beta`` (equal on the point mass). ``reset`` and the first ``act`` after ``pause``
take the commanded pair from the state, so control resumes where the aircraft is. ``pause`` drops the
pending transition: no update spans a gap in which somebody else flew. ``reset`` starts a new flight
but keeps theta (online learning carries over; use ``load_theta`` or a new controller to start afresh).

Paper values (section 6) are the defaults. ``beta_max = 45 deg`` and ``mu_max = 25 deg`` are the
paper's; MODELS.md notes they look swapped (a 45 deg sideslip is extreme, a 25 deg bank limit is
tight for thermalling). They are kept as published.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Final

import numpy as np

from soarlab.aircraft.base import AircraftState, Command
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.features import (
    N_FEATURES,
    STEPS,
    ObservationScales,
    Reading,
    clip,
    effective_increments,
    first_max,
    greedy_action,
    make_reading,
    norm,
    td_error,
    tie_count,
)
from soarlab.errors import ParameterError, SoarlabError, check_finite, check_positive, check_range
from soarlab.units import RAD_PER_DEG

THETA_FORMAT: Final = "soarlab.q_theta"
THETA_FORMAT_VERSION: Final = 1
_UNIFORM_BLOCK: Final = 4096


@dataclass(frozen=True, slots=True)
class QLearningConfig:
    """Parameters of the learner. Field names are the registry's parameter names.

    ``learning_rate`` is the paper's alpha, ``discount`` its eta; angles in degrees as the paper gives
    them; ``dmu_deg``/``dbeta_deg`` are per control step. ``reward_scale`` (> 0) multiplies the energy
    rate after ``reward_baseline_mps`` is subtracted.
    """

    epsilon: float = 0.01
    learning_rate: float = 0.001
    discount: float = 0.99
    dmu_deg: float = 0.003
    dbeta_deg: float = 0.003
    mu_max_deg: float = 25.0
    beta_max_deg: float = 45.0
    scale_zdot_mps: float = 5.0
    scale_gammadot_radps: float = 0.5
    scale_mu_deg: float = 25.0
    scale_beta_deg: float = 45.0
    reading: str = "post_action"
    reward_scale: float = 1.0
    reward_baseline_mps: float = 0.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            if name != "reading":
                object.__setattr__(self, name, check_finite(name, getattr(self, name)))
        check_range("epsilon", self.epsilon, 0.0, 1.0)
        check_positive("learning_rate", self.learning_rate)
        if not 0.0 <= self.discount < 1.0:
            raise ParameterError(f"discount: must be in [0, 1), got {self.discount!r}")
        check_positive("dmu_deg", self.dmu_deg)
        check_positive("dbeta_deg", self.dbeta_deg)
        check_range("mu_max_deg", self.mu_max_deg, 0.0, 90.0, low_open=True)
        check_range("beta_max_deg", self.beta_max_deg, 0.0, 90.0, low_open=True)
        check_positive("reward_scale", self.reward_scale)
        make_reading(self.reading, self.scales(), 1.0)

    def scales(self) -> ObservationScales:
        return ObservationScales(
            zdot_mps=check_positive("scale_zdot_mps", self.scale_zdot_mps),
            gammadot_radps=check_positive("scale_gammadot_radps", self.scale_gammadot_radps),
            mu_rad=check_positive("scale_mu_deg", self.scale_mu_deg) * RAD_PER_DEG,
            beta_rad=check_positive("scale_beta_deg", self.scale_beta_deg) * RAD_PER_DEG,
        )


class QLearningController:
    """The paper's learner on the ``Controller`` seam (``soarlab.control.base``).

    ``rng`` is the exploration stream (``soarlab.seeding.generator(seed, "exploration")``); ``theta``
    an optional warm start of the reading's shape (default zeros).
    """

    def __init__(
        self,
        config: QLearningConfig,
        *,
        alpha_policy: AlphaPolicy,
        rng: np.random.Generator,
        theta: np.ndarray | None = None,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ParameterError(f"rng: expected a numpy Generator, got {type(rng).__name__}")
        self.config = config
        self._alpha_policy = alpha_policy
        self._rng = rng
        self._scales = config.scales()
        self._dmu = config.dmu_deg * RAD_PER_DEG
        self._dbeta = config.dbeta_deg * RAD_PER_DEG
        self._mu_max = config.mu_max_deg * RAD_PER_DEG
        self._beta_max = config.beta_max_deg * RAD_PER_DEG
        self._reading: Reading = make_reading(config.reading, self._scales, self._dmu)
        self._learns_beta = self._reading.n_actions == 9
        n = self._reading.n_actions
        self._n_actions = n
        self._step_i = tuple(a // 3 for a in range(n)) if self._learns_beta else tuple(range(n))
        self._step_j = tuple(a % 3 for a in range(n)) if self._learns_beta else (1,) * n
        self._theta = np.zeros(self._reading.theta_shape)
        if theta is not None:
            self._set_theta(theta)
        self._F = self._reading.new_buffers()
        self._q = np.empty(n)
        self._phi_prev = np.empty(N_FEATURES)
        self._eff = np.zeros(6)
        self._uniforms: list[float] = []
        self._u_next = 0
        self._pending = False
        self._resync = False
        self._a_prev = 0
        self._q_prev = 0.0
        self._E_prev_m = 0.0
        self._t_prev_s = 0.0
        self._mu_cmd = 0.0
        self._beta_cmd = 0.0
        self._alpha_cmd = 0.0
        self._exploratory = False
        self._action = -1
        self._clear_log()

    # -- the Controller seam ------------------------------------------------------------------------

    def reset(self, state: AircraftState) -> Command:
        self._pending = False
        self._resync = False
        self._sync_commands(state)
        self._clear_log()
        self._observe(state, self._mu_cmd, self._beta_cmd)
        return self._choose(state)

    def act(self, state: AircraftState) -> Command:
        if self._resync:
            self._sync_commands(state)
            self._resync = False
        self._observe(state, self._mu_cmd, self._beta_cmd)
        if self._pending:
            self._update(state)
        else:
            self._clear_log()
        return self._choose(state)

    def pause(self) -> None:
        self._pending = False
        self._resync = True
        self._clear_log()

    def log_fields(self) -> dict[str, float]:
        return {
            "reward_mps": self._reward,
            "measured_energy_rate_mps": self._energy_rate_mps,
            "td_error": self._td_error,
            "updated": float(self._updated),
            "theta_norm": norm(self._theta.reshape(-1)),
            "exploratory": float(self._exploratory),
            "action": float(self._action),
            "mu_cmd_rad": self._mu_cmd,
            "beta_cmd_rad": self._beta_cmd,
            "alpha_cmd_rad": self._alpha_cmd,
        }

    # -- theta: inspection, warm start --------------------------------------------------------------

    @property
    def theta(self) -> np.ndarray:
        """A copy of the current parameters (shape ``(15,)``, or ``(9, 15)`` for ``per_action``)."""
        return self._theta.copy()

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    @property
    def reading(self) -> str:
        return self._reading.name

    @property
    def n_actions(self) -> int:
        return self._n_actions

    def save_theta(self, path: str | Path) -> None:
        save_theta(path, self._theta, reading=self._reading.name, scales=self._scales)

    def load_theta(self, path: str | Path) -> None:
        """Replace theta by a saved one (same reading, shape and scales); drops the pending update."""
        self._set_theta(load_theta(path, reading=self._reading.name, scales=self._scales))
        self._pending = False

    def action_features(
        self, state: AircraftState, mu_cmd_rad: float | None = None, beta_cmd_rad: float | None = None
    ) -> np.ndarray:
        """``phi(state, a)`` for every action, shape (n_actions, 15), with the commanded pair
        ``(mu_cmd_rad, beta_cmd_rad)`` (default: the controller's own) setting the clipped increments.
        For tests and analysis; allocates, and changes nothing the next ``act`` uses."""
        self._observe(state, *self._commanded(mu_cmd_rad, beta_cmd_rad))
        return np.array([self._F[self._reading.row(a)] for a in range(self._n_actions)])

    def q_values(
        self, state: AircraftState, mu_cmd_rad: float | None = None, beta_cmd_rad: float | None = None
    ) -> np.ndarray:
        """``Q(state, a)`` for every action under the current theta (see ``action_features``)."""
        self._observe(state, *self._commanded(mu_cmd_rad, beta_cmd_rad))
        return self._q.copy()

    def _commanded(self, mu_cmd_rad: float | None, beta_cmd_rad: float | None) -> tuple[float, float]:
        mu = self._mu_cmd if mu_cmd_rad is None else clip(mu_cmd_rad, self._mu_max)
        beta = self._beta_cmd if beta_cmd_rad is None else clip(beta_cmd_rad, self._beta_max)
        return mu, beta if self._learns_beta else 0.0

    # -- internals -----------------------------------------------------------------------------------

    def _set_theta(self, theta: np.ndarray) -> None:
        array = np.asarray(theta, dtype=float)
        if array.shape != self._reading.theta_shape:
            raise ParameterError(
                f"theta: reading {self._reading.name!r} needs shape {self._reading.theta_shape}, "
                f"got {array.shape}"
            )
        if not np.all(np.isfinite(array)):
            raise ParameterError("theta: expected finite values, got NaN or inf")
        self._theta = array.copy()

    def _sync_commands(self, state: AircraftState) -> None:
        self._mu_cmd = clip(state.mu_rad, self._mu_max)
        self._beta_cmd = clip(state.beta_rad, self._beta_max) if self._learns_beta else 0.0

    def _observe(self, state: AircraftState, mu: float, beta: float) -> None:
        """Fill the features of every action at ``state`` and their Q-values under theta; ``mu``,
        ``beta`` are the commanded pair the increments apply to."""
        eff = self._eff
        effective_increments(mu, beta, self._dmu, self._dbeta, self._mu_max, self._beta_max, eff)
        reading = self._reading
        reading.fill(self._F, state.zdot_mps, state.gammadot_radps, state.mu_rad, state.beta_rad, eff)
        reading.q_values(self._theta, self._F, self._q)

    def _update(self, state: AircraftState) -> None:
        """The TD update of the pending transition, then the Q-values at ``state`` under the new theta."""
        dt = state.t_s - self._t_prev_s
        if not dt > 0.0:
            raise ParameterError(
                f"state.t_s: must increase between act() calls, got {state.t_s!r} after {self._t_prev_s!r}"
            )
        config = self.config
        energy_rate, reward, delta = td_error(
            state.energy_height_m, self._E_prev_m, dt, config.reward_scale, config.reward_baseline_mps,
            config.discount, first_max(self._q, self._n_actions), self._q_prev,
        )  # fmt: skip
        self._apply_td_error(delta)
        self._reading.q_values(self._theta, self._F, self._q)
        self._energy_rate_mps = energy_rate
        self._reward = reward
        self._td_error = delta
        self._updated = True

    def _apply_td_error(self, delta: float) -> None:
        """``theta += learning_rate delta phi(s, a)``: the one step a learning rule may replace."""
        self._reading.add(self._theta, self._a_prev, self._phi_prev, self.config.learning_rate * delta)

    def _choose(self, state: AircraftState) -> Command:
        """Epsilon-greedy action at the observed state; applies it and stores the pending transition."""
        if self._uniform() < self.config.epsilon:
            action = int(self._uniform() * self._n_actions)
            self._exploratory = True
        else:
            n = self._n_actions
            q_max = first_max(self._q, n)
            count = tie_count(self._q, n, q_max)
            if count == 0:
                raise SoarlabError(
                    f"Q-learning: non-finite Q-values {self._q.tolist()} (diverged theta or bad state)"
                )
            action = greedy_action(self._q, n, q_max, 0 if count == 1 else int(self._uniform() * count))
            self._exploratory = False
        self._action = action
        self._mu_cmd += float(self._eff[self._step_i[action]])
        self._beta_cmd += float(self._eff[3 + self._step_j[action]])
        self._phi_prev[:] = self._F[self._reading.row(action)]
        self._q_prev = float(self._q[action])
        self._a_prev = action
        self._E_prev_m = state.energy_height_m
        self._t_prev_s = state.t_s
        self._pending = True
        self._alpha_cmd = self._alpha_policy.alpha_rad(state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=self._beta_cmd, mu_rad=self._mu_cmd)

    def _uniform(self) -> float:
        """Next U[0, 1) of the exploration stream, drawn in blocks (the order of values is the stream's)."""
        i = self._u_next
        if i >= len(self._uniforms):
            self._uniforms = self._rng.random(_UNIFORM_BLOCK).tolist()
            i = 0
        self._u_next = i + 1
        return self._uniforms[i]

    def _clear_log(self) -> None:
        nan = math.nan
        self._reward = nan
        self._energy_rate_mps = nan
        self._td_error = nan
        self._updated = False


# -- saving and loading theta ---------------------------------------------------------------------------


def save_theta(path: str | Path, theta: np.ndarray, *, reading: str, scales: ObservationScales) -> None:
    """Write theta as JSON with its reading, shape and observation scales (floats round-trip exactly)."""
    document = {
        "format": THETA_FORMAT,
        "version": THETA_FORMAT_VERSION,
        "reading": reading,
        "shape": list(np.shape(theta)),
        "scales": asdict(scales),
        "theta": np.asarray(theta, dtype=float).tolist(),
    }
    from soarlab.runs import atomic_write_bytes

    atomic_write_bytes(Path(path), (json.dumps(document, indent=1) + "\n").encode("utf-8"))


def load_theta(path: str | Path, *, reading: str, scales: ObservationScales) -> np.ndarray:
    """Read a theta saved by ``save_theta``; raise ParameterError unless its format, reading, shape
    and scales match what the caller will use it for."""
    where = f"warm start {str(path)!r}"
    try:
        document = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ParameterError(f"{where}: cannot read a theta file ({error})") from None
    if not isinstance(document, dict) or document.get("format") != THETA_FORMAT:
        raise ParameterError(f"{where}: not a {THETA_FORMAT} file")
    if document.get("version") != THETA_FORMAT_VERSION:
        raise ParameterError(f"{where}: version {document.get('version')!r}, expected {THETA_FORMAT_VERSION}")
    if document.get("reading") != reading:
        raise ParameterError(f"{where}: reading {document.get('reading')!r}, expected {reading!r}")
    expected_shape = make_reading(reading, scales, 1.0).theta_shape
    try:
        theta = np.asarray(document.get("theta"), dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: theta is not a numeric array") from None
    if tuple(document.get("shape", ())) != expected_shape or theta.shape != expected_shape:
        raise ParameterError(
            f"{where}: shape {tuple(document.get('shape', ()))} (data {theta.shape}), "
            f"expected {expected_shape} for reading {reading!r}"
        )
    if document.get("scales") != asdict(scales):
        raise ParameterError(
            f"{where}: observation scales {document.get('scales')}, expected {asdict(scales)}"
        )
    if not np.all(np.isfinite(theta)):
        raise ParameterError(f"{where}: theta holds NaN or inf")
    return theta


# The increment table's signs, for readers of the log's ``action`` column.
ACTION_STEPS: Final = tuple((STEPS[a // 3], STEPS[a % 3]) for a in range(9))
"""Action a -> (bank sign, sideslip sign) for the 9-action readings; the increment reading's action a
is bank sign ``STEPS[a]`` with no sideslip."""
