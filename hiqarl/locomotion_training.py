"""Training the low-level Go1 locomotion policy with PPO: experiment config, run folder, resume.

One experiment, top to bottom: build the batched :class:`Go1Locomotion`, a
:class:`KLAdaptivePPO` agent and a :class:`VectorCore`; per iteration collect
``n_envs * steps_per_env`` transitions (Table 1: batch 2048), fit, append one CSV row; checkpoint
every few minutes; export the policy at the end. A finished run is not redone and a killed run
resumes from its last checkpoint.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from agents.locomotion_policy import export_policy
from agents.ppo import PPOConfig, build_ppo_agent
from environments.locomotion import REWARD_TERM_NAMES, Go1Locomotion, UnstableSimulation
from environments.locomotion_config import LocomotionEnvConfig
from foundation.checkpoint import load_checkpoint, save_checkpoint
from foundation.errors import CheckpointError, DivergenceError
from foundation.config import ConfigError, require, to_dict
from foundation.run_folder import RunFolder, write_run_metadata
from foundation.stopping import StopRequest, stop_request
from hiqarl.vector_core import VectorCore


@dataclasses.dataclass(frozen=True)
class LocomotionTrainConfig:
    """The locomotion experiment."""

    env: LocomotionEnvConfig = LocomotionEnvConfig()
    """The task (simulation options, commands, rewards, randomisation)."""
    ppo: PPOConfig = PPOConfig()
    """PPO hyper-parameters (Table 1)."""
    n_envs: int = 128
    """Environments stepped together, one batched policy call per step (128, not 64: more
    physics per call amortises the Python around it; launchers/measure_locomotion_speed.py
    measures the collection against physics alone, docs/performance.md)."""
    steps_per_env: int = 16
    """Steps per environment per iteration: batch = n_envs * steps_per_env (Table 1: 2048)."""
    total_env_steps: int = 25_000_000
    """Training length in control steps (the paper does not give one)."""
    seed: int = 0
    """Seed of the environments, torch and numpy."""
    checkpoint_minutes: float = 5.0
    """Wall-clock minutes between checkpoints."""
    physics_threads: int = 0
    """Threads stepping the physics (0: every core this process may use)."""
    fit_threads: int = 0
    """Torch threads during PPO fits (0: every core; collection always uses one)."""

    def validate(self) -> None:
        require(self.n_envs >= 1, f"n_envs={self.n_envs} must be >= 1")
        require(self.steps_per_env >= 1, f"steps_per_env={self.steps_per_env} must be >= 1")
        require(self.total_env_steps >= self.batch_size,
                f"total_env_steps={self.total_env_steps} must be >= one batch ({self.batch_size})")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.checkpoint_minutes > 0, "checkpoint_minutes must be > 0")

    @property
    def batch_size(self) -> int:
        return self.n_envs * self.steps_per_env

    @property
    def n_iterations(self) -> int:
        return math.ceil(self.total_env_steps / self.batch_size)


FINITE_COLUMNS = ("mean_step_reward", "actor_loss", "kl", "entropy", "policy_std", "value_mean")
"""Log columns that must stay finite numbers (a diverged PPO run stops)."""

PRESETS: dict[str, LocomotionTrainConfig] = {
    # Minutes on 2 cores: checks the whole pipeline, does not learn to walk.
    "quick": LocomotionTrainConfig(n_envs=16, steps_per_env=32, total_env_steps=16 * 32 * 20,
                                   checkpoint_minutes=1.0),
    # Table 1 PPO, batch 2048 = 128 envs x 16 steps. The shipped policy was trained with 64 envs
    # x 32 steps and a (256, 256, 128) actor (its COMMAND gives them as overrides of this preset).
    "paper": LocomotionTrainConfig(),
}


def preset(name: str) -> LocomotionTrainConfig:
    if name not in PRESETS:
        raise ConfigError(f"unknown config preset {name!r}; allowed: {sorted(PRESETS)}")
    return PRESETS[name]


LOG_FIELDS = (["iteration", "env_steps", "wall_s", "steps_per_s", "episodes", "mean_return",
               "mean_episode_length", "fall_rate", "mean_step_reward", "penalty_factor",
               "actor_loss", "kl", "clip_fraction", "lr", "entropy", "policy_std", "value_mean"]
              + ["reward_" + t for t in REWARD_TERM_NAMES])


class LocomotionTrainer:
    """Owns one run folder ``results/locomotion/ppo/seed-<n>/``."""

    def __init__(self, cfg: LocomotionTrainConfig, run_dir: str | Path, extend: bool = False):
        cfg.validate()
        self.cfg = cfg
        self.run = RunFolder(run_dir, cfg, LOG_FIELDS, extendable=("total_env_steps",))
        if self.run.needs_extension:
            if not extend:
                raise ConfigError(f"{self.run.path} holds a run with a smaller total_env_steps; "
                                  "pass --extend to continue it to the new budget")
            self.run.extend()
        self.run_dir = self.run.path
        self.ckpt_path, self.log_path = self.run.checkpoint, self.run.log

    @property
    def finished(self) -> bool:
        return self.run.finished

    # ------------------------------------------------------------------ training
    def train(self, quiet: bool = False, command: list[str] | None = None) -> dict[str, Any]:
        if self.finished:
            return self.run.summary()
        with self.run.lock(), stop_request() as stop:  # one writer per run folder
            return self._train(quiet, command, stop)

    def _train(self, quiet: bool, command: list[str] | None,
               stop: StopRequest | None = None) -> dict[str, Any]:
        """The training loop; a stop signal (:mod:`foundation.stopping`) ends it after the
        current iteration and a checkpoint."""
        cfg = self.cfg
        torch.manual_seed(cfg.seed)
        np.random.seed(cfg.seed)
        env = Go1Locomotion(cfg.env, n_envs=cfg.n_envs, seed=cfg.seed,
                            n_threads=cfg.physics_threads or None)
        resumed = None
        if self.ckpt_path.exists():
            agents, state = load_checkpoint(self.ckpt_path)
            agent = agents["ppo"]
            if "env" not in state:
                raise CheckpointError(f"{self.ckpt_path} holds no environment state (a checkpoint "
                                      "of an older hiqarl): it cannot be resumed exactly; start "
                                      "the run in a new folder")
            iteration, env_steps, wall = state["iteration"], state["env_steps"], state["wall_s"]
            self.run.truncate_log(iteration)
            resumed = state
        else:
            write_run_metadata(self.run_dir, to_dict(cfg), command)
            agent = build_ppo_agent(env.info, cfg.ppo)
            iteration, env_steps, wall = 0, 0, 0.0
            self.run.truncate_log(0)
        core = VectorCore(agent, env)
        if resumed is not None:  # the in-flight episodes go on where they were
            env.load_state_dict(resumed["env"])
            core.load_state_dict(resumed["core"])
        fit_threads = cfg.fit_threads or torch.get_num_threads()
        last_ckpt = time.monotonic()
        bar = tqdm(total=cfg.n_iterations, initial=iteration, disable=quiet, dynamic_ncols=True,
                   desc="locomotion PPO")
        while iteration < cfg.n_iterations and not stop:
            t0 = time.perf_counter()
            env.env_steps = env_steps
            try:
                torch.set_num_threads(1)
                dataset, info = core.collect(cfg.steps_per_env)
                torch.set_num_threads(fit_threads)
                agent.fit(dataset, **info)
            except (ValueError, RuntimeError) as err:
                diverged = self._divergence_in(iteration + 1, agent, err)
                if diverged is None:
                    raise
                raise diverged from err
            iteration += 1
            env_steps += cfg.batch_size
            dt = time.perf_counter() - t0
            wall += dt
            row = self._log_row(iteration, env_steps, wall, dt, env, agent, core, dataset, info)
            bad = [k for k in FINITE_COLUMNS if k in row and not math.isfinite(row[k])]
            if bad or not np.all(np.isfinite(agent.policy.get_weights())):
                quantity = f"{bad[0]} = {row[bad[0]]}" if bad else "a policy parameter"
                raise DivergenceError(f"{self.run_dir} diverged at iteration {iteration}: "
                                      f"{quantity} is not finite; lower the learning rates")
            self.run.append_log(row)
            bar.update(1)
            bar.set_postfix(ret=f"{row['mean_return']:.2f}", fall=f"{row['fall_rate']:.2f}",
                            len=f"{row['mean_episode_length']:.0f}")
            if time.monotonic() - last_ckpt > 60 * cfg.checkpoint_minutes:
                self._checkpoint(agent, env, core, iteration, env_steps, wall)
                last_ckpt = time.monotonic()
        bar.close()
        self._checkpoint(agent, env, core, iteration, env_steps, wall)
        if stop and iteration < cfg.n_iterations:  # a stop signal came
            stop.stop(self.run_dir, iteration)
        export_policy(agent, cfg.env, self.run_dir / "policy", train_log=self.log_path)
        summary = {"iterations": iteration, "env_steps": env_steps, "train_wall_s": wall}
        self.run.mark_done(summary)
        return summary

    def _divergence_in(self, iteration: int, agent, err: Exception) -> DivergenceError | None:
        """The DivergenceError that ``err``, raised while collecting or fitting ``iteration``,
        stands for (None where it is no divergence): MuJoCo's warnings of a blown-up
        simulation (:class:`UnstableSimulation`), or torch refusing a distribution whose
        parameters are not finite (a policy parameter, or its standard deviation overflowing)."""
        if isinstance(err, UnstableSimulation):
            what = str(err)
        elif not np.all(np.isfinite(agent.policy.get_weights())):
            what = "a policy parameter is not finite"
        elif "invalid values" in str(err):
            what = ("a policy's output is not finite (torch: " + str(err).splitlines()[0][:80]
                    + ")")
        else:
            return None
        return DivergenceError(f"{self.run_dir} diverged during iteration {iteration}: {what}; "
                               "lower the learning rates or check the inputs")

    def _checkpoint(self, agent, env, core, iteration, env_steps, wall) -> None:
        save_checkpoint(self.ckpt_path, {"ppo": agent}, {
            "iteration": iteration, "env_steps": env_steps, "wall_s": wall,
            "env": env.state_dict(), "core": core.state_dict()})
        export_policy(agent, self.cfg.env, self.run_dir / "policy", train_log=self.log_path)

    # ------------------------------------------------------------------ log
    def _log_row(self, iteration, env_steps, wall, dt, env, agent, core, dataset, info):
        episodes = core.pop_episode_stats()
        rewards = np.array([s[2] for s in dataset])
        row: dict[str, Any] = {
            "iteration": iteration, "env_steps": env_steps, "wall_s": round(wall, 2),
            "steps_per_s": round(self.cfg.batch_size / dt, 1), "episodes": len(episodes),
            "mean_return": float(np.mean([e["return"] for e in episodes])) if episodes else math.nan,
            "mean_episode_length": (float(np.mean([e["length"] for e in episodes]))
                                    if episodes else math.nan),
            "fall_rate": (float(np.mean([e["absorbing"] for e in episodes]))
                          if episodes else math.nan),
            "mean_step_reward": float(rewards.mean()), "penalty_factor": env.penalty_factor,
        }
        row.update(agent.fit_stats)
        for term, mean in zip(REWARD_TERM_NAMES, np.mean(info["reward_terms"], axis=0)):
            row["reward_" + term] = float(mean)
        return row
