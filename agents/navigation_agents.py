"""Building the navigation-level agents for a :class:`Go1Navigation` environment."""
from __future__ import annotations

from typing import Literal

import numpy as np
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.decimated import DecimatedAgent, SharedAdversary
from agents.hierarchical import HierarchicalNavigationAgent
from agents.locomotion_policy import LocomotionPolicy
from agents.greedy_blocker import GreedyBlockerAgent
from agents.random_obstacle import RandomObstacleAgent
from agents.learners import build_sac
from agents.sac_config import SACConfig
from agents.scripted_navigator import ScriptedNavigator
from agents.temperature_slot import observation_index
from agents.uniform_random import StillAgent, UniformRandomAgent
from environments.navigation import ADV_OBS_DIM, ADV_OBSTACLE_Y, ADV_ROBOT_DY, Go1Navigation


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
    (full speed towards the robot's y: :mod:`agents.greedy_blocker`). With several moving
    boxes (``env.n_moving`` > 1), one such policy shared by them all
    (:class:`agents.decimated.SharedAdversary`), each box acting on its own block."""
    index = observation_index(env.adv_slice, env.info.observation_space.shape[0],
                              policy == "temperature_sac")
    info = decision_info(env, index, 1)  # one box's decision problem, the same for each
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
    if env.n_moving > 1:
        return SharedAdversary(env.info, inner, env.k, box_index(env, len(index) > ADV_OBS_DIM))
    return DecimatedAgent(env.info, inner, env.k, index)


def box_index(env: Go1Navigation, reads_temperature: bool) -> np.ndarray:
    """(n_moving, entries): where each moving box's adversary observation lies in the state the
    core passes (its block, then the temperature slot where the policy reads it)."""
    obs_dim = env.info.observation_space.shape[0]
    return np.stack([observation_index(block, obs_dim, reads_temperature)
                     for block in env.adv_slices])


def observed_index(obs_slice: slice | np.ndarray) -> np.ndarray:
    """The entries of the state a decimated agent reading ``obs_slice`` sees."""
    if isinstance(obs_slice, slice):
        return np.arange(obs_slice.start or 0, obs_slice.stop, obs_slice.step or 1)
    return np.asarray(obs_slice)


def adversary_for(adversary: DecimatedAgent, env: Go1Navigation) -> DecimatedAgent:
    """A saved adversary as it plays ``env``: its policy reading each of ``env``'s moving boxes'
    blocks (and the temperature slot after ``env``'s observation where it reads one), at the
    rate it was trained at. Unchanged where it already reads those entries (an adversary in a
    room observed as its own was). Else its inner policy is wrapped anew: shared by every box
    with several (:class:`agents.decimated.SharedAdversary`; how the benchmark's single-box
    adversary plays a room of several moving boxes, and a shared one a room of any number), and
    pointed at the one box's block with one. A box's block holds the same values whatever the
    protagonist observes, but it sits after the navigation block, whose width follows the
    protagonist's observation settings (``observed_obstacles``, ``observe_walls``,
    ``history``): a saved adversary's entries are moved with it (docs/deviations.md). A policy
    that does not read one box's block (6 entries, and a temperature) is refused in one line."""
    boxes = getattr(adversary, "boxes", 1)
    index = np.atleast_2d(observed_index(adversary.obs_slice))
    width = index.shape[1]
    if width not in (ADV_OBS_DIM, ADV_OBS_DIM + 1):
        raise ValueError(f"the adversary moves {boxes} box(es), reading {width} entries per "
                         f"box; an adversary reads a box's {ADV_OBS_DIM} entries (and a "
                         "temperature)")
    wanted = box_index(env, width == ADV_OBS_DIM + 1)
    if boxes == env.n_moving and np.array_equal(index, wanted):
        return adversary
    played = (DecimatedAgent(env.info, adversary.inner, adversary.k, wanted[0])
              if env.n_moving == 1 else
              SharedAdversary(env.info, adversary.inner, adversary.k, wanted))
    played.deterministic = adversary.deterministic
    return played


def protagonist_for(protagonist: DecimatedAgent, env: Go1Navigation) -> DecimatedAgent:
    """A saved protagonist reading ``env``'s navigation block, and the temperature slot after
    ``env``'s observation where it reads one (the slot moves with the number of moving boxes:
    a protagonist trained with one box plays rooms of several). Unchanged where its entries
    are already those; a navigation block of another size is refused in one line."""
    index = observed_index(protagonist.obs_slice)
    width = env.nav_slice.stop - env.nav_slice.start
    if len(index) not in (width, width + 1):
        raise ValueError(f"the protagonist reads {len(index)} entries; this environment's "
                         f"navigation block holds {width} (and a temperature): evaluate it with "
                         "its run's observation settings (hiqarl.benchmark.as_played_by)")
    wanted = observation_index(env.nav_slice, env.info.observation_space.shape[0],
                               len(index) == width + 1)
    if not np.array_equal(index, wanted):
        protagonist.obs_slice = wanted
    return protagonist
