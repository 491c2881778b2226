"""Controllers by name, their parameter checks, and one closed loop with the point mass."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.aircraft.base import Command, InitialState, UniformWind
from soarlab.aircraft.point_mass import PointMassGlider
from soarlab.atmosphere.field import ThermalField
from soarlab.control.alpha import AirRelativeAlpha, ConstantAlpha, GammadotDamping
from soarlab.control.arena import ArenaGuard
from soarlab.control.base import Controller
from soarlab.control.baselines import ClimbRule, FixedBank, Straight
from soarlab.control.ekf_thermal import EkfThermal
from soarlab.control.oracle import Oracle
from soarlab.control.q_lambda import QLambdaController
from soarlab.control.q_learning import QLearningController
from soarlab.control.registry import build_controller, controller_names
from soarlab.errors import ParameterError
from soarlab.polar import steady_glide
from soarlab.seeding import generator
from soarlab.units import G_MPS2

AIRFRAME = BeelerAirframe()


def build(name, params=None, **kwargs):
    kwargs.setdefault("airframe", AIRFRAME)
    kwargs.setdefault("rng", generator(0, "exploration"))
    kwargs.setdefault("control_dt_s", 0.001)
    return build_controller(name, params, **kwargs)


def test_every_name_builds_a_controller_with_the_best_glide_alpha(state_factory):
    from soarlab.control.cue_sarsa import CueSarsaController

    assert controller_names() == [
        "climb_rule", "cue_sarsa", "ekf_thermal", "fixed_bank", "oracle", "ppo_policy", "qlambda",
        "qlearning", "straight",
    ]  # fmt: skip
    kinds = {
        "cue_sarsa": CueSarsaController,
        "ekf_thermal": EkfThermal,
        "oracle": Oracle,
        "qlearning": QLearningController,
        "qlambda": QLambdaController,
        "straight": Straight,
        "fixed_bank": FixedBank,
        "climb_rule": ClimbRule,
    }
    no_thermals = ThermalField(
        0, thermal_seed=np.random.SeedSequence(1), noise_seed=np.random.SeedSequence(2)
    )
    # ppo_policy loads a trained model (the rl extra): tests/control/test_ppo_policy.py builds it.
    for name in (n for n in controller_names() if n != "ppo_policy"):
        c = build(name, field=no_thermals)  # the oracle reads it, the cue learner senses it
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


QL_PARAMETERS = (
    "['beta_max_deg', 'dbeta_deg', 'discount', 'dmu_deg', 'epsilon', 'learning_rate', 'mu_max_deg', "
    "'reading', 'reward_baseline_mps', 'reward_scale', 'scale_beta_deg', 'scale_gammadot_radps', "
    "'scale_mu_deg', 'scale_zdot_mps']"
)
ALPHA_MODES = "['constant', 'damped', 'air_relative', 'air_relative_damped']"


@pytest.mark.parametrize(
    ("name", "params", "kwargs", "message"),
    [
        (
            "glider_pilot",
            {},
            {},
            "controller: unknown controller 'glider_pilot'; expected one of " + str(controller_names()),
        ),
        (
            "qlearning",
            {"epsilonn": 0.1},
            {},
            f"controller 'qlearning': unknown parameter 'epsilonn'; expected one of {QL_PARAMETERS}",
        ),
        (
            "qlearning",
            {"epsilon": 1.5},
            {},
            "controller 'qlearning': epsilon: must be in [0.0, 1.0], got 1.5",
        ),
        (
            "qlearning",
            {"learning_rate": -1.0},
            {},
            "controller 'qlearning': learning_rate: must be > 0, got -1.0",
        ),
        ("qlearning", {"discount": 1.0}, {}, "controller 'qlearning': discount: must be in [0, 1), got 1.0"),
        (
            "qlearning",
            {"reading": "sideways"},
            {},
            "controller 'qlearning': reading: expected one of ['increment', 'per_action', 'post_action'], "
            "got 'sideways'",
        ),
        (
            "qlearning",
            {},
            {"rng": None},
            "controller 'qlearning': rng: qlearning needs a numpy Generator "
            "(seeding.generator(seed, 'exploration')), got None",
        ),
        (
            "straight",
            {"bank_deg": 10.0},
            {},
            "controller 'straight': unknown parameter 'bank_deg'; this controller takes none",
        ),
        (
            "fixed_bank",
            {"bank_deg": -95.0},
            {},
            "controller 'fixed_bank': bank_deg: must be in (-90, 90) deg, got -95.0",
        ),
        (
            "climb_rule",
            {"smoothing_tau_s": -1.0},
            {},
            "controller 'climb_rule': smoothing_tau_s: must be > 0, got -1.0",
        ),
        (
            "straight",
            {},
            {"airframe": None},
            "controller 'straight': alpha_rad: required when no airframe is given (airframe is None)",
        ),
        (
            "straight",
            {},
            {"alpha_mode": "pid"},
            f"controller 'straight': alpha_mode: expected one of {ALPHA_MODES}, got 'pid'",
        ),
        (
            "straight",
            {},
            {"alpha_damping_gain_s": 0.2},
            "controller 'straight': alpha_damping_gain_s: only for the damped alpha modes, got 0.2",
        ),
        (
            "straight",
            {},
            {"alpha_mode": "air_relative", "alpha_damping_gain_s": 0.2},
            "controller 'straight': alpha_damping_gain_s: only for the damped alpha modes, got 0.2",
        ),
        ("straight", {}, {"control_dt_s": 0.0}, "controller 'straight': control_dt_s: must be > 0, got 0.0"),
    ],
)
def test_bad_input_is_named(name, params, kwargs, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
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
    """Same seed, same flight, bit for bit; another seed, another flight."""
    r1, theta1 = fly_closed_loop(7)
    r2, theta2 = fly_closed_loop(7)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(theta1, theta2)
    r3, _ = fly_closed_loop(8)
    assert not np.array_equal(r1, r3)
    assert np.isfinite(r1).all()


def test_closed_loop_reward_settles_to_the_steady_glide_energy_rate():
    """The learner (exploring, learning) at 100 Hz with bank and sideslip steps of 1e-6 deg, so that
    |mu|, |beta| stay below 0.006 deg over the flight: a wings-level glide (their O(mu^2) sink change
    is ~1e-8). Its reward is the energy rate dE/dt (QLearningConfig defaults: scale 1, no baseline);
    once V is steady, dE/dt = zdot = w - sink_air(alpha_w) in a uniform updraft w, with alpha_w the
    air-relative alpha of the held inertial best-glide alpha (fixed point of alpha_w = alpha + gamma -
    gamma_air on the calm polar, as in tests/aircraft/test_point_mass.py).

    The 15 m/s level start excites the phugoid. Lanchester's phugoid decays as exp(-g t / (E V))
    (E the glide ratio, V the speed: damping ratio 1 / (sqrt(2) E) at frequency sqrt(2) g / V); the
    flown one decays faster, so the reward's largest deviation in the first period, shrunk by that
    factor over 40 s, bounds its deviation from 40 s on: 1.7 % here, the "about 2 %" band."""
    w, dt, duration_s, settled_s = 1.0, 0.01, 60.0, 40.0
    alpha_0 = AIRFRAME.best_glide_alpha_rad()
    alpha_w = alpha_0
    for _ in range(200):
        air = steady_glide(AIRFRAME, alpha_w)
        gamma = math.atan2(air.V_mps * math.sin(air.gamma_rad) + w, air.V_mps * math.cos(air.gamma_rad))
        alpha_w = alpha_0 + gamma - air.gamma_rad
    air = steady_glide(AIRFRAME, alpha_w)
    steady_reward = w - air.sink_mps

    glider = PointMassGlider(AIRFRAME, UniformWind(up_mps=w))
    params = {"epsilon": 0.1, "dmu_deg": 1e-6, "dbeta_deg": 1e-6}
    learner = build("qlearning", params, rng=generator(7, "exploration"), control_dt_s=dt)
    command = learner.reset(glider.reset(InitialState(z_m=300.0, V_mps=15.0)))
    n = round(duration_s / dt)
    rewards, banks = np.empty(n), np.empty(n)
    for k in range(n):
        state = glider.step(command, dt)
        command = learner.act(state)
        rewards[k] = learner.log_fields()["reward_mps"]
        banks[k] = max(abs(state.mu_rad), abs(state.beta_rad))
    assert banks.max() <= n * math.radians(1e-6) + 1e-15

    t = dt * np.arange(1, n + 1)
    period_s = 2.0 * math.pi * air.V_mps / (math.sqrt(2.0) * G_MPS2)
    first_swing = np.abs(rewards[t <= period_s] - steady_reward).max()
    bound = first_swing * math.exp(-G_MPS2 * settled_s / (air.glide_ratio * air.V_mps))
    assert bound < 0.02 * steady_reward
    late = rewards[t >= settled_s]
    assert np.abs(late - steady_reward).max() <= bound
    assert late.mean() == pytest.approx(steady_reward, abs=bound)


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
