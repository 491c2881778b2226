"""The oracle: its steady turn is the polar's, its updraft is Allen's, its circle is the profile's
optimum, and its thermal table is the field's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.atmosphere import allen
from soarlab.atmosphere.field import Thermal, ThermalField
from soarlab.control.alpha import AirRelativeAlpha
from soarlab.control.oracle import (
    O_CL_HI,
    O_CL_LO,
    O_MU_HI,
    O_MU_LO,
    O_N_CL,
    O_N_MU,
    T_BIRTH,
    T_C,
    T_DEATH,
    T_VX,
    T_X,
    T_Y,
    Oracle,
    OracleConfig,
    best_circle,
    steady_turn,
    thermal_updraft_mps,
)
from soarlab.errors import ParameterError
from soarlab.polar import steady_glide
from soarlab.units import G_MPS2, RAD_PER_DEG

AIRFRAME = BeelerAirframe()
PARAMETERS = OracleConfig().parameters(0.001, AIRFRAME)
POLAR = (PARAMETERS[16], AIRFRAME.CD0, AIRFRAME.CdL, AIRFRAME.CLmin, AIRFRAME.induced_k)


@pytest.mark.parametrize("alpha_deg", [4.1, 6.0, 8.0])
@pytest.mark.parametrize("bank_deg", [15.0, 30.0, 50.0])
def test_the_steady_turn_is_the_polars_helix(alpha_deg, bank_deg):
    alpha, mu = alpha_deg * RAD_PER_DEG, bank_deg * RAD_PER_DEG
    expected = steady_glide(AIRFRAME, alpha, mu)
    V, sink, radius = steady_turn(AIRFRAME.lift_coefficient(alpha), mu, *POLAR)
    assert (V, sink, radius) == (
        pytest.approx(expected.V_mps, rel=1e-12),
        pytest.approx(expected.sink_mps, rel=1e-12),
        pytest.approx(expected.turn_radius_m, rel=1e-12),
    )


@pytest.mark.parametrize(("alpha_deg", "bank_deg"), [(7.0, 0.0), (7.0, 30.0), (7.0, 45.0), (4.1, 20.0)])
def test_the_steady_turn_is_the_point_mass_drag_law_to_the_bit(alpha_deg, bank_deg):
    # MODELS.md §3 at beta = 0, written out: CD = CD0 + CdL (CL - CLmin)^2 + k (CL^2) (the point mass's
    # drag_polar), gamma = -atan2(CD, CL cos mu), V^2 = K cos(gamma) / (CL cos mu), sink = -V sin(gamma),
    # r = V^2 cos(gamma) / (g |tan mu|). At alpha 7 deg k (CL CL) and (k CL) CL give sinks a bit apart, so
    # a copy of the drag law that multiplies in another order fails here.
    K, CD0, CdL, CLmin, k = POLAR
    CL, mu = AIRFRAME.lift_coefficient(alpha_deg * RAD_PER_DEG), bank_deg * RAD_PER_DEG
    CD = CD0 + CdL * (CL - CLmin) * (CL - CLmin) + k * (CL * CL)
    assert CD == AIRFRAME.drag_coefficient(CL, 0.0)
    gamma = -math.atan2(CD, CL * math.cos(mu))
    V = math.sqrt(K * math.cos(gamma) / (CL * math.cos(mu)))
    radius = math.inf if bank_deg == 0.0 else V * V * math.cos(gamma) / (G_MPS2 * abs(math.tan(mu)))
    assert steady_turn(CL, mu, *POLAR) == (V, -V * math.sin(gamma), radius)


def test_a_jsbsim_twin_flies_the_polar_of_the_airframe_it_copies_and_a_full_model_is_refused():
    class Twin:
        twin_of = "beeler_glider"

    class Full:
        name = "sgs126"
        twin_of = None

    assert np.array_equal(OracleConfig().parameters(0.001, Twin()), PARAMETERS)
    with pytest.raises(ParameterError, match=r"oracle needs a Beeler polar.*sgs126"):
        OracleConfig().parameters(0.001, Full())


@pytest.mark.parametrize("z_m", [50.0, 300.0, 900.0, 1300.0])
@pytest.mark.parametrize("r_m", [0.0, 20.0, 45.0, 120.0, 400.0])
def test_the_updraft_is_allens_thermal_times_its_life(r_m, z_m):
    expected = 0.7 * float(allen.thermal_updraft_mps(r_m, z_m, 2.5, 1400.0))
    assert thermal_updraft_mps(r_m, z_m, 2.5, 1400.0, 0.7) == pytest.approx(expected, rel=1e-15, abs=1e-300)


@pytest.mark.parametrize(("z_m", "w_star_mps", "zi_m"), [(300.0, 2.56, 1401.0), (250.0, 2.56, 3000.0)])
def test_the_chosen_circle_is_the_profiles_best_over_a_four_times_finer_grid(z_m, w_star_mps, zi_m):
    # The optimum written out: every (bank, CL) of a grid four times finer than the oracle's (so it holds
    # the oracle's points), the polar's steady helix and Allen's updraft at its radius.
    n_mu, n_CL = 4 * (int(PARAMETERS[O_N_MU]) - 1) + 1, 4 * (int(PARAMETERS[O_N_CL]) - 1) + 1
    mus = np.linspace(PARAMETERS[O_MU_LO], PARAMETERS[O_MU_HI], n_mu)
    CLs = np.linspace(PARAMETERS[O_CL_LO], PARAMETERS[O_CL_HI], n_CL)
    climbs = np.empty((n_mu, n_CL))
    for i, mu in enumerate(mus):
        for j, CL in enumerate(CLs):
            glide = steady_glide(AIRFRAME, AIRFRAME.alpha_for_CL(CL), mu)
            w = float(allen.thermal_updraft_mps(glide.turn_radius_m, z_m, w_star_mps, zi_m))
            climbs[i, j] = w - glide.sink_mps
    i, j = np.unravel_index(np.argmax(climbs), climbs.shape)
    climb, CL, mu, _ = best_circle(z_m, w_star_mps, zi_m, 1.0, PARAMETERS)
    assert climb <= climbs[i, j] + 1e-9  # no better than the best of the finer grid ...
    assert climb >= climbs[i, j] - 0.02  # ... and within 2 cm/s of it (the surface is flat at its top)
    assert abs(mu - mus[i]) <= (mus[1] - mus[0]) * 4 and abs(CL - CLs[j]) <= (CLs[1] - CLs[0]) * 4
    assert climb > 0.0  # these thermals can be soared


def test_the_table_is_the_fields_thermals_now():
    thermals = (
        Thermal(x0_m=100.0, y0_m=-50.0, vx_mps=0.4, vy_mps=-0.2, t_birth_s=-10.0, t_life_s=300.0, xi=0.5),
        Thermal(x0_m=-300.0, y0_m=200.0, t_birth_s=5.0, t_off_s=10.0, t_life_s=200.0),
    )
    field = ThermalField(
        0, thermal_seed=np.random.SeedSequence(1), noise_seed=np.random.SeedSequence(2), scripted=thermals,
        arena_radius_m=550.0,
    )  # fmt: skip
    oracle = Oracle(
        OracleConfig(),
        alpha_policy=AirRelativeAlpha(0.07),
        control_dt_s=0.001,
        airframe=AIRFRAME,
        field=field,
    )
    table = oracle.thermal_table(40.0)
    snap = field.thermals_at(40.0)
    assert table.shape == (2, 9)
    np.testing.assert_array_equal(table[:, T_X], snap.x_m)
    np.testing.assert_array_equal(table[:, T_Y], snap.y_m)
    np.testing.assert_array_equal(table[:, T_C], snap.c)
    assert (
        table[0, T_X] == pytest.approx(100.0 + 0.4 * (40.0 + 10.0)) and table[0, T_VX] == 0.4
    )  # x0 at birth
    assert list(table[:, T_BIRTH]) == [-10.0, 5.0]
    assert list(table[:, T_DEATH]) == [th.t_death_s for th in thermals]


def test_without_a_field_it_says_how_to_give_it_one():
    policy = AirRelativeAlpha(0.07)
    oracle = Oracle(OracleConfig(), alpha_policy=policy, control_dt_s=0.001, airframe=AIRFRAME)
    with pytest.raises(ParameterError, match="bind_field"):
        oracle.thermal_table(0.0)


@pytest.mark.parametrize(("key", "value"), [("bank_min_deg", 70.0), ("n_CL", 1), ("horizon_s", 0.0)])
def test_a_bad_parameter_is_named(key, value):
    with pytest.raises(ParameterError, match=key):
        OracleConfig(**{key: value})


def test_the_grid_stays_below_the_stall_by_its_margin():
    assert PARAMETERS[O_CL_HI] == AIRFRAME.lift_coefficient(AIRFRAME.alpha_max_rad - 4.0 * RAD_PER_DEG)
    assert PARAMETERS[O_CL_LO] == AIRFRAME.best_glide_CL()
    assert np.isfinite(PARAMETERS).all()
