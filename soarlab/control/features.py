"""The Q-learner's observation, its normalisation and its 15 quadratic basis functions (MODELS.md §4).

The observation is ``(zdot, gammadot, mu, beta)`` (paper section 5.2). Each variable is squashed by

    n(x) = 2 / (1 + exp(-x ln(99) / s)) - 1 = tanh(x ln(99) / (2 s)),

which maps ``+-s`` to ``+-0.98`` (MODELS.md §4), with one scale ``s`` per variable. The basis functions
are all monomials of degree 0 to 2 of four normalised variables ``x1..x4``, in graded lexicographic order:

    1, x1, x2, x3, x4, x1^2, x1 x2, x1 x3, x1 x4, x2^2, x2 x3, x2 x4, x3^2, x3 x4, x4^2.

With ``x0 = 1`` these are the products ``x_p x_q`` over ``0 <= p <= q <= 4``.

How the action enters ``phi(s, a)`` is not said in the paper; three readings are offered by name.
``eff_dmu_a`` is action a's bank increment *after clipping* the commanded bank to ``+-mu_max``
(``clip(mu_cmd + dmu_a) - mu_cmd``), likewise ``eff_dbeta_a``; an action blocked by a limit therefore has
the same features as the zero increment.

- ``post_action`` (default, the reading that fits the paper's single theta of 15): one theta of 15 over
  ``x = (n(zdot), n(gammadot), n(mu + eff_dmu_a), n(beta + eff_dbeta_a))``, 9 actions.
- ``per_action``: 9 thetas of 15 (shape (9, 15)), ``Q(s, a) = theta_a . phi(s)`` with
  ``x = (n(zdot), n(gammadot), n(mu), n(beta))``, 9 actions.
- ``increment``: bank only. One theta of 15 over ``x = (n(zdot), n(gammadot), n(mu), k_a)`` where
  ``k_a = eff_dmu_a / dmu`` in ``[-1, 1]`` is the bank increment in units of ``dmu`` (not squashed: it is
  bounded already). The three actions are ``{-dmu, 0, +dmu}`` on the bank; sideslip is not learned and is
  commanded 0 (coordinated flight). ``Q`` is then quadratic in the increment, so the greedy direction
  ``sign(dQ/dk)`` is a linear function of the state's features instead of being scaled down by ``dmu``.

``mu`` and ``beta`` in ``x`` are the *measured* angles of the state (identical to the commanded ones on
the point mass); the controller increments its own commanded pair (see ``q_learning.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from soarlab.errors import ParameterError, check_positive
from soarlab.numerics import kernel
from soarlab.units import RAD_PER_DEG

LN99: Final = math.log(99.0)
N_VARIABLES: Final = 4
N_FEATURES: Final = 15
PAIRS_P, PAIRS_Q = np.triu_indices(N_VARIABLES + 1)
"""Feature k is ``x[PAIRS_P[k]] * x[PAIRS_Q[k]]`` with ``x[0] = 1``."""
FEATURE_NAMES: Final = (
    "1", "x1", "x2", "x3", "x4", "x1^2", "x1*x2", "x1*x3", "x1*x4", "x2^2", "x2*x3", "x2*x4", "x3^2",
    "x3*x4", "x4^2",
)  # fmt: skip

STEPS: Final = (-1, 0, 1)
"""Increment index -> sign; action ``a = 3 i + j`` is bank step ``STEPS[i]``, sideslip step ``STEPS[j]``."""


def squash(x: float, scale: float) -> float:
    """``n(x) = 2 / (1 + exp(-x ln(99) / s)) - 1``, written as the equal ``tanh(x ln(99) / (2 s))``
    (MODELS.md §4)."""
    return math.tanh(x * LN99 / (2.0 * scale))


def quadratic_features(x1: float, x2: float, x3: float, x4: float) -> np.ndarray:
    """The 15 monomials of degree 0..2 of four variables, in the module's order (reference version)."""
    x = np.array([1.0, x1, x2, x3, x4])
    return x[PAIRS_P] * x[PAIRS_Q]


@dataclass(frozen=True, slots=True)
class ObservationScales:
    """One sigmoid scale per observed variable: ``+-scale`` maps to ``+-0.98``.

    The paper gives none. Defaults, for the Beeler glider near its best-glide speed (about 16 m/s,
    sink about 0.7 m/s, L/D about 23, from ``BeelerAirframe``):

    - ``zdot_mps = 5``: climb in the strongest Allen thermal of the paper (peak about 2.7 m/s, so about
      +2 m/s net) plus phugoid swings of 1-2 m/s stay below 4 m/s, i.e. inside ``|n| < 0.9``, so the
      features are not saturated where the decisions are made.
    - ``gammadot_radps = 0.5``: the phugoid (period ``sqrt(2) pi V / g``, about 7 s, angular frequency
      0.9 rad/s) with flight-path swings of 0.1-0.2 rad gives 0.1-0.2 rad/s; a 2 m/s gust at 16 m/s
      changes the angle of attack by 0.12 rad and gives transient rates near 0.7 rad/s, at the edge.
    - ``mu_rad``, ``beta_rad`` = the paper's limits (25 and 45 deg): the commandable range maps onto
      ``+-0.98``, the same span the two rates use over their typical ranges, so all features have
      comparable size and one learning rate suits them all.
    """

    zdot_mps: float = 5.0
    gammadot_radps: float = 0.5
    mu_rad: float = 25.0 * RAD_PER_DEG
    beta_rad: float = 45.0 * RAD_PER_DEG

    def __post_init__(self) -> None:
        for name in ("zdot_mps", "gammadot_radps", "mu_rad", "beta_rad"):
            check_positive(f"scale_{name}", getattr(self, name))

    def gains(self) -> tuple[float, float, float, float]:
        """``ln(99) / (2 s)`` per variable, so that ``n(x) = tanh(gain x)``."""
        return (
            LN99 / (2.0 * self.zdot_mps),
            LN99 / (2.0 * self.gammadot_radps),
            LN99 / (2.0 * self.mu_rad),
            LN99 / (2.0 * self.beta_rad),
        )


# --- the kernels: every path (the readable controller, the compiled engine) calls these -------------

POST_ACTION, PER_ACTION, INCREMENT = 0, 1, 2
"""Reading codes, as kernels take them."""


@kernel(inline=True)
def clip(value: float, limit: float) -> float:
    """``value`` clipped to ``[-limit, limit]`` (NaN stays NaN)."""
    return limit if value > limit else -limit if value < -limit else value


@kernel(inline=True)
def effective_increments(
    mu_rad: float, beta_rad: float, dmu_rad: float, dbeta_rad: float, mu_max_rad: float,
    beta_max_rad: float, eff: np.ndarray,
) -> None:  # fmt: skip
    """The increments each action really applies to the commanded ``(mu, beta)`` once clipped to the
    limits, into ``eff``: ``(dmu for steps -1, 0, +1, dbeta for steps -1, 0, +1)``."""
    eff[0] = clip(mu_rad - dmu_rad, mu_max_rad) - mu_rad
    eff[1] = 0.0
    eff[2] = clip(mu_rad + dmu_rad, mu_max_rad) - mu_rad
    eff[3] = clip(beta_rad - dbeta_rad, beta_max_rad) - beta_rad
    eff[4] = 0.0
    eff[5] = clip(beta_rad + dbeta_rad, beta_max_rad) - beta_rad


@kernel(inline=True)
def features_row(F: np.ndarray, row: int, x1: float, x2: float, x3: float, x4: float) -> None:
    """``F[row] = x_p x_q`` over ``0 <= p <= q <= 4`` with ``x_0 = 1``, in the module's order."""
    F[row, 0] = 1.0 * 1.0
    F[row, 1] = 1.0 * x1
    F[row, 2] = 1.0 * x2
    F[row, 3] = 1.0 * x3
    F[row, 4] = 1.0 * x4
    F[row, 5] = x1 * x1
    F[row, 6] = x1 * x2
    F[row, 7] = x1 * x3
    F[row, 8] = x1 * x4
    F[row, 9] = x2 * x2
    F[row, 10] = x2 * x3
    F[row, 11] = x2 * x4
    F[row, 12] = x3 * x3
    F[row, 13] = x3 * x4
    F[row, 14] = x4 * x4


@kernel(inline=True)
def observe_features(
    reading: int, F: np.ndarray, zdot_mps: float, gammadot_radps: float, mu_rad: float, beta_rad: float,
    eff: np.ndarray, gain_zdot: float, gain_gammadot: float, gain_mu: float, gain_beta: float, dmu_rad: float,
) -> None:  # fmt: skip
    """The features of every action at an observation (module docstring, "Readings"): ``eff`` holds
    the effective bank and sideslip increments ``(dmu[0..2], dbeta[0..2])`` of the commanded pair."""
    x1 = math.tanh(gain_zdot * zdot_mps)
    x2 = math.tanh(gain_gammadot * gammadot_radps)
    if reading == POST_ACTION:
        b0 = math.tanh(gain_beta * (beta_rad + eff[3]))
        b1 = math.tanh(gain_beta * (beta_rad + eff[4]))
        b2 = math.tanh(gain_beta * (beta_rad + eff[5]))
        for i in range(3):
            m = math.tanh(gain_mu * (mu_rad + eff[i]))
            features_row(F, 3 * i, x1, x2, m, b0)
            features_row(F, 3 * i + 1, x1, x2, m, b1)
            features_row(F, 3 * i + 2, x1, x2, m, b2)
    elif reading == PER_ACTION:
        features_row(F, 0, x1, x2, math.tanh(gain_mu * mu_rad), math.tanh(gain_beta * beta_rad))
    else:
        m = math.tanh(gain_mu * mu_rad)
        inv = 1.0 / dmu_rad
        for i in range(3):
            features_row(F, i, x1, x2, m, eff[i] * inv)


@kernel(inline=True)
def q_values(reading: int, n_actions: int, theta: np.ndarray, F: np.ndarray, q: np.ndarray) -> None:
    """``q[a] = theta . phi(s, a)`` (``per_action``: ``theta_a . phi(s)``), summed in feature order;
    ``theta`` flat."""
    for a in range(n_actions):
        q[a] = 0.0
    # Feature by feature, every action's sum one term further: each sum still adds its terms in
    # feature order (the same bits as one action at a time), but the actions' sums are independent
    # chains the processor runs side by side.
    if reading == PER_ACTION:
        for f in range(N_FEATURES):
            x = F[0, f]
            for a in range(n_actions):
                q[a] += x * theta[a * N_FEATURES + f]
    else:
        for f in range(N_FEATURES):
            w = theta[f]
            for a in range(n_actions):
                q[a] += F[a, f] * w


@kernel(inline=True)
def td_step(reading: int, theta: np.ndarray, action: int, phi: np.ndarray, step: float) -> None:
    """``theta <- theta + step phi`` on the parameters of ``Q(., action)``; ``theta`` flat."""
    offset = action * N_FEATURES if reading == PER_ACTION else 0
    for f in range(N_FEATURES):
        theta[offset + f] += step * phi[f]


@kernel(inline=True)
def td_error(
    energy_m: float, energy_prev_m: float, dt_s: float, reward_scale: float, reward_baseline_mps: float,
    discount: float, q_next_max: float, q_prev: float,
) -> tuple[float, float, float]:  # fmt: skip
    """The paper's transition (Algorithm 1): ``(energy rate, reward, delta)`` with the reward
    ``scale (dE/dt - baseline)`` measured from two energy heights ``dt_s`` apart and the TD error
    ``delta = reward + discount max_a' Q(s', a') - Q(s, a)``."""
    energy_rate = (energy_m - energy_prev_m) / dt_s
    reward = reward_scale * (energy_rate - reward_baseline_mps)
    return energy_rate, reward, reward + discount * q_next_max - q_prev


@kernel(inline=True)
def trace_step(
    reading: int, theta: np.ndarray, trace: np.ndarray, trace_factor: float, action: int, phi: np.ndarray,
    step: float,
) -> None:  # fmt: skip
    """Watkins's Q(lambda) on flat ``theta`` and ``trace``: ``e <- factor e + phi(s, a)``, then
    ``theta <- theta + step e`` (``step = learning_rate delta``)."""
    for i in range(trace.shape[0]):
        trace[i] *= trace_factor
    td_step(reading, trace, action, phi, 1.0)
    for i in range(trace.shape[0]):
        theta[i] += step * trace[i]


@kernel(inline=True)
def first_max(q: np.ndarray, n: int) -> float:
    """Python's ``max(q[:n])``: the first element, replaced by any later one that compares greater."""
    best = q[0]
    for a in range(1, n):
        if q[a] > best:
            best = q[a]
    return best


@kernel(inline=True)
def greedy_action(q: np.ndarray, n: int, q_max: float, pick: int) -> int:
    """The ``pick``-th (from 0) of the actions with ``q == q_max``; -1 if there is none."""
    for a in range(n):
        if q[a] == q_max:
            if pick == 0:
                return a
            pick -= 1
    return -1


@kernel(inline=True)
def tie_count(q: np.ndarray, n: int, q_max: float) -> int:
    """How many of ``q[:n]`` equal ``q_max`` (a tie needs one more uniform to break)."""
    count = 0
    for a in range(n):
        if q[a] == q_max:
            count += 1
    return count


@kernel(inline=True)
def norm(values: np.ndarray) -> float:
    """The Euclidean norm, summed in order (theta's size in the log)."""
    total = 0.0
    for v in values:
        total += v * v
    return math.sqrt(total)


class Reading:
    """How the action enters the features (see the module docstring), as the kernels above compute it.

    ``F`` has one row per action, except for ``per_action`` where all actions share one row.
    """

    name: str = ""
    code: int = POST_ACTION
    n_actions: int = 9
    theta_shape: tuple[int, ...] = (N_FEATURES,)
    n_rows: int = 9

    def __init__(self, scales: ObservationScales, dmu_rad: float) -> None:
        self._gz, self._gg, self._gm, self._gb = scales.gains()
        self._dmu_rad = dmu_rad

    def new_buffers(self) -> np.ndarray:
        """``F`` (rows x 15), allocated once by the caller."""
        return np.zeros((self.n_rows, N_FEATURES))

    def fill(
        self,
        F: np.ndarray,
        zdot_mps: float,
        gammadot_radps: float,
        mu_rad: float,
        beta_rad: float,
        eff: np.ndarray,
    ) -> None:
        """The features of every action into ``F`` (``observe_features``); ``eff`` holds the
        effective increments (``effective_increments``)."""
        observe_features(
            self.code, F, zdot_mps, gammadot_radps, mu_rad, beta_rad, eff,
            self._gz, self._gg, self._gm, self._gb, self._dmu_rad,
        )  # fmt: skip

    def q_values(self, theta: np.ndarray, F: np.ndarray, out: np.ndarray) -> None:
        """``Q(s, a) = theta . phi(s, a)`` for every action."""
        q_values(self.code, self.n_actions, theta.reshape(-1), F, out)

    def row(self, action: int) -> int:
        """Row of ``F`` holding ``phi(s, action)``."""
        return 0 if self.code == PER_ACTION else action

    def add(self, theta: np.ndarray, action: int, phi: np.ndarray, step: float) -> None:
        """``theta <- theta + step * phi`` on the parameters of ``Q(., action)``."""
        td_step(self.code, theta.reshape(-1), action, phi, step)


class PostActionReading(Reading):
    """One theta of 15 over the post-action bank and sideslip."""

    name = "post_action"
    code = POST_ACTION


class PerActionReading(Reading):
    """Nine thetas of 15 over the current observation."""

    name = "per_action"
    code = PER_ACTION
    theta_shape = (9, N_FEATURES)
    n_rows = 1


class IncrementReading(Reading):
    """One theta of 15 over the observation with the bank increment ``k_a`` in place of ``beta``."""

    name = "increment"
    code = INCREMENT
    n_actions = 3
    n_rows = 3


READINGS: Final[dict[str, type[Reading]]] = {
    cls.name: cls for cls in (PostActionReading, PerActionReading, IncrementReading)
}


def make_reading(name: str, scales: ObservationScales, dmu_rad: float) -> Reading:
    """The named reading, or ParameterError listing the known ones."""
    try:
        cls = READINGS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"reading: expected one of {sorted(READINGS)}, got {name!r}") from None
    return cls(scales, dmu_rad)
