"""Speed measurement (not a test): locomotion collection throughput against physics-only
stepping.

    hiqarl measure-locomotion-speed [--policy DIR] [--n-envs 128 [64 ...]]
        [--steps N] [--rounds 15]

Both measurements use the same compiled model (the locomotion simulation options), the same
number of environments and the same physics threads (every core). *Collection* is what training
does: ``VectorCore.collect`` with the PPO policy in the loop (one batched policy call per control
step, observations, rewards, resets, the MushroomRL dataset), by default with the paper preset's
environments and steps per iteration. *Physics only* replays the very physics calls the
collection made (the same states, solver warm starts, resets, pushes and controls, so the same
contacts and solver work: MuJoCo is deterministic) on the same ``mujoco.batch.Batch`` with
nothing else in the loop.
Each round is one iteration's collection followed by its replay; the printed ratio is the median
of the per-round ratios (with their quartiles), measured in this one run.
"""
from __future__ import annotations

import statistics
import sys
import time

import numpy as np
import torch

from agents.locomotion_policy import load_trained_agent
from agents.ppo import build_ppo_agent
from environments.locomotion import Go1Locomotion, default_threads
from hiqarl.command_arguments import CommandParser
from hiqarl.locomotion_training import preset
from hiqarl.vector_core import VectorCore

STATE_FIELDS = ("qpos", "qvel", "qacc_warmstart", "ctrl")
"""The state a physics call starts from (the warm start too: the solver's work depends on it)."""


class StepRecorder:
    """Wraps ``batch.step`` to record the state and controls each physics call starts from."""

    def __init__(self, env: Go1Locomotion):
        self.env, self._step = env, env.batch.step
        self.fields = [env.batch.bind(name) for name in STATE_FIELDS]
        self.records: list[tuple[np.ndarray, ...]] = []
        env.batch.step = self

    def __call__(self, *args, **kwargs):
        self.records.append(tuple(f.copy() for f in self.fields))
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
    """Replay the same physics calls (same states, warm starts, pushes, resets and controls:
    MuJoCo is deterministic, so the same contacts and solver work) with nothing else in the
    loop."""
    fields = [env.batch.bind(name) for name in STATE_FIELDS]
    nsub = env.cfg.sim.n_substeps
    start = time.perf_counter()
    for record in records:
        for field, value in zip(fields, record):
            field[:] = value
        env.batch.step(nstep=nsub)
    return env.n_envs * len(records) / (time.perf_counter() - start)


def measure(n_envs: int, steps: int, rounds: int, policy: str | None) -> dict[str, list[float]]:
    """Per round: one collection of ``steps`` control steps per environment (what one training
    iteration collects), then the replay of its physics calls; short rounds, alternated, so that
    the machine's slow drifts in speed reach both halves of a ratio alike."""
    # training collects with the stochastic PPO policy: a folder's trained one (on the task it
    # was trained on), or a fresh one on the paper preset's task
    paper = preset("paper")
    agent, env_cfg = load_trained_agent(policy) if policy else (None, paper.env)
    env = Go1Locomotion(env_cfg, n_envs=n_envs, seed=0)
    if agent is None:
        agent = build_ppo_agent(env.info, paper.ppo)
    core = VectorCore(agent, env)
    collection(core, env, 8)  # warm-up
    out: dict[str, list[float]] = {"collection": [], "physics": [], "ratio": []}
    for _ in range(rounds):
        c, records = collection(core, env, steps)
        p = physics_only(env, records)
        out["collection"].append(c)
        out["physics"].append(p)
        out["ratio"].append(c / p)
    return out


def main(argv: list[str] | None = None) -> int:
    training = preset("paper")
    parser = CommandParser(__doc__)
    parser.add_argument("--n-envs", type=int, nargs="+", default=[training.n_envs],
                        help="environment counts to measure (default: the paper preset's, "
                             f"{training.n_envs})")
    parser.add_argument("--steps", type=int, default=None,
                        help="control steps per env per round (default: one iteration of the "
                             f"paper preset's batch, {training.batch_size} // n_envs)")
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--policy", default=None,
                        help="a policy folder whose trained PPO agent collects (default: a fresh one)")
    parser.add_argument("--policy-threads", type=int, default=1,
                        help="torch threads of the policy call (the physics threads are idle then)")
    args = parser.parse_args(argv)
    for name in ("steps", "rounds", "policy_threads"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')}={getattr(args, name)} must be >= 1")
    if min(args.n_envs) < 1:
        parser.error(f"--n-envs {min(args.n_envs)} must be >= 1")
    if args.steps is None and max(args.n_envs) > training.batch_size:
        parser.error(f"--n-envs {max(args.n_envs)} exceeds the paper preset's batch "
                     f"({training.batch_size}): give --steps")
    torch.set_num_threads(args.policy_threads)
    print(f"physics threads: {default_threads()}, policy threads: {args.policy_threads}, "
          f"substeps/control step: {training.env.sim.n_substeps}, "
          f"rounds: {args.rounds}")
    for n_envs in args.n_envs:
        steps = args.steps or training.batch_size // n_envs
        m = measure(n_envs, steps, args.rounds, args.policy)
        note = " (the paper preset's)" if n_envs == training.n_envs else ""
        print(f"{n_envs} environments{note}, rounds of {steps} control steps per environment:")
        print(f"  collection with policy : {statistics.median(m['collection']):9.0f} control steps/s")
        print(f"  physics only (replay)  : {statistics.median(m['physics']):9.0f} control steps/s")
        quartiles = statistics.quantiles(m["ratio"], n=4) if len(m["ratio"]) > 1 else m["ratio"] * 3
        print(f"  ratio collection/physics: {statistics.median(m['ratio']):.3f} "
              f"(quartiles {quartiles[0]:.3f}-{quartiles[2]:.3f}; target >= 0.85)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
