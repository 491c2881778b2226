"""The netto variometer against the steady-glide polar and a glider flown in uniformly rising air."""

from __future__ import annotations

import math

import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.aircraft.base import Command, InitialState, UniformWind
from soarlab.aircraft.point_mass import PointMassGlider
from soarlab.control.alpha import AirRelativeAlpha
from soarlab.control.variometer import PolarCoefficients, netto_mps, polar_sink_mps
from soarlab.polar import steady_glide
from soarlab.units import G_MPS2, RAD_PER_DEG, RHO_SEA_LEVEL_KGPM3

AIRFRAME = BeelerAirframe()
POLAR = PolarCoefficients.of(AIRFRAME).as_tuple()


def test_the_polar_coefficients_are_the_airframes_and_its_lift_factor():
    K, CD0, CdL, CLmin, k = POLAR
    assert K == 2.0 * AIRFRAME.mass_kg * G_MPS2 / (RHO_SEA_LEVEL_KGPM3 * AIRFRAME.wing_area_m2)
    assert (CD0, CdL, CLmin, k) == (AIRFRAME.CD0, AIRFRAME.CdL, AIRFRAME.CLmin, AIRFRAME.induced_k)


def test_the_polar_sink_is_the_turns_drag_over_lift_times_the_airspeed():
    V, mu = 17.0, 30.0 * RAD_PER_DEG
    CL = 2.0 * AIRFRAME.weight_N() / (RHO_SEA_LEVEL_KGPM3 * AIRFRAME.wing_area_m2 * V * V * math.cos(mu))
    CD = AIRFRAME.drag_coefficient(CL, 0.0)
    expected = V * math.sin(math.atan(CD / (CL * math.cos(mu))))
    assert polar_sink_mps(V, mu, *POLAR) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize(("V_mps", "bank_deg"), [(10.0, 30.0), (12.0, 20.0), (14.0, 45.0), (17.0, 0.0)])
def test_the_polar_sink_is_the_point_mass_drag_law_to_the_bit(V_mps, bank_deg):
    # MODELS.md §3 at beta = 0: CD = CD0 + CdL (CL - CLmin)^2 + k (CL^2), the induced term as the point
    # mass's drag_polar rounds it, at the turn's CL = K / (V^2 cos mu); the sink is V sin(atan2(CD,
    # CL cos mu)). The first three points are where k (CL CL) and (k CL) CL give sinks a bit apart, so a
    # copy of the drag law that multiplies in another order fails here.
    K, CD0, CdL, CLmin, k = POLAR
    mu = bank_deg * RAD_PER_DEG
    CL = K / (V_mps * V_mps * math.cos(mu))
    CD = CD0 + CdL * (CL - CLmin) * (CL - CLmin) + k * (CL * CL)
    assert CD == AIRFRAME.drag_coefficient(CL, 0.0)
    assert polar_sink_mps(V_mps, mu, *POLAR) == V_mps * math.sin(math.atan2(CD, CL * math.cos(mu)))


@pytest.mark.parametrize("alpha_deg", [2.0, 4.1, 7.0, 10.0])
@pytest.mark.parametrize("bank_deg", [0.0, 25.0, 45.0, -30.0])
def test_netto_is_zero_in_a_steady_glide_through_still_air(alpha_deg, bank_deg):
    # In a steady glide the energy rate is minus the sink; the polar drops cos(gamma) from the lift
    # balance, so netto is off by a few times the sink times 1 - cos(gamma) (0.4 % of it at best glide).
    glide = steady_glide(AIRFRAME, alpha_deg * RAD_PER_DEG, bank_deg * RAD_PER_DEG)
    netto = netto_mps(-glide.sink_mps, glide.airspeed_mps, bank_deg * RAD_PER_DEG, *POLAR)
    bound = 3.0 * glide.sink_mps * (1.0 - math.cos(glide.gamma_rad))
    assert abs(netto) <= bound


@pytest.mark.parametrize("updraft_mps", [0.0, 1.5, -0.8])
def test_netto_reads_the_updraft_of_uniformly_rising_air(updraft_mps):
    # Uniformly rising air carries the glider up at its speed without changing the air-relative
    # motion: once the glide has settled, netto is the updraft.
    glider = PointMassGlider(AIRFRAME, UniformWind(up_mps=updraft_mps))
    alpha = AIRFRAME.best_glide_alpha_rad()
    glide = steady_glide(AIRFRAME, alpha, 0.0)
    hold = AirRelativeAlpha(alpha)  # Beeler's alpha is inertial: hold it relative to the air
    state = glider.reset(InitialState(0.0, 0.0, 300.0, glide.V_mps, 0.0, glide.gamma_rad, alpha))
    for _ in range(12000):  # 120 s: the lightly damped phugoid has settled to millimetres per second
        state = glider.step(Command(alpha_rad=hold.alpha_rad(state), beta_rad=0.0, mu_rad=0.0), 0.01)
    netto = netto_mps(state.energy_rate_mps, state.airspeed_mps, state.mu_rad, *POLAR)
    assert netto == pytest.approx(updraft_mps, abs=0.01)


def test_a_jsbsim_twin_reads_the_polar_of_the_airframe_it_copies():
    class Twin:
        twin_of = "beeler_glider"

    assert PolarCoefficients.of(Twin()).as_tuple() == POLAR


def test_an_airframe_without_a_beeler_polar_is_refused_by_name():
    from soarlab.errors import ParameterError

    class Full:
        name = "sgs126"
        twin_of = None

    with pytest.raises(ParameterError, match="sgs126"):
        PolarCoefficients.of(Full())
    with pytest.raises(ParameterError, match="sgs126"):
        PolarCoefficients.airframe_of(Full())
