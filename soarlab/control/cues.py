"""Wing-span cues a glider can sense on board, as kernels: the updraft difference between the wing tips
and the vertical wind acceleration along the flight path (Reddy et al., Nature 2018).

- **Wing tips.** The body y axis (the right wing) in the earth frame, from the aerodynamic angles of
  ``soarlab.aircraft.base`` (``chi``, ``gamma``, ``beta``, ``mu`` relative to the inertial velocity):
  in north-east-down axes the velocity frame is ``x_v = (cg cc, cg sc, -sg)``, ``y_v = (-sc, cc, 0)``,
  ``z_v = (sg cc, sg sc, cg)``; a bank ``mu`` about ``x_v`` gives the wind-axes ``y_w = cm y_v + sm z_v``
  (positive ``mu``: right wing down), and the body y axis is ``sb x_w + cb y_w`` (the wind-to-body
  rotation of Etkin & Reid §4.4; the angle of attack turns about y and does not move it). The tips are
  the centre of gravity ``+- b/2`` along it. The point mass has this attitude exactly; the JSBSim twin
  reports the same angles from its own attitude (``soarlab.aircraft.jsbsim``).
- **Tip difference** ``dw = w_up(right tip) - w_up(left tip)``: positive when the updraft is stronger
  under the right wing, which a real wing feels as a rolling moment to the left (the torque cue).
  The field's noise is one value per instant over the whole field, so it cancels in the difference;
  a real sensor is noisy, hence the cue's own noise option.
- **Vertical wind acceleration** ``a_z = (mean_k - mean_{k-1}) / T``: the mean updraft at the centre of
  gravity over each decision interval of length ``T``, differenced. A point sample of the updraft's
  rate of change is swamped by the field's vertical noise; the interval mean averages it away.
- **Levels.** A tabular learner sees each cue as one of ``n`` (odd) levels of width ``w`` about zero:
  ``clamp(floor(v / w + 1/2), -(n-1)/2, (n-1)/2) + (n-1)/2``, so the middle level is ``|v| < w / 2``.

Sensor noise (optional, standard deviation per cue) is drawn from its own Generator
(``soarlab.seeding.generator(seed, "cue_noise")``) in blocks by ``CueNoise``, so that the readable loop
and the compiled engine consume the same values in the same order.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from soarlab.errors import ParameterError, check_positive
from soarlab.numerics import kernel

NOISE_BLOCK: Final = 4096
"""Standard normals drawn at once from the cue-noise stream (the order of values is the stream's)."""


@kernel(inline=True)
def right_wing_axis(
    chi_rad: float, gamma_rad: float, beta_rad: float, mu_rad: float
) -> tuple[float, float, float]:
    """The body y axis (towards the right wing tip) as an earth-frame unit vector (north, east, up)."""
    cc, sc = math.cos(chi_rad), math.sin(chi_rad)
    cg, sg = math.cos(gamma_rad), math.sin(gamma_rad)
    cb, sb = math.cos(beta_rad), math.sin(beta_rad)
    cm, sm = math.cos(mu_rad), math.sin(mu_rad)
    # North-east-down components of y_w = cm y_v + sm z_v, then y_b = sb x_v + cb y_w.
    yw_n = -cm * sc + sm * sg * cc
    yw_e = cm * cc + sm * sg * sc
    yw_d = sm * cg
    north = sb * cg * cc + cb * yw_n
    east = sb * cg * sc + cb * yw_e
    down = -sb * sg + cb * yw_d
    return north, east, -down


@kernel(inline=True)
def wing_tips_m(
    x_m: float, y_m: float, z_m: float, chi_rad: float, gamma_rad: float, beta_rad: float, mu_rad: float,
    span_m: float,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """``(right tip x, y, z, left tip x, y, z)``: the centre of gravity ``+- span / 2`` along the body
    y axis."""
    n, e, u = right_wing_axis(chi_rad, gamma_rad, beta_rad, mu_rad)
    h = 0.5 * span_m
    return x_m + h * n, y_m + h * e, z_m + h * u, x_m - h * n, y_m - h * e, z_m - h * u


@kernel(inline=True)
def gradient_roll_rate_radps(right_up_mps: float, left_up_mps: float, span_m: float) -> float:
    """The air roll rate a spanwise updraft gradient is equivalent to: ``p = dw_up/dy = -dw/dy`` with
    ``w`` positive down (body y to the right), from the tips' updraft difference over the span. A wing
    rolling at ``p`` (right wing down) meets the air at ``p y`` more from below at station ``y``; a
    gradient of updraft does the same, so its rolling moment is the roll damping's at ``p``:
    ``q S b Cl_p p b / (2 V)`` (strip theory, Etkin & Reid §B.8)."""
    return (right_up_mps - left_up_mps) / span_m


@kernel(inline=True)
def updraft_acceleration_mps2(mean_up_mps: float, previous_mean_up_mps: float, interval_s: float) -> float:
    """``a_z``: the change of the interval-mean updraft between two decision intervals, per second."""
    return (mean_up_mps - previous_mean_up_mps) / interval_s


@kernel(inline=True)
def cue_level(value: float, width: float, n_levels: int) -> int:
    """The level (0 .. n-1, middle ``(n-1)/2``) of ``value`` on ``n_levels`` (odd) bins of ``width``
    centred on zero; the outer levels extend to infinity. A NaN reads as the middle level."""
    half = (n_levels - 1) // 2
    if not value == value:
        return half
    k = math.floor(value / width + 0.5)
    if k > half:
        k = half
    elif k < -half:
        k = -half
    return int(k) + half


def decision_steps(decision_s: float, control_dt_s: float) -> int:
    """How many control periods of ``control_dt_s`` make one decision of ``decision_s`` (a cue
    controller's or environment's decision period); an error naming ``decision_s`` unless a whole
    number of at least one."""
    dt = check_positive("control_dt_s", control_dt_s)
    steps = check_positive("decision_s", decision_s) / dt
    if abs(steps - round(steps)) > 1e-6 * steps or round(steps) < 1:
        raise ParameterError(
            f"decision_s: must be a whole number of control periods ({dt!r} s), got {decision_s!r}"
        )
    return round(steps)


def check_bank_levels(bank_max_deg: float, bank_step_deg: float) -> None:
    """A cue controller's bank targets, ``bank_step_deg`` apart up to ``+-bank_max_deg``: an error
    naming ``bank_max_deg`` unless it is a whole number of steps."""
    steps = bank_max_deg / bank_step_deg
    if abs(steps - round(steps)) > 1e-9:
        raise ParameterError(
            f"bank_max_deg: must be a whole number of bank_step_deg ({bank_step_deg!r}), got {bank_max_deg!r}"
        )


class CueNoise:
    """Gaussian sensor noise for the cues from its own Generator, standard normals drawn in blocks of
    ``NOISE_BLOCK``; ``sigma * next()`` is one noisy reading's error. Without noise nothing is drawn."""

    def __init__(self, rng: np.random.Generator | None) -> None:
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ParameterError(f"cue_rng: expected a numpy Generator or None, got {type(rng).__name__}")
        self._rng = rng
        self._block: list[float] = []
        self._next = 0

    def normal(self) -> float:
        if self._rng is None:
            raise ParameterError("cue noise: a noise standard deviation > 0 needs a cue-noise Generator")
        i = self._next
        if i >= len(self._block):
            self._block = self._rng.standard_normal(NOISE_BLOCK).tolist()
            i = 0
        self._next = i + 1
        return self._block[i]
