"""A scripted navigation policy: walk towards the target, turning to face it.

The reference protagonist against which the benchmark adversary is trained (it belongs to no
method, so the adversary is not tuned against any of the compared protagonists). It reads the
current navigation frame (target position in the body frame at entries 7, 8) and outputs
navigation actions in [-1, 1]^3: forward speed falling with the bearing error, no sideways
motion, yaw rate proportional to the bearing.
"""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy

TARGET_IN_BODY = slice(7, 9)


class GoToTargetPolicy(Policy):
    def __init__(self, turn_gain: float = 1.5):
        self.turn_gain = float(turn_gain)
        self._add_save_attr(turn_gain="primitive")

    def draw_action(self, state):
        tx, ty = np.asarray(state)[TARGET_IN_BODY]
        bearing = np.arctan2(ty, tx)
        forward = np.clip(np.cos(bearing), 0.0, 1.0) * np.clip(np.hypot(tx, ty), 0.0, 1.0)
        return np.array([forward, 0.0, np.clip(self.turn_gain * bearing, -1.0, 1.0)])

    def reset(self):
        pass


class ScriptedNavigator(Agent):
    """Go-to-target navigation policy as a MushroomRL agent (learns nothing)."""

    def __init__(self, mdp_info, turn_gain: float = 1.5):
        super().__init__(mdp_info, GoToTargetPolicy(turn_gain))

    def fit(self, dataset, **info):
        pass
