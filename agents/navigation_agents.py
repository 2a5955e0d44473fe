"""Building the navigation-level agents for a :class:`Go1Navigation` environment."""
from __future__ import annotations

from typing import Literal

import numpy as np
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.decimated import DecimatedAgent
from agents.hierarchical import HierarchicalNavigationAgent
from agents.locomotion_policy import LocomotionPolicy
from agents.sac import SACConfig, build_sac
from agents.uniform_random import UniformRandomAgent
from environments.navigation import Go1Navigation


def decision_info(env: Go1Navigation, obs: slice, action_dim: int) -> MDPInfo:
    """The decision-level MDP seen by a navigation-rate agent reading ``state[obs]``."""
    dim = obs.stop - obs.start
    return MDPInfo(Box(-np.inf * np.ones(dim), np.inf * np.ones(dim)),
                   Box(-np.ones(action_dim), np.ones(action_dim)), env.nav_cfg.gamma,
                   env.info.horizon // env.k, env.info.dt * env.k)


def build_protagonist(env: Go1Navigation, locomotion: LocomotionPolicy,
                      policy: Literal["sac", "random"] = "sac", sac: SACConfig = SACConfig(),
                      seed: int = 0) -> HierarchicalNavigationAgent:
    """The hierarchical navigation agent; checks the locomotion policy fits the environment."""
    locomotion.check_compatible(env.cfg.sim, env.nav_cfg.commands)
    info = decision_info(env, env.nav_slice, 3)
    inner = build_sac(info, sac) if policy == "sac" else UniformRandomAgent(info, seed)
    return HierarchicalNavigationAgent(env.info, inner, locomotion, env.k, env.nav_slice,
                                       env.loco_slice)


def build_adversary(env: Go1Navigation, policy: Literal["sac", "random"] = "sac",
                    sac: SACConfig = SACConfig(), seed: int = 0) -> DecimatedAgent:
    """The obstacle's agent: lateral velocity in [-1, 1] at the navigation rate."""
    info = decision_info(env, env.adv_slice, 1)
    inner = build_sac(info, sac) if policy == "sac" else UniformRandomAgent(info, seed)
    return DecimatedAgent(env.info, inner, env.k, env.adv_slice)
