"""Benchmark (not a test): locomotion collection throughput against physics-only stepping.

    python launchers/benchmark_locomotion_throughput.py [--n-envs 64] [--steps 64] [--rounds 3]
        [--policy DIR]

Both measurements use the same compiled model (the locomotion simulation options), the same
number of environments and the same physics threads (every core). *Collection* is what training
does: ``VectorCore.collect`` with the PPO policy in the loop (one batched policy call per control
step, observations, rewards, resets, the MushroomRL dataset). *Physics only* replays the very physics
calls the collection made (the same states, resets, pushes and controls, so the same contacts and
solver work: MuJoCo is deterministic) on the same ``mujoco.batch.Batch`` with nothing else in the
loop. Rounds alternate the two and
the printed ratio is the median of the per-round ratios, measured in this one run.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from agents.locomotion_policy import load_trained_agent
from agents.ppo import PPOConfig, build_ppo_agent
from environments.locomotion import Go1Locomotion, default_threads
from hiqarl.vector_core import VectorCore


class StepRecorder:
    """Wraps ``batch.step`` to record the state and controls each physics call starts from."""

    def __init__(self, env: Go1Locomotion):
        self.env, self._step = env, env.batch.step
        self.qpos, self.qvel, self.ctrl = env.batch.bind("qpos"), env.batch.bind("qvel"), env.batch.bind("ctrl")
        self.records: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        env.batch.step = self

    def __call__(self, *args, **kwargs):
        self.records.append((self.qpos.copy(), self.qvel.copy(), self.ctrl.copy()))
        return self._step(*args, **kwargs)

    def detach(self) -> None:
        self.env.batch.step = self._step


def collection(core: VectorCore, env: Go1Locomotion, steps: int) -> tuple[float, list]:
    """Control steps/s of ``core.collect``, and the physics calls it made."""
    recorder = StepRecorder(env)
    start = time.perf_counter()
    core.collect(steps)
    rate = core.n_envs * steps / (time.perf_counter() - start)
    recorder.detach()
    return rate, recorder.records


def physics_only(env: Go1Locomotion, records: list) -> float:
    """Replay the same physics calls (same states, pushes, resets and controls: MuJoCo is
    deterministic, so the same contacts and solver work) with nothing else in the loop."""
    qpos, qvel, ctrl = env.batch.bind("qpos"), env.batch.bind("qvel"), env.batch.bind("ctrl")
    nsub = env.cfg.sim.n_substeps
    start = time.perf_counter()
    for q, v, u in records:
        qpos[:], qvel[:], ctrl[:] = q, v, u
        env.batch.step(nstep=nsub)
    return env.n_envs * len(records) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=64, help="control steps per env per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--policy", default=None,
                        help="a policy folder whose trained PPO agent collects (default: a fresh one)")
    parser.add_argument("--policy-threads", type=int, default=1,
                        help="torch threads of the policy call (the physics threads are idle then)")
    args = parser.parse_args()
    torch.set_num_threads(args.policy_threads)
    env = Go1Locomotion(n_envs=args.n_envs, seed=0)
    # training collects with the stochastic PPO policy: a folder's trained one, or a fresh one
    agent = (load_trained_agent(args.policy)[0] if args.policy
             else build_ppo_agent(env.info, PPOConfig()))
    core = VectorCore(agent, env)
    collection(core, env, 8)  # warm-up
    ratios, coll, phys = [], [], []
    for _ in range(args.rounds):
        core.reset_episodes()
        c, records = collection(core, env, args.steps)
        p = physics_only(env, records)
        coll.append(c)
        phys.append(p)
        ratios.append(c / p)
    print(f"environments: {args.n_envs}, physics threads: {default_threads()}, "
          f"policy threads: {args.policy_threads}, "
          f"substeps/control step: {env.cfg.sim.n_substeps}, rounds: {args.rounds}")
    print(f"collection with policy : {statistics.median(coll):9.0f} control steps/s "
          f"(rounds: {', '.join(f'{x:.0f}' for x in coll)})")
    print(f"physics only (replay)  : {statistics.median(phys):9.0f} control steps/s "
          f"(rounds: {', '.join(f'{x:.0f}' for x in phys)})")
    print(f"ratio collection/physics: {statistics.median(ratios):.3f} (target >= 0.85)")


if __name__ == "__main__":
    main()
