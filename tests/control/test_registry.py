"""Controllers by name, their parameter checks, and one closed loop with the point mass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.aircraft.base import Command, InitialState, UniformWind
from soarlab.aircraft.point_mass import PointMassGlider
from soarlab.control.alpha import AirRelativeAlpha, ConstantAlpha, GammadotDamping
from soarlab.control.arena import ArenaGuard
from soarlab.control.base import Controller
from soarlab.control.baselines import ClimbRule, FixedBank, Straight
from soarlab.control.q_lambda import QLambdaController
from soarlab.control.q_learning import QLearningController
from soarlab.control.registry import build_controller, controller_names
from soarlab.errors import ParameterError
from soarlab.seeding import generator

AIRFRAME = BeelerAirframe()


def build(name, params=None, **kwargs):
    kwargs.setdefault("airframe", AIRFRAME)
    kwargs.setdefault("rng", generator(0, "exploration"))
    kwargs.setdefault("control_dt_s", 0.001)
    return build_controller(name, params, **kwargs)


def test_every_name_builds_a_controller_with_the_best_glide_alpha(state_factory):
    assert controller_names() == ["climb_rule", "fixed_bank", "qlambda", "qlearning", "straight"]
    kinds = {
        "qlearning": QLearningController,
        "qlambda": QLambdaController,
        "straight": Straight,
        "fixed_bank": FixedBank,
        "climb_rule": ClimbRule,
    }
    for name in controller_names():
        c = build(name)
        assert isinstance(c, kinds[name]) and isinstance(c, Controller)
        command = c.reset(state_factory(0.0))
        assert command.alpha_rad == AIRFRAME.best_glide_alpha_rad()
        assert isinstance(c.alpha_policy, ConstantAlpha)


def test_parameters_reach_the_controller():
    c = build("qlearning", {"epsilon": 0.2, "reading": "per_action", "dmu_deg": 0.01})
    assert c.config.epsilon == 0.2 and c.reading == "per_action" and c.theta.shape == (9, 15)
    assert build("fixed_bank", {"bank_deg": 30}).config.bank_deg == 30.0
    assert build("climb_rule", {"smoothing_tau_s": 5}).config.smoothing_tau_s == 5.0


def test_alpha_policy_choices(state_factory):
    damped = build("straight", alpha_mode="damped", alpha_rad=0.05, alpha_damping_gain_s=0.3)
    assert isinstance(damped.alpha_policy, GammadotDamping)
    assert damped.act(state_factory(0.0, gammadot_radps=0.1)).alpha_rad == pytest.approx(0.05 - 0.03)
    held = build("fixed_bank", airframe=None, alpha_rad=0.06)
    assert held.reset(state_factory(0.0)).alpha_rad == 0.06
    air = build("climb_rule", alpha_mode="air_relative")
    assert isinstance(air.alpha_policy, AirRelativeAlpha)
    assert air.reset(state_factory(0.0)).alpha_rad == pytest.approx(
        AIRFRAME.best_glide_alpha_rad(), abs=1e-15
    )


@pytest.mark.parametrize(
    ("name", "params", "kwargs", "match"),
    [
        ("glider_pilot", {}, {}, "glider_pilot"),
        ("qlearning", {"epsilonn": 0.1}, {}, "epsilonn"),
        ("qlearning", {"epsilon": 1.5}, {}, "epsilon"),
        ("qlearning", {"learning_rate": -1.0}, {}, "learning_rate"),
        ("qlearning", {"discount": 1.0}, {}, "discount"),
        ("qlearning", {"reading": "sideways"}, {}, "sideways"),
        ("qlearning", {}, {"rng": None}, "rng"),
        ("straight", {"bank_deg": 10.0}, {}, "bank_deg"),
        ("fixed_bank", {"bank_deg": -95.0}, {}, "bank_deg"),
        ("climb_rule", {"smoothing_tau_s": -1.0}, {}, "smoothing_tau_s"),
        ("straight", {}, {"airframe": None}, "alpha_rad"),
        ("straight", {}, {"alpha_mode": "pid"}, "alpha_mode"),
        ("straight", {}, {"alpha_damping_gain_s": 0.2}, "alpha_damping_gain_s"),
        ("straight", {}, {"alpha_mode": "air_relative", "alpha_damping_gain_s": 0.2}, "alpha_damping_gain_s"),
        ("straight", {}, {"control_dt_s": 0.0}, "control_dt_s"),
    ],
)
def test_bad_input_is_named(name, params, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        build(name, params, **kwargs)


def fly_closed_loop(seed: int, steps: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """Point mass in a 1 m/s updraft, Q-learner at 1 kHz inside the arena guard."""
    glider = PointMassGlider(AIRFRAME, UniformWind(up_mps=1.0))
    learner = build("qlearning", {"epsilon": 0.1, "dmu_deg": 0.01}, rng=generator(seed, "exploration"))
    guard = ArenaGuard(learner, control_dt_s=0.001)
    state = glider.reset(InitialState(z_m=300.0, V_mps=15.0))
    command = guard.reset(state)
    rewards = []
    for _ in range(steps):
        state = glider.step(command, 0.001)
        command = guard.act(state)
        rewards.append(guard.log_fields()["reward_mps"])
    return np.array(rewards), learner.theta


def test_closed_loop_is_deterministic():
    """Same seed, same flight, bit for bit; another seed, another flight. The rewards lie in a band
    around 1 m/s of updraft minus the best-glide sink V CD / CL (about 0.7 m/s, from the airframe),
    +-50 % for the phugoid excited by the 15 m/s start."""
    r1, theta1 = fly_closed_loop(7)
    r2, theta2 = fly_closed_loop(7)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(theta1, theta2)
    r3, _ = fly_closed_loop(8)
    assert not np.array_equal(r1, r3)
    CL = AIRFRAME.best_glide_CL()
    sink = AIRFRAME.steady_airspeed_mps(CL) * AIRFRAME.drag_coefficient(CL, 0.0) / CL
    assert np.all((r1 > 1.0 - 1.5 * sink) & (r1 < 1.0 - 0.5 * sink))


def test_finite_difference_reward_matches_the_model_energy_rate():
    """The learner only sees states; here the glider flies a held command (a 10 deg bank in a 1 m/s
    updraft) and the learner's reward (E(t + dt) - E(t)) / dt must equal the model's rate at the
    midpoint, approximated by the mean of the two end rates: the difference is the trapezoid error
    dt^2 E'(3) / 12 plus an O(dt^2) midpoint term, far below 1e-7 m/s at dt = 1 ms."""
    glider = PointMassGlider(AIRFRAME, UniformWind(up_mps=1.0))
    learner = build("qlearning", {"epsilon": 0.0})
    held = Command(AIRFRAME.best_glide_alpha_rad(), 0.0, math.radians(10.0))
    state = glider.reset(InitialState(z_m=300.0, V_mps=15.0, mu_rad=held.mu_rad))
    learner.reset(state)
    for _ in range(500):
        previous = state
        state = glider.step(held, 0.001)
        learner.act(state)
        midpoint_rate = 0.5 * (previous.energy_rate_mps + state.energy_rate_mps)
        assert learner.log_fields()["reward_mps"] == pytest.approx(midpoint_rate, abs=1e-7)
        assert learner.log_fields()["measured_energy_rate_mps"] == learner.log_fields()["reward_mps"]


def test_air_relative_damped_alpha_is_the_damped_target_less_the_wind_share(state_factory):
    # alpha_0 - k_q gammadot (clipped to the authority), less the vane's wind share alpha_air - alpha.
    policy = build_alpha_policy_for_test("air_relative_damped", damping_gain_s=0.2, authority_rad=0.05)
    assert isinstance(policy, AirRelativeAlpha)
    alpha_0 = AIRFRAME.best_glide_alpha_rad()
    state = state_factory(0.0)._replace(gammadot_radps=0.1, alpha_rad=0.05, alpha_air_rad=0.12)
    assert policy.alpha_rad(state) == pytest.approx(alpha_0 - 0.2 * 0.1 - (0.12 - 0.05), abs=1e-15)
    steep = state._replace(gammadot_radps=-1.0)  # -k_q gammadot = +0.2, clipped to +0.05
    assert policy.alpha_rad(steep) == pytest.approx(alpha_0 + 0.05 - 0.07, abs=1e-15)


def build_alpha_policy_for_test(mode: str, **gains):
    from soarlab.control.registry import build_alpha_policy

    return build_alpha_policy(mode, airframe=AIRFRAME, **gains)
