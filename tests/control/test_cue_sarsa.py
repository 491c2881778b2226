"""The cue learner on hand-built states: when it decides, what it senses, how it learns and banks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.control.alpha import ConstantAlpha
from soarlab.control.cue_sarsa import CueSarsaConfig, CueSarsaController, cue_state
from soarlab.control.registry import build_controller
from soarlab.errors import ParameterError
from soarlab.units import G_MPS2
from tests.control.conftest import make_state

DT = 0.01
DEG = math.pi / 180.0


class LinearUpdraft:
    """Updraft ``w0 + G y_east`` everywhere (a spanwise gradient for a glider heading north)."""

    def __init__(self, gradient_per_s: float, w0_mps: float = 0.0) -> None:
        self.G, self.w0 = gradient_per_s, w0_mps

    def wind_at(self, position_m, t_s):
        p = np.asarray(position_m, dtype=float)
        return np.stack([0 * p[..., 0], 0 * p[..., 0], self.w0 + self.G * p[..., 1]], axis=-1)

    def wind_at_point(self, x_m, y_m, z_m, t_s):
        return 0.0, 0.0, self.w0 + self.G * y_m


def controller(field=None, **params) -> CueSarsaController:
    config = CueSarsaConfig(**{"span_m": 1.5, "reward_baseline_mps": -0.7, "epsilon": 0.0, **params})
    c = CueSarsaController(
        config, alpha_policy=ConstantAlpha(0.07), rng=np.random.default_rng(1), control_dt_s=DT
    )
    c.bind_air(LinearUpdraft(0.0) if field is None else field, None)
    return c


def test_it_decides_once_a_decision_period() -> None:
    c = controller(learning_rate=0.5)
    c.reset(make_state(0.0))
    decided = []
    for k in range(1, 301):
        c.act(make_state(k * DT))
        decided.append(c.log_fields()["updated"] == 1.0)
    assert [k + 1 for k, d in enumerate(decided) if d] == [100, 200, 300]


def test_the_tip_cue_is_the_updraft_difference_across_the_span() -> None:
    """Heading north in w = G y_east, the right tip is b/2 east: dw = G b; heading south, -G b."""
    c = controller(LinearUpdraft(0.02, w0_mps=1.0))
    c.reset(make_state(0.0))
    assert c.log_fields()["cue_dw_mps"] == pytest.approx(0.02 * 1.5, rel=1e-12)
    c.reset(make_state(0.0, chi_rad=math.pi))
    assert c.log_fields()["cue_dw_mps"] == pytest.approx(-0.02 * 1.5, rel=1e-12)


def test_a_z_is_the_change_of_the_interval_mean_updraft() -> None:
    """An updraft rising at 0.3 m/s^2 along the path: the interval means differ by 0.3 m/s per 1 s."""
    c = controller()
    c.reset(make_state(0.0))
    readings = []
    for k in range(1, 301):
        c.act(make_state(k * DT)._replace(wind_up_mps=0.3 * k * DT))
        if c.log_fields()["updated"] == 1.0:
            readings.append(c.log_fields()["cue_az_mps2"])
    assert math.isnan(readings[0])  # no previous interval yet: the middle level
    assert readings[1:] == pytest.approx([0.3, 0.3], rel=1e-9)


def test_the_bank_moves_a_level_at_the_bank_rate() -> None:
    """A table whose greedy action is "bank right" in every state: the target rises one 15 deg level
    per decision, the command at most 30 deg/s x dt per control step, and stops at 45 deg."""
    c = controller()
    table = np.zeros(c.theta.shape)
    table[:, 2] = 1.0
    c._set_table(table)
    command = c.reset(make_state(0.0))
    mus = [command.mu_rad]
    for k in range(1, 501):
        mus.append(c.act(make_state(k * DT, mu_rad=mus[-1])).mu_rad)
    steps = np.diff(mus)
    assert np.max(np.abs(steps)) <= 30.0 * DEG * DT * (1 + 1e-12)
    assert mus[50] == pytest.approx(15.0 * DEG, abs=1e-12)  # 15 deg reached after 0.5 s
    assert mus[-1] == pytest.approx(45.0 * DEG, abs=1e-12)
    assert c.log_fields()["bank_level"] == 3.0


def test_sarsa_updates_the_taken_pair_towards_reward_plus_discounted_next() -> None:
    """One interval climbing 0.5 m/s at constant speed: r = 0.5 - (-0.7) = 1.2; from a zero table,
    Q(s, a) becomes lr (r + eta Q(s', a') - 0) = lr r."""
    c = controller(learning_rate=0.25, discount=0.9)
    c.reset(make_state(0.0))
    s0, a0 = int(c.log_fields()["cue_state"]), int(c.log_fields()["action"])
    for k in range(1, 101):
        c.act(make_state(k * DT, z_m=300.0 + 0.5 * k * DT))
    fields = c.log_fields()
    assert fields["reward_mps"] == pytest.approx(1.2, rel=1e-9)
    assert c.theta[s0, a0] == pytest.approx(0.25 * 1.2, rel=1e-9)
    assert fields["td_error"] == pytest.approx(1.2, rel=1e-9)
    assert np.count_nonzero(c.theta) == 1


def test_the_state_index_orders_cues_then_bank() -> None:
    """3 x 3 x 3 cue levels and 7 bank levels: (az high, dw low, climb middle, bank +2) is row
    ((2 * 3 + 0) * 3 + 1) * 7 + (2 + 3) = 138."""
    assert cue_state(1.0, -1.0, 0.0, 2, 0.1, 3, 0.04, 3, 0.5, 3, 3) == 138
    assert CueSarsaConfig().table_shape == (189, 3)


def test_a_saved_table_warm_starts_another_controller(tmp_path) -> None:
    c = controller()
    table = np.arange(189 * 3, dtype=float).reshape(189, 3) / 7.0
    c._set_table(table)
    c.save_theta(tmp_path / "t.json")
    other = controller()
    other.load_theta(tmp_path / "t.json")
    assert np.array_equal(other.theta, table)
    different = controller(dw_width_mps=0.05)
    with pytest.raises(ParameterError, match="layout"):
        different.load_theta(tmp_path / "t.json")


def test_without_a_bound_field_the_tip_cue_is_a_clear_error() -> None:
    config = CueSarsaConfig(span_m=1.5, reward_baseline_mps=-0.7)
    c = CueSarsaController(
        config, alpha_policy=ConstantAlpha(0.07), rng=np.random.default_rng(1), control_dt_s=DT
    )
    with pytest.raises(ParameterError, match="no wind field bound"):
        c.reset(make_state(0.0))


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"az_levels": 4}, "az_levels: expected an odd integer"),
        ({"bank_max_deg": 40.0}, "bank_max_deg: must be a whole number of bank_step_deg"),
        ({"decision_s": 0.015}, "decision_s: must be a whole number of control periods"),
        ({"discount": 1.0}, "discount"),
        ({"bogus": 1}, "unknown parameter 'bogus'"),
    ],
)
def test_bad_parameters_are_refused_by_name(params, message) -> None:
    with pytest.raises(ParameterError, match=message):
        build_controller(
            "cue_sarsa", params, airframe=BeelerAirframe(), rng=np.random.default_rng(0), control_dt_s=DT
        )


def test_the_registry_takes_span_and_baseline_from_the_airframe() -> None:
    """The baseline is minus the best-glide sink: V CD / CL at the best-glide CL (small-angle glide),
    i.e. V over the best glide ratio; V = sqrt(2 W / (rho S CL))."""
    airframe = BeelerAirframe()
    c = build_controller("cue_sarsa", {}, airframe=airframe, rng=np.random.default_rng(0), control_dt_s=DT)
    CL = airframe.best_glide_CL()
    V = math.sqrt(2.0 * airframe.mass_kg * G_MPS2 / (1.225 * airframe.wing_area_m2 * CL))
    assert c.config.span_m == airframe.span_m
    assert c.config.reward_baseline_mps == pytest.approx(
        -V * airframe.drag_coefficient(CL, 0.0) / CL, rel=1e-9
    )
