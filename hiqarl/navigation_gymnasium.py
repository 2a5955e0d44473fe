"""The Go1 navigation task (paper sections 4 and 4.1) from the protagonist's side as the
Gymnasium environment ``hiqarl/Go1Navigation-v0``: navigation actions at the navigation rate,
the frozen locomotion policy below them and the obstacle driven by a fixed adversary (with
several moving boxes, each box driven by it)."""
from __future__ import annotations

import os
from typing import Any

import gymnasium
import mujoco
import numpy as np
from mushroom_rl.core import Agent

from agents.decimated import DecimatedAgent
from agents.hierarchical import HierarchicalNavigationAgent
from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import adversary_for, build_adversary, decision_info
from agents.temperature_slot import with_temperature
from agents.uniform_random import StillAgent
from environments.locomotion_gymnasium import (RENDER_MODES, TaskFrames, check_render_mode,
                                               float32_box)
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.checkpoint import load_saved_agent
from foundation.paths import PRETRAINED_DIR, repo_path

LOCOMOTION_POLICY = PRETRAINED_DIR / "locomotion"
"""The shipped locomotion policy, the default low level."""
FIXED_ADVERSARIES = ("still", "random")


class Go1NavigationEnv(gymnasium.Env):
    """Reach the target past a moving box, commanding the frozen Go1 gait (sections 4, 4.1).

    One step is one decision of the navigation policy: the action (vx, vy, wz) in [-1, 1]^3 is
    mapped onto the locomotion policy's command range and rate-limited by
    :class:`agents.hierarchical.HierarchicalNavigationAgent`, whose frozen locomotion policy
    (``locomotion_policy``: a policy folder, by default the shipped one) turns it into joint
    targets at each of the k control steps (k = 50 Hz / ``config.nav_hz``). The box moves as
    ``adversary`` decides at the same rate: ``"still"``, ``"random"`` (the Random baseline's
    waypoints) or the folder of a saved adversary (an exported ``agent.msh`` such as
    ``results/pretrained/benchmark_adversary``, or a training run), which acts with its mean
    action and, if it reads the adversary temperature (Hi-QARL), is given ``temperature``.

    Several moving boxes (``config.n_moving`` > 1, beyond the paper: docs/many_obstacles.md):
    the adversary's policy moves every box, each on its own observation (one policy shared by
    the boxes, :class:`agents.decimated.SharedAdversary`; a saved single-box adversary is shared
    so, :func:`agents.navigation_agents.adversary_for`); ``config.observed_obstacles`` K puts the
    nearest K boxes in each navigation frame.

    Observation: the navigation block of :class:`environments.navigation.Go1Navigation`
    (``history`` frames of 11 values; 2 more per observed box beyond the first), float32.
    Reward: the sum of the k control steps' navigation rewards (Table 4). ``terminated``: a
    fall, or a collision or the target reached where the config ends episodes on them;
    ``truncated``: the episode's ``config.episode_s`` ran out. ``info``: ``reached`` and
    ``collided`` (at some control step of this step), ``success`` (reached, with no collision or
    fall so far), ``fell``, ``distance`` to the target and the adversary's reward (Table 5)
    summed over the step; with several moving boxes, ``adversary_reward`` is the mean of the
    boxes' (the scale of one box's, as the two-agent core's adversary return) and
    ``adversary_rewards`` holds each box's.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 10}

    def __init__(self, config: NavigationEnvConfig = NavigationEnvConfig(),
                 adversary: str | os.PathLike = "still",
                 locomotion_policy: str | os.PathLike = LOCOMOTION_POLICY,
                 temperature: float = 1e-3, seed: int = 0, render_mode: str | None = None,
                 width: int = 640, height: int = 480):
        check_render_mode(render_mode)
        self.mdp = Go1Navigation(config, n_envs=1, seed=seed)
        """The MushroomRL environment stepped (at the 50 Hz control rate)."""
        mdp = self.mdp
        self.k = mdp.k
        self.metadata = {**self.metadata, "render_fps": config.nav_hz}
        self.render_mode = render_mode
        self.action_space = float32_box(-np.ones(3), np.ones(3))
        nav_dim = mdp.nav_slice.stop - mdp.nav_slice.start
        self.observation_space = float32_box(np.full(nav_dim, -np.inf), np.full(nav_dim, np.inf))
        self.protagonist = self._protagonist(LocomotionPolicy.load(repo_path(locomotion_policy)))
        """The package's hierarchical agent; its navigation decisions are this env's actions."""
        self._adversary_name = adversary
        self.adversary = self._adversary(seed)
        """The obstacle's agent (decides every k control steps)."""
        obs_dim = mdp.info.observation_space.shape[0]
        reads_temperature = obs_dim in observed_entries(self.adversary.obs_slice)
        self.temperature = float(temperature) if reads_temperature else None
        """The temperature the saved adversary reads (Hi-QARL); None for one that reads none."""
        self._obs = np.zeros(obs_dim)
        self._ended = True  # until the first reset
        self._frames = TaskFrames(render_mode, width, height)

    def _protagonist(self, locomotion: LocomotionPolicy) -> HierarchicalNavigationAgent:
        """The hierarchical agent as :func:`agents.navigation_agents.build_protagonist` builds
        it, deciding what it is handed (MushroomRL's ``next_action``) instead of a SAC's draw."""
        mdp, cfg = self.mdp, self.mdp.nav_cfg
        locomotion.check_compatible(mdp.cfg.sim, cfg.commands)
        index = np.arange(mdp.nav_slice.start, mdp.nav_slice.stop)
        rate = cfg.command_rate_limit if cfg.limit_command_rate else None
        return HierarchicalNavigationAgent(mdp.info, StillAgent(decision_info(mdp, index, 3)),
                                           locomotion, self.k, index, mdp.loco_slice,
                                           command_rate_limit=rate)

    def _adversary(self, seed: int) -> DecimatedAgent:
        if str(self._adversary_name) in FIXED_ADVERSARIES:
            return build_adversary(self.mdp, str(self._adversary_name), seed=seed)
        agent = load_saved_agent(repo_path(self._adversary_name), "adversary")
        check_saved_adversary(agent, self.mdp)
        agent = adversary_for(agent, self.mdp)  # its entries in this room, each box's
        agent.deterministic = True
        return agent

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode; with ``seed``, the environment's generator (start, target, obstacles)
        and a random adversary's start from it."""
        super().reset(seed=seed)
        if seed is not None:
            self.mdp.seed(seed)
            if str(self._adversary_name) == "random":
                self.adversary = self._adversary(seed)
        self._obs = self.mdp.reset()
        self.protagonist.episode_start()
        self.adversary.episode_start()
        self._ended = False
        return self._observation(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._ended:
            raise RuntimeError("no episode is running (none started, or it ended): call reset()")
        protagonist, adversary = self.protagonist, self.adversary
        protagonist.inner.next_action = np.asarray(action, dtype=np.float64).reshape(3)
        reward = adversary_reward = 0.0
        box_rewards = np.zeros(self.mdp.n_moving)
        reached = collided = False
        for _ in range(self.k):
            state = with_temperature(self._obs, self.temperature)
            a_p = np.asarray(protagonist.draw_action(state))
            a_a = np.ravel(adversary.draw_action(state))
            self._obs, r, absorbing, record = self.mdp.step(np.concatenate(
                [a_p[protagonist.env_action_slot], a_a[adversary.env_action_slot]]))
            reward += r
            adversary_reward += float(record.adversary_reward)
            box_rewards += record.moving_rewards
            reached |= bool(record.reached)
            collided |= bool(record.collided)
            if absorbing or record.timeout:
                break
        truncated = bool(record.timeout)
        self._ended = absorbing or truncated
        info = {"success": bool(record.success), "reached": reached, "collided": collided,
                "fell": bool(record.fell), "distance": float(record.distance),
                "adversary_reward": adversary_reward}
        if self.mdp.n_moving > 1:  # the boxes' mean, one box's scale (docs/deviations.md)
            info.update(adversary_reward=float(np.mean(box_rewards)),
                        adversary_rewards=box_rewards)
        return self._observation(), float(reward), bool(absorbing), truncated, info

    def _observation(self) -> np.ndarray:
        return self._obs[self.mdp.nav_slice].astype(np.float32)

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the room from above, with the robot, the boxes and
        the target."""
        return self._frames.frame(self.mdp, self._camera)

    def _camera(self) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.lookat[:] = (0.0, 0.0, 0.0)
        camera.distance = 1.6 * max(abs(w.x) + w.hx for w in self.mdp.layout.walls) + 2.0
        camera.elevation, camera.azimuth = -60.0, 90.0
        return camera

    def close(self) -> None:
        self._frames.close()
        self.mdp.close()


def check_saved_adversary(agent: Agent, env: Go1Navigation) -> None:
    """Refuse a saved adversary that is no decimated agent, or that decides at another rate
    than this environment's navigation rate (a step here is one navigation decision). Where it
    reads its box's block is moved to this room's by
    :func:`agents.navigation_agents.adversary_for`, which refuses a policy that reads no box's
    block."""
    if not isinstance(agent, DecimatedAgent):
        raise ValueError(f"a saved adversary is a DecimatedAgent, not {type(agent).__name__}")
    if agent.k != env.k:
        raise ValueError(f"the saved adversary decides every {agent.k} control steps; this "
                         f"environment's navigation step is {env.k} control steps "
                         f"(nav_hz={env.nav_cfg.nav_hz})")


def observed_entries(obs_slice: slice | np.ndarray) -> np.ndarray:
    """The entries of the state that a decimated agent reading ``obs_slice`` sees."""
    if isinstance(obs_slice, slice):
        return np.arange(obs_slice.start or 0, obs_slice.stop, obs_slice.step or 1)
    return np.asarray(obs_slice)
