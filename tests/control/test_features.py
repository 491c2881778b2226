"""The squashing function and the 15 quadratic features against hand-written values (MODELS.md §4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.control.alpha import ConstantAlpha
from soarlab.control.features import N_FEATURES, ObservationScales, quadratic_features, squash
from soarlab.control.q_learning import QLearningConfig, QLearningController
from soarlab.errors import ParameterError
from soarlab.seeding import generator

D = math.radians


def logistic_squash(x: float, s: float) -> float:
    """MODELS.md §4 as written: n(x) = 2 / (1 + exp(-x ln(99) / s)) - 1."""
    return 2.0 / (1.0 + math.exp(-x * math.log(99.0) / s)) - 1.0


def monomials_by_hand(x1: float, x2: float, x3: float, x4: float) -> list[float]:
    return [
        1.0, x1, x2, x3, x4,
        x1 * x1, x1 * x2, x1 * x3, x1 * x4,
        x2 * x2, x2 * x3, x2 * x4,
        x3 * x3, x3 * x4,
        x4 * x4,
    ]  # fmt: skip


@pytest.mark.parametrize("s", [0.5, 5.0, D(25.0)])
def test_squash_maps_plus_minus_scale_to_plus_minus_098(s):
    # 2 / (1 + 1/99) - 1 = 2 * 99/100 - 1 = 0.98
    assert squash(s, s) == pytest.approx(0.98, rel=1e-14)
    assert squash(-s, s) == pytest.approx(-0.98, rel=1e-14)
    assert squash(0.0, s) == 0.0


@pytest.mark.parametrize("x", [-7.3, -1.0, -0.01, 0.2, 3.3, 12.0])
def test_squash_is_the_logistic_form(x):
    assert squash(x, 2.5) == pytest.approx(logistic_squash(x, 2.5), rel=1e-13, abs=1e-15)


def test_fifteen_monomials_by_hand():
    x = (0.3, -0.7, 0.11, 0.9)
    phi = quadratic_features(*x)
    assert phi.shape == (N_FEATURES,)
    np.testing.assert_allclose(phi, monomials_by_hand(*x), rtol=1e-15, atol=0.0)
    # Spot values written out: x1 x4 = 0.27, x2 x3 = -0.077, x4^2 = 0.81.
    assert (
        phi[8] == pytest.approx(0.27) and phi[10] == pytest.approx(-0.077) and phi[14] == pytest.approx(0.81)
    )


def controller(reading: str, **overrides) -> QLearningController:
    config = QLearningConfig(reading=reading, dmu_deg=1.0, dbeta_deg=2.0, **overrides)
    return QLearningController(config, alpha_policy=ConstantAlpha(0.07), rng=generator(0, "exploration"))


def test_post_action_features_of_every_action(state_factory):
    """phi(s, a) = monomials(n(zdot), n(gammadot), n(mu + dmu_a), n(beta + dbeta_a)), a = 3 i + j."""
    state = state_factory(zdot_mps=1.7, gammadot_radps=-0.12, mu_rad=D(10.0), beta_rad=D(-3.0))
    c = controller("post_action")
    F = c.action_features(state, D(10.0), D(-3.0))
    scales = ObservationScales()
    n_z = logistic_squash(1.7, scales.zdot_mps)
    n_g = logistic_squash(-0.12, scales.gammadot_radps)
    for a in range(9):
        i, j = divmod(a, 3)
        n_m = logistic_squash(D(10.0 + (i - 1) * 1.0), D(25.0))
        n_b = logistic_squash(D(-3.0 + (j - 1) * 2.0), D(45.0))
        np.testing.assert_allclose(F[a], monomials_by_hand(n_z, n_g, n_m, n_b), rtol=1e-12, atol=1e-15)


def test_per_action_features_are_the_observation(state_factory):
    state = state_factory(zdot_mps=-0.8, gammadot_radps=0.3, mu_rad=D(-20.0), beta_rad=D(5.0))
    F = controller("per_action").action_features(state, D(3.0), D(-1.0))
    scales = ObservationScales()
    expected = monomials_by_hand(
        logistic_squash(-0.8, scales.zdot_mps),
        logistic_squash(0.3, scales.gammadot_radps),
        logistic_squash(D(-20.0), D(25.0)),
        logistic_squash(D(5.0), D(45.0)),
    )
    assert F.shape == (9, N_FEATURES)
    for a in range(9):
        np.testing.assert_allclose(F[a], expected, rtol=1e-12, atol=1e-15)


def test_increment_features_use_the_bank_step_in_units_of_dmu(state_factory):
    """x4 = k_a = eff_dmu_a / dmu: -1, 0, +1, except where the bank limit blocks the step."""
    c = controller("increment", mu_max_deg=25.0)
    state = state_factory(zdot_mps=0.4, gammadot_radps=0.05, mu_rad=D(24.5))
    F = c.action_features(state, D(24.5))  # half a step below the limit: +dmu is clipped to +0.5 dmu
    scales = ObservationScales()
    n_z, n_g = logistic_squash(0.4, scales.zdot_mps), logistic_squash(0.05, scales.gammadot_radps)
    n_m = logistic_squash(D(24.5), D(25.0))
    assert F.shape == (3, N_FEATURES)
    for a, k in enumerate((-1.0, 0.0, 0.5)):
        np.testing.assert_allclose(F[a], monomials_by_hand(n_z, n_g, n_m, k), rtol=1e-9, atol=1e-12)


def test_observation_uses_measured_angles_and_clipped_increments(state_factory):
    """Post-action bank = measured bank + (clip(cmd + dmu) - cmd): a blocked step equals the zero step."""
    c = controller("post_action", mu_max_deg=25.0)
    state = state_factory(mu_rad=D(24.0), beta_rad=D(1.0))
    F = c.action_features(state, D(25.0), D(0.0))  # commanded at the limit; measured 1 deg behind
    n_m_zero = logistic_squash(D(24.0), D(25.0))
    n_m_minus = logistic_squash(D(23.0), D(25.0))
    for a in range(9):
        i = a // 3
        expected_m = n_m_minus if i == 0 else n_m_zero
        assert F[a][3] == pytest.approx(expected_m, rel=1e-12)
    np.testing.assert_array_equal(F[7], F[4])  # (+dmu, 0) blocked by the limit: same as (0, 0)


def test_scales_must_be_positive():
    with pytest.raises(ParameterError, match="scale_zdot_mps"):
        ObservationScales(zdot_mps=-1.0)
    with pytest.raises(ParameterError, match="scale_gammadot_radps"):
        QLearningConfig(scale_gammadot_radps=0.0)
    with pytest.raises(ParameterError, match="scale_beta_deg"):
        QLearningConfig(scale_beta_deg=-45.0)
