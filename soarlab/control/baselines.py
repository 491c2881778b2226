"""Non-learning controllers on the same seam as the learner, for comparison (MODELS.md §5).

- ``Straight``: wings level, no sideslip (the still-air optimum of paper section 6).
- ``FixedBank``: one constant bank angle from the first step on.
- ``ClimbRule``: a plain thermalling rule. The climb rate ``zdot`` is smoothed exponentially with a time
  constant ``tau`` (``y <- y + (1 - exp(-dt/tau)) (zdot - y)`` per control period, the exact
  discretisation of ``tau dy/dt = zdot - y`` for a held input); while ``y`` exceeds the threshold the
  target bank is ``bank``, otherwise 0. The bank moves towards its target at most ``bank_rate * dt``
  per period, so a change of circling state is a physical roll, not a jump.

All command ``beta = 0`` and take alpha from their alpha policy. ``act`` is called once every
``control_dt_s`` (the loop's contract); rates and the smoothing use that period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from soarlab.aircraft.base import AircraftState, Command
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.base import NoTheta
from soarlab.errors import ParameterError, check_finite, check_positive
from soarlab.numerics import kernel
from soarlab.units import RAD_PER_DEG


class Straight(NoTheta):
    """``mu = beta = 0``."""

    def __init__(self, *, alpha_policy: AlphaPolicy) -> None:
        self._alpha_policy = alpha_policy
        self._alpha_cmd = math.nan

    def reset(self, state: AircraftState) -> Command:
        return self.act(state)

    def act(self, state: AircraftState) -> Command:
        self._alpha_cmd = self._alpha_policy.alpha_rad(state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=0.0)

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def pause(self) -> None:
        pass

    def log_fields(self) -> dict[str, float]:
        return {"mu_cmd_rad": 0.0, "beta_cmd_rad": 0.0, "alpha_cmd_rad": self._alpha_cmd}


@dataclass(frozen=True, slots=True)
class FixedBankConfig:
    """``bank_deg``: the constant bank, positive right, in (-90, 90) deg."""

    bank_deg: float = 20.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "bank_deg", check_bank_deg("bank_deg", self.bank_deg))


class FixedBank(NoTheta):
    """``mu = bank``, ``beta = 0`` at every step."""

    def __init__(self, config: FixedBankConfig, *, alpha_policy: AlphaPolicy) -> None:
        self.config = config
        self._bank_rad = config.bank_deg * RAD_PER_DEG
        self._alpha_policy = alpha_policy
        self._alpha_cmd = math.nan

    def reset(self, state: AircraftState) -> Command:
        return self.act(state)

    def act(self, state: AircraftState) -> Command:
        self._alpha_cmd = self._alpha_policy.alpha_rad(state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=self._bank_rad)

    @property
    def bank_rad(self) -> float:
        return self._bank_rad

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def pause(self) -> None:
        pass

    def log_fields(self) -> dict[str, float]:
        return {"mu_cmd_rad": self._bank_rad, "beta_cmd_rad": 0.0, "alpha_cmd_rad": self._alpha_cmd}


@dataclass(frozen=True, slots=True)
class ClimbRuleConfig:
    """Defaults: bank at the paper's ``mu_max`` (25 deg), circle whenever the smoothed climb rate is
    positive, a 3 s time constant (a first-order filter then passes 35 % of the 7 s phugoid's
    ``zdot`` swing, 1 / sqrt(1 + (omega tau)^2) at omega = 0.9 rad/s), and a 3 deg/s roll rate, the
    learner's own limit (``dmu = 0.003 deg`` per 1 ms step), so the two are compared on equal actuators.
    """

    bank_deg: float = 25.0
    climb_threshold_mps: float = 0.0
    smoothing_tau_s: float = 3.0
    bank_rate_dps: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "bank_deg", check_bank_deg("bank_deg", self.bank_deg))
        check_finite("climb_threshold_mps", self.climb_threshold_mps)
        check_positive("smoothing_tau_s", self.smoothing_tau_s)
        check_positive("bank_rate_dps", self.bank_rate_dps)


class ClimbRule(NoTheta):
    """Bank while the smoothed climb rate exceeds a threshold, else level; rate-limited bank."""

    def __init__(self, config: ClimbRuleConfig, *, alpha_policy: AlphaPolicy, control_dt_s: float) -> None:
        self.config = config
        dt = check_positive("control_dt_s", control_dt_s)
        self._alpha_policy = alpha_policy
        self._bank_rad = config.bank_deg * RAD_PER_DEG
        self._threshold_mps = config.climb_threshold_mps
        self._gain = 1.0 - math.exp(-dt / config.smoothing_tau_s)
        self._max_step_rad = config.bank_rate_dps * RAD_PER_DEG * dt
        self._smoothed_mps = 0.0
        self._mu_cmd = 0.0
        self._alpha_cmd = math.nan
        self._circling = False
        self._resync = False

    def reset(self, state: AircraftState) -> Command:
        self._start(state)
        return self._command(state)

    def act(self, state: AircraftState) -> Command:
        if self._resync:
            self._start(state)
        else:
            self._smoothed_mps = climb_rule_smooth(self._smoothed_mps, state.zdot_mps, self._gain)
        return self._command(state)

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def pause(self) -> None:
        """Someone else flies: on return, restart the smoother and the bank from the state then."""
        self._resync = True

    def log_fields(self) -> dict[str, float]:
        return {
            "climb_smoothed_mps": self._smoothed_mps,
            "circling": float(self._circling),
            "mu_cmd_rad": self._mu_cmd,
            "beta_cmd_rad": 0.0,
            "alpha_cmd_rad": self._alpha_cmd,
        }

    @property
    def parameters(self) -> tuple[float, float, float, float]:
        """``(bank_rad, threshold_mps, gain, max_step_rad)``: what ``climb_rule_bank`` and
        ``climb_rule_smooth`` take besides the state."""
        return self._bank_rad, self._threshold_mps, self._gain, self._max_step_rad

    def _start(self, state: AircraftState) -> None:
        self._smoothed_mps = state.zdot_mps
        self._mu_cmd = state.mu_rad
        self._resync = False

    def _command(self, state: AircraftState) -> Command:
        self._circling, self._mu_cmd = climb_rule_bank(
            self._smoothed_mps, self._mu_cmd, self._threshold_mps, self._bank_rad, self._max_step_rad
        )
        self._alpha_cmd = self._alpha_policy.alpha_rad(state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=self._mu_cmd)


def check_bank_deg(name: str, value: float) -> float:
    """A bank angle in degrees strictly inside (-90, 90)."""
    bank = check_finite(name, value)
    if not -90.0 < bank < 90.0:
        raise ParameterError(f"{name}: must be in (-90, 90) deg, got {value!r}")
    return bank


@kernel(inline=True)
def climb_rule_smooth(smoothed_mps: float, zdot_mps: float, gain: float) -> float:
    """One control period of the climb-rate filter: ``y + (1 - exp(-dt/tau)) (zdot - y)``."""
    return smoothed_mps + gain * (zdot_mps - smoothed_mps)


@kernel(inline=True)
def climb_rule_bank(
    smoothed_mps: float, mu_cmd_rad: float, threshold_mps: float, bank_rad: float, max_step_rad: float
) -> tuple[bool, float]:
    """``(circling, bank command)``: circle at ``bank`` while the smoothed climb exceeds the threshold,
    else level, the bank command moving at most ``max_step_rad`` a period towards its target."""
    circling = smoothed_mps > threshold_mps
    change = (bank_rad if circling else 0.0) - mu_cmd_rad
    step = max_step_rad if change > max_step_rad else -max_step_rad if change < -max_step_rad else change
    return circling, mu_cmd_rad + step
