"""Environment steps per second of the cue environment (``soarlab/CueSoaring-v0``), single-threaded.

    python benchmarks/env_speed.py [--steps 20000] [--scenario scenarios/env_young_thermal_cues.yaml]

Flies episodes of the point mass at one-second decisions with uniformly random bank targets (from a
seeded Generator) until ``--steps`` env steps are done, after a warm-up episode that compiles (or loads)
the kernels, and prints env steps per wall second and the simulated seconds per wall second. Resets are
counted in the wall time. Absolute timings drift with the machine's load; compare within one run.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from soarlab.gym_env import CUE_DEFAULT_SCENARIO, CueSoaringEnv


def measure(env: CueSoaringEnv, n_steps: int, seed: int = 0) -> tuple[float, float]:
    """``(env steps per second, simulated seconds per second)`` over ``n_steps`` random steps."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    started = time.perf_counter()
    simulated = 0.0
    for _ in range(n_steps):
        _, _, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        if terminated or truncated:
            simulated += info["t_s"]
            env.reset()
    wall = time.perf_counter() - started
    return n_steps / wall, simulated / wall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--scenario", default=str(CUE_DEFAULT_SCENARIO))
    parser.add_argument("--decision-s", type=float, default=1.0)
    args = parser.parse_args(argv)
    env = CueSoaringEnv(args.scenario, decision_s=args.decision_s)
    measure(env, 400)  # warm-up: compile or load the kernels
    steps_per_s, sim_per_s = measure(env, args.steps)
    print(f"{args.steps} env steps at {env.decision_dt_s:g} s decisions ({args.scenario})")
    print(f"env steps/s: {steps_per_s:,.0f}   simulated s per wall s: {sim_per_s:,.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
