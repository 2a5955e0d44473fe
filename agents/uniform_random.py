"""Agents that learn nothing: uniform actions (random policies, the Random baseline) and the
zero action (the Static baseline's obstacle)."""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy


class UniformPolicy(Policy):
    """Uniform actions in ``[low, high]`` from its own seeded generator."""

    def __init__(self, low: np.ndarray, high: np.ndarray, seed: int = 0):
        self.low, self.high = np.asarray(low, float), np.asarray(high, float)
        self.rng = np.random.default_rng(seed)
        self._add_save_attr(low="numpy", high="numpy", rng="pickle")

    def draw_action(self, state):
        return self.rng.uniform(self.low, self.high)

    def reset(self):
        pass


class UniformRandomAgent(Agent):
    """Acts uniformly at random and learns nothing."""

    def __init__(self, mdp_info, seed: int = 0):
        super().__init__(mdp_info, UniformPolicy(mdp_info.action_space.low,
                                                 mdp_info.action_space.high, seed))

    def fit(self, dataset, **info):
        pass


class ZeroPolicy(Policy):
    """Always the zero action (one row of zeros per row of a batch of states)."""

    def __init__(self, dim: int):
        self.dim = int(dim)
        self._add_save_attr(dim="primitive")

    def draw_action(self, state):
        return np.zeros(np.shape(state)[:-1] + (self.dim,))

    def reset(self):
        pass


class StillAgent(Agent):
    """Always acts 0 (a static obstacle) and learns nothing."""

    def __init__(self, mdp_info):
        super().__init__(mdp_info, ZeroPolicy(mdp_info.action_space.shape[0]))

    def fit(self, dataset, **info):
        pass
