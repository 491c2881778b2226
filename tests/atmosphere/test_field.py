"""The thermal field (MODELS.md §1-2): respawn, determinism, sink, drift, noise, arena and bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from soarlab.aircraft.base import CalmAir, UniformWind, WindField, point_wind
from soarlab.atmosphere import allen
from soarlab.atmosphere.field import Thermal, ThermalField, ThermalRanges
from soarlab.errors import ParameterError
from soarlab.seeding import generator, seed_sequence

SHORT_LIVES = ThermalRanges(
    w_star_mps=(1.5, 3.0),
    zi_m=(800.0, 1200.0),
    vx_mps=(-1.0, 1.0),
    vy_mps=(-1.0, 1.0),
    t_off_s=(0.0, 5.0),
    t_life_s=(5.0, 15.0),
    xi=(0.1, 1.0),
)


def field(seed: int = 11, n: int = 8, **options) -> ThermalField:
    options.setdefault("ranges", SHORT_LIVES)
    return ThermalField.from_seed(seed, n, **options)


def queries(count: int, t_max: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    positions = np.column_stack(
        [rng.uniform(-550, 550, count), rng.uniform(-550, 550, count), rng.uniform(-10, 1200, count)]
    )
    return positions, rng.uniform(0.0, t_max, count)


def near_thermal_queries(f: ThermalField, times: np.ndarray, seed: int = 1) -> np.ndarray:
    """Points within 2.5 r2 of a present thermal's centre, at heights up to its zi."""
    rng = np.random.default_rng(seed)
    points = []
    for t in times:
        snap = f.thermals_at(float(t))
        k = rng.integers(len(snap))
        z = (
            rng.uniform(-5.0, 1.0) * snap.zi_m[k]
            if rng.uniform() < 0.1
            else rng.uniform(0, 0.95) * snap.zi_m[k]
        )
        r = rng.uniform(0.0, 2.5) * float(allen.outer_radius_m(max(z, 0.0), snap.zi_m[k]))
        angle = rng.uniform(0, 2 * math.pi)
        points.append([snap.x_m[k] + r * math.cos(angle), snap.y_m[k] + r * math.sin(angle), z])
    return np.array(points)


def test_is_a_wind_field() -> None:
    assert isinstance(field(), WindField)


def test_count_stays_constant_through_many_deaths() -> None:
    f = field(n=6)
    previous: dict[int, Thermal] = {}
    respawns = 0
    for t in np.arange(0.0, 200.0, 0.25):
        snap = f.thermals_at(float(t))
        assert len(snap) == 6
        assert sorted(snap.slot.tolist()) == list(range(6))
        assert len(set(snap.thermal_id.tolist())) == 6
        for slot, thermal in zip(snap.slot.tolist(), snap.thermals, strict=True):
            assert thermal.t_birth_s <= t < thermal.t_death_s
            old = previous.get(slot)
            if old is not None and old is not thermal:
                assert thermal.t_birth_s == old.t_death_s  # replaced at once
                respawns += 1
            previous[slot] = thermal
    # Cycles last at most 20 s, so 200 s sees at least 6 * 9 deaths; at 0.25 s sampling none is missed
    # because every life lasts >= 5 s.
    assert respawns >= 6 * 9


def test_same_seed_gives_identical_winds() -> None:
    positions, times = queries(300, 120.0)
    a = field(noise_std_horizontal_mps=0.2, noise_std_vertical_mps=0.3)
    b = field(noise_std_horizontal_mps=0.2, noise_std_vertical_mps=0.3)
    wa = np.array([a.wind_at(p, t) for p, t in zip(positions, times, strict=True)])
    wb = np.array([b.wind_at(p, t) for p, t in zip(positions, times, strict=True)])
    assert np.array_equal(wa, wb)
    assert np.any(wa[:, 2] != wa[0, 2])


def test_query_order_does_not_matter() -> None:
    times = np.sort(np.random.default_rng(3).uniform(0.0, 150.0, 200))
    reference = field(noise_std_vertical_mps=0.2)
    positions = near_thermal_queries(reference, times)
    in_order = np.array([reference.wind_at(p, t) for p, t in zip(positions, times, strict=True)])
    shuffled = field(noise_std_vertical_mps=0.2)
    order = np.random.default_rng(4).permutation(len(times))
    out_of_order = np.empty_like(in_order)
    for k in np.concatenate([order, order[::-1]]):  # backwards and forwards, each point twice
        shuffled.wind_at(positions[k] + 7.0, times[k] * 2.0)  # interleaved unrelated queries
        out_of_order[k] = shuffled.wind_at(positions[k], times[k])
    assert np.array_equal(in_order, out_of_order)
    assert np.count_nonzero(in_order[:, 2] > 0.5) > 20  # the queries do hit thermals


def test_single_point_and_batch_paths_agree() -> None:
    f = field(n=10, scripted=[Thermal(x0_m=0.0, y0_m=0.0, t_birth_s=3.0, t_off_s=1.0, t_life_s=50.0)])
    times = np.random.default_rng(5).uniform(0.0, 60.0, 400)
    positions = near_thermal_queries(f, times)
    for t in np.unique(np.round(times, 0)):
        batch = f.wind_at(positions, float(t), noise=False)
        single = np.array([f.wind_at(p, float(t), noise=False) for p in positions])
        assert single == pytest.approx(batch, rel=1e-12, abs=1e-12)
        assert f.updraft_at(positions, float(t), noise=False) == pytest.approx(
            batch[:, 2], rel=1e-12, abs=1e-12
        )


def test_one_point_query_is_wind_at_to_the_bit() -> None:
    """``wind_at_point`` (what backends ask every step) is ``wind_at`` at that point, noise included."""
    f = field(
        n=10, noise_std_horizontal_mps=0.3, noise_std_vertical_mps=0.2, ambient_wind_mps=(1.0, -0.5, -0.1)
    )
    times = np.random.default_rng(6).uniform(0.0, 60.0, 300)
    for p, t in zip(near_thermal_queries(f, times), times, strict=False):
        assert f.wind_at_point(*p.tolist(), float(t)) == tuple(f.wind_at(p, float(t)).tolist())
    assert point_wind(f) == f.wind_at_point
    with pytest.raises(ParameterError, match="t_s"):
        f.wind_at_point(0.0, 0.0, 100.0, -1.0)


def test_point_wind_falls_back_to_wind_at() -> None:
    class Sloped:
        def wind_at(self, position_m, t_s):
            return np.array([0.0, 0.1 * t_s, 0.01 * position_m[2]])

    assert point_wind(Sloped())(0.0, 0.0, 300.0, 2.0) == (0.0, 0.2, 3.0)
    assert point_wind(CalmAir())(1.0, 2.0, 3.0, 4.0) == (0.0, 0.0, 0.0)
    assert point_wind(UniformWind(1.0, -2.0, 0.5))(1.0, 2.0, 3.0, 4.0) == (1.0, -2.0, 0.5)


def test_shapes() -> None:
    f = field(noise_std_vertical_mps=0.1)
    grid = np.zeros((2, 5, 3))
    grid[..., 2] = 300.0
    grid[..., 0] = np.linspace(-200, 200, 5)
    wind = f.wind_at(grid, 4.0)
    assert wind.shape == (2, 5, 3)
    assert f.updraft_at(grid, 4.0).shape == (2, 5)
    assert wind[1, 3] == pytest.approx(f.wind_at(grid[1, 3], 4.0), rel=1e-12, abs=1e-12)
    assert f.wind_at([0.0, 0.0, 300.0], 4.0).shape == (3,)
    with pytest.raises(ParameterError, match=r"position_m.*\(2,\)"):
        f.wind_at([0.0, 1.0], 1.0)
    with pytest.raises(ParameterError, match=r"t_s.*-1"):
        f.wind_at([0.0, 0.0, 100.0], -1.0)
    with pytest.raises(ParameterError, match=r"t_s.*nan"):
        f.updraft_at([0.0, 0.0, 100.0], math.nan)


def test_exploration_seed_leaves_the_wind_unchanged() -> None:
    """The field takes only the "thermals" and "noise" streams: consuming the exploration stream of
    another seed changes nothing, while another thermal stream does."""
    positions, times = queries(100, 60.0)
    options = {"ranges": SHORT_LIVES, "noise_std_vertical_mps": 0.2}
    a = ThermalField(
        8, thermal_seed=seed_sequence(5, "thermals"), noise_seed=seed_sequence(5, "noise"), **options
    )
    b = ThermalField.from_seed(5, 8, **options)
    winds = {}
    for name, f, explore_seed in (("a", a, 1), ("b", b, 2)):
        rng = generator(explore_seed, "exploration")
        out = []
        for p, t in zip(positions, times, strict=True):
            rng.random(3)
            out.append(f.wind_at(p, t))
        winds[name] = np.array(out)
    assert np.array_equal(winds["a"], winds["b"])
    other = ThermalField(
        8, thermal_seed=seed_sequence(6, "thermals"), noise_seed=seed_sequence(5, "noise"), **options
    )
    assert not np.array_equal(
        np.array([other.wind_at(p, t) for p, t in zip(positions, times, strict=True)]), winds["a"]
    )


def test_noise_seed_changes_only_the_noise() -> None:
    positions, times = queries(100, 60.0)
    options = {"ranges": SHORT_LIVES, "noise_std_vertical_mps": 0.2}
    a = ThermalField(
        8, thermal_seed=seed_sequence(5, "thermals"), noise_seed=seed_sequence(5, "noise"), **options
    )
    b = ThermalField(
        8, thermal_seed=seed_sequence(5, "thermals"), noise_seed=seed_sequence(9, "noise"), **options
    )
    for p, t in zip(positions, times, strict=True):
        assert a.updraft_at(p, t, noise=False) == b.updraft_at(p, t, noise=False)
        assert a.updraft_at(p, t) - a.noise_mps(t)[2] == pytest.approx(
            a.updraft_at(p, t, noise=False), abs=1e-12
        )
    assert not np.array_equal(a.noise_mps(1.0), b.noise_mps(1.0))


TWO = (
    Thermal(x0_m=0.0, y0_m=0.0, w_star_mps=2.0, zi_m=1000.0, t_birth_s=0.0, t_life_s=100.0, xi=0.5),
    Thermal(x0_m=300.0, y0_m=0.0, w_star_mps=3.0, zi_m=1500.0, t_birth_s=20.0, t_life_s=100.0, xi=0.5),
)


def hand_sink(z: float, t: float, thermals: tuple[Thermal, ...], area: float) -> float:
    """Eq. 21 with the life coefficients of MODELS.md §2, written out."""
    numerator = covered = 0.0
    for th in thermals:
        h = z / th.zi_m
        tau = t - th.t_birth_s - th.t_off_s - th.t_life_s / 2
        t_prime = (1 + th.xi) / th.t_life_s
        d = (1 - th.xi) / (2 * t_prime)
        if abs(tau) <= d:
            c = 1.0
        elif abs(tau) <= th.t_life_s / 2:
            c = (1 + math.cos(math.pi * t_prime * (abs(tau) - d) / th.xi)) / 2
        else:
            c = 0.0
        w_bar = th.w_star_mps * h ** (1 / 3) * (1 - 1.1 * h)
        r2bar = 0.102 * h ** (1 / 3) * (1 - 0.25 * h) * th.zi_m
        swd = 2.5 * (h - 0.5) if h > 0.5 else 0.0
        numerator += c * w_bar * math.pi * r2bar**2 * (1 - swd)
        covered += math.pi * r2bar**2
    return min(0.0, -numerator / (area - covered))


def test_environment_sink_for_two_thermals_by_hand() -> None:
    """At t = 50 s thermal A is mature (c = 1) and B is growing (|tau| = 20 s > D = 16.7 s); at 600 m
    A is at h = 0.6 (swd = 0.25) and B at h = 0.4."""
    f = ThermalField.from_seed(0, 0, scripted=TWO)
    expected = hand_sink(600.0, 50.0, TWO, f.area_m2)
    assert float(f.environment_sink_mps(600.0, 50.0)) == pytest.approx(expected, rel=1e-12)
    assert expected < 0.0
    far = np.array([-400.0, 300.0, 600.0])  # beyond 2 r2 of both
    assert float(f.updraft_at(far, 50.0)) == pytest.approx(expected, rel=1e-12)
    doubled = tuple(Thermal(**{**_as_dict(th), "w_star_mps": 2 * th.w_star_mps}) for th in TWO)
    g = ThermalField.from_seed(0, 0, scripted=doubled)
    assert float(g.environment_sink_mps(600.0, 50.0)) == pytest.approx(2 * expected, rel=1e-12)
    # At 1000 m A is above its ceiling (h = 1) and counts in neither sum; at 1400 m so is B (h = 0.93).
    z = np.array([[100.0, 600.0], [1000.0, 1400.0]])
    expected_grid = [
        [hand_sink(100.0, 50.0, TWO, f.area_m2), expected],
        [hand_sink(1000.0, 50.0, TWO[1:], f.area_m2), 0.0],
    ]
    assert f.environment_sink_mps(z, 50.0) == pytest.approx(np.array(expected_grid), rel=1e-12)


def _as_dict(th: Thermal) -> dict[str, float]:
    return {name: getattr(th, name) for name in Thermal.__dataclass_fields__}


def test_check_case_through_the_field() -> None:
    """MODELS.md §1 check case: 5 mature thermals of w* = 2.56, zi = 1401 in an arena of 1 km^2."""
    centres = [(0.0, 0.0), (400.0, 0.0), (-400.0, 0.0), (0.0, 400.0), (0.0, -400.0)]
    thermals = [Thermal(x0_m=x, y0_m=y, t_life_s=1000.0, xi=0.1) for x, y in centres]
    f = ThermalField.from_seed(0, 0, scripted=thermals, arena_radius_m=math.sqrt(1e6 / math.pi))
    we = float(f.environment_sink_mps(280.0, 500.0))
    assert we == pytest.approx(-0.1283, rel=1e-3)
    p = allen.thermal_profile(0.0, 280.0, 2.56, 1401.0)
    centre = float(f.updraft_at([0.0, 0.0, 280.0], 500.0))
    assert centre == pytest.approx(we + float(p.w2_mps) * (1 - we / float(p.w_peak_mps)), rel=1e-12)
    assert centre == pytest.approx(2.7390, abs=0.01)  # "about 2.7 m/s at the centre"


def test_thermals_that_cannot_fit_are_refused() -> None:
    zi = 1401.0
    per_thermal = math.pi * (0.102 * 0.9 ** (1 / 3) * (1 - 0.225) * zi) ** 2
    area = math.pi * 550.0**2
    n_max = math.floor(area / per_thermal)
    assert n_max == 26
    ranges = ThermalRanges(zi_m=(1000.0, zi))
    assert len(ThermalField.from_seed(1, n_max, ranges=ranges).thermals_at(0.0)) == n_max
    with pytest.raises(ParameterError) as info:
        ThermalField.from_seed(1, n_max + 1, ranges=ranges)
    message = str(info.value)
    assert "n_thermals: 27" in message
    assert f"{area:.0f} m^2" in message
    with pytest.raises(ParameterError, match="n_thermals"):  # scripted thermals count when they overlap
        ThermalField.from_seed(1, n_max, ranges=ranges, scripted=[Thermal(x0_m=0.0, y0_m=0.0, zi_m=zi)])
    late = Thermal(x0_m=0.0, y0_m=0.0, zi_m=zi, t_birth_s=10.0, t_life_s=5.0)
    ThermalField.from_seed(1, 0, scripted=[late] * n_max)
    sequential = [Thermal(x0_m=0.0, y0_m=0.0, zi_m=zi, t_birth_s=10.0 * k, t_life_s=5.0) for k in range(60)]
    assert len(ThermalField.from_seed(1, 0, scripted=sequential).scripted) == 60


def test_scripted_thermal_appears_after_latency_and_goes_at_death() -> None:
    th = Thermal(x0_m=50.0, y0_m=-20.0, t_birth_s=10.0, t_off_s=5.0, t_life_s=50.0, xi=0.5)
    f = ThermalField.from_seed(0, 0, scripted=[th])
    centre = [50.0, -20.0, 300.0]
    assert len(f.thermals_at(9.99)) == 0
    assert f.updraft_at(centre, 9.99) == 0.0
    latent = f.thermals_at(12.0)
    assert len(latent) == 1 and latent.c[0] == 0.0 and latent.thermal_id[0] == 0
    assert f.updraft_at(centre, 15.0) == 0.0  # c(t_birth + t_off) = 0: the growth starts continuously
    assert f.updraft_at(centre, 15.5) > 0.0
    mid = 15.0 + 25.0
    p = allen.thermal_profile(0.0, 300.0, th.w_star_mps, th.zi_m)
    we = float(f.environment_sink_mps(300.0, mid))
    assert we == pytest.approx(hand_sink(300.0, mid, (th,), f.area_m2), rel=1e-12)
    assert float(f.updraft_at(centre, mid)) == pytest.approx(
        we + float(p.w2_mps) * (1 - we / float(p.w_peak_mps)), rel=1e-12
    )
    assert f.updraft_at(centre, 64.99) > 0.0
    assert len(f.thermals_at(65.0)) == 0
    assert f.updraft_at(centre, 65.0) == 0.0 and f.updraft_at(centre, 500.0) == 0.0


def test_drift_moves_the_centre_by_v_t() -> None:
    moving = Thermal(x0_m=-100.0, y0_m=40.0, vx_mps=1.5, vy_mps=-0.5, t_birth_s=0.0, t_life_s=400.0)
    f = ThermalField.from_seed(0, 0, scripted=[moving])
    for t in (0.0, 10.0, 123.4, 300.0):
        snap = f.thermals_at(t)
        assert (snap.x_m[0], snap.y_m[0]) == pytest.approx((-100.0 + 1.5 * t, 40.0 - 0.5 * t), abs=1e-12)
        still = Thermal(
            **{
                **_as_dict(moving),
                "x0_m": float(snap.x_m[0]),
                "y0_m": float(snap.y_m[0]),
                "vx_mps": 0.0,
                "vy_mps": 0.0,
            }
        )
        g = ThermalField.from_seed(0, 0, scripted=[still])
        for offset in ((0.0, 0.0), (15.0, -3.0), (60.0, 20.0)):
            p = [snap.x_m[0] + offset[0], snap.y_m[0] + offset[1], 400.0]
            assert f.updraft_at(p, t) == pytest.approx(g.updraft_at(p, t), rel=1e-12, abs=1e-15)
    # Random thermals drift the same way within a generation.
    r = field(n=5)
    a, b = r.thermals_at(20.0), r.thermals_at(21.5)
    for k in range(5):
        if a.thermal_id[k] == b.thermal_id[k]:
            th = a.thermals[k]
            assert b.x_m[k] - a.x_m[k] == pytest.approx(1.5 * th.vx_mps, abs=1e-9)
            assert b.y_m[k] - a.y_m[k] == pytest.approx(1.5 * th.vy_mps, abs=1e-9)


def test_noise_statistics() -> None:
    """Over n independent intervals the sample std s of N(0, sigma^2) has sd sigma / sqrt(2 n) and the
    mean sd sigma / sqrt(n): five of those is the tolerance (about 1 in 1.7 million to fail)."""
    n, dt = 20_000, 0.001
    f = ThermalField.from_seed(8, 0, noise_std_horizontal_mps=0.3, noise_std_vertical_mps=0.1, noise_dt_s=dt)
    t = (np.arange(n) + 0.5) * dt
    samples = np.array([f.wind_at([0.0, 0.0, 300.0], float(tk)) for tk in t])
    sigma = np.array([0.3, 0.3, 0.1])
    assert np.all(np.abs(samples.std(axis=0) / sigma - 1) < 5 / math.sqrt(2 * n))
    assert np.all(np.abs(samples.mean(axis=0)) < 5 * sigma / math.sqrt(n))
    assert abs(np.corrcoef(samples[:, 0], samples[:, 1])[0, 1]) < 5 / math.sqrt(n)
    # Piecewise constant: t = k dt (even where k dt / dt rounds below k) is in interval k.
    for k in (1, 3, 7, 29, 4095, 4096, 12_345):
        assert np.array_equal(f.noise_mps(k * dt), f.noise_mps((k + 0.5) * dt))
        assert not np.array_equal(f.noise_mps(k * dt), f.noise_mps((k - 0.5) * dt))
    assert np.array_equal(f.wind_at([0.0, 0.0, 300.0], 0.01, noise=False), np.zeros(3))


def test_ambient_wind_and_still_air() -> None:
    """The paper's still air: no thermal, a uniform downdraft, vertical noise only."""
    f = ThermalField.from_seed(1, 0, ambient_wind_mps=(1.0, -2.0, -0.128), noise_std_vertical_mps=0.1)
    assert np.array_equal(f.wind_at([10.0, 20.0, 300.0], 3.0, noise=False), np.array([1.0, -2.0, -0.128]))
    w = f.wind_at(np.zeros((4, 3)), 3.0)
    assert np.array_equal(w[:, :2], np.tile([1.0, -2.0], (4, 1)))
    assert w[0, 2] == pytest.approx(-0.128 + f.noise_mps(3.0)[2], abs=1e-15)


def test_initial_population_is_stationary() -> None:
    """t_off ~ U[0, 200] s, t_life = 100 s: a stationary renewal process is in latency a fraction
    E[t_off] / E[t_off + t_life] = 1/2 of the time; slots started with uniform phase but unbiased
    lengths would give E[t_off / (t_off + 100)] = 1 - ln(3) / 2 = 0.451. With 4000 slots the
    fraction's sd is 0.0079, so 4 sd (0.032) separates the two."""
    ranges = ThermalRanges(zi_m=(100.0, 100.0), t_off_s=(0.0, 200.0), t_life_s=(100.0, 100.0))
    f = ThermalField.from_seed(2, 4000, ranges=ranges)
    tolerance = 4 * math.sqrt(0.25 / 4000)
    for t in (0.0, 700.0):
        snap = f.thermals_at(t)
        latent = np.mean([t < th.t_start_s for th in snap.thermals])
        assert abs(latent - 0.5) < tolerance
        assert abs(np.mean(snap.c == 0.0) - 0.5) < tolerance


def test_records_match_the_snapshot() -> None:
    f = field(n=4, scripted=TWO)
    snap = f.thermals_at(30.0, z_m=400.0)
    rows = f.thermal_records(30.0, z_m=400.0)
    assert len(rows) == len(snap) == 6
    for k, row in enumerate(rows):
        assert len(row) == 8
        assert row[1] == snap.thermal_id[k] and row[6] == snap.c[k]
        assert row[7] == pytest.approx(float(allen.outer_radius_m(400.0, snap.zi_m[k])), rel=1e-12)
    assert sorted(snap.thermal_id[snap.slot < 0].tolist()) == [0, 1]


def test_from_config_of_a_shipped_scenario() -> None:
    from soarlab.scenario import load_scenario

    scenario = load_scenario(Path(__file__).parents[2] / "scenarios" / "long_flight.yaml")
    f = ThermalField.from_config(
        scenario.atmosphere,
        arena_radius_m=scenario.arena.radius_m,
        thermal_seed=seed_sequence(scenario.seed, "thermals"),
        noise_seed=seed_sequence(scenario.seed, "noise"),
    )
    assert f.n_thermals == scenario.atmosphere.thermals.count == len(f.thermals_at(100.0))
    assert f.ranges.zi_m == tuple(scenario.atmosphere.thermals.ranges.zi_m)
    assert np.array_equal(
        f.wind_at([0.0, 0.0, 300.0], 5.0),
        ThermalField.from_seed(scenario.seed, 4, ranges=f.ranges, noise_std_vertical_mps=0.1).wind_at(
            [0.0, 0.0, 300.0], 5.0
        ),
    )


@pytest.mark.parametrize(
    ("kwargs", "name", "value"),
    [
        ({"zi_m": -1401.0}, "thermal.zi_m", "-1401"),
        ({"zi_m": 0.0}, "thermal.zi_m", "0.0"),
        ({"w_star_mps": -2.0}, "thermal.w_star_mps", "-2"),
        ({"xi": 0.0}, "thermal.xi", "0.0"),
        ({"xi": 1.01}, "thermal.xi", "1.01"),
        ({"t_life_s": 0.0}, "thermal.t_life_s", "0.0"),
        ({"t_life_s": -3.0}, "thermal.t_life_s", "-3"),
        ({"t_off_s": -1.0}, "thermal.t_off_s", "-1"),
        ({"x0_m": math.nan}, "thermal.x0_m", "nan"),
        ({"vy_mps": math.inf}, "thermal.vy_mps", "inf"),
        ({"t_birth_s": "soon"}, "thermal.t_birth_s", "soon"),
    ],
)
def test_bad_thermal_names_parameter_and_value(kwargs: dict, name: str, value: str) -> None:
    with pytest.raises(ParameterError) as info:
        Thermal(**({"x0_m": 0.0, "y0_m": 0.0} | kwargs))
    assert name in str(info.value) and value in str(info.value)


@pytest.mark.parametrize(
    ("build", "name", "value"),
    [
        (lambda: field(n=-1), "n_thermals", "-1"),
        (lambda: field(n=2.5), "n_thermals", "2.5"),
        (lambda: field(n=True), "n_thermals", "True"),
        (lambda: field(ranges=ThermalRanges(zi_m=(-5.0, 100.0))), "ranges.zi_m", "-5"),
        (lambda: field(ranges=ThermalRanges(w_star_mps=(3.0, 2.0))), "ranges.w_star_mps", "(3.0, 2.0)"),
        (lambda: field(ranges=ThermalRanges(xi=(0.5, 1.2))), "ranges.xi", "1.2"),
        (lambda: field(ranges=ThermalRanges(t_life_s=(0.0, 5.0))), "ranges.t_life_s", "0.0"),
        (lambda: field(ranges=ThermalRanges(t_off_s=(math.nan, 5.0))), "ranges.t_off_s", "nan"),
        (lambda: field(noise_std_vertical_mps=-0.1), "noise_std_vertical_mps", "-0.1"),
        (lambda: field(noise_dt_s=0.0), "noise_dt_s", "0.0"),
        (lambda: field(arena_radius_m=-550.0), "arena_radius_m", "-550"),
        (lambda: field(ambient_wind_mps=(0.0, math.nan, 0.0)), "ambient_wind_mps[1]", "nan"),
        (lambda: field(scripted=[{"x0_m": 0.0}]), "scripted[0]", "x0_m"),
        (lambda: ThermalField(3, thermal_seed=5, noise_seed=seed_sequence(1, "noise")), "thermal_seed", "5"),
    ],
)
def test_bad_field_input_names_parameter_and_value(build, name: str, value: str) -> None:
    with pytest.raises(ParameterError) as info:
        build()
    assert name in str(info.value) and value in str(info.value)
