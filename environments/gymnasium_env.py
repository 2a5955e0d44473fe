"""A gymnasium task as a MushroomRL ``Environment`` (MushroomRL 1.10's ``Gym`` wraps the retired
``gym`` package). Used for small agent checks such as the SAC parity run on Pendulum-v1."""
from __future__ import annotations

import gymnasium
import numpy as np
from mushroom_rl.core import Environment, MDPInfo
from mushroom_rl.utils.spaces import Box


class GymnasiumEnv(Environment):
    """A continuous-action gymnasium environment; episodes end at termination (absorbing) or at
    MushroomRL's horizon (truncation is left to the horizon)."""

    def __init__(self, name: str, horizon: int, gamma: float = 0.99, **kwargs):
        self.env = gymnasium.make(name, max_episode_steps=horizon, **kwargs)
        obs, act = self.env.observation_space, self.env.action_space
        if not isinstance(act, gymnasium.spaces.Box):
            raise ValueError(f"{name} has a {type(act).__name__} action space; only Box is supported")
        info = MDPInfo(Box(obs.low, obs.high), Box(act.low, act.high), gamma, horizon)
        self._next_seed: int | None = None
        super().__init__(info)

    def seed(self, seed: int) -> None:
        self._next_seed = int(seed)
        self.env.action_space.seed(int(seed))

    def reset(self, state=None):
        obs, _ = self.env.reset(seed=self._next_seed)
        self._next_seed = None  # only the first reset after seed() is seeded
        return np.asarray(obs, dtype=np.float64)

    def step(self, action):
        obs, reward, terminated, _, info = self.env.step(np.asarray(action, dtype=np.float32))
        return np.asarray(obs, dtype=np.float64), float(reward), bool(terminated), info
