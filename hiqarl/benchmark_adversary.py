"""The benchmark adversary (paper section 5, "a pre-trained highly rational adversary").

The adversary is SAC whose temperature is fixed at 1e-3 (the curriculum's target mean, so nearly
rational; :class:`agents.sac.TemperatureSAC` with the temperature in its observation), trained on
the benchmark maze against a reference protagonist that belongs to no compared method: the
scripted go-to-target navigator (:mod:`agents.scripted_navigator`) driving the Go1 through the
shipped locomotion policy. Its reward is Table 5's lateral tracking; it learns every 3 navigation
steps (Table 2 SAC, 500 warm-up transitions). The paper does not say how its adversary was
trained: docs/deviations.md.
"""
from __future__ import annotations

import csv
import dataclasses
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from tqdm import tqdm

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from agents.sac_config import SACConfig
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.atomic_io import atomic_write, atomic_write_json
from foundation.checkpoint import save_agent
from foundation.config import require, to_dict
from hiqarl.benchmark import BENCHMARK_ENV, BenchmarkConfig
from hiqarl.two_agent_core import TwoAgentCore


@dataclasses.dataclass(frozen=True)
class BenchmarkAdversaryConfig:
    """How the benchmark adversary is trained."""

    episodes: int = 150
    """Training episodes against the reference protagonist."""
    seed: int = 0
    """Seed of the environment, torch and numpy."""
    episode_s: float = 12.0
    """Episode length in seconds (no termination on collision or reach while training)."""
    fit_every: int = 3
    """Navigation steps between fits (one SAC gradient step per fit)."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.episode_s > 0, f"episode_s={self.episode_s} must be > 0")
        require(self.fit_every >= 1, f"fit_every={self.fit_every} must be >= 1")


def training_env(episode_s: float) -> NavigationEnvConfig:
    """The benchmark room as an adversary trains in it: episodes of ``episode_s`` seconds that
    go on after a collision or the target (the adversary keeps learning)."""
    return dataclasses.replace(BENCHMARK_ENV, terminate_on_collision=False,
                               terminate_on_reach=False, episode_s=episode_s)


def train_adversary_against(core: TwoAgentCore, episodes: int, fit_every: int,
                            desc: str = "adversary", quiet: bool = False
                            ) -> list[dict[str, Any]]:
    """Fit the core's adversary, and only it, for ``episodes`` episodes (one SAC step every
    ``fit_every`` navigation steps); the protagonist acts and never learns. One log row per
    episode."""
    rows = []
    for episode in tqdm(range(episodes), desc=desc, disable=quiet):
        r = core.run(n_episodes=1, learners=("adversary",),
                     n_steps_per_fit=fit_every * core.mdp.k)[0]
        rows.append({"episode": episode + 1, "adversary_return": round(r.adversary_return, 4),
                     "collided": int(r.collided), "reached": int(r.reached),
                     "protagonist_success": int(r.success)})
    return rows


def train_benchmark_adversary(cfg: BenchmarkAdversaryConfig, locomotion: LocomotionPolicy,
                              output: Path, quiet: bool = False) -> list[dict[str, Any]]:
    """Train the adversary and write ``agent.msh``, ``config.json`` and ``train_log.csv`` into
    ``output``; returns the log rows (one per episode)."""
    cfg.validate()
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    env_cfg = training_env(cfg.episode_s)
    env = Go1Navigation(env_cfg, n_envs=1, seed=cfg.seed)
    sac = dataclasses.replace(SACConfig(), initial_replay_size=256, warmup_transitions=500)
    protagonist = build_protagonist(env, locomotion, "scripted")
    adversary = build_adversary(env, "temperature_sac", sac)
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = BenchmarkConfig().temperature
    rows = train_adversary_against(core, cfg.episodes, cfg.fit_every, "benchmark adversary",
                                   quiet)
    save_agent(output / "agent.msh", adversary)
    atomic_write_json(output / "config.json", {"env": to_dict(env_cfg), "sac": to_dict(sac),
                                               "temperature": core.temperature,
                                               "episodes": cfg.episodes, "seed": cfg.seed,
                                               "reference_protagonist": "scripted go-to-target"})
    atomic_write(output / "train_log.csv", _csv_writer(rows))
    return rows


def _csv_writer(rows: list[dict[str, Any]]) -> Callable[[str], None]:
    def write(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return write
