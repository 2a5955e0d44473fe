"""Benchmark (not a test): locomotion collection throughput against physics-only stepping.

    python launchers/benchmark_locomotion_throughput.py [--n-envs 64] [--steps 64] [--rounds 3]
        [--policy DIR]

Both measurements use the same compiled model (the locomotion simulation options), the same
number of environments and the same physics threads (every core). *Collection* is what training
does: ``VectorCore.collect`` with the PPO policy in the loop (one batched policy call per control
step, observations, rewards, resets, the MushroomRL dataset). *Physics only* steps the same
``mujoco.batch.Batch`` for the same number of control steps with the robots held at the home pose
plus small random targets (all four feet in contact, as in walking). Rounds alternate the two and
the printed ratio is the median of the per-round ratios, measured in this one run.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from agents.locomotion_policy import LocomotionPolicy
from agents.ppo import PPOConfig, build_ppo_agent
from environments.locomotion import Go1Locomotion, default_threads
from hiqarl.vector_core import VectorCore


def physics_only(env: Go1Locomotion, steps: int, rng: np.random.Generator) -> float:
    env.reset_all()
    n, nsub = env.n_envs, env.cfg.sim.n_substeps
    ctrl = env.ix.home_ctrl + 0.05 * rng.standard_normal((steps, n, 12))
    bound = env.batch.bind("ctrl")
    start = time.perf_counter()
    for t in range(steps):
        bound[:] = ctrl[t]
        env.batch.step(nstep=nsub)
    return n * steps / (time.perf_counter() - start)


def collection(core: VectorCore, steps: int) -> float:
    start = time.perf_counter()
    core.collect(steps)
    return core.n_envs * steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=64, help="control steps per env per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--policy", default=None, help="a policy folder (default: a fresh PPO agent)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = Go1Locomotion(n_envs=args.n_envs, seed=0)
    agent = (LocomotionPolicy.load(args.policy) if args.policy
             else build_ppo_agent(env.info, PPOConfig()))
    core = VectorCore(agent, env)
    rng = np.random.default_rng(0)
    collection(core, 8)  # warm-up
    physics_only(env, 8, rng)
    ratios, coll, phys = [], [], []
    for _ in range(args.rounds):
        core.reset_episodes()
        c = collection(core, args.steps)
        p = physics_only(env, args.steps, rng)
        coll.append(c)
        phys.append(p)
        ratios.append(c / p)
    print(f"environments: {args.n_envs}, physics threads: {default_threads()}, "
          f"substeps/control step: {env.cfg.sim.n_substeps}, rounds: {args.rounds}")
    print(f"collection with policy : {statistics.median(coll):9.0f} control steps/s "
          f"(rounds: {', '.join(f'{x:.0f}' for x in coll)})")
    print(f"physics only           : {statistics.median(phys):9.0f} control steps/s "
          f"(rounds: {', '.join(f'{x:.0f}' for x in phys)})")
    print(f"ratio collection/physics: {statistics.median(ratios):.3f} (target >= 0.85)")


if __name__ == "__main__":
    main()
