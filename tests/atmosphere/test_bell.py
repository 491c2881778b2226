"""The Gaussian bell thermal model (``soarlab.atmosphere.bell``), checked against its equation written
out here, ``w = -S + sum_k c_k W_k exp(-(r_k / R)^2)`` below the thermals' tops, and its selection from
YAML with bad options refused."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from soarlab.atmosphere.field import Thermal, ThermalField
from soarlab.atmosphere.lifecycle import life_coefficient
from soarlab.atmosphere.registry import THERMAL_MODELS, thermal_model
from soarlab.errors import ParameterError, SoarlabError
from soarlab.scenario import load_scenario
from soarlab.seeding import seed_sequence

SCENARIOS = Path(__file__).parents[2] / "scenarios"
W_MPS, R_M, S_MPS, ZI_M = 3.0, 80.0, 0.5, 1500.0


def bell_field(*thermals: Thermal, sink_mps: float = S_MPS, radius_m: float = R_M) -> ThermalField:
    return ThermalField(
        thermal_seed=seed_sequence(1, "thermals"),
        noise_seed=seed_sequence(1, "noise"),
        scripted=thermals,
        model="bell",
        model_options={"radius_m": radius_m, "sink_mps": sink_mps},
    )


def mature(x0_m: float = 0.0, y0_m: float = 0.0, **options) -> Thermal:
    """A thermal at full strength (c = 1) from t = 0 to 400 s: born at -100 s, mature for +-D around
    t_mid = 150 s with D = (1 - xi) / (2 (1 + xi) / t_life) = 0.9 / (2.2 / 500) = 204.5 s."""
    options.setdefault("w_star_mps", W_MPS)
    options.setdefault("zi_m", ZI_M)
    return Thermal(x0_m=x0_m, y0_m=y0_m, t_birth_s=-100.0, t_life_s=500.0, xi=0.1, **options)


@pytest.mark.parametrize("r_over_R", [0.0, 0.5, 1.0, 2.0, 3.0])
def test_the_profile_is_the_gaussian_less_the_sink(r_over_R):
    f = bell_field(mature())
    r = r_over_R * R_M
    expected = W_MPS * math.exp(-(r_over_R**2)) - S_MPS
    for angle in (0.0, 1.0, 2.5):
        w = f.wind_at([r * math.cos(angle), r * math.sin(angle), 400.0], 50.0, noise=False)[2]
        assert w == pytest.approx(expected, rel=1e-15, abs=1e-15)
    if r_over_R == 1.0:  # R is where the updraft has fallen to W / e
        assert expected + S_MPS == pytest.approx(W_MPS / math.e, rel=1e-15)


def test_the_thermal_acts_up_to_its_top_and_not_above():
    f = bell_field(mature(zi_m=1000.0))
    at = [f.wind_at([0.0, 0.0, z], 10.0, noise=False)[2] for z in (1.0, 999.0, 1000.0, 1000.5, 3000.0)]
    assert at[:3] == [pytest.approx(W_MPS - S_MPS, rel=1e-15)] * 3
    assert at[3:] == [0.0, 0.0]  # no thermal reaches there, so no sink either
    assert f.wind_at([0.0, 0.0, 0.0], 10.0, noise=False)[2] == 0.0  # the ground: h = 0 is outside (0, 1]


def test_the_core_drifts_with_the_thermal():
    drifting = mature(x0_m=-50.0, y0_m=20.0, vx_mps=1.5, vy_mps=-0.5)
    f = bell_field(drifting)
    for t in (0.0, 40.0, 300.0):
        x, y = drifting.centre_m(t)  # x0 + v (t - t_birth)
        assert f.wind_at([x, y, 500.0], t, noise=False)[2] == pytest.approx(W_MPS - S_MPS, rel=1e-15)
        off = f.wind_at([x + R_M, y, 500.0], t, noise=False)[2]
        assert off == pytest.approx(W_MPS / math.e - S_MPS, rel=1e-14)


def test_the_life_cycle_scales_the_strength_and_latency_leaves_only_the_sink():
    young = Thermal(x0_m=0.0, y0_m=0.0, w_star_mps=W_MPS, zi_m=ZI_M, t_birth_s=0.0, t_off_s=10.0,
                    t_life_s=100.0, xi=0.3)  # fmt: skip
    f = bell_field(young)
    assert f.wind_at([0.0, 0.0, 300.0], 5.0, noise=False)[2] == -S_MPS  # latent: c = 0
    for t in (12.0, 20.0, 60.0, 105.0):
        c = float(life_coefficient(t, 0.0, 10.0, 100.0, 0.3))
        w = f.wind_at([30.0, 0.0, 300.0], t, noise=False)[2]
        assert w == pytest.approx(c * W_MPS * math.exp(-((30.0 / R_M) ** 2)) - S_MPS, rel=1e-14)
    assert f.wind_at([0.0, 0.0, 300.0], 111.0, noise=False)[2] == 0.0  # dead: no thermal, no sink


def test_thermals_add_and_the_sink_is_counted_once():
    f = bell_field(mature(0.0, 0.0), mature(100.0, 0.0, w_star_mps=2.0))
    w = f.wind_at([40.0, 0.0, 300.0], 20.0, noise=False)[2]
    expected = W_MPS * math.exp(-((40.0 / R_M) ** 2)) + 2.0 * math.exp(-((60.0 / R_M) ** 2)) - S_MPS
    assert w == pytest.approx(expected, rel=1e-15)


def test_one_point_and_many_points_give_the_same_bits():
    f = bell_field(mature(0.0, 0.0), mature(120.0, -40.0, w_star_mps=1.5, vx_mps=0.3))
    rng = np.random.default_rng(3)
    points = np.column_stack(
        [rng.uniform(-200, 300, 64), rng.uniform(-200, 200, 64), rng.uniform(-5, 1600, 64)]
    )
    many = f.wind_at(points, 33.0, noise=False)[:, 2]
    ones = [f.wind_at(point, 33.0, noise=False)[2] for point in points]
    assert many.tolist() == ones


def test_the_thermal_log_gives_the_radius_below_the_top():
    f = bell_field(mature(zi_m=1000.0))
    assert f.thermals_at(10.0, z_m=500.0).r2_m.tolist() == [R_M]
    assert f.thermals_at(10.0, z_m=1200.0).r2_m.tolist() == [0.0]
    assert f.environment_sink_mps([500.0, 1200.0], 10.0).tolist() == [-S_MPS, 0.0]


def test_the_registry_names_both_models():
    assert set(THERMAL_MODELS) == {"allen", "bell"}
    assert [m.code for m in THERMAL_MODELS.values()] == list(range(len(THERMAL_MODELS)))
    with pytest.raises(ParameterError, match="unknown thermal model 'gauss'"):
        thermal_model("gauss")


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "atmosphere.model.type=bel",
            "atmosphere.model.type: unknown thermal model 'bel'; did you mean 'bell'",
        ),
        ("atmosphere.model.options={radius: 50}", "atmosphere.model.options.radius: not an option of"),
        (
            "atmosphere.model.options={radius_m: 0}",
            "atmosphere.model.options.radius_m: must be in [1.0, 10000.0]",
        ),
        (
            "atmosphere.model.options={sink_mps: -1}",
            "atmosphere.model.options.sink_mps: must be in [0.0, 20.0]",
        ),
        ("atmosphere.model={type: allen, options: {radius_m: 80}}", "not an option of thermal model 'allen'"),
    ],
)
def test_bad_model_settings_are_refused_by_name(override, message):
    with pytest.raises(SoarlabError) as raised:
        load_scenario(SCENARIOS / "bell_thermal.yaml", [override])
    assert message in str(raised.value)
    assert len(str(raised.value)) < 1000


def test_the_scenario_selects_the_bell():
    scenario = load_scenario(SCENARIOS / "bell_thermal.yaml")
    assert scenario.atmosphere.model.type == "bell"
    assert dict(scenario.atmosphere.model.options) == {"radius_m": 80, "sink_mps": 0.5}
    assert load_scenario(SCENARIOS / "thermal_birth.yaml").atmosphere.model.type == "allen"
