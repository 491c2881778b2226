"""ekf_thermal: its filter step against a step worked by hand, its circle law, its entry and its inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.control.alpha import ConstantAlpha
from soarlab.control.ekf_thermal import (
    CRUISE,
    GOLDEN_FRACTION,
    M_ALPHA_0,
    M_COURSE,
    M_MODE,
    M_RESYNC,
    M_SPIRAL_R2,
    M_SPIRAL_SIGN,
    M_X,
    PAPER_RING_RADIUS_M,
    PARAMETERS,
    THERMAL,
    EkfThermal,
    EkfThermalConfig,
    circle_bank_target,
    ekf_update,
    min_sink_alpha_rad,
)
from soarlab.control.variometer import PolarCoefficients, polar_sink_mps
from soarlab.errors import ParameterError
from soarlab.units import G_MPS2, RAD_PER_DEG

from .conftest import make_state

AIRFRAME = BeelerAirframe()


def _hand_step(x, P, z, px, py, drift, q_w, q_xy, r_var):
    """The EKF step written out: predict, a Jacobian by central differences (not the kernel's analytic
    one), gain, update; the covariance as (I - K H) P, which equals P - K (P H')' for symmetric P."""
    x = np.array(x, dtype=float)
    x[2:] += drift
    P = np.array(P, dtype=float) + np.diag([q_w, q_xy, q_xy, q_xy])

    def h(s):
        return s[0] * math.exp(-((s[2] - px) ** 2 + (s[3] - py) ** 2) / s[1] ** 2)

    H = np.empty(4)
    for i in range(4):
        step = 1e-6 * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += step
        down[i] -= step
        H[i] = (h(up) - h(down)) / (2.0 * step)
    S = H @ P @ H + r_var
    K = P @ H / S
    x_new = x + K * (z - h(x))
    P_new = (np.eye(4) - np.outer(K, H)) @ P
    return x_new, P_new, h(x)


def test_one_filter_step_is_the_extended_kalman_update_worked_by_hand():
    x0 = [1.8, 70.0, 25.0, -12.0]
    P0 = np.diag([0.0049, 400.0, 400.0, 400.0])
    P0[2, 3] = P0[3, 2] = 30.0  # a correlation, so the off-diagonal terms count too
    z, px, py, drift = 1.1, 3.0, 4.0, np.array([0.01, -0.02])
    q_w, q_xy, r_var = 0.001**2, 0.03**2, 0.45**2
    X, P = np.array(x0), P0.ravel().copy()
    predicted = ekf_update(X, P, z, px, py, drift[0], drift[1], q_w, q_xy, r_var, 10.0)
    x_hand, P_hand, w_hand = _hand_step(x0, P0, z, px, py, drift, q_w, q_xy, r_var)
    assert predicted == pytest.approx(w_hand, rel=1e-12)
    np.testing.assert_allclose(X, x_hand, rtol=1e-7)
    np.testing.assert_allclose(P.reshape(4, 4), P_hand, rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(P.reshape(4, 4), P.reshape(4, 4).T)  # symmetrised


def test_the_radius_estimate_stops_at_its_floor():
    X = np.array([2.0, 12.0, 0.0, 0.0])
    P = np.diag([0.0049, 400.0, 400.0, 400.0]).ravel()
    # Air rising where a wide thermal would not put it: the update shrinks R below the floor.
    ekf_update(X, P, 0.0, 14.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 10.0)
    assert X[1] == 10.0


@pytest.mark.parametrize("radius_m", [30.0, 51.0])
@pytest.mark.parametrize("turn", [1.0, -1.0])
def test_on_the_circle_and_along_it_the_bank_is_the_coordinated_turns(radius_m, turn):
    V, theta = 17.0, 0.7  # the glider's bearing from the centre (north = 0)
    x, y = 100.0 + radius_m * math.cos(theta), -50.0 + radius_m * math.sin(theta)
    chi = theta + turn * 0.5 * math.pi  # the tangent, turning right (+1) or left (-1)
    bank = circle_bank_target(x, y, chi, V, 100.0, -50.0, radius_m, turn, 1.0, 0.5, 1.2)
    assert bank == pytest.approx(turn * math.atan(V * V / (G_MPS2 * radius_m)), rel=1e-12)


def test_outside_the_circle_it_turns_in_harder_and_inside_less():
    V, r = 17.0, 50.0
    on = circle_bank_target(r, 0.0, 0.5 * math.pi, V, 0.0, 0.0, r, 1.0, 1.0, 0.5, 1.2)
    out = circle_bank_target(1.5 * r, 0.0, 0.5 * math.pi, V, 0.0, 0.0, r, 1.0, 1.0, 0.5, 1.2)
    inside = circle_bank_target(0.5 * r, 0.0, 0.5 * math.pi, V, 0.0, 0.0, r, 1.0, 1.0, 0.5, 1.2)
    assert inside < on < out


def _controller(**params) -> EkfThermal:
    return EkfThermal(
        EkfThermalConfig(**params), alpha_policy=ConstantAlpha(0.07), control_dt_s=0.01, airframe=AIRFRAME
    )


def test_in_still_air_it_cruises_wings_level():
    controller = _controller()
    V = 15.94
    sink = polar_sink_mps(V, 0.0, *PolarCoefficients.of(AIRFRAME).as_tuple())
    command = controller.reset(make_state(V_mps=V, energy_rate_mps=-sink))
    for k in range(1, 3001):  # 30 s
        command = controller.act(make_state(0.01 * k, x_m=V * 0.01 * k, V_mps=V, energy_rate_mps=-sink))
        assert controller.memory[M_MODE] == CRUISE
    assert command.mu_rad == 0.0


def test_it_enters_after_the_minimum_cruise_when_netto_beats_the_thermalling_sink_by_vspeed():
    # Netto 2 m/s: with the 30 deg thermalling sink at 15.94 m/s (0.83 m/s) the trigger clears
    # vspeed 0.7 once its filter has risen past 1.53 m/s; the filter starts from the first reading.
    controller = _controller()
    polar = PolarCoefficients.of(AIRFRAME).as_tuple()
    V, netto = 15.94, 2.0
    rate = netto - polar_sink_mps(V, 0.0, *polar)
    controller.reset(make_state(V_mps=V, energy_rate_mps=rate))
    entered = None
    for k in range(1, 2001):
        t = 0.01 * k
        controller.act(make_state(t, x_m=V * t, V_mps=V, chi_rad=0.3, energy_rate_mps=rate))
        if controller.memory[M_MODE] == THERMAL:
            entered = t
            break
    assert entered == pytest.approx(10.0, abs=0.011)  # SOAR_MIN_CRSE_S: the trigger is long past
    # The start is the trigger value, INITIAL_THERMAL_RADIUS and a centre SOAR_DIST_AHEAD ahead; the
    # entry step's first update then moves it by its gain times a small innovation (the reading, 2 m/s,
    # against 2 exp(-5^2 / 80^2)), under a millimetre per second and a decimetre.
    W, R, x, y = controller.memory[M_X : M_X + 4]
    assert W == pytest.approx(netto, abs=1e-3)
    assert R == pytest.approx(80.0, abs=0.1)
    assert x == pytest.approx(V * entered + 5.0 * math.cos(0.3), abs=0.1)
    assert y == pytest.approx(5.0 * math.sin(0.3), abs=0.1)


def test_the_parameters_carry_ardupilots_noise_as_variances_and_the_rates_per_period():
    controller = _controller()
    p = dict(zip(PARAMETERS, controller.parameters, strict=True))
    assert p["q_strength_var"] == 0.001**2 and p["q_position_var"] == 0.03**2 and p["r_var"] == 0.45**2
    assert p["ekf_steps"] == 2.0  # 50 Hz at a 100 Hz control rate
    assert p["max_bank_step_rad"] == pytest.approx(20.0 * RAD_PER_DEG * 0.01)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("r_mps", 0.0), ("thermal_bank_deg", 85.0), ("min_cruise_s", -1.0), ("height_margin_m", -1.0),
        ("thermal_stall_margin_deg", 0.0), ("alpha_rate_dps", -1.0), ("cruise", "zigzag"),
        ("climb_exit_mps", math.inf), ("climb_exit_mps", "-inf"), ("cruise_speed", "fast"),
        ("ring_radius_m", 0.0), ("ring_radius_m", math.nan), ("spiral_spacing_m", 0.0),
        ("spiral_inner_m", -1.0), ("spiral_outer_m", math.inf),
    ],
)  # fmt: skip
def test_a_bad_parameter_is_named(key, value):
    with pytest.raises(ParameterError, match=key):
        EkfThermalConfig(**{key: value})


def _enter(controller: EkfThermal, V: float = 15.94, netto: float = 2.0) -> float:
    """Cruise in rising air until the controller enters; the entry time."""
    rate = netto - polar_sink_mps(V, 0.0, *PolarCoefficients.of(AIRFRAME).as_tuple())
    controller.reset(make_state(V_mps=V, energy_rate_mps=rate))
    for k in range(1, 2001):
        t = 0.01 * k
        controller.act(make_state(t, x_m=V * t, V_mps=V, energy_rate_mps=rate))
        if controller.memory[M_MODE] == THERMAL:
            return t
    raise AssertionError("never entered")


def test_by_default_the_circle_holds_the_alpha_policys_alpha():
    controller = _controller()
    _enter(controller)
    command = controller.act(make_state(10.5, V_mps=15.94, energy_rate_mps=1.0))
    assert command.alpha_rad == 0.07  # ConstantAlpha(0.07): ArduPilot's SOAR_THML_ARSPD = 0


def test_a_thermalling_alpha_is_reached_at_the_alpha_rate_in_the_circle_and_left_in_cruise():
    # 3 deg below the stall limit, reached from 0.07 rad at 1 deg/s (0.01 deg per 10 ms period).
    controller = _controller(thermal_stall_margin_deg=3.0, alpha_rate_dps=1.0)
    target = AIRFRAME.alpha_max_rad - 3.0 * RAD_PER_DEG
    entered = _enter(controller)
    assert controller.memory[M_ALPHA_0] == pytest.approx(0.07 + 0.01 * RAD_PER_DEG, abs=1e-12)
    steps = math.ceil((target - 0.07) / (0.01 * RAD_PER_DEG)) + 5
    for k in range(1, steps + 1):
        command = controller.act(make_state(entered + 0.01 * k, V_mps=15.94, energy_rate_mps=1.0))
    assert controller.memory[M_MODE] == THERMAL
    assert command.alpha_rad == pytest.approx(target, abs=1e-12)
    controller.pause()  # the guard flies: back in cruise the policy's alpha again
    command = controller.act(make_state(entered + 0.01 * (steps + 1), V_mps=15.94))
    assert controller.memory[M_MODE] == CRUISE and command.alpha_rad == 0.07


def test_search_legs_turn_off_the_course_at_each_hand_back_by_the_golden_sequence():
    # Leg k's course is the course at the hand-back plus asin(frac(k (sqrt 5 - 1) / 2)): the chord from
    # the arena's edge towards its centre is turned to pass frac(...) radii from the centre, so the legs'
    # distances from the centre spread evenly over [0, 1) radii, as lines that cover a disc evenly do.
    controller = _controller(cruise="search")
    controller.reset(make_state(V_mps=15.94, chi_rad=0.2))
    assert controller.memory[M_COURSE] == pytest.approx(0.2)  # leg 0: the start, no offset
    for k in (1, 2, 3):
        controller.pause()
        controller.act(make_state(float(k), V_mps=15.94, chi_rad=0.2))
        offset = math.asin((k * GOLDEN_FRACTION) % 1.0)
        assert controller.memory[M_COURSE] == pytest.approx(0.2 + offset, abs=1e-12)
    assert math.asin(GOLDEN_FRACTION) == pytest.approx(38.17 * RAD_PER_DEG, abs=1e-4)
    # It banks right towards the course, at most the thermalling bank (30 deg), and the bank then
    # moves at the roll rate: here the course error is asin(frac(3 phi)) = 58.6 deg.
    assert controller.memory[M_RESYNC] == 0.0
    mu = 0.0
    for k in range(1, 400):
        mu = controller.act(make_state(3.0 + 0.01 * k, V_mps=15.94, chi_rad=0.2)).mu_rad
    assert mu == pytest.approx(30.0 * RAD_PER_DEG)
    straight = _controller()
    straight.reset(make_state(V_mps=15.94, chi_rad=0.2))
    straight.pause()
    assert straight.act(make_state(1.0, V_mps=15.94, chi_rad=0.2)).mu_rad == 0.0


def test_the_minimum_sink_alpha_is_the_exact_polars_minimum_sink():
    # The oracle: soarlab.polar's exact steady glide, minimised over alpha by its own golden search.
    # The variometer's polar drops cos(gamma) from the lift balance (gamma is 2.7 deg at minimum sink),
    # which moves the minimum by a few thousandths of a degree.
    from soarlab.polar import analytic_polar, steady_glide

    exact = analytic_polar(AIRFRAME, []).min_sink
    alpha = min_sink_alpha_rad(AIRFRAME)
    assert alpha == pytest.approx(exact.alpha_rad, abs=0.01 * RAD_PER_DEG)
    assert steady_glide(AIRFRAME, alpha).sink_mps == pytest.approx(exact.sink_mps, rel=1e-6)
    # Slower than best glide and below the stall limit (the polar's minimum is inside the range).
    assert AIRFRAME.best_glide_alpha_rad() < alpha < AIRFRAME.alpha_max_rad - RAD_PER_DEG


def test_a_minimum_sink_cruise_holds_that_alpha_in_cruise_and_the_thermalling_alpha_in_the_circle():
    controller = _controller(cruise_speed="min_sink", thermal_stall_margin_deg=4.0, alpha_rate_dps=1.0)
    target = min_sink_alpha_rad(AIRFRAME)
    V = 15.94
    sink = polar_sink_mps(V, 0.0, *PolarCoefficients.of(AIRFRAME).as_tuple())
    controller.reset(make_state(V_mps=V, energy_rate_mps=-sink))
    steps = math.ceil((target - 0.07) / (0.01 * RAD_PER_DEG)) + 5  # from 0.07 rad at 0.01 deg a period
    for k in range(1, steps + 1):
        command = controller.act(make_state(0.01 * k, x_m=V * 0.01 * k, V_mps=V, energy_rate_mps=-sink))
    assert controller.memory[M_MODE] == CRUISE
    assert command.alpha_rad == pytest.approx(target, abs=1e-12)
    assert command.mu_rad == 0.0  # straight cruise: wings level
    default = _controller(thermal_stall_margin_deg=4.0)
    default.reset(make_state(V_mps=V))
    assert default.act(make_state(0.01, V_mps=V)).alpha_rad == 0.07  # the policy's alpha by default


@pytest.mark.parametrize("ring_m", [PAPER_RING_RADIUS_M, 250.0])
def test_on_the_search_ring_it_banks_the_rings_coordinated_turn(ring_m):
    # On the ring round the arena's centre (the origin), along its right-hand tangent, the bank settles
    # at the coordinated turn of that circle, atan(V^2 / (g r)): 4.7 deg on the 389 m ring at 15.94 m/s.
    controller = _controller(cruise="ring", ring_radius_m=ring_m)
    V, theta = 15.94, 1.1
    x, y, chi = ring_m * math.cos(theta), ring_m * math.sin(theta), theta + 0.5 * math.pi
    controller.reset(make_state(x_m=x, y_m=y, V_mps=V, chi_rad=chi))
    for k in range(1, 201):
        mu = controller.act(make_state(0.01 * k, x_m=x, y_m=y, V_mps=V, chi_rad=chi)).mu_rad
    assert mu == pytest.approx(math.atan(V * V / (G_MPS2 * ring_m)), rel=1e-12)
    assert PAPER_RING_RADIUS_M**2 == pytest.approx(0.5 * 550.0**2)  # half the arena's area inside
    # Near the centre, heading 135 deg off the course it wants (45 deg right of the bearing out, since
    # the law aims 45 deg outward of the tangent there), it turns left at the thermalling bank, its limit.
    far = _controller(cruise="ring", ring_radius_m=ring_m)
    far.reset(make_state(x_m=1.0, V_mps=V, chi_rad=math.pi))
    for k in range(1, 401):
        mu = far.act(make_state(0.01 * k, x_m=1.0, V_mps=V, chi_rad=math.pi)).mu_rad
    assert mu == pytest.approx(-30.0 * RAD_PER_DEG)


def test_the_search_spiral_sweeps_its_spacing_per_turn_out_to_its_bound_and_back():
    # An Archimedean spiral of spacing s per turn has dr/ds = s / (2 pi r), so r^2 grows by s / pi per
    # metre flown: 80 m spacing at 15 m/s, 0.01 s periods, adds 80 * 0.15 / pi = 3.8197 m^2 a period.
    spacing, V, dt = 80.0, 15.0, 0.01
    controller = _controller(cruise="spiral", spiral_spacing_m=spacing, spiral_inner_m=40.0,
                             spiral_outer_m=60.0)  # fmt: skip
    m = controller.memory
    controller.reset(make_state(x_m=30.0, y_m=40.0, V_mps=V, chi_rad=0.0))  # 50 m out: within bounds
    assert m[M_SPIRAL_R2] == pytest.approx(50.0**2 + spacing * V * dt / math.pi, rel=1e-15)
    assert m[M_SPIRAL_SIGN] == 1.0  # a first start spirals outwards
    r2 = [m[M_SPIRAL_R2]]
    for k in range(1, 400):
        controller.act(make_state(k * dt, x_m=30.0, y_m=40.0, V_mps=V, chi_rad=0.0))
        r2.append(m[M_SPIRAL_R2])
    steps = np.diff(r2)
    per_period = spacing * V * dt / math.pi
    # Out to 60 m (3600 m^2), then in: every step +-s V dt / pi but the one that stops at the bound.
    outward = math.floor((60.0**2 - r2[0]) / per_period)
    np.testing.assert_allclose(steps[:outward], per_period, rtol=1e-9)
    assert max(r2) == 60.0**2 and r2[outward + 1] == 60.0**2 and m[M_SPIRAL_SIGN] == -1.0
    assert 0.0 < steps[outward] < per_period
    np.testing.assert_allclose(steps[outward + 1 : outward + 100], -per_period, rtol=1e-9)
    # A hand-back of the guard puts the spiral where the glider is, clamped to the bounds: 10 m out is
    # inside the 40 m bound, and the inward sweep it was on turns outwards there.
    assert m[M_SPIRAL_SIGN] == -1.0
    controller.pause()
    controller.act(make_state(4.0, x_m=10.0, V_mps=V))
    assert m[M_SPIRAL_R2] == 40.0**2 and m[M_SPIRAL_SIGN] == 1.0
    # On its circle it banks the coordinated turn of the spiral's radius there: with the radius held
    # (spacing tiny), atan(V^2 / (g r)) on the 45 m circle, along its right-hand tangent.
    held = _controller(cruise="spiral", spiral_spacing_m=1e-12, spiral_inner_m=40.0, spiral_outer_m=60.0)
    x, y, chi = 45.0 * math.cos(0.3), 45.0 * math.sin(0.3), 0.3 + 0.5 * math.pi
    held.reset(make_state(x_m=x, y_m=y, V_mps=V, chi_rad=chi))
    for k in range(1, 201):
        mu = held.act(make_state(0.01 * k, x_m=x, y_m=y, V_mps=V, chi_rad=chi)).mu_rad
    assert mu == pytest.approx(math.atan(V * V / (G_MPS2 * 45.0)), rel=1e-9)
