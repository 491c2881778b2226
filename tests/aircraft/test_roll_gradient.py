"""A spanwise updraft gradient rolls the JSBSim twin by the moment strip theory gives.

Strip theory for the twin's untapered wing (chord c = S / b, span b, lift slope a per radian of local
angle of attack): an updraft ``w(y) = w0 + G y`` across the span (y to the right) raises the local angle of
attack by ``G y / V`` at station y, so the lift per unit span changes by ``q c a G y / V`` and the rolling
moment (positive right wing down) is

    L = -int_{-b/2}^{b/2} y q c a G y / V dy = -q c a G b^3 / (12 V) = -rho V c a G b^3 / 24.

The twin's roll damping is Etkin & Reid's ``Cl_p = -a / 6`` on the same wing, so ``q S b Cl_p (b/2V) p``
at ``p = G`` is the same moment: the backend's equivalent air roll rate must reproduce it. The point
mass has no roll dynamics; there the gradient is a cue only (``soarlab.control.cues``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.aircraft.airframes import get_airframe
from soarlab.aircraft.base import Command, InitialState
from soarlab.aircraft.jsbsim import build
from soarlab.errors import ParameterError

FT_PER_M = 1.0 / 0.3048
N_PER_LBF = 4.4482216152605
NM_PER_LBSFT = N_PER_LBF * 0.3048


class SpanwiseUpdraft:
    """``w_up = w0 + G y_east``: for a glider heading north, a gradient G along its right wing."""

    def __init__(self, gradient_per_s: float, w0_mps: float = 0.5) -> None:
        self.G, self.w0 = gradient_per_s, w0_mps

    def wind_at(self, position_m, t_s):
        p = np.asarray(position_m, dtype=float)
        return np.stack([0 * p[..., 0], 0 * p[..., 0], self.w0 + self.G * p[..., 1]], axis=-1)

    def wind_at_point(self, x_m, y_m, z_m, t_s):
        return 0.0, 0.0, self.w0 + self.G * y_m


def external_roll_moment_nm(glider) -> float:
    return glider.fdm["moments/l-external-lbsft"] * NM_PER_LBSFT


@pytest.mark.parametrize("gradient_per_s", [0.02, -0.05])
def test_the_twins_gradient_moment_is_strip_theorys(gradient_per_s):
    glider = build("beeler_glider", SpanwiseUpdraft(gradient_per_s), {"roll_gradient": True})
    state = glider.reset(InitialState(z_m=300.0, V_mps=16.0, heading_rad=0.0))
    glider.step(Command(alpha_rad=glider.airframe.best_glide_alpha_rad()), 0.001)
    beeler = get_airframe("beeler_glider")
    rho = glider.fdm["atmosphere/rho-slugs_ft3"] * 515.378818
    V = glider.fdm["velocities/vt-fps"] / FT_PER_M
    # The untapered wing's chord is its area over its span (S = c b).
    b, a = beeler.span_m, beeler.CLalpha_per_rad
    c = beeler.wing_area_m2 / b
    # The gradient felt along the body y axis: the wings are all but level, heading all but north.
    mu, chi = state.mu_rad, state.chi_rad
    G_body = gradient_per_s * math.cos(mu) * math.cos(chi)
    expected = -rho * V * c * a * G_body * b**3 / 24.0
    assert external_roll_moment_nm(glider) == pytest.approx(expected, rel=2e-3)
    assert math.copysign(1.0, external_roll_moment_nm(glider)) == -math.copysign(1.0, gradient_per_s)


def test_without_the_option_nothing_rolls_the_twin():
    glider = build("beeler_glider", SpanwiseUpdraft(0.05), {})
    glider.reset(InitialState(z_m=300.0, V_mps=16.0))
    glider.step(Command(alpha_rad=glider.airframe.best_glide_alpha_rad()), 0.001)
    assert external_roll_moment_nm(glider) == 0.0


def test_the_gradient_rolls_the_glider_towards_the_weaker_updraft():
    """Stronger updraft under the right wing: the roll rate goes negative (left) within a step, where
    the same flight without the option keeps its wings level to far less."""
    rates = {}
    for enabled in (False, True):
        glider = build("beeler_glider", SpanwiseUpdraft(0.1), {"roll_gradient": enabled})
        glider.reset(InitialState(z_m=300.0, V_mps=16.0))
        for _ in range(20):
            glider.step(Command(alpha_rad=glider.airframe.best_glide_alpha_rad()), 0.001)
        rates[enabled] = glider.fdm["velocities/p-rad_sec"]
    assert rates[True] < 0.0
    assert abs(rates[True]) > 10.0 * abs(rates[False])


def test_a_bad_option_value_is_refused_by_name():
    with pytest.raises(ParameterError, match="roll_gradient: expected true or false"):
        build("beeler_glider", SpanwiseUpdraft(0.0), {"roll_gradient": "yes"})
