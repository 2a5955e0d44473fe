"""The gymnasium wrapper used for the SAC parity run: MushroomRL episodes, seeding, bad spaces."""
import numpy as np
import pytest
from mushroom_rl.core import Core

from agents.uniform_random import UniformRandomAgent
from environments.gymnasium_env import GymnasiumEnv


def rollout(seed):
    env = GymnasiumEnv("Pendulum-v1", horizon=50)
    env.seed(seed)
    agent = UniformRandomAgent(env.info, seed=seed)
    return Core(agent, env).evaluate(n_episodes=2, quiet=True), env


def test_pendulum_episodes_follow_the_horizon_and_the_seed():
    dataset, env = rollout(3)
    assert env.info.action_space.shape == (1,) and env.info.observation_space.shape == (3,)
    assert len(dataset) == 100 and sum(step[5] for step in dataset) == 2  # two 50-step episodes
    rewards = np.array([step[2] for step in dataset])
    assert np.all(rewards <= 0) and np.all(rewards >= -16.3)  # Pendulum's cost bounds
    again, _ = rollout(3)
    assert np.array_equal(np.array([s[0] for s in dataset]), np.array([s[0] for s in again]))
    other, _ = rollout(4)
    assert not np.array_equal(dataset[0][0], other[0][0])


def test_discrete_action_spaces_are_refused():
    with pytest.raises(ValueError, match="CartPole-v1 has a Discrete action space"):
        GymnasiumEnv("CartPole-v1", horizon=10)
