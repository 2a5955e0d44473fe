"""The hierarchical navigation agent of section 4.1: navigation SAC over the frozen PPO policy.

Every k control steps the navigation SAC picks ``(vx, vy, wz)`` in [-1, 1]^3 from the navigation
observation; the action is mapped linearly onto the command range the locomotion policy was
trained on, passed through a rate limiter at every 50 Hz step (when one is given:
:mod:`agents.command_rate`) and put into the locomotion observation's command slot; the frozen
PPO policy then turns it into joint targets. The returned action is
``[12 joint targets | 3 navigation actions]``: the Core sends the joint targets to the
environment and the dataset keeps the navigation action for learning.
"""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent

from agents.command_rate import CommandRateLimiter
from agents.decimated import DecimatedAgent
from agents.locomotion_policy import LocomotionPolicy, PolicyReference
from environments.locomotion import obs_slice as loco_obs_slice
from environments.locomotion_config import CommandRange

JOINTS = slice(0, 12)
NAV_ACTION = slice(12, 15)


def command_from_action(action: np.ndarray, commands: CommandRange) -> np.ndarray:
    """Map [-1, 1]^3 linearly onto the command box (vx, vy, wz)."""
    low = np.array([commands.vx[0], commands.vy[0], commands.wz[0]])
    high = np.array([commands.vx[1], commands.vy[1], commands.wz[1]])
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return low + (a + 1.0) * 0.5 * (high - low)


class HierarchicalNavigationAgent(DecimatedAgent):
    """Navigation SAC (``inner``) every ``k`` steps, frozen locomotion PPO every step."""

    def __init__(self, mdp_info, nav_sac: Agent, locomotion: LocomotionPolicy, k: int,
                 nav_slice: slice, loco_slice: slice,
                 command_rate_limit: tuple[float, float, float] | None = None):
        super().__init__(mdp_info, nav_sac, k, nav_slice)
        self.locomotion = locomotion
        self.loco_slice = loco_slice
        self.commands = locomotion.env_config.commands
        self.command = np.zeros(3)
        self._command_slot = loco_obs_slice("command")
        if command_rate_limit is not None:  # (vx, vy m/s^2, wz rad/s^2)
            self._limiter = CommandRateLimiter(command_rate_limit,
                                               locomotion.env_config.sim.control_dt)
        # a gait loaded from a folder is saved as a reference to it (path and content hash,
        # checked on load): a kept protagonist holds only its own networks
        self.locomotion_reference = locomotion.reference
        self._add_save_attr(locomotion="mushroom" if locomotion.reference is None else "none",
                            locomotion_reference="pickle", loco_slice="pickle",
                            commands="pickle", command="numpy", _command_slot="pickle",
                            _limiter="pickle")

    locomotion_reference: PolicyReference | None = None
    """The gait's folder and hash (None: a copy of the gait is saved with the agent, as for a
    policy built in memory and in agents saved before references)."""

    def _post_load(self) -> None:
        super()._post_load()
        if self.locomotion is None and self.locomotion_reference is not None:
            self.locomotion = self.locomotion_reference.load()

    _limiter: CommandRateLimiter | None = None
    """The command rate limiter; None: commands pass unchanged (as in agents saved before it)."""

    @property
    def action_slot(self) -> slice:
        return NAV_ACTION

    @property
    def env_action_slot(self) -> slice:
        return JOINTS

    def episode_start(self) -> None:
        super().episode_start()
        if self._limiter is not None:
            self._limiter.reset()

    def draw_action(self, state: np.ndarray) -> np.ndarray:
        nav_action = self.decide(state)
        self.command = command_from_action(nav_action, self.commands)
        if self._limiter is not None:
            self.command = self._limiter(self.command)
        loco_obs = np.array(state[self.loco_slice], dtype=np.float64)
        loco_obs[self._command_slot] = self.command
        joints = self.locomotion.act(loco_obs)
        return np.concatenate([joints, nav_action])
