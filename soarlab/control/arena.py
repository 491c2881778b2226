"""The return-to-arena guard: wraps any controller and steers back in when the glider leaves
(paper section 6: "whenever the glider exits the arena, an autopilot steers it back in").

With ``r`` the horizontal distance from the centre:

- Flying the inner controller, the guard takes over when ``r > radius`` and calls ``inner.pause()``:
  from then on the inner controller neither acts nor learns.
- Guarding, with ``e = wrap(bearing_to_centre - chi)`` the heading error: when ``|e| > 2 tol`` it banks
  towards ``sign(e)`` (the shorter way round, the one that turns the heading inward fastest; a
  positive bank increases ``chi``) and keeps that direction until ``|e| <= tol``, then rolls level.
  The target bank is ``+-bank``; the bank moves towards it at most ``bank_rate * dt`` per period,
  starting from the state's measured bank at take-over. The factor 2 between starting and stopping a
  turn keeps the roll-out's overshoot from starting a new turn.
- The inner controller flies again once ``r < radius - hysteresis`` (the margin avoids chatter at the
  border); its next ``act`` sees a state whose bank is the guard's (near level).

``log_fields`` returns the inner controller's fields plus ``guard_active`` and ``arena_distance_m``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from soarlab.aircraft.base import AircraftState, Command
from soarlab.aircraft.kinematics import wrap_angle_rad
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.base import Controller
from soarlab.errors import ParameterError, check_finite, check_non_negative, check_positive
from soarlab.numerics import distance_m, kernel
from soarlab.units import RAD_PER_DEG


class ArenaGuard:
    """Fly ``inner`` inside the arena; fly back in, alone, outside it.

    Defaults: the paper's arena (radius 550 m, MODELS.md §2) centred on the origin; hand back 20 m
    inside the border; bank 25 deg (the learner's ``mu_max``; a 56 m turn radius at 16 m/s); roll at
    20 deg/s, well inside a 1.5 m glider's roll authority; 10 deg heading tolerance. ``alpha_policy``
    defaults to the inner controller's. ``enabled=False`` passes everything through (never guards).
    """

    def __init__(
        self,
        inner: Controller,
        *,
        control_dt_s: float,
        arena_radius_m: float = 550.0,
        centre_x_m: float = 0.0,
        centre_y_m: float = 0.0,
        hysteresis_m: float = 20.0,
        bank_rad: float = 25.0 * RAD_PER_DEG,
        bank_rate_radps: float = 20.0 * RAD_PER_DEG,
        heading_tolerance_rad: float = 10.0 * RAD_PER_DEG,
        enabled: bool = True,
        alpha_policy: AlphaPolicy | None = None,
    ) -> None:
        self.inner = inner
        self.radius_m = check_positive("arena_radius_m", arena_radius_m)
        self.centre_x_m = check_finite("centre_x_m", centre_x_m)
        self.centre_y_m = check_finite("centre_y_m", centre_y_m)
        if not check_non_negative("hysteresis_m", hysteresis_m) < self.radius_m:
            raise ParameterError(
                f"hysteresis_m: must be < arena_radius_m ({self.radius_m}), got {hysteresis_m!r}"
            )
        if not 0.0 < check_finite("bank_rad", bank_rad) < 0.5 * math.pi:
            raise ParameterError(f"bank_rad: must be in (0, pi/2), got {bank_rad!r}")
        if not 0.0 < check_finite("heading_tolerance_rad", heading_tolerance_rad) < 0.5 * math.pi:
            raise ParameterError(
                f"heading_tolerance_rad: must be in (0, pi/2), got {heading_tolerance_rad!r}"
            )
        if alpha_policy is None:
            alpha_policy = inner.alpha_policy
            if alpha_policy is None:
                raise ParameterError(
                    f"alpha_policy: required, the inner controller {type(inner).__name__} has none to share"
                )
        self.enabled = bool(enabled)
        self.hysteresis_m = float(hysteresis_m)
        self.bank_rad = float(bank_rad)
        self.tolerance_rad = float(heading_tolerance_rad)
        self._alpha_policy = alpha_policy
        self._max_step_rad = check_positive("bank_rate_radps", bank_rate_radps) * check_positive(
            "control_dt_s", control_dt_s
        )
        self._enter_radius_m = self.radius_m - self.hysteresis_m
        self._active = False
        self._turn_sign = 0
        self._mu_cmd = 0.0
        self._distance_m = math.nan

    @property
    def active(self) -> bool:
        """Whether the guard is flying (the inner controller paused)."""
        return self._active

    @property
    def theta(self) -> np.ndarray | None:
        """The inner controller's (the guard learns nothing of its own)."""
        return self.inner.theta

    def save_theta(self, path: str | Path) -> None:
        self.inner.save_theta(path)

    def load_theta(self, path: str | Path) -> None:
        self.inner.load_theta(path)

    def reset(self, state: AircraftState) -> Command:
        self._active = False
        command = self.inner.reset(state)
        if self._distance(state) > self.radius_m and self.enabled:
            return self._take_over(state)
        return command

    def act(self, state: AircraftState) -> Command:
        r = self._distance(state)
        if not self.enabled:
            return self.inner.act(state)
        if self._active:
            if r < self._enter_radius_m:
                self._active = False
                return self.inner.act(state)
            return self._steer(state)
        if r > self.radius_m:
            return self._take_over(state)
        return self.inner.act(state)

    def pause(self) -> None:
        """Somebody above the guard flies: pass it on."""
        self.inner.pause()

    def log_fields(self) -> dict[str, float]:
        fields = self.inner.log_fields()
        fields["guard_active"] = float(self._active)
        fields["arena_distance_m"] = self._distance_m
        return fields

    def _distance(self, state: AircraftState) -> float:
        self._distance_m = distance_m(state.x_m - self.centre_x_m, state.y_m - self.centre_y_m)
        return self._distance_m

    def _take_over(self, state: AircraftState) -> Command:
        self.inner.pause()
        self._active = True
        self._turn_sign = 0
        self._mu_cmd = state.mu_rad
        return self._steer(state)

    def _steer(self, state: AircraftState) -> Command:
        self._turn_sign, self._mu_cmd = steer_to_centre(
            state.x_m, state.y_m, state.chi_rad, self.centre_x_m, self.centre_y_m, self.tolerance_rad,
            self.bank_rad, self._max_step_rad, self._turn_sign, self._mu_cmd,
        )  # fmt: skip
        return Command(alpha_rad=self._alpha_policy.alpha_rad(state), beta_rad=0.0, mu_rad=self._mu_cmd)


@kernel(inline=True)
def steer_to_centre(
    x_m: float, y_m: float, chi_rad: float, centre_x_m: float, centre_y_m: float, tolerance_rad: float,
    bank_rad: float, max_step_rad: float, turn_sign: int, mu_cmd_rad: float,
) -> tuple[int, float]:  # fmt: skip
    """The guard's steering law: ``(turn sign, bank command)`` after one control step.

    It turns (bank ``+-bank_rad``, towards the bearing of the centre) once the heading error exceeds
    twice the tolerance, and levels the wings once it is within the tolerance (the hysteresis keeps it
    from dithering); the bank command moves towards its target by at most ``max_step_rad`` a step.
    """
    bearing = math.atan2(centre_y_m - y_m, centre_x_m - x_m)
    error = wrap_angle_rad(bearing - chi_rad)
    if turn_sign != 0:
        if abs(error) <= tolerance_rad:
            turn_sign = 0
    elif abs(error) > 2.0 * tolerance_rad:
        turn_sign = 1 if error > 0.0 else -1
    change = turn_sign * bank_rad - mu_cmd_rad
    step = (
        change
        if -max_step_rad <= change <= max_step_rad
        else (max_step_rad if change > 0.0 else -max_step_rad)
    )
    return turn_sign, mu_cmd_rad + step
