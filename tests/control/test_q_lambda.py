"""Watkins's Q(lambda) against hand computations (Sutton & Barto 2018 §12.10; soarlab.control.q_lambda)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.control.alpha import ConstantAlpha
from soarlab.control.q_lambda import QLambdaConfig, QLambdaController
from soarlab.control.q_learning import QLearningConfig, QLearningController
from soarlab.control.registry import build_controller
from soarlab.errors import ParameterError
from soarlab.seeding import generator
from soarlab.units import G_MPS2

D = math.radians


def n(x: float, s: float) -> float:
    return 2.0 / (1.0 + math.exp(-x * math.log(99.0) / s)) - 1.0


def phi(zdot: float, gdot: float, mu: float, beta: float) -> np.ndarray:
    x = [1.0, n(zdot, 5.0), n(gdot, 0.5), n(mu, D(25.0)), n(beta, D(45.0))]
    return np.array([x[p] * x[q] for p in range(5) for q in range(p, 5)])


def energy(z: float, V: float) -> float:
    return z + V * V / (2.0 * G_MPS2)


def make_lambda(q: QLearningConfig, lam: float, theta=None, seed: int = 0) -> QLambdaController:
    return QLambdaController(
        QLambdaConfig(q, trace_decay=lam), alpha_policy=ConstantAlpha(0.07),
        rng=generator(seed, "exploration"), theta=theta,
    )  # fmt: skip


def test_two_updates_follow_the_trace(state_factory):
    """Per-action reading (phi of the observation, one theta row per action), greedy: three states.
    e1 = phi(s0) in row a0; theta1 = theta0 + alpha delta0 e1; e2 = eta lambda e1 + phi(s1) in row a1;
    theta2 = theta1 + alpha delta1 e2, with delta_t = r_t + eta max_a Q(s_{t+1}, a) - Q(s_t, a_t)."""
    lr, eta, lam = 0.05, 0.9, 0.8
    q = QLearningConfig(epsilon=0.0, learning_rate=lr, discount=eta, reading="per_action")
    rng = np.random.default_rng(7)
    theta0 = rng.normal(size=(9, 15))
    c = make_lambda(q, lam, theta=theta0)
    states = [
        state_factory(0.0, z_m=300.0, V_mps=15.0, zdot_mps=-0.5, gammadot_radps=0.02, mu_rad=D(5.0)),
        state_factory(0.1, z_m=299.95, V_mps=15.01, zdot_mps=0.4, gammadot_radps=-0.01, mu_rad=D(6.0)),
        state_factory(0.2, z_m=300.02, V_mps=14.99, zdot_mps=0.7, gammadot_radps=0.03, mu_rad=D(4.0)),
    ]
    f = [phi(s.zdot_mps, s.gammadot_radps, s.mu_rad, s.beta_rad) for s in states]

    c.reset(states[0])
    a0 = int(np.argmax(theta0 @ f[0]))
    c.act(states[1])
    r0 = (energy(299.95, 15.01) - energy(300.0, 15.0)) / 0.1
    delta0 = r0 + eta * (theta0 @ f[1]).max() - theta0[a0] @ f[0]
    e1 = np.zeros((9, 15))
    e1[a0] = f[0]
    theta1 = theta0 + lr * delta0 * e1
    np.testing.assert_allclose(c.theta, theta1, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(c.trace, e1, rtol=1e-12, atol=1e-14)

    a1 = int(np.argmax(theta1 @ f[1]))
    c.act(states[2])
    r1 = (energy(300.02, 14.99) - energy(299.95, 15.01)) / 0.1
    delta1 = r1 + eta * (theta1 @ f[2]).max() - theta1[a1] @ f[1]
    e2 = eta * lam * e1
    e2[a1] += f[1]
    theta2 = theta1 + lr * delta1 * e2
    np.testing.assert_allclose(c.trace, e2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(c.theta, theta2, rtol=1e-12, atol=1e-14)
    assert c.log_fields()["td_error"] == pytest.approx(delta1, rel=1e-12)


def test_lambda_zero_is_the_one_step_learner(state_factory):
    """With lambda = 0 the trace is phi(s_t, a_t) alone: theta equals QLearningController's, step by
    step, on the same states and exploration stream (epsilon = 0.3, post-action reading)."""
    q = QLearningConfig(epsilon=0.3, learning_rate=0.02, discount=0.95, dmu_deg=0.5, dbeta_deg=0.5)
    one = QLearningController(q, alpha_policy=ConstantAlpha(0.07), rng=generator(3, "exploration"))
    lam = make_lambda(q, 0.0, seed=3)
    rng = np.random.default_rng(1)
    for k in range(200):
        s = state_factory(
            0.01 * k, z_m=300.0 + rng.normal(), zdot_mps=rng.normal(), mu_rad=D(rng.normal(0, 5))
        )
        cmd_one, cmd_lam = (one.reset(s), lam.reset(s)) if k == 0 else (one.act(s), lam.act(s))
        assert cmd_one == cmd_lam
    np.testing.assert_allclose(lam.theta, one.theta, rtol=1e-12, atol=1e-13)
    assert np.linalg.norm(one.theta) > 0.0


def test_a_non_greedy_action_cuts_the_trace(state_factory):
    """Watkins: after an exploratory action that is not greedy the trace is zero; after a greedy one
    it holds phi of the transition just learned from."""
    q = QLearningConfig(epsilon=1.0, learning_rate=0.01, discount=0.9, reading="per_action")
    theta0 = np.zeros((9, 15))
    theta0[4, 0] = 1.0  # action 4 is the only greedy one everywhere
    c = make_lambda(q, 0.9, theta=theta0.copy())
    c.reset(state_factory(0.0))
    cut = kept = 0
    for k in range(1, 60):
        c.act(state_factory(0.01 * k, zdot_mps=0.1 * math.sin(k)))
        action = int(c.log_fields()["action"])
        if action != int(np.argmax(c.q_values(state_factory(0.01 * k, zdot_mps=0.1 * math.sin(k))))):
            assert not c.trace.any()
            cut += 1
        else:
            assert c.trace.any()
            kept += 1
    assert cut > 0 and kept > 0


def test_registry_builds_it_and_checks_lambda():
    c = build_controller(
        "qlambda", {"trace_decay": 0.5, "learning_rate": 0.01}, airframe=None, alpha_rad=0.07,
        rng=generator(0, "exploration"), control_dt_s=0.1,
    )  # fmt: skip
    assert isinstance(c, QLambdaController) and c.lambda_config.trace_decay == 0.5
    with pytest.raises(ParameterError, match="trace_decay"):
        build_controller("qlambda", {"trace_decay": 1.5}, airframe=None, alpha_rad=0.07,
                         rng=generator(0, "exploration"), control_dt_s=0.1)  # fmt: skip
