"""The Gymnasium environment: API conformance, determinism and the meaning of actions, observations,
rewards and episode ends, each checked against the equations of MODELS.md §4 recomputed here."""

from __future__ import annotations

import math
import re
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from soarlab import runs, sim
from soarlab.errors import ParameterError
from soarlab.gym_env import (
    DEFAULT_SCENARIO,
    ENV_ID,
    EpisodeOverError,
    SoaringEnv,
    register_envs,
)
from soarlab.scenario.load import load_scenario
from soarlab.units import G_MPS2, RAD_PER_DEG

SCENARIO = DEFAULT_SCENARIO
SHORT = ("duration_s=2",)
# The paper's 9 actions {-dmu, 0, +dmu} x {-dbeta, 0, +dbeta}, bank-major: a = 3 i + j.
EXPECTED_STEPS = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)]


def make(*overrides: str, decision_steps: int = 1, **kwargs) -> SoaringEnv:
    return SoaringEnv(SCENARIO, overrides=(*SHORT, *overrides), decision_steps=decision_steps, **kwargs)


def sigmoid(x: float, scale: float) -> float:
    """MODELS.md §4: n(x) = 2 / (1 + exp(-x ln(99) / s)) - 1."""
    return 2.0 / (1.0 + math.exp(-x * math.log(99.0) / scale)) - 1.0


def rollout(env: SoaringEnv, seed: int, actions) -> tuple[list[np.ndarray], list[float], list[dict]]:
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return observations, rewards, infos


# -- Gymnasium conformance ------------------------------------------------------------------------------


def test_check_env_passes_without_warnings():
    register_envs()
    env = gymnasium.make(ENV_ID, overrides=list(SHORT), decision_steps=10).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
    assert env.action_space == gymnasium.spaces.Discrete(9)
    assert env.observation_space.shape == (4,) and env.observation_space.dtype == np.float64
    assert np.all(env.observation_space.low == -1.0) and np.all(env.observation_space.high == 1.0)


def test_registration_is_idempotent_and_defaults_to_thermal_birth():
    register_envs()
    register_envs()
    assert sum(1 for name in gymnasium.registry if name == ENV_ID) == 1
    spec = gymnasium.spec(ENV_ID)
    assert spec.kwargs["scenario"] == str(DEFAULT_SCENARIO) and DEFAULT_SCENARIO.is_file()
    env = gymnasium.make(ENV_ID)
    assert env.unwrapped.base_scenario.id == "thermal_birth"
    assert env.unwrapped.base_scenario.duration_s == 100.0


def test_bad_arguments_raise_naming_them():
    with pytest.raises(ParameterError, match=re.escape("decision_steps: must be >= 1, got 0")):
        make(decision_steps=0)
    with pytest.raises(
        ParameterError, match=re.escape("render_mode: expected None or one of ['ansi'], got 'human'")
    ):
        make(render_mode="human")
    env = make()
    with pytest.raises(EpisodeOverError, match=re.escape("SoaringEnv.step: call reset() before step()")):
        env.step(4)
    env.reset(seed=0)
    for bad in (9, -1, 1.5, True, "4"):
        with pytest.raises(
            ParameterError, match=re.escape(f"action: expected an integer in [0, 8], got {bad!r}")
        ):
            env.step(bad)
    with pytest.raises(
        ParameterError, match=re.escape("options: SoaringEnv.reset takes none, got {'z_m': 10}")
    ):
        env.reset(options={"z_m": 10})
    # Gymnasium's own seed check (gymnasium.utils.seeding.np_random) words these.
    for bad_seed, message in (
        (-1, "Seed must be greater or equal to zero, actual value: -1"),
        (1.5, "Seed must be a python integer, actual type: <class 'float'>"),
    ):
        with pytest.raises(gymnasium.error.Error, match=re.escape(message)):
            env.reset(seed=bad_seed)


# -- same construction as `soarlab run` ------------------------------------------------------------------


def test_zero_action_flight_equals_soarlab_run_of_the_straight_baseline(tmp_path):
    """The straight baseline commands (alpha_policy, beta = 0, mu = 0) every period; so does action 4
    (no increment) from a level start: the logged final state of `soarlab run` must match exactly."""
    scenario = load_scenario("scenarios/baseline_straight.yaml", ["duration_s=0.5"])
    sim.run(scenario, tmp_path, progress=False)
    last = runs.read_trajectory(tmp_path).iloc[-1]
    env = SoaringEnv(scenario, decision_steps=50)
    env.reset()
    for _ in range(10):
        _, _, terminated, truncated, info = env.step(4)
    assert truncated and not terminated
    state = info["state"]
    assert last["t_s"] == state.t_s
    for name in ("x_m", "y_m", "z_m", "V_mps", "gamma_rad", "chi_rad", "alpha_rad"):
        assert last[name] == getattr(state, name), name


def test_episode_builds_the_scenario_of_its_seed():
    env = make("atmosphere.thermals.count=3", "initial.random_heading=true", "initial.random_offset_m=100")
    for seed in (11, 12):
        env.reset(seed=seed)
        reference = env.base_scenario.model_copy(update={"seed": seed})
        assert env.scenario.seed == seed
        assert env.flight.initial == sim.initial_state(reference)
        np.testing.assert_array_equal(
            env.flight.field.thermal_records(0.0), sim.build_field(reference).thermal_records(0.0)
        )


# -- determinism and seeding -----------------------------------------------------------------------------


def test_same_seed_and_actions_give_identical_rollouts():
    actions = np.random.default_rng(5).integers(0, 9, size=60)
    first = rollout(make(decision_steps=10), 7, actions)
    second = rollout(make(decision_steps=10), 7, actions)
    again_env = make(decision_steps=10)
    rollout(again_env, 99, actions[:5])
    again = rollout(again_env, 7, actions)
    for other in (second, again):
        assert len(other[0]) == len(first[0]) == 61
        assert all(np.array_equal(a, b) for a, b in zip(first[0], other[0], strict=True))
        assert other[1] == first[1]
        assert [i["state"].z_m for i in other[2]] == [i["state"].z_m for i in first[2]]


def test_different_seed_redraws_thermals_noise_and_start():
    overrides = ("atmosphere.thermals.count=3", "initial.random_heading=true", "initial.random_offset_m=100")
    a, b = make(*overrides), make(*overrides)
    a.reset(seed=1)
    b.reset(seed=2)
    start_a, start_b = a.flight.initial, b.flight.initial
    assert start_a.heading_rad != start_b.heading_rad and start_a.x_m != start_b.x_m
    assert math.hypot(start_a.x_m + 150.0, start_a.y_m) <= 100.0
    thermals_a, thermals_b = a.flight.field.thermal_records(0.0), b.flight.field.thermal_records(0.0)
    assert len(thermals_a) == len(thermals_b) == 4  # the scripted thermal and 3 random ones
    assert thermals_a[0][2:4] == thermals_b[0][2:4] == (0.0, 0.0)
    assert all(ta[2:4] != tb[2:4] for ta, tb in zip(thermals_a[1:], thermals_b[1:], strict=True))
    # thermal_birth's only random input is the noise: the same start, a different felt updraft.
    c, d = make(), make()
    obs_c, info_c = c.reset(seed=1)
    obs_d, info_d = d.reset(seed=2)
    assert c.flight.initial == d.flight.initial
    assert info_c["state"].wind_up_mps != info_d["state"].wind_up_mps and obs_c[1] != obs_d[1]
    assert c.step(4)[0][0] != d.step(4)[0][0]


def test_first_unseeded_reset_flies_the_scenario_seed_then_draws_reproducibly():
    a, b = make(), make()
    seeds_a = [a.reset()[1]["seed"] for _ in range(3)]
    seeds_b = [b.reset()[1]["seed"] for _ in range(3)]
    assert seeds_a[0] == a.base_scenario.seed == 2
    assert seeds_a == seeds_b and len(set(seeds_a)) == 3
    assert a.reset(seed=2)[1]["seed"] == 2


# -- actions ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("action", range(9))
def test_action_adds_its_increment_once_and_agrees_with_the_q_learner(action):
    """From mu0 = 5 deg, beta0 = 3 deg with dmu = 0.5 deg, dbeta = 0.25 deg (point mass: the state's angles
    are the command), one step of 10 control periods adds the increment exactly once."""
    env = make(
        "initial.mu_deg=5",
        "initial.beta_deg=3",
        "controller.params.dmu_deg=0.5",
        "controller.params.dbeta_deg=0.25",
        decision_steps=10,
    )
    _, info0 = env.reset(seed=3)
    s0 = info0["state"]
    _, _, _, _, info = env.step(action)
    s1 = info["state"]
    sign_mu, sign_beta = EXPECTED_STEPS[action]
    assert s1.mu_rad == s0.mu_rad + sign_mu * 0.5 * RAD_PER_DEG
    assert s1.beta_rad == s0.beta_rad + sign_beta * 0.25 * RAD_PER_DEG
    assert info["cmd_mu_rad"] == s1.mu_rad and info["cmd_beta_rad"] == s1.beta_rad
    assert info["action_applied"] and not info["guard_active"] and info["control_steps"] == 10
    # The Q-learner scores action a at the post-action angles (post_action reading, MODELS.md §4).
    learner = sim.build(env.scenario).learner
    phi = learner.action_features(s0, s0.mu_rad, s0.beta_rad)[action]
    scales = learner.config.scales()
    assert phi[3] == pytest.approx(sigmoid(s1.mu_rad, scales.mu_rad), abs=1e-15)
    assert phi[4] == pytest.approx(sigmoid(s1.beta_rad, scales.beta_rad), abs=1e-15)


def test_default_increments_are_the_papers():
    env = make()
    env.reset(seed=0)
    state = env.step(8)[4]["state"]
    assert state.mu_rad == 0.003 * RAD_PER_DEG and state.beta_rad == 0.003 * RAD_PER_DEG
    state = env.step(0)[4]["state"]
    assert state.mu_rad == 0.0 and state.beta_rad == 0.0


def test_commands_clip_at_mu_max_and_beta_max():
    env = make(
        "initial.mu_deg=24.8",
        "initial.beta_deg=-44.9",
        "controller.params.dmu_deg=0.5",
        "controller.params.dbeta_deg=0.5",
    )
    env.reset(seed=0)
    mu_max, beta_max = 25.0 * RAD_PER_DEG, 45.0 * RAD_PER_DEG
    for _ in range(3):
        state = env.step(6)[4]["state"]  # +dmu, -dbeta
        assert state.mu_rad == mu_max and state.beta_rad == -beta_max
    state = env.step(1)[4]["state"]  # -dmu, 0
    assert state.mu_rad == mu_max - 0.5 * RAD_PER_DEG and state.beta_rad == -beta_max
    # A start beyond the limit is clipped on the first command, as the Q-learner syncs it.
    env = make("initial.mu_deg=30", "controller.params.mu_max_deg=20")
    env.reset(seed=0)
    assert env.step(4)[4]["state"].mu_rad == 20.0 * RAD_PER_DEG


def test_arena_guard_flies_and_ignores_the_agent_outside_the_arena():
    """Start 1 m inside the 550 m border heading out (north): the guard takes over at the first period
    that starts outside and rolls towards its 25 deg bank at 20 deg/s (ArenaGuard defaults)."""
    overrides = ("initial.x_m=549", "initial.y_m=0")
    a, b = make(*overrides), make(*overrides)
    start = a.reset(seed=4)[1]["state"]
    b.reset(seed=4)
    outside = False
    guarded_steps = 0
    for k in range(400):
        outside = outside or math.hypot(start.x_m, start.y_m) > 550.0
        obs_a, _, _, _, info_a = a.step((8 if k % 2 else 0) if outside else 4)
        obs_b = b.step((0 if k % 2 else 8) if outside else 4)[0]
        assert info_a["guard_active"] is outside and info_a["action_applied"] is not outside
        assert np.array_equal(obs_a, obs_b)
        state = info_a["state"]
        if outside:
            guarded_steps += 1
            assert state.mu_rad - start.mu_rad == pytest.approx(20.0 * RAD_PER_DEG * 0.001, abs=1e-15)
            assert state.beta_rad == 0.0
        start = state
    assert guarded_steps > 300


# -- observation, reward, episode end ----------------------------------------------------------------------


def test_observation_is_the_sigmoid_of_the_state_with_the_learners_scales():
    env = make(
        "initial.mu_deg=5",
        "initial.beta_deg=-3",
        "controller.params.scale_zdot_mps=2",
        "controller.params.scale_gammadot_radps=0.3",
        "controller.params.scale_mu_deg=10",
        "controller.params.scale_beta_deg=20",
        decision_steps=10,
    )
    actions = np.random.default_rng(2).integers(0, 9, size=100)
    observations, _, infos = rollout(env, 8, actions)
    scales = (2.0, 0.3, 10.0 * RAD_PER_DEG, 20.0 * RAD_PER_DEG)
    for obs, info in zip(observations, infos, strict=True):
        s = info["state"]
        expected = [
            sigmoid(x, k)
            for x, k in zip((s.zdot_mps, s.gammadot_radps, s.mu_rad, s.beta_rad), scales, strict=True)
        ]
        np.testing.assert_allclose(obs, expected, rtol=0.0, atol=1e-15)
        assert obs.dtype == np.float64 and np.all(np.abs(obs) < 1.0)


@pytest.mark.parametrize(
    ("overrides", "scale", "baseline"),
    [
        ((), 1.0, 0.0),
        (("controller.params.reward_scale=2", "controller.params.reward_baseline_mps=-0.5"), 2.0, -0.5),
    ],
)
def test_reward_is_the_measured_energy_rate_over_the_decision(overrides, scale, baseline):
    env = make(*overrides, decision_steps=25)
    actions = np.random.default_rng(3).integers(0, 9, size=80)
    _, rewards, infos = rollout(env, 5, actions)
    assert len(rewards) == 80
    for before, after, reward in zip(infos, infos[1:], rewards, strict=False):
        s0, s1 = before["state"], after["state"]
        for s in (s0, s1):
            assert s.energy_height_m == pytest.approx(s.z_m + s.V_mps**2 / (2.0 * G_MPS2), rel=1e-15)
        assert s1.t_s - s0.t_s == pytest.approx(0.025, rel=1e-9)
        rate = (s1.energy_height_m - s0.energy_height_m) / (s1.t_s - s0.t_s)
        assert after["energy_rate_mps"] == rate
        assert reward == scale * (rate - baseline)


@pytest.mark.parametrize(("decision_steps", "n_steps"), [(10, 50), (30, 17)])
def test_truncated_exactly_when_the_duration_is_reached(decision_steps, n_steps):
    """0.5 s at 1 kHz is 500 control periods: 50 decisions of 10, or 16 of 30 and a last one of 20."""
    env = make("duration_s=0.5", decision_steps=decision_steps)
    env.reset(seed=0)
    for k in range(1, n_steps + 1):
        _, _, terminated, truncated, info = env.step(4)
        assert not terminated
        assert truncated is (k == n_steps)
        assert info["control_steps"] == min(k * decision_steps, 500)
    assert info["t_s"] == pytest.approx(0.5, abs=1e-12)
    with pytest.raises(EpisodeOverError, match="truncated"):
        env.step(4)
    env.reset(seed=0)
    assert env.step(4)[3] is False


def test_terminated_on_ground_contact():
    """From 1 m in a 10 deg dive at 15 m/s (sink 2.6 m/s) the ground comes within a second."""
    env = make("initial.z_m=1", "initial.gamma_deg=-10", decision_steps=10)
    env.reset(seed=0)
    for _ in range(200):
        _, _, terminated, truncated, info = env.step(4)
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["status"] == "ground_contact" and info["state"].z_m <= 0.0
    assert info["t_s"] < 1.0 and info["control_steps"] == round(info["t_s"] / 0.001)
    with pytest.raises(EpisodeOverError, match="ground_contact"):
        env.step(4)


def test_ansi_render_shows_the_state():
    env = make(render_mode="ansi")
    _, info = env.reset(seed=0)
    text = env.render()
    s = info["state"]
    assert f"z={s.z_m:.2f} m" in text and f"t={s.t_s:.3f} s" in text and "flying" in text


# -- The cue environment (soarlab/CueSoaring-v0) on the compiled engine ---------------------------------

CUE_SHORT = ("duration_s=20",)


def cue_env(*overrides: str, **kwargs):
    from soarlab.gym_env import CUE_DEFAULT_SCENARIO, CueSoaringEnv

    return CueSoaringEnv(CUE_DEFAULT_SCENARIO, overrides=(*CUE_SHORT, *overrides), **kwargs)


def test_the_cue_env_passes_check_env_and_is_registered():
    from soarlab.gym_env import CUE_ENV_ID

    register_envs()
    env = gymnasium.make(CUE_ENV_ID, overrides=list(CUE_SHORT)).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
    assert env.action_space == gymnasium.spaces.Discrete(7)
    assert env.observation_space.shape == (5,)
    assert gymnasium.spec(CUE_ENV_ID).kwargs["scenario"].endswith("env_young_thermal_cues.yaml")


def test_a_default_cue_episode_is_hundreds_of_one_second_decisions():
    from soarlab.gym_env import CueSoaringEnv

    env = CueSoaringEnv()
    assert env.decision_dt_s == 1.0
    env.reset(seed=3)
    n, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(3)
        n += 1
        done = terminated or truncated
    assert n == 300 and truncated and not terminated
    assert info["t_s"] == pytest.approx(300.0, abs=1e-6)


def test_a_bank_target_moves_the_glider_at_the_bank_rate():
    """From the start's 25 deg, target +45 deg: reached within the first 1 s decision (20 deg at
    30 deg/s); then target -45 deg: 30 deg of command change per decision (0.3 deg per 0.01 s period).
    The state's bank is the command its last period flew, one 0.3 deg step behind the newest one, so
    the banks read 45 - 29.7 = 15.3, then -14.7, then -44.7 deg."""
    env = cue_env()
    env.reset(seed=1)
    banks = []
    for action in (6, 0, 0, 0):
        obs, *_ = env.step(action)
        banks.append(obs[3] * 45.0)
        assert obs[4] * 45.0 == pytest.approx(45.0 if action == 6 else -45.0, abs=1e-9)
    assert banks == pytest.approx([45.0, 15.3, -14.7, -44.7], abs=1e-9)


def test_cue_observation_reward_and_info_are_the_flights():
    """climb = (E' - E) / T from the engine's energy heights, the reward adds the best-glide sink,
    ``dw`` is the field's updraft difference at the wing tips (recomputed here from the state), and
    info's altitude and climb are floats."""
    from soarlab.control.cues import wing_tips_m

    env = cue_env()
    _, info = env.reset(seed=5)
    field = sim.build(env._rollout.scenario).field
    sink = -env._rollout.learner.config.reward_baseline_mps
    E_prev = float(env._batch.st[0]["energy_height_m"])
    for action in (3, 4, 5, 5, 4):
        obs, reward, _, _, info = env.step(action)
        s = env._batch.st[0]
        climb = (float(s["energy_height_m"]) - E_prev) / 1.0
        E_prev = float(s["energy_height_m"])
        assert isinstance(info["altitude_m"], float) and isinstance(info["climb_mps"], float)
        assert info["altitude_m"] == float(s["z_m"])
        assert info["climb_mps"] == pytest.approx(climb, rel=1e-9, abs=1e-12)
        assert obs[2] == pytest.approx(climb, rel=1e-9, abs=1e-12)
        assert reward == pytest.approx(climb + sink, rel=1e-12)
        xr, yr, zr, xl, yl, zl = wing_tips_m(
            *(float(s[k]) for k in ("x_m", "y_m", "z_m", "chi_rad", "gamma_rad", "beta_rad", "mu_rad")),
            1.524,
        )
        t = float(s["t_s"])
        dw = field.wind_at_point(xr, yr, zr, t)[2] - field.wind_at_point(xl, yl, zl, t)[2]
        assert obs[1] * 0.04 == pytest.approx(dw, rel=1e-9, abs=1e-15)
    energy_env = cue_env(reward="energy")
    energy_env.reset(seed=5)
    _, reward, _, _, info = energy_env.step(3)
    assert reward == info["climb_mps"]


def test_cue_env_same_seed_same_episode_and_a_vector_env():
    from soarlab.gym_env import make_cue_vector_env

    runs_ = []
    for _ in range(2):
        env = cue_env()
        obs, _ = env.reset(seed=11)
        trace = [obs]
        for action in (0, 6, 2, 4, 3):
            trace.append(env.step(action)[0])
        runs_.append(np.array(trace))
    assert np.array_equal(runs_[0], runs_[1])
    vec = make_cue_vector_env(2, overrides=list(CUE_SHORT))
    obs, infos = vec.reset(seed=11)
    assert obs.shape == (2, 5) and np.array_equal(obs[0], runs_[0][0])
    obs, rewards, terminated, truncated, infos = vec.step(np.array([0, 6]))
    assert obs.shape == (2, 5) and np.array_equal(obs[0], runs_[0][1])
    assert rewards.shape == terminated.shape == truncated.shape == (2,) and not terminated.any()
    assert infos["altitude_m"].shape == (2,)


def test_cue_env_refuses_bad_arguments_by_name():
    with pytest.raises(ParameterError, match="reward: expected one of"):
        cue_env(reward="height")
    with pytest.raises(ParameterError, match="decision_s: must be a whole number"):
        cue_env(decision_s=0.015)
    env = cue_env()
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=re.escape("action: expected an integer in [0, 6]")):
        env.step(7)


def test_cue_env_reset_observation_holds_the_start_bank_and_no_cues_yet():
    """At reset no decision has been flown: a_z, dw and climb read 0 (``ppo_policy.cue_observation``
    with no previous mean and no tip reading), the bank is the start's 25 deg (25/45 of the scale) and
    the bank target 0; the first step's target is its action's (``bank_target_rad``)."""
    env = cue_env()
    obs, _ = env.reset(seed=2)
    assert obs[[0, 1, 2, 4]].tolist() == [0.0, 0.0, 0.0, 0.0]
    assert obs[3] == pytest.approx(25.0 / 45.0, rel=1e-12)
    obs, *_ = env.step(1)
    assert obs[4] == pytest.approx(-30.0 / 45.0, rel=1e-12)
