"""Baselines and alpha policies against their defining formulas."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.aircraft.base import Command
from soarlab.aircraft.point_mass import air_data
from soarlab.control.alpha import AirRelativeAlpha, ConstantAlpha, GammadotDamping
from soarlab.control.baselines import ClimbRule, ClimbRuleConfig, FixedBank, FixedBankConfig, Straight
from soarlab.errors import ParameterError

D = math.radians
ALPHA0 = 0.0717


def test_straight_commands_zero_bank_and_sideslip(state_factory):
    c = Straight(alpha_policy=ConstantAlpha(ALPHA0))
    first = c.reset(state_factory(0.0, mu_rad=D(20.0), beta_rad=D(3.0)))
    assert (first.alpha_rad, first.beta_rad, first.mu_rad) == (ALPHA0, 0.0, 0.0)
    for k, (mu, zdot) in enumerate([(D(-30.0), 2.0), (D(5.0), -1.0), (0.0, 0.0)]):
        cmd = c.act(state_factory(0.01 * (k + 1), mu_rad=mu, zdot_mps=zdot))
        assert (cmd.alpha_rad, cmd.beta_rad, cmd.mu_rad) == (ALPHA0, 0.0, 0.0)


def test_fixed_bank_commands_its_angle(state_factory):
    c = FixedBank(FixedBankConfig(bank_deg=-17.5), alpha_policy=ConstantAlpha(ALPHA0))
    for cmd in (c.reset(state_factory(0.0)), c.act(state_factory(0.01, mu_rad=D(40.0)))):
        assert cmd.mu_rad == D(-17.5) and cmd.beta_rad == 0.0 and cmd.alpha_rad == ALPHA0
    assert c.log_fields()["mu_cmd_rad"] == D(-17.5)
    with pytest.raises(ParameterError, match=re.escape("bank_deg: must be in (-90, 90) deg, got 90.0")):
        FixedBankConfig(bank_deg=90.0)


def test_climb_rule_smooths_with_its_time_constant_and_rolls_at_its_rate(state_factory):
    """zdot steps from -1 to +2 m/s at t = 0. Exponential smoothing with tau = 2 s gives exactly
    y(n dt) = 2 - 3 exp(-n dt / tau): 2 - 3/e at n = tau/dt. It exceeds the 0.5 m/s threshold from
    t = tau ln 2 = 1.386 s (step 139 at dt = 0.01 s); from then the bank grows by rate dt = 0.1 deg
    per step and reaches 20 deg 200 steps later. zdot back to -1 m/s at step 600: y falls below 0.5
    once exp(-m dt/tau) < 1.5 / (y_600 + 1), and the bank then returns at the same rate."""
    tau, dt, rate_dps, bank_deg, threshold = 2.0, 0.01, 10.0, 20.0, 0.5
    c = ClimbRule(
        ClimbRuleConfig(
            bank_deg=bank_deg, climb_threshold_mps=threshold, smoothing_tau_s=tau, bank_rate_dps=rate_dps
        ),
        alpha_policy=ConstantAlpha(ALPHA0),
        control_dt_s=dt,
    )
    c.reset(state_factory(0.0, zdot_mps=-1.0))
    smoothed, mu, circling = [], [], []
    for k in range(1, 1201):
        zdot = 2.0 if k < 600 else -1.0
        cmd = c.act(state_factory(k * dt, zdot_mps=zdot))
        fields = c.log_fields()
        smoothed.append(fields["climb_smoothed_mps"])
        circling.append(fields["circling"])
        mu.append(cmd.mu_rad)
    smoothed, mu, circling = np.array(smoothed), np.degrees(mu), np.array(circling)

    n = np.arange(1, 600)
    np.testing.assert_allclose(smoothed[:599], 2.0 - 3.0 * np.exp(-n * dt / tau), rtol=1e-12, atol=1e-13)
    assert smoothed[int(tau / dt) - 1] == pytest.approx(2.0 - 3.0 / math.e, rel=1e-12)

    first = math.ceil(tau * math.log(2.0) / dt)  # 139
    assert np.all(circling[: first - 1] == 0.0) and circling[first - 1] == 1.0
    assert np.all(mu[: first - 1] == 0.0)
    step = rate_dps * dt
    ramp = mu[first - 1 : first - 1 + 200]
    np.testing.assert_allclose(ramp, step * np.arange(1, 201), rtol=1e-9)
    assert np.all(mu[first - 1 + 199 : 599] == pytest.approx(bank_deg))

    y_600 = smoothed[598]
    m_level = math.ceil(-tau / dt * math.log((threshold + 1.0) / (y_600 + 1.0)))
    last_circling = 599 + m_level - 1  # index of the first non-circling step
    assert circling[last_circling - 1] == 1.0 and circling[last_circling] == 0.0
    np.testing.assert_allclose(
        mu[last_circling : last_circling + 200], bank_deg - step * np.arange(1, 201), atol=1e-9
    )
    assert np.all(np.abs(np.diff(mu)) <= step + 1e-9)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("smoothing_tau_s", 0.0, "smoothing_tau_s: must be > 0, got 0.0"),
        ("bank_rate_dps", -1.0, "bank_rate_dps: must be > 0, got -1.0"),
        ("bank_deg", 120.0, "bank_deg: must be in (-90, 90) deg, got 120.0"),
    ],
)
def test_climb_rule_rejects_bad_parameters(field, value, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        ClimbRuleConfig(**{field: value})


def test_gammadot_damping_formula_and_clip(state_factory):
    """alpha = alpha_0 - k_q gammadot, within alpha_0 +- authority."""
    policy = GammadotDamping(ALPHA0, k_q_s=0.2, authority_rad=D(3.0))
    assert policy.alpha_rad(state_factory(gammadot_radps=0.1)) == pytest.approx(ALPHA0 - 0.02, rel=1e-14)
    assert policy.alpha_rad(state_factory(gammadot_radps=-0.05)) == pytest.approx(ALPHA0 + 0.01, rel=1e-14)
    assert policy.alpha_rad(state_factory(gammadot_radps=1.0)) == pytest.approx(ALPHA0 - D(3.0), rel=1e-14)
    assert policy.alpha_rad(state_factory(gammadot_radps=-1.0)) == pytest.approx(ALPHA0 + D(3.0), rel=1e-14)
    assert ConstantAlpha(ALPHA0).alpha_rad(state_factory(gammadot_radps=0.3)) == ALPHA0
    with pytest.raises(ParameterError, match=re.escape("alpha_k_q_s: must be >= 0, got -0.1")):
        GammadotDamping(ALPHA0, k_q_s=-0.1)


def test_air_relative_alpha_makes_the_point_mass_see_alpha_0(state_factory):
    """The point mass's own air-data read-out (MODELS.md §3 steps 1-2) at the commanded alpha gives
    alpha_w = alpha_0 to rounding, for winds with updraft and horizontal parts, banked and climbing:
    from the wind formula (state without a vane reading) and from a vane reading of the state's angle."""
    airframe = BeelerAirframe()
    policy = AirRelativeAlpha(ALPHA0)
    rng = np.random.default_rng(12)
    for _ in range(50):
        gamma, chi, mu = rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi), rng.uniform(-0.6, 0.6)
        V = rng.uniform(10.0, 25.0)
        wind = rng.uniform(-3.0, 3.0, size=3)
        x = (0.0, 0.0, 300.0, V, gamma, chi)
        state = state_factory(V_mps=V, chi_rad=chi, mu_rad=mu)._replace(
            gamma_rad=gamma,
            wind_north_mps=wind[0],
            wind_east_mps=wind[1],
            wind_up_mps=wind[2],
        )
        assert math.isnan(state.alpha_air_rad)
        alpha = policy.alpha_rad(state)
        assert air_data(x, Command(alpha, 0.0, mu), wind, airframe).alpha_w_rad == pytest.approx(
            ALPHA0, abs=1e-12
        )
        vane = air_data(x, Command(state.alpha_rad, 0.0, mu), wind, airframe).alpha_w_rad
        with_vane = policy.alpha_rad(state._replace(alpha_air_rad=vane))
        assert with_vane == pytest.approx(alpha, abs=1e-12)
    still = state_factory(V_mps=15.0, mu_rad=0.4)
    assert policy.alpha_rad(still) == pytest.approx(ALPHA0, abs=1e-15)
