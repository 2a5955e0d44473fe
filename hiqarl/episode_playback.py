"""One navigation episode played and drawn: the top-down picture and, where an offscreen GL
exists, a video (MuJoCo's renderer in a process of its own, :mod:`hiqarl.navigation_video`).

Agents are given as a folder holding ``agent.msh`` (a saved navigation or adversary agent), a
training run folder (its checkpoint's protagonist or adversary), or ``random`` (uniform actions
at the navigation rate). Saved agents act with their mean action, as benchmarked.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from environments.navigation_layouts import Box2D, Layout
from foundation.checkpoint import load_saved_agent
from foundation.config import to_dict
from foundation.errors import ConfigError
from hiqarl.navigation_plot import offscreen_gl_available, plot_episode
from hiqarl.two_agent_core import EpisodeRecord, TwoAgentCore


@dataclasses.dataclass
class PlayedEpisode:
    """An episode with what its picture needs (the target and static boxes of its reset)."""

    config: NavigationEnvConfig
    seed: int
    layout: Layout
    record: EpisodeRecord
    target: list[float]
    statics: list[Box2D]


def play_episode(cfg: NavigationEnvConfig, seed: int, locomotion: LocomotionPolicy,
                 navigation: str = "random", adversary: str = "random",
                 temperature: float | None = None) -> PlayedEpisode:
    """Play the first episode of ``cfg``'s environment seeded with ``seed``; ``temperature`` is
    appended to the observations (Hi-QARL protagonists and the benchmark adversary read it)."""
    if temperature is not None and not temperature > 0:
        raise ConfigError(f"temperature {temperature} must be > 0")
    env = Go1Navigation(cfg, n_envs=1, seed=seed)
    protagonist = (build_protagonist(env, locomotion, "random", seed=seed)
                   if navigation == "random" else load_saved_agent(navigation, "protagonist"))
    obstacle = (build_adversary(env, "random", seed=seed + 1)
                if adversary == "random" else load_saved_agent(adversary, "adversary"))
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    torch.manual_seed(seed)
    for given, agent in ((navigation, protagonist), (adversary, obstacle)):
        if given != "random":
            agent.deterministic = True
    core = TwoAgentCore(protagonist, obstacle, env)
    core.temperature = temperature
    record = core.run(n_episodes=1, record_trajectory=True)[0]
    # the episode's target and static boxes, kept until the next reset
    return PlayedEpisode(cfg, seed, env.layout, record, env.target[0].tolist(),
                         env.obstacle_boxes()[0][env.n_moving:])


def draw_episode(episode: PlayedEpisode, path: str | os.PathLike, title: str = "") -> None:
    """The top-down picture of ``episode`` (PNG)."""
    plot_episode(episode.layout, episode.record, episode.target, episode.statics, path, title=title)


def film_episode(episode: PlayedEpisode, path: str | os.PathLike) -> str | None:
    """Render ``episode`` into an animated GIF; returns the GL backend used, or None (and
    writes nothing) where no offscreen GL backend (EGL or OSMesa) exists."""
    backend = offscreen_gl_available()
    if backend is None:
        return None
    record = episode.record
    with tempfile.TemporaryDirectory() as tmp:
        recorded = Path(tmp) / "episode.json"
        recorded.write_text(json.dumps({
            "config": to_dict(episode.config), "seed": episode.seed,
            "qpos": record.trajectory["qpos"], "obstacle_x": record.trajectory["obstacle_x"],
            "obstacle_y": record.trajectory["obstacle_y"],
            **{k: record.trajectory[k] for k in ("moving_x", "moving_y")
               if k in record.trajectory},  # several moving boxes
            "target": list(episode.target), "statics": [[b.x, b.y] for b in episode.statics]}))
        subprocess.run([sys.executable, "-m", "hiqarl.navigation_video", str(recorded), str(path)],
                       check=True, env={**os.environ, "MUJOCO_GL": backend})
    return backend
