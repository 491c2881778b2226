"""Train PPO (stable-baselines3, default settings) on the cue environment, on training seeds only.

    python experiments/ppo_train.py --out docs/results/ppo/model.zip --timesteps 307200 \
        --figure docs/img/ppo_curve.png

Needs the optional ``rl`` extra (``pip install -e ".[rl]"``). One ``CueSoaringEnv``
(``soarlab/CueSoaring-v0``) per condition of the learner study (young thermal, still air, thermal
death: ``experiments/cues_study.py``'s ``CUE_FILES``, the cue learner's scenarios), at the cue
environment's 0.01 s RK4 step (``cues_study.COARSE_TIMING``), side by side in one process
(stable-baselines3's ``DummyVecEnv``): the cue learner also trains on the three conditions pooled, and a
policy trained on the young thermal alone never sees still air or a dying thermal. Episode ``k`` of a
condition flies roll-out ``k`` of the training batch seed (``cues_study.TRAIN_BATCH_SEED``,
``soarlab.scenario.rollouts.rollout_seed``), the seeds the cue learner trained on; the evaluation seeds
are never flown here.

PPO is stable-baselines3's defaults (``MlpPolicy``, 2048 steps per environment and update, minibatches of
64, 10 epochs, learning rate 3e-4, gamma 0.99, GAE 0.95, clip 0.2), seeded by ``--seed``, on the CPU
with one torch thread (the machine's cores are shared). Writes the model (``--out``, a ``.zip``), its
learning curve (``<out>.curve.csv``: per update, the timesteps so far, the mean episode return and the
mean altitude change of the episodes finished since the previous update, and the number of them) and a
figure of it (``--figure``, default ``<out>.curve.png``); prints a line per update (timesteps, the
curve's values, timesteps per wall second).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cues_study import COARSE_TIMING, CUE_FILES, TRAIN_BATCH_SEED

from soarlab.errors import SoarlabError

RL_HINT = 'pip install -e ".[rl]"'
CONDITIONS = ("young_thermal", "still_air", "thermal_death")


def require_rl():
    """stable-baselines3 and torch, or a SoarlabError naming the extra to install."""
    try:
        import stable_baselines3
        import torch
    except ImportError as error:
        raise SoarlabError(
            f"PPO training needs stable-baselines3 and torch, the optional rl extra ({error.name} is "
            f"missing): {RL_HINT}"
        ) from None
    return stable_baselines3, torch


def training_env(condition: str, batch_seed: int = TRAIN_BATCH_SEED):
    """The cue environment of one condition whose episode ``k`` flies ``rollout_seed(batch_seed, k)``,
    reporting ``info["altitude_change_m"]`` at an episode's end."""
    import gymnasium

    from soarlab.gym_env import CueSoaringEnv
    from soarlab.scenario.rollouts import rollout_seed

    class TrainingSeeds(gymnasium.Wrapper):
        def __init__(self, env) -> None:
            super().__init__(env)
            self.episode = 0
            self.z0_m = 0.0

        def reset(self, *, seed=None, options=None):
            obs, info = self.env.reset(seed=rollout_seed(batch_seed, self.episode), options=options)
            self.episode += 1
            self.z0_m = info["altitude_m"]
            return obs, info

        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            if terminated or truncated:
                info = {**info, "altitude_change_m": info["altitude_m"] - self.z0_m}
            return obs, reward, terminated, truncated, info

    return TrainingSeeds(CueSoaringEnv(CUE_FILES[condition], overrides=COARSE_TIMING))


def train(args) -> None:
    sb3, torch = require_rl()
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    curve_path = out.with_suffix(".curve.csv")
    conditions = args.condition or list(CONDITIONS)
    vec = DummyVecEnv(
        [lambda c=c: Monitor(training_env(c), info_keywords=("altitude_change_m",)) for c in conditions]
    )
    model = sb3.PPO("MlpPolicy", vec, seed=args.seed, device="cpu", verbose=0)

    class Curve(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict] = []
            self.returns: list[float] = []
            self.dz: list[float] = []
            self.started = time.perf_counter()

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.returns.append(float(info["episode"]["r"]))
                    self.dz.append(float(info["altitude_change_m"]))
            return True

        def _on_rollout_end(self) -> None:
            wall = time.perf_counter() - self.started
            row = {
                "timesteps": self.num_timesteps,
                "mean_episode_return": np.mean(self.returns) if self.returns else np.nan,
                "mean_altitude_change_m": np.mean(self.dz) if self.dz else np.nan,
                "episodes": len(self.returns),
                "wall_s": wall,
            }
            self.rows.append(row)
            self.returns, self.dz = [], []
            print(
                f"{row['timesteps']:9d} steps  return {row['mean_episode_return']:+8.1f}  "
                f"dz {row['mean_altitude_change_m']:+7.1f} m  ({row['episodes']} episodes)  "
                f"{row['timesteps'] / wall:6.0f} steps/s",
                flush=True,
            )
            write_curve(self.rows, curve_path)

    curve = Curve()
    model.learn(total_timesteps=args.timesteps, callback=curve)
    model.save(str(out))
    write_curve(curve.rows, curve_path)
    figure = Path(args.figure) if args.figure else out.with_suffix(".curve.png")
    plot_curve(curve_path, figure)
    print(f"wrote {out}, {curve_path} and {figure}")


def write_curve(rows, path: Path) -> None:
    import pandas as pd

    pd.DataFrame(rows).to_csv(path, index=False)


def plot_curve(curve_csv: Path, png: Path) -> None:
    """The learning curve: mean episode return and mean altitude change against timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    frame = pd.read_csv(curve_csv)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    top.plot(frame["timesteps"], frame["mean_episode_return"], marker=".")
    top.set_ylabel("mean episode return")
    top.axhline(0.0, color="grey", lw=0.5)
    bottom.plot(frame["timesteps"], frame["mean_altitude_change_m"], marker=".", color="C1")
    bottom.set_ylabel("mean altitude change (m)")
    bottom.set_xlabel("timesteps (1 s decisions, three conditions pooled)")
    bottom.axhline(0.0, color="grey", lw=0.5)
    top.set_title("PPO on soarlab/CueSoaring-v0, training seeds")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", required=True, help="the model file (.zip)")
    parser.add_argument("--timesteps", type=int, default=307_200)
    parser.add_argument("--seed", type=int, default=0, help="PPO's own seed (network, sampling)")
    parser.add_argument("--condition", action="append", default=[], choices=CONDITIONS, help="only these")
    parser.add_argument("--figure", default=None, help="the learning-curve PNG (default <out>.curve.png)")
    args = parser.parse_args(argv)
    try:
        train(args)
    except SoarlabError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
