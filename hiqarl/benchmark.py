"""The paper's benchmark (section 5): the unseen maze, two random static obstacles and a trained,
highly rational adversary; the metric is the success rate.

Every protagonist is evaluated on the same episodes: one environment seeded with the fixed
evaluation seed plays ``episodes`` episodes in turn (start, target and static obstacles come from
that seed alone). Success (strict): the target reached with no collision and no fall; a
collision ends the episode, and so does reaching the target. The benchmark adversary acts with
its mean action at the temperature it was trained with (1e-3), which is also what a Hi-QARL
protagonist reads as the adversary's temperature.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch
from mushroom_rl.core import Agent

from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from hiqarl.config import require
from hiqarl.two_agent_core import TwoAgentCore

BENCHMARK_ENV = NavigationEnvConfig(layout="benchmark", terminate_on_collision=True,
                                    terminate_on_reach=True)


@dataclasses.dataclass(frozen=True)
class BenchmarkConfig:
    """How protagonists are evaluated."""

    episodes: int = 50
    """Episodes per trained protagonist."""
    seed: int = 20260
    """Fixed evaluation seed: the same layouts, starts and targets for every run."""
    temperature: float = 1e-3
    """The benchmark adversary's temperature (the curriculum's target mean)."""
    deterministic: bool = True
    """Protagonists act with their SAC mean action."""
    env: NavigationEnvConfig = BENCHMARK_ENV
    """The benchmark maze, strict success."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")


def evaluate_protagonist(protagonist: Agent, adversary: Agent,
                         cfg: BenchmarkConfig = BenchmarkConfig()) -> list[dict[str, Any]]:
    """Each benchmark episode's outcome for one protagonist."""
    cfg.validate()
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    protagonist.deterministic = cfg.deterministic
    adversary.deterministic = True
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = cfg.temperature
    return [{"episode": i, "success": r.success, "reached": r.reached, "collided": r.collided,
             "collided_with": r.collided_with, "fell": r.fell, "timeout": r.timeout,
             "length": r.length, "return": r.protagonist_return}
            for i, r in enumerate(core.run(n_episodes=cfg.episodes))]


def success_rate(episodes: list[dict[str, Any]]) -> float:
    """Fraction of episodes that reached the target with no collision and no fall."""
    if not episodes:
        raise ValueError("no episodes to score")
    return float(np.mean([bool(e["success"]) and not e["collided"] and not e["fell"]
                          for e in episodes]))
