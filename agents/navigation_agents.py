"""Building the navigation-level agents for a :class:`Go1Navigation` environment."""
from __future__ import annotations

from typing import Literal

import numpy as np
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.decimated import DecimatedAgent
from agents.hierarchical import HierarchicalNavigationAgent
from agents.locomotion_policy import LocomotionPolicy
from agents.greedy_blocker import GreedyBlockerAgent
from agents.random_obstacle import RandomObstacleAgent
from agents.learners import build_sac
from agents.sac_config import SACConfig
from agents.scripted_navigator import ScriptedNavigator
from agents.temperature_slot import observation_index
from agents.uniform_random import StillAgent, UniformRandomAgent
from environments.navigation import ADV_OBSTACLE_Y, ADV_ROBOT_DY, Go1Navigation


def decision_info(env: Go1Navigation, obs: np.ndarray, action_dim: int) -> MDPInfo:
    """The decision-level MDP seen by a navigation-rate agent reading ``state[obs]``."""
    dim = len(obs)
    return MDPInfo(Box(-np.inf * np.ones(dim), np.inf * np.ones(dim)),
                   Box(-np.ones(action_dim), np.ones(action_dim)), env.nav_cfg.gamma,
                   env.info.horizon // env.k, env.info.dt * env.k)


def build_protagonist(env: Go1Navigation, locomotion: LocomotionPolicy,
                      policy: Literal["sac", "random", "scripted", "swerve"] = "sac",
                      sac: SACConfig = SACConfig(),
                      seed: int = 0, with_temperature: bool = False
                      ) -> HierarchicalNavigationAgent:
    """The hierarchical navigation agent: ordinary SAC with learned temperature, ``random``,
    or a calibration protagonist (``scripted``: the straight walker; ``swerve``: the swerver;
    :mod:`agents.scripted_navigator`); checks that the locomotion policy fits the environment. ``with_temperature``: the adversary's alpha,
    appended by the core, is part of its observation (Hi-QARL)."""
    locomotion.check_compatible(env.cfg.sim, env.nav_cfg.commands)
    index = observation_index(env.nav_slice, env.info.observation_space.shape[0], with_temperature)
    info = decision_info(env, index, 3)
    inner = {"sac": lambda: build_sac(info, sac), "random": lambda: UniformRandomAgent(info, seed),
             "scripted": lambda: ScriptedNavigator(info),
             "swerve": lambda: ScriptedNavigator(info, rule="swerve")}[policy]()
    rate = env.nav_cfg.command_rate_limit if env.nav_cfg.limit_command_rate else None
    return HierarchicalNavigationAgent(env.info, inner, locomotion, env.k, index, env.loco_slice,
                                       command_rate_limit=rate)


def build_adversary(env: Go1Navigation,
                    policy: Literal["sac", "temperature_sac", "random", "still",
                                    "greedy"] = "sac",
                    sac: SACConfig = SACConfig(), seed: int = 0) -> DecimatedAgent:
    """The obstacle's agent, lateral velocity in [-1, 1] at the navigation rate: ``sac``
    (learned temperature, RARL), ``temperature_sac`` (alpha read from its observation, which
    then ends with it: Hi-QARL), ``random`` (full-speed moves to random lane positions: the
    Random baseline, :mod:`agents.random_obstacle`), ``still`` (never moves) or ``greedy``
    (full speed towards the robot's y: :mod:`agents.greedy_blocker`)."""
    index = observation_index(env.adv_slice, env.info.observation_space.shape[0],
                              policy == "temperature_sac")
    info = decision_info(env, index, 1)
    if policy in ("sac", "temperature_sac"):
        inner = build_sac(info, sac, per_sample_temperature=policy == "temperature_sac")
    elif policy == "random":
        inner = RandomObstacleAgent(info, env.layout.moving_obstacle_y,
                                    env.nav_cfg.obstacle_speed / env.nav_cfg.nav_hz,
                                    ADV_OBSTACLE_Y, seed)
    elif policy == "still":
        inner = StillAgent(info)
    elif policy == "greedy":
        inner = GreedyBlockerAgent(info, env.nav_cfg.obstacle_speed / env.nav_cfg.nav_hz,
                                   ADV_ROBOT_DY)
    else:
        raise ValueError(f"unknown adversary policy {policy!r}; allowed: sac, temperature_sac, "
                         "random, still, greedy")
    return DecimatedAgent(env.info, inner, env.k, index)
