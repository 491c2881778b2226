"""The Q-learner against hand computations: TD update, exploration statistics, clipping, pause,
saving theta and input checks (MODELS.md §4, paper Algorithm 1)."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from soarlab.control.alpha import ConstantAlpha
from soarlab.control.q_learning import QLearningConfig, QLearningController
from soarlab.errors import ParameterError
from soarlab.seeding import generator
from soarlab.units import G_MPS2

D = math.radians
ALPHA0 = 0.07


def n(x: float, s: float) -> float:
    return 2.0 / (1.0 + math.exp(-x * math.log(99.0) / s)) - 1.0


def phi(x1: float, x2: float, x3: float, x4: float) -> np.ndarray:
    return np.array(
        [
            1,
            x1,
            x2,
            x3,
            x4,
            x1 * x1,
            x1 * x2,
            x1 * x3,
            x1 * x4,
            x2 * x2,
            x2 * x3,
            x2 * x4,
            x3 * x3,
            x3 * x4,
            x4 * x4,
        ],
        dtype=float,
    )


def make(config: QLearningConfig, seed: int = 0, theta=None) -> QLearningController:
    return QLearningController(
        config, alpha_policy=ConstantAlpha(ALPHA0), rng=generator(seed, "exploration"), theta=theta
    )


# -- the TD update ----------------------------------------------------------------------------------


def test_two_td_updates_equal_the_formula(state_factory):
    """Greedy (epsilon = 0) post-action learner over three states, every number recomputed here:
    r_t = (E_{t+1} - E_t) / dt from z + V^2/(2g) (not the state's energy_rate_mps, set to nonsense),
    delta_t = r_t + eta max_a' Q(s_{t+1}, a') - Q(s_t, a_t), theta += alpha delta_t phi(s_t, a_t).
    The measured bank differs from the commanded one by 0.2 deg in s1, as on a tracking backend."""
    lr, eta, dmu, dbeta = 0.1, 0.9, D(1.0), D(2.0)
    config = QLearningConfig(epsilon=0.0, learning_rate=lr, discount=eta, dmu_deg=1.0, dbeta_deg=2.0)
    theta0 = np.array([0.3, -0.2, 0.5, 0.8, -0.6, 0.1, 0.05, -0.3, 0.2, -0.1, 0.15, 0.07, -0.9, 0.25, -0.4])
    c = make(config, theta=theta0)
    sz, sg, sm, sb = 5.0, 0.5, D(25.0), D(45.0)

    def q_all(theta, zdot, gdot, mu_meas, beta_meas, mu_cmd, beta_cmd):
        rows = []
        for a in range(9):
            i, j = divmod(a, 3)
            dm = min(D(25.0), max(-D(25.0), mu_cmd + (i - 1) * dmu)) - mu_cmd
            db = min(D(45.0), max(-D(45.0), beta_cmd + (j - 1) * dbeta)) - beta_cmd
            rows.append(phi(n(zdot, sz), n(gdot, sg), n(mu_meas + dm, sm), n(beta_meas + db, sb)))
        F = np.array(rows)
        return F @ theta, F

    def energy(z, V):
        return z + V * V / (2.0 * G_MPS2)

    # s0: reset picks a0 greedily under theta0.
    s0 = state_factory(0.0, z_m=300.0, V_mps=15.0, zdot_mps=-0.5, gammadot_radps=0.02, mu_rad=D(5.0),
                       beta_rad=D(1.0), energy_rate_mps=99.0)  # fmt: skip
    cmd0 = c.reset(s0)
    q0, F0 = q_all(theta0, -0.5, 0.02, D(5.0), D(1.0), D(5.0), D(1.0))
    a0 = int(np.argmax(q0))
    assert np.sum(q0 == q0[a0]) == 1
    i0, j0 = divmod(a0, 3)
    mu1_cmd, beta1_cmd = D(5.0) + (i0 - 1) * dmu, D(1.0) + (j0 - 1) * dbeta
    assert cmd0.mu_rad == pytest.approx(mu1_cmd, abs=1e-15)
    assert cmd0.beta_rad == pytest.approx(beta1_cmd, abs=1e-15)
    assert cmd0.alpha_rad == ALPHA0

    # s1, 10 ms later: first update, then a1 greedily under theta1.
    s1 = state_factory(0.01, z_m=299.994, V_mps=15.002, zdot_mps=-0.45, gammadot_radps=0.01,
                       mu_rad=mu1_cmd + D(0.2), beta_rad=beta1_cmd, energy_rate_mps=99.0)  # fmt: skip
    cmd1 = c.act(s1)
    r0 = (energy(299.994, 15.002) - energy(300.0, 15.0)) / 0.01
    q1_old, _ = q_all(theta0, -0.45, 0.01, mu1_cmd + D(0.2), beta1_cmd, mu1_cmd, beta1_cmd)
    delta0 = r0 + eta * q1_old.max() - q0[a0]
    theta1 = theta0 + lr * delta0 * F0[a0]
    np.testing.assert_allclose(c.theta, theta1, rtol=1e-12, atol=1e-14)
    fields = c.log_fields()
    assert fields["reward_mps"] == pytest.approx(r0, rel=1e-9)
    assert fields["td_error"] == pytest.approx(delta0, rel=1e-9)
    assert fields["updated"] == 1.0 and fields["exploratory"] == 0.0
    q1, F1 = q_all(theta1, -0.45, 0.01, mu1_cmd + D(0.2), beta1_cmd, mu1_cmd, beta1_cmd)
    a1 = int(np.argmax(q1))
    assert fields["action"] == a1
    i1, j1 = divmod(a1, 3)
    mu2_cmd, beta2_cmd = mu1_cmd + (i1 - 1) * dmu, beta1_cmd + (j1 - 1) * dbeta
    assert cmd1.mu_rad == pytest.approx(mu2_cmd, abs=1e-15)

    # s2: second update.
    s2 = state_factory(0.02, z_m=299.990, V_mps=15.001, zdot_mps=-0.42, gammadot_radps=-0.03,
                       mu_rad=mu2_cmd, beta_rad=beta2_cmd, energy_rate_mps=99.0)  # fmt: skip
    c.act(s2)
    r1 = (energy(299.990, 15.001) - energy(299.994, 15.002)) / 0.01
    q2_old, _ = q_all(theta1, -0.42, -0.03, mu2_cmd, beta2_cmd, mu2_cmd, beta2_cmd)
    delta1 = r1 + eta * q2_old.max() - q1[a1]
    theta2 = theta1 + lr * delta1 * F1[a1]
    np.testing.assert_allclose(c.theta, theta2, rtol=1e-12, atol=1e-14)
    assert c.log_fields()["td_error"] == pytest.approx(delta1, rel=1e-9)
    assert c.log_fields()["theta_norm"] == pytest.approx(np.linalg.norm(theta2), rel=1e-12)


def test_per_action_update_touches_only_the_chosen_theta(state_factory):
    """theta[a0] += alpha delta phi(s0); r = 0 (constant energy) so delta = eta max Q(s1) - Q(s0, a0)."""
    theta0 = np.zeros((9, 15))
    theta0[4, 0] = 1.0  # Q(., 4) = 1 everywhere: a0 = 4 greedily
    c = make(
        QLearningConfig(reading="per_action", epsilon=0.0, learning_rate=0.5, discount=0.8), theta=theta0
    )
    s0 = state_factory(0.0, zdot_mps=0.3, mu_rad=D(2.0))
    c.reset(s0)
    s1 = state_factory(0.001, zdot_mps=0.3, mu_rad=D(2.0))
    c.act(s1)
    delta = 0.0 + 0.8 * 1.0 - 1.0
    expected = theta0.copy()
    expected[4] += 0.5 * delta * phi(n(0.3, 5.0), 0.0, n(D(2.0), D(25.0)), 0.0)
    np.testing.assert_allclose(c.theta, expected, rtol=1e-14, atol=1e-16)


# -- exploration ----------------------------------------------------------------------------------------


def run_fixed_state(c: QLearningController, state_factory, steps: int, *, pause_each: bool) -> np.ndarray:
    c.reset(state_factory(0.0))
    actions = np.empty(steps, dtype=int)
    explored = 0
    for k in range(steps):
        if pause_each:
            c.pause()
        c.act(state_factory((k + 1) * 1e-3))
        fields = c.log_fields()
        actions[k] = int(fields["action"])
        explored += int(fields["exploratory"])
    return actions, explored


def test_epsilon_greedy_frequencies_are_binomial(state_factory):
    """epsilon = 0.2, one strictly greedy action (per_action theta[6, 0] = 1), N = 20000 decisions.
    P(greedy) = 1 - eps + eps/9 = 0.82222, P(other) = eps/9 = 0.02222, P(exploratory) = eps: each
    count within 4 binomial sigmas, sqrt(N p (1 - p)). The learning rate is 1e-9 so theta moves by at
    most 2e-5 and the greedy action never changes."""
    theta0 = np.zeros((9, 15))
    theta0[6, 0] = 1.0
    eps, N = 0.2, 20000
    c = make(QLearningConfig(reading="per_action", epsilon=eps, learning_rate=1e-9), seed=11, theta=theta0)
    actions, explored = run_fixed_state(c, state_factory, N, pause_each=False)
    counts = np.bincount(actions, minlength=9)
    for a in range(9):
        p = 1.0 - eps + eps / 9.0 if a == 6 else eps / 9.0
        assert abs(counts[a] - N * p) < 4.0 * math.sqrt(N * p * (1.0 - p)), (a, counts[a], N * p)
    assert abs(explored - N * eps) < 4.0 * math.sqrt(N * eps * (1.0 - eps))
    assert np.max(np.abs(c.theta - theta0)) < 2e-5


def test_ties_are_broken_uniformly(state_factory):
    """theta = 0: all 9 Q-values tie (and pause() before each act keeps theta at 0). N = 18000
    greedy decisions, each action 1/9: within 4 sigma = 4 sqrt(N (1/9)(8/9))."""
    N = 18000
    c = make(QLearningConfig(epsilon=0.0), seed=5)
    actions, explored = run_fixed_state(c, state_factory, N, pause_each=True)
    counts = np.bincount(actions, minlength=9)
    p = 1.0 / 9.0
    assert explored == 0
    assert np.all(np.abs(counts - N * p) < 4.0 * math.sqrt(N * p * (1.0 - p))), counts
    assert np.all(c.theta == 0.0)


def test_three_way_tie_picks_each_with_one_third(state_factory):
    theta0 = np.zeros((9, 15))
    theta0[[0, 4, 8], 0] = 1.0
    N = 9000
    c = make(QLearningConfig(reading="per_action", epsilon=0.0), seed=6, theta=theta0)
    actions, _ = run_fixed_state(c, state_factory, N, pause_each=True)
    counts = np.bincount(actions, minlength=9)
    p = 1.0 / 3.0
    assert counts[[1, 2, 3, 5, 6, 7]].sum() == 0
    assert np.all(np.abs(counts[[0, 4, 8]] - N * p) < 4.0 * math.sqrt(N * p * (1.0 - p))), counts


def test_same_seed_same_flight_other_seed_other_flight(state_factory):
    def flight(seed):
        c = make(QLearningConfig(epsilon=0.3, learning_rate=0.05, dmu_deg=1.0), seed=seed)
        c.reset(state_factory(0.0))
        mus = []
        for k in range(1, 300):
            cmd = c.act(
                state_factory(
                    k * 1e-2, z_m=300.0 - 0.01 * k + 0.001 * (k % 7), mu_rad=mus[-1] if mus else 0.0
                )
            )
            mus.append(cmd.mu_rad)
        return np.array(mus), c.theta

    m1, t1 = flight(3)
    m2, t2 = flight(3)
    m3, _ = flight(4)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_array_equal(t1, t2)
    assert not np.array_equal(m1, m3)


# -- limits and pause -----------------------------------------------------------------------------------


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_commands_are_clipped_at_mu_max_and_beta_max(state_factory, sign):
    """theta = sign (x3 + x4) makes increasing (or decreasing) both angles greedy. From 0, dmu = 1 deg
    reaches 25 deg after 25 steps and dbeta = 2 deg reaches 45 deg after 23 steps (44 -> 45 clipped);
    60 steps later both sit exactly on the limits."""
    theta0 = np.zeros(15)
    theta0[3] = theta0[4] = sign
    c = make(QLearningConfig(epsilon=0.0, dmu_deg=1.0, dbeta_deg=2.0), theta=theta0)
    cmd = c.reset(state_factory(0.0))
    mus, betas = [cmd.mu_rad], [cmd.beta_rad]
    for k in range(1, 60):
        c.pause()  # keep theta fixed: this test is about the limits
        cmd = c.act(state_factory(k * 1e-3, mu_rad=cmd.mu_rad, beta_rad=cmd.beta_rad))
        mus.append(cmd.mu_rad)
        betas.append(cmd.beta_rad)
    mus, betas = np.array(mus), np.array(betas)
    assert np.max(np.abs(mus)) == D(25.0) and np.max(np.abs(betas)) == D(45.0)
    assert mus[24] == pytest.approx(sign * D(25.0), abs=1e-12) and abs(mus[23]) < D(25.0)
    assert betas[22] == sign * D(45.0) and abs(betas[21]) == pytest.approx(D(44.0))
    assert np.all(mus[24:] == sign * D(25.0)) and np.all(betas[22:] == sign * D(45.0))


def test_pause_drops_the_pending_update(state_factory):
    """act(s1) updates; pause(); act(s2) must not update (theta unchanged, no reward over the gap);
    act(s3) updates with the reward of s2 -> s3 only."""
    c = make(QLearningConfig(epsilon=0.0, learning_rate=0.1, discount=0.5))
    c.reset(state_factory(0.0, z_m=300.0))
    c.act(state_factory(0.1, z_m=300.1))
    theta_before = c.theta
    assert np.any(theta_before != 0.0)
    c.pause()
    assert math.isnan(c.log_fields()["td_error"])
    c.act(state_factory(5.0, z_m=250.0))  # the guard flew meanwhile: 50 m lost, not the learner's doing
    np.testing.assert_array_equal(c.theta, theta_before)
    assert c.log_fields()["updated"] == 0.0 and math.isnan(c.log_fields()["reward_mps"])
    c.act(state_factory(5.1, z_m=250.2))
    assert c.log_fields()["updated"] == 1.0
    assert c.log_fields()["reward_mps"] == pytest.approx(0.2 / 0.1, rel=1e-9)


def test_after_pause_the_commanded_pair_restarts_from_the_state(state_factory):
    c = make(QLearningConfig(epsilon=0.0, dmu_deg=1.0, dbeta_deg=1.0))
    c.reset(state_factory(0.0, mu_rad=D(20.0)))
    c.pause()
    cmd = c.act(state_factory(1.0, mu_rad=D(-3.0), beta_rad=D(2.0)))
    assert abs(cmd.mu_rad - D(-3.0)) <= D(1.0) + 1e-15
    assert abs(cmd.beta_rad - D(2.0)) <= D(1.0) + 1e-15


def test_time_must_advance(state_factory):
    c = make(QLearningConfig())
    c.reset(state_factory(1.0))
    with pytest.raises(
        ParameterError, match=re.escape("state.t_s: must increase between act() calls, got 1.0 after 1.0")
    ):
        c.act(state_factory(1.0))


# -- theta files ----------------------------------------------------------------------------------------


def learned(reading: str, state_factory) -> QLearningController:
    c = make(QLearningConfig(reading=reading, epsilon=0.5, learning_rate=0.05, dmu_deg=1.0))
    c.reset(state_factory(0.0))
    for k in range(1, 50):
        c.act(state_factory(k * 0.01, z_m=300.0 - 0.007 * k * k, zdot_mps=-0.1 * k, gammadot_radps=0.01))
    return c


@pytest.mark.parametrize("reading", ["post_action", "per_action", "increment"])
def test_theta_round_trip(tmp_path, state_factory, reading):
    c = learned(reading, state_factory)
    path = tmp_path / "theta.json"
    c.save_theta(path)
    fresh = make(QLearningConfig(reading=reading))
    fresh.load_theta(path)
    np.testing.assert_array_equal(fresh.theta, c.theta)
    assert np.any(c.theta != 0.0)


def test_theta_file_mismatches_are_named(tmp_path, state_factory):
    path = tmp_path / "theta.json"
    learned("per_action", state_factory).save_theta(path)
    with pytest.raises(
        ParameterError, match=re.escape(f"warm start '{path}': reading 'per_action', expected 'post_action'")
    ):
        make(QLearningConfig(reading="post_action")).load_theta(path)
    stored, wanted = "observation scales {'zdot_mps': 5.0,", "expected {'zdot_mps': 3.0,"
    with pytest.raises(
        ParameterError, match=re.escape(f"warm start '{path}': {stored}") + ".*" + re.escape(wanted)
    ):
        make(QLearningConfig(reading="per_action", scale_zdot_mps=3.0)).load_theta(path)
    document = json.loads(path.read_text())
    document["shape"] = [15]
    document["theta"] = document["theta"][0]
    path.write_text(json.dumps(document))
    shape_message = (
        f"warm start '{path}': shape (15,) (data (15,)), expected (9, 15) for reading 'per_action'"
    )
    with pytest.raises(ParameterError, match=re.escape(shape_message)):
        make(QLearningConfig(reading="per_action")).load_theta(path)
    with pytest.raises(
        ParameterError, match=re.escape("theta: reading 'per_action' needs shape (9, 15), got (15,)")
    ):
        make(QLearningConfig(reading="per_action"), theta=np.zeros(15))
    path.write_text("not json")
    with pytest.raises(
        ParameterError, match=re.escape(f"warm start '{path}': cannot read a theta file (Expecting value")
    ):
        make(QLearningConfig(reading="per_action")).load_theta(path)


# -- input checks ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("epsilon", 1.5, "epsilon: must be in [0.0, 1.0], got 1.5"),
        ("epsilon", -0.01, "epsilon: must be in [0.0, 1.0], got -0.01"),
        ("learning_rate", 0.0, "learning_rate: must be > 0, got 0.0"),
        ("learning_rate", -0.001, "learning_rate: must be > 0, got -0.001"),
        ("discount", 1.0, "discount: must be in [0, 1), got 1.0"),
        ("discount", -0.1, "discount: must be in [0, 1), got -0.1"),
        ("scale_zdot_mps", -5.0, "scale_zdot_mps: must be > 0, got -5.0"),
        ("scale_mu_deg", 0.0, "scale_mu_deg: must be > 0, got 0.0"),
        ("dmu_deg", 0.0, "dmu_deg: must be > 0, got 0.0"),
        ("mu_max_deg", 95.0, "mu_max_deg: must be in (0.0, 90.0], got 95.0"),
        ("reward_scale", 0.0, "reward_scale: must be > 0, got 0.0"),
        ("epsilon", float("nan"), "epsilon: expected a finite number, got nan"),
        ("learning_rate", "fast", "learning_rate: expected a finite number, got 'fast'"),
    ],
)
def test_bad_parameters_are_named(field, value, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        QLearningConfig(**{field: value})


def test_unknown_reading_is_named():
    with pytest.raises(
        ParameterError,
        match=re.escape(
            "reading: expected one of ['increment', 'per_action', 'post_action'], got 'pre_action'"
        ),
    ):
        QLearningConfig(reading="pre_action")


def test_rng_must_be_a_generator():
    with pytest.raises(ParameterError, match=re.escape("rng: expected a numpy Generator, got RandomState")):
        QLearningController(QLearningConfig(), alpha_policy=ConstantAlpha(0.07), rng=np.random.RandomState(0))
