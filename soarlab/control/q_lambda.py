"""Watkins's Q(lambda) on the paper's linear Q-function: the learner of ``q_learning`` with an
eligibility trace (Watkins 1989; Sutton & Barto 2018, section 12.10, linear function approximation).

Per transition ``(s, a, r, s')``, with the TD error ``delta`` of ``q_learning`` (paper Algorithm 1):

    e     <- eta * lambda * e + phi(s, a)        (accumulating trace, theta's shape)
    theta <- theta + alpha * delta * e

and, when the action then taken at ``s'`` is not greedy (an exploratory draw that missed every greedy
action), ``e <- 0``: Watkins's cut, so the trace only credits greedy continuations. ``lambda = 0`` is
exactly the one-step learner. The trace spans ``dt / (1 - eta lambda)`` seconds of control steps
``dt``; it starts at zero, and is cleared by ``reset`` and ``pause`` (no trace spans a guard turn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soarlab.aircraft.base import AircraftState, Command
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.features import trace_step
from soarlab.control.q_learning import QLearningConfig, QLearningController
from soarlab.errors import ParameterError, check_range


@dataclass(frozen=True, slots=True)
class QLambdaConfig:
    """``q`` the one-step learner's parameters; ``trace_decay`` the paper-free lambda in [0, 1]."""

    q: QLearningConfig
    trace_decay: float = 0.9

    def __post_init__(self) -> None:
        if not isinstance(self.q, QLearningConfig):
            raise ParameterError(f"q: expected a QLearningConfig, got {type(self.q).__name__}")
        check_range("trace_decay", self.trace_decay, 0.0, 1.0)


class QLambdaController(QLearningController):
    """``QLearningController`` whose TD step moves theta along the eligibility trace."""

    def __init__(
        self,
        config: QLambdaConfig,
        *,
        alpha_policy: AlphaPolicy,
        rng: np.random.Generator,
        theta: np.ndarray | None = None,
    ) -> None:
        super().__init__(config.q, alpha_policy=alpha_policy, rng=rng, theta=theta)
        self.lambda_config = config
        self._trace_factor = config.q.discount * config.trace_decay
        self._trace = np.zeros(self._reading.theta_shape)

    @property
    def trace_factor(self) -> float:
        """``discount * trace_decay``: what the trace decays by at each transition."""
        return self._trace_factor

    @property
    def trace(self) -> np.ndarray:
        """A copy of the eligibility trace (theta's shape)."""
        return self._trace.copy()

    def reset(self, state: AircraftState) -> Command:
        self._trace[:] = 0.0
        return super().reset(state)

    def pause(self) -> None:
        self._trace[:] = 0.0
        super().pause()

    def _apply_td_error(self, delta: float) -> None:
        """Watkins Q(lambda): decay the trace, add phi(s, a), and step theta along the trace."""
        trace_step(
            self._reading.code, self._theta.reshape(-1), self._trace.reshape(-1), self._trace_factor,
            self._a_prev, self._phi_prev, self.config.learning_rate * delta,
        )  # fmt: skip

    def _choose(self, state: AircraftState) -> Command:
        command = super()._choose(state)
        if self._exploratory and self._q[self._action] < max(self._q.tolist()):
            self._trace[:] = 0.0
        return command
