"""The trained-policy controller (``ppo_policy``) sees what ``CueSoaringEnv`` gives, in the readable loop.

None of these needs the optional ``rl`` extra: a stand-in policy (an object with ``predict``) plays the
trained one; the registry's model loading is checked for its errors only.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from soarlab import sim
from soarlab.aircraft.airframes import beeler_airframe_of
from soarlab.control.ppo_policy import (
    CUE_OBSERVATION_SCALES,
    PolicyConfig,
    PolicyController,
    bank_target_rad,
    cue_observation,
)
from soarlab.control.registry import build_controller
from soarlab.errors import ParameterError, SoarlabError
from soarlab.gym_env import CUE_DEFAULT_SCENARIO, CueSoaringEnv
from soarlab.units import RAD_PER_DEG


class ScriptedPolicy:
    """Plays a fixed action sequence (cycled) and keeps every observation it is given."""

    def __init__(self, actions) -> None:
        self.actions = list(actions)
        self.seen: list[np.ndarray] = []

    def predict(self, observation, deterministic=True):
        self.seen.append(np.array(observation))
        return np.int64(self.actions[(len(self.seen) - 1) % len(self.actions)]), None


def fly_readable(scenario, policy, **config):
    """Fly ``scenario`` through ``sim.fly`` with a ``PolicyController`` of ``policy`` in the learner's seat
    (inside the scenario's arena guard); the controller."""
    flight = sim.build(scenario)
    controller = PolicyController(
        policy,
        PolicyConfig(**config),
        alpha_policy=flight.learner.alpha_policy,
        control_dt_s=scenario.timing.control_dt_s,
        span_m=beeler_airframe_of(flight.aircraft.airframe).span_m,
        field=flight.field,
    )
    flight.controller.inner = controller
    sim.fly(flight, sim.Recorder(flight, None))
    return controller


def env_observations(env, seed, actions, n):
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    for k in range(n):
        obs, _, terminated, truncated, _ = env.step(actions[k % len(actions)])
        trace.append(obs)
        if terminated or truncated:
            break
    return np.array(trace)


# Targets swept across the grid, so the bank moves both ways and the tips cross the thermal's gradient.
ACTIONS = (6, 6, 5, 3, 0, 0, 1, 4, 6, 2, 3, 3, 5, 6, 6, 6, 1, 0, 4, 2)


@pytest.mark.parametrize("seed", [5, 23])
def test_the_controllers_observations_are_the_envs_to_the_bit(seed):
    """Same scenario, seed and actions: the readable loop's observation sequence (reset and every 1 s
    decision) equals the cue environment's on the compiled engine, exactly, over a 40 s flight."""
    overrides = ("duration_s=40",)
    env = CueSoaringEnv(CUE_DEFAULT_SCENARIO, overrides=overrides)
    expected = env_observations(env, seed, ACTIONS, 40)
    scenario = env._base.model_copy(update={"seed": seed})
    policy = ScriptedPolicy(ACTIONS)
    controller = fly_readable(scenario, policy)
    got = np.array(policy.seen)
    # The env's last observation ends the episode; the controller is asked at that instant too.
    assert got.shape == expected.shape == (41, 5)
    assert np.array_equal(got, expected)
    assert np.array_equal(np.array(controller.observations), got)
    assert np.count_nonzero(expected[1:, 1]) >= 20  # the tip cue is live, not the reset's 0


def test_the_observation_kernel_is_the_scaled_clipped_cues():
    """Hand values: a_z = (0.35 - 0.25) / 1 s = 0.1 m/s^2 reads 1; dw 0.02 m/s reads 0.5; a climb of
    -0.7 m/s reads -0.7; 45 deg reads 1; an a_z of 1000 m/s^2 clips at 100; no previous mean gives 0."""
    obs = cue_observation(0.35, 0.25, 1.0, 0.02, -0.7, 45.0 * RAD_PER_DEG, -15.0 * RAD_PER_DEG)
    assert obs == pytest.approx((1.0, 0.5, -0.7, 1.0, -1.0 / 3.0), rel=1e-12)
    assert cue_observation(1000.0, 0.0, 1.0, math.nan, 0.0, 0.0, 0.0)[:2] == (100.0, 0.0)
    assert cue_observation(0.5, math.nan, 1.0, 0.0, 0.0, 0.0, 0.0)[0] == 0.0
    assert CUE_OBSERVATION_SCALES[3] == pytest.approx(math.pi / 4.0, rel=1e-15)
    assert [bank_target_rad(a, 3, 15.0 * RAD_PER_DEG) / RAD_PER_DEG for a in range(7)] == pytest.approx(
        [-45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0], rel=1e-12
    )


def test_the_controller_flies_the_jsbsim_twin_deciding_once_a_second():
    """On the twin the same controller decides at t = 0, 1, ..., 6 s (7 observations), each holding the
    target its previous action chose; holding +45 deg from a 25 deg start the twin banks right."""
    from soarlab.scenario.load import load_scenario

    scenario = load_scenario("scenarios/learner_young_thermal_cues.yaml", ["duration_s=6"], backend="jsbsim")
    policy = ScriptedPolicy((6,))
    fly_readable(scenario, policy)
    seen = np.array(policy.seen)
    assert seen.shape == (7, 5)
    assert seen[0, 4] == 0.0 and np.all(seen[1:, 4] == 1.0)
    assert seen[-1, 3] * 45.0 > 35.0


def test_a_policy_outside_the_action_space_is_an_error():
    env = CueSoaringEnv(CUE_DEFAULT_SCENARIO, overrides=("duration_s=3",))
    with pytest.raises(SoarlabError, match=r"the policy chose action 7, outside \[0, 6\]"):
        fly_readable(env._base, ScriptedPolicy((7,)))


def test_the_registry_refuses_bad_parameters_and_names_the_missing_extra(tmp_path, monkeypatch):
    flight = sim.build(CueSoaringEnv(CUE_DEFAULT_SCENARIO)._base)
    common = {
        "airframe": flight.aircraft.airframe,
        "control_dt_s": 0.01,
        "field": flight.field,
        "rng": np.random.default_rng(0),
    }
    with pytest.raises(ParameterError, match="unknown parameter 'table'"):
        build_controller("ppo_policy", {"table": "x"}, **common)
    with pytest.raises(ParameterError, match="model_path: no such file"):
        build_controller("ppo_policy", {"model_path": str(tmp_path / "none.zip")}, **common)
    with pytest.raises(ParameterError, match="bank_max_deg: must be a whole number of bank_step_deg"):
        build_controller("ppo_policy", {"model_path": "m.zip", "bank_max_deg": 40.0}, **common)
    model = tmp_path / "model.zip"
    model.write_bytes(b"not a model")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # as without the rl extra
    with pytest.raises(SoarlabError, match=r'pip install -e "\.\[rl\]"'):
        build_controller("ppo_policy", {"model_path": str(model)}, **common)


def test_the_training_command_without_the_extra_names_it_and_shows_no_traceback(tmp_path):
    """``experiments/ppo_train.py`` run as if stable-baselines3 were not installed: exit status 2, one
    line naming the rl extra's install command, no traceback, no model written."""
    import subprocess
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "experiments" / "ppo_train.py"
    code = (
        "import runpy, sys; sys.modules['stable_baselines3'] = None; "
        f"sys.argv = ['ppo_train.py', '--out', {str(tmp_path / 'm.zip')!r}, '--timesteps', '10']; "
        f"runpy.run_path({str(script)!r}, run_name='__main__')"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.startswith("error: PPO training needs stable-baselines3 and torch")
    assert 'pip install -e ".[rl]"' in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "m.zip").exists()


def test_the_controller_is_a_controller_with_the_alpha_policy_it_is_given():
    from soarlab.control.alpha import ConstantAlpha
    from soarlab.control.base import Controller

    flight = sim.build(CueSoaringEnv(CUE_DEFAULT_SCENARIO)._base)
    controller = PolicyController(
        ScriptedPolicy((4,)),
        PolicyConfig(),
        alpha_policy=ConstantAlpha(0.07),
        control_dt_s=0.01,
        span_m=1.524,
        field=flight.field,
    )
    assert isinstance(controller, Controller) and controller.theta is None
    command = controller.reset(flight.aircraft.reset(flight.initial))
    assert command.alpha_rad == 0.07 and command.beta_rad == 0.0
    assert command.mu_rad == pytest.approx(25.0 * RAD_PER_DEG, rel=1e-12)  # the start's bank, held
