"""The greedy blocker: a scripted obstacle that maximises Table 5's reward one decision ahead.

Table 5 pays the obstacle exp(-|y_robot - y_obstacle|) per navigation step. One decision moves
the box laterally by ``action * max_step`` (``max_step = obstacle_speed / nav_hz``; the
environment clips it to the lane), so, holding the robot's y for that decision, the action that
maximises the next reward takes the box as close to the robot's y as one decision can: full
speed towards it, and no overshoot,

    action = clip((y_robot - y_obstacle) / max_step, -1, 1).

It is deterministic, needs no training and plays at any obstacle speed: the evaluation
protocols use it as a rational adversary whose strength does not depend on how one was trained
(``benchmark-greedy``, ``validation-greedy``: :data:`hiqarl.benchmark.PROTOCOLS`).
"""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy


class GreedyBlockerPolicy(Policy):
    """``clip(dy / max_step, -1, 1)``, dy the robot's y relative to the box's, read from the
    adversary's observation at ``dy_index``."""

    def __init__(self, max_step: float, dy_index: int):
        if not max_step > 0:
            raise ValueError(f"max_step={max_step} must be > 0 (the obstacle must move)")
        self.max_step, self.dy_index = float(max_step), int(dy_index)
        self._add_save_attr(max_step="primitive", dy_index="primitive")

    def draw_action(self, state):
        if np.ndim(state) == 2:  # several boxes, one row each: each blocks on its own dy
            dy = np.asarray(state, dtype=np.float64)[:, self.dy_index]
            return np.clip(dy / self.max_step, -1.0, 1.0)[:, None]
        return np.array([np.clip(float(state[self.dy_index]) / self.max_step, -1.0, 1.0)])

    def reset(self):
        pass


class GreedyBlockerAgent(Agent):
    """The greedy blocker (module docstring); learns nothing."""

    def __init__(self, mdp_info, max_step: float, dy_index: int):
        super().__init__(mdp_info, GreedyBlockerPolicy(max_step, dy_index))

    def fit(self, dataset, **info):
        pass
