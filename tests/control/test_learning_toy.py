"""The learner on a toy whose answer is known: a synthetic 'aircraft' that holds the commanded bank
and sideslip exactly and whose energy rate is

    Edot(mu, beta) = -(n_mu(mu) - n_mu(mu*))^2 - n_beta(beta)^2,   mu* = 10 deg,

with the learner's own squashing ``n`` (scales 25 and 45 deg). The optimum is (mu*, 0). The reward of
the step after an action is Edot at the post-action pair, so with the ``post_action`` reading and
``eta = 0`` the Q-function is exactly representable:

    Q*(s, a) = Edot(post-action) = -n*^2 + 2 n* x3 - x3^2 - x4^2,   n* = n_mu(mu*),

i.e. ``theta* = (-n*^2, 0, 0, 2 n*, 0, ..., -1 [x3^2], 0, -1 [x4^2])``, and TD(0) becomes least-mean-squares
regression onto a noise-free target, which converges to theta* exactly at a constant rate.
"""

from __future__ import annotations

import math

import numpy as np

from soarlab.control.alpha import ConstantAlpha
from soarlab.control.features import quadratic_features, squash
from soarlab.control.q_learning import QLearningConfig, QLearningController
from soarlab.seeding import generator

D = math.radians
MU_STAR_DEG = 10.0
DMU_DEG, DBETA_DEG = 5.0, 9.0
DT_S = 0.1
N_STAR = squash(D(MU_STAR_DEG), D(25.0))


def energy_rate(mu_rad: float, beta_rad: float) -> float:
    return -((squash(mu_rad, D(25.0)) - N_STAR) ** 2) - squash(beta_rad, D(45.0)) ** 2


def fly_toy(c: QLearningController, state_factory, steps: int, mu0_deg=0.0, beta0_deg=0.0, on_step=None):
    """Fly the toy: the state reports the commanded angles, and the energy integrates Edot."""
    t, E = 0.0, 300.0
    cmd = c.reset(state_factory(t, energy_height_m=E, mu_rad=D(mu0_deg), beta_rad=D(beta0_deg)))
    for _ in range(steps):
        t += DT_S
        E += energy_rate(cmd.mu_rad, cmd.beta_rad) * DT_S
        cmd = c.act(state_factory(t, energy_height_m=E, mu_rad=cmd.mu_rad, beta_rad=cmd.beta_rad))
        if on_step is not None:
            on_step(c)
    return cmd


def grid():
    """The pairs the toy can visit from (0, 0): mu in 5 deg steps to +-25, beta in 9 deg steps to +-45."""
    return [(m, b) for m in range(-25, 26, 5) for b in range(-45, 46, 9)]


def test_learner_reaches_the_known_optimum(state_factory):
    """Budget. The behaviour is uniform random (epsilon = 1), a lazy random walk on the 11 x 11 grid
    whose stationary law is uniform (symmetric transitions). For LMS on that law the mean error decays
    as (1 - alpha lambda_min)^n, lambda_min the smallest eigenvalue of E[phi phi^T] over the grid
    (computed below, about 0.06), i.e. a time constant 1/(alpha lambda_min) of about 160 steps for
    alpha = 0.1. The walk's samples are correlated over its mixing time, (10 cells)^2 / (2/3 per
    step) = 150 steps, which slows this by a small factor; allowing 4x gives 640 steps. From
    |theta*| ~ 2 to 1e-3 takes ln(2000) ~ 7.6 time constants, about 4900 steps: the budget is 5000.

    Then a greedy learner (epsilon = 0) warm-started with the learned theta flies to (10, 0) deg
    from four starting pairs, in at most 7 steps (35 deg / 5 deg), and stays there."""
    alpha = 0.1
    visited = np.array(
        [quadratic_features(0.0, 0.0, squash(D(m), D(25.0)), squash(D(b), D(45.0))) for m, b in grid()]
    )[:, [0, 3, 4, 12, 13, 14]]  # the six features that are not identically 0 (zdot = gammadot = 0)
    lam_min = np.linalg.eigvalsh(visited.T @ visited / len(visited))[0]
    tau = 4.0 / (alpha * lam_min)
    theta_star = np.zeros(15)
    theta_star[[0, 3, 12, 14]] = (-(N_STAR**2), 2.0 * N_STAR, -1.0, -1.0)
    budget = 5000
    assert budget >= math.log(np.linalg.norm(theta_star) / 1e-3) * tau

    config = QLearningConfig(
        epsilon=1.0, learning_rate=alpha, discount=0.0, dmu_deg=DMU_DEG, dbeta_deg=DBETA_DEG
    )
    learner = QLearningController(config, alpha_policy=ConstantAlpha(0.07), rng=generator(1, "exploration"))
    fly_toy(learner, state_factory, budget)
    assert np.linalg.norm(learner.theta - theta_star) < 1e-3

    greedy = QLearningConfig(
        epsilon=0.0, learning_rate=1e-6, discount=0.0, dmu_deg=DMU_DEG, dbeta_deg=DBETA_DEG
    )
    for mu0, beta0 in [(-25.0, 45.0), (25.0, -45.0), (0.0, 0.0), (15.0, 9.0)]:
        pilot = QLearningController(
            greedy, alpha_policy=ConstantAlpha(0.07), rng=generator(2, "exploration"), theta=learner.theta
        )
        trace = []
        fly_toy(
            pilot, state_factory, 20, mu0, beta0, on_step=lambda c, trace=trace: trace.append(c.log_fields())
        )
        mus = np.degrees([f["mu_cmd_rad"] for f in trace])
        betas = np.degrees([f["beta_cmd_rad"] for f in trace])
        np.testing.assert_allclose(mus[7:], MU_STAR_DEG, atol=1e-9)
        np.testing.assert_allclose(betas[7:], 0.0, atol=1e-9)


def test_bootstrapped_learning_settles_at_the_projected_fixed_point(state_factory):
    """With eta = 0.5 the target bootstraps on max_a' Q(s', a'). Under the uniform behaviour law the
    expected update vanishes at the fixed point of the projected Bellman optimality operator, found
    here by fitted Q-iteration (least squares over the grid of post-action pairs, each of whose 9
    successors is known). Constant-step TD then fluctuates around it by O(alpha): after the
    budget (alpha = 0.02: time constant 1/(alpha (1 - eta) lambda_min) ~ 1700 steps, 15000 steps ~ 9
    of them), the average of theta over 5000 more steps lies within 10 % of the fixed point, and both
    rank the same post-action pair first.

    (The fixed point puts the greedy optimum at 5 deg, not 10 deg: with bootstrapping Q* is not
    quadratic in n(mu), and the projection moves its maximum. That is a property of the features,
    not of the implementation.)"""
    eta, alpha = 0.5, 0.02
    pairs = grid()
    index = {p: k for k, p in enumerate(pairs)}
    Phi = np.array(
        [quadratic_features(0.0, 0.0, squash(D(m), D(25.0)), squash(D(b), D(45.0))) for m, b in pairs]
    )
    successors = np.array(
        [
            [
                index[(min(25, max(-25, m + i)), min(45, max(-45, b + j)))]
                for i in (-5, 0, 5)
                for j in (-9, 0, 9)
            ]
            for m, b in pairs
        ]
    )
    reward = np.array([energy_rate(D(m), D(b)) for m, b in pairs])
    theta_fp = np.zeros(15)
    pinv = np.linalg.pinv(Phi)
    for _ in range(500):
        updated = pinv @ (reward + eta * (Phi @ theta_fp)[successors].max(axis=1))
        if np.max(np.abs(updated - theta_fp)) < 1e-13:
            break
        theta_fp = updated
    assert np.max(np.abs(updated - theta_fp)) < 1e-13

    config = QLearningConfig(
        epsilon=1.0, learning_rate=alpha, discount=eta, dmu_deg=DMU_DEG, dbeta_deg=DBETA_DEG
    )
    learner = QLearningController(config, alpha_policy=ConstantAlpha(0.07), rng=generator(1, "exploration"))
    total = np.zeros(15)
    count = [0]

    def accumulate(c):
        count[0] += 1
        if count[0] > 15000:
            total[:] += c.theta

    fly_toy(learner, state_factory, 20000, on_step=accumulate)
    theta_mean = total / 5000
    assert np.linalg.norm(theta_mean - theta_fp) < 0.1 * np.linalg.norm(theta_fp)
    assert pairs[int(np.argmax(Phi @ theta_mean))] == pairs[int(np.argmax(Phi @ theta_fp))] == (5, 0)
