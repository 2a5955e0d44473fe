"""The Random baseline's obstacle: "an obstacle with random movements" (paper section 5).

The paper gives no movement model (docs/deviations.md). Independent uniform velocities at the
navigation rate average out (a random walk of 0.03 m steps: about 0.17 m RMS lateral displacement
over a 20-s episode in the training lane), which makes Random a second Static. Here the obstacle
goes to random positions of its lane at full speed: it draws a lane position uniformly, moves
there at ``obstacle_speed``, and draws the next one on arrival (about 1 m RMS displacement over a
20-s episode in the default 3-m lane). Shared by several moving boxes, it is given their
observations as a batch and keeps one goal per box: each box goes its own random way.
"""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy


class RandomWaypointPolicy(Policy):
    """Full-speed moves to uniformly drawn lane positions, read from the obstacle's y."""

    def __init__(self, lane: tuple[float, float], max_step: float, y_index: int, seed: int = 0):
        if not lane[0] < lane[1]:
            raise ValueError(f"lane {lane} must be (low, high) with low < high")
        if not max_step > 0:
            raise ValueError(f"max_step={max_step} must be > 0 (the obstacle must move)")
        self.lane, self.max_step, self.y_index = (float(lane[0]), float(lane[1])), float(max_step), int(y_index)
        self.rng = np.random.default_rng(seed)
        self.goal: float | None = None
        self._add_save_attr(lane="primitive", max_step="primitive", y_index="primitive",
                            rng="pickle", goal="primitive", goals="numpy")

    goals: np.ndarray | None = None
    """Each box's goal where the policy moves several boxes (a batch of observations)."""

    def draw_action(self, state):
        if np.ndim(state) == 2:  # several boxes, one row each (agents/decimated.py)
            y = np.asarray(state)[:, self.y_index].astype(np.float64)
            if self.goals is None or len(self.goals) != len(y):
                self.goals = np.full(len(y), np.nan)
            for j in range(len(y)):  # box after box, as one box draws its goals
                if np.isnan(self.goals[j]) or abs(self.goals[j] - y[j]) < 1e-6:
                    self.goals[j] = float(self.rng.uniform(*self.lane))
            return np.clip((self.goals - y) / self.max_step, -1.0, 1.0)[:, None]
        y = float(state[self.y_index])
        if self.goal is None or abs(self.goal - y) < 1e-6:  # arrived: the next position
            self.goal = float(self.rng.uniform(*self.lane))
        # one decision moves the obstacle by action * max_step: full speed, no overshoot
        return np.array([np.clip((self.goal - y) / self.max_step, -1.0, 1.0)])

    def reset(self):
        self.goal = None
        self.goals = None


class RandomObstacleAgent(Agent):
    """The Random baseline's obstacle (module docstring); learns nothing."""

    def __init__(self, mdp_info, lane: tuple[float, float], max_step: float, y_index: int,
                 seed: int = 0):
        super().__init__(mdp_info, RandomWaypointPolicy(lane, max_step, y_index, seed))

    def fit(self, dataset, **info):
        pass
