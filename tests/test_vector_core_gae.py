"""VectorCore's dataset layout and PPO's GAE on it, against a worked example."""
import numpy as np
import pytest
from mushroom_rl.core import Agent, Environment, MDPInfo
from mushroom_rl.policy import Policy
from mushroom_rl.utils.spaces import Box
from mushroom_rl.utils.value_functions import compute_gae

from hiqarl.vector_core import VectorCore


class CountingEnv(Environment):
    """Batched toy: state = step count of each env; env e ends (absorbing) after `ends[e]` steps."""

    def __init__(self, ends, horizon=100):
        self.n_envs = len(ends)
        self.ends = np.array(ends)
        self.t = np.zeros(self.n_envs)
        super().__init__(MDPInfo(Box(-np.inf, np.inf, (1,)), Box(-1, 1, (1,)), 0.9, horizon))

    def reset_all(self, mask=None):
        self.t[slice(None) if mask is None else mask] = 0
        return self.t[:, None].copy()

    def step_all(self, actions):
        self.t += 1
        absorbing = self.t >= self.ends
        return self.t[:, None].copy(), self.t.copy(), absorbing, {"tag": np.arange(self.n_envs)}


class ZeroAgent(Agent):
    def __init__(self, mdp_info):
        class P(Policy):
            def draw_action(self, state):
                return np.zeros((len(state), 1))
        super().__init__(mdp_info, P())
        self.fits = []

    def fit(self, dataset, **info):
        self.fits.append((dataset, info))


def test_dataset_is_env_major_with_segment_ends_flagged():
    env = CountingEnv(ends=[2, 10])
    core = VectorCore(ZeroAgent(env.info), env)
    dataset, info = core.collect(3)
    states = [float(s[0][0]) for s in dataset]
    # env 0 ends after 2 steps and restarts; env 1 keeps counting
    assert states == [0, 1, 0, 0, 1, 2]
    assert [s[4] for s in dataset] == [False, True, False, False, False, False]
    assert [s[5] for s in dataset] == [False, True, True, False, False, True]
    assert list(info["tag"]) == [0, 0, 0, 1, 1, 1]
    # episodes continue across collects
    dataset, _ = core.collect(2)
    assert [float(s[0][0]) for s in dataset] == [1, 0, 3, 4]


def test_horizon_truncates_without_absorbing():
    env = CountingEnv(ends=[100], horizon=2)
    core = VectorCore(ZeroAgent(env.info), env)
    dataset, _ = core.collect(3)
    assert [s[4] for s in dataset] == [False, False, False]
    assert [s[5] for s in dataset] == [False, True, True]
    assert core.pop_episode_stats() == [{"return": 3.0, "length": 2, "absorbing": False}]


def test_gae_on_vector_dataset_matches_hand_values():
    env = CountingEnv(ends=[2, 10])
    core = VectorCore(ZeroAgent(env.info), env)
    dataset, _ = core.collect(3)
    s = np.array([d[0] for d in dataset]); ss = np.array([d[3] for d in dataset])
    r = np.array([d[2] for d in dataset]); ab = np.array([d[4] for d in dataset])
    last = np.array([d[5] for d in dataset])
    V = lambda x: np.full((len(x), 1), 0.5)  # constant value 0.5
    gamma, lam = 0.9, 0.8
    v_target, adv = compute_gae(V, s, ss, r, ab, last, gamma, lam)
    # env 0: (r=1, not absorbing) (r=2, absorbing: no bootstrap) | (r=1, segment end: bootstrap)
    d = [1 + 0.9 * 0.5 - 0.5, 2 - 0.5, 1 + 0.9 * 0.5 - 0.5]
    a1 = d[1]
    a0 = d[0] + gamma * lam * a1
    a2 = d[2]
    # env 1: rewards 1, 2, 3, all bootstrapped, last one is the segment end
    e = [r_ + 0.9 * 0.5 - 0.5 for r_ in (1, 2, 3)]
    b2 = e[2]; b1 = e[1] + gamma * lam * b2; b0 = e[0] + gamma * lam * b1
    assert adv[:, 0] == pytest.approx([a0, a1, a2, b0, b1, b2])
    assert v_target[:, 0] == pytest.approx(np.array([a0, a1, a2, b0, b1, b2]) + 0.5)


def test_learn_refuses_counts_that_do_not_divide():
    env = CountingEnv(ends=[5, 5])
    core = VectorCore(ZeroAgent(env.info), env)
    with pytest.raises(ValueError, match="multiple of n_envs=2"):
        core.learn(n_steps=5, n_steps_per_fit=5)
    core.learn(n_steps=8, n_steps_per_fit=4)
    assert len(core.agent.fits) == 2 and len(core.agent.fits[0][0]) == 4


def test_evaluate_runs_whole_episodes():
    env = CountingEnv(ends=[2, 3, 4])
    core = VectorCore(ZeroAgent(env.info), env)
    dataset, info = core.evaluate(n_episodes=4, get_env_info=True)
    lengths = np.diff(np.flatnonzero([True] + [d[5] for d in dataset]) )
    assert len(lengths) == 4 and list(lengths) == [2, 3, 4, 2]
    assert len(info["tag"]) == len(dataset)


def test_locomotion_speed_measurement_replays_the_collections_physics():
    """The speed measurement's physics-only half replays exactly the collection's physics calls:
    each replayed call ends where the collection's next call started (pushes change qvel only,
    and no episode ends in 5 steps from a standing start)."""
    from agents.ppo import PPOConfig, build_ppo_agent
    from environments.locomotion import Go1Locomotion
    from launchers.measure_locomotion_speed import collection, measure, physics_only

    env = Go1Locomotion(n_envs=3, seed=0)
    core = VectorCore(build_ppo_agent(env.info, PPOConfig()), env)
    rate, records = collection(core, env, 5)
    assert rate > 0 and len(records) == 5
    qpos = env.batch.bind("qpos")
    for k in range(len(records) - 1):
        physics_only(env, records[k:k + 1])
        assert np.array_equal(qpos, records[k + 1][0])
    m = measure(n_envs=2, steps=3, rounds=2, policy=None)
    assert len(m["ratio"]) == 2 and all(0 < r for r in m["ratio"])


class StepAllOnly:
    """A batched environment seen through reset_all/step_all only (no split step)."""

    def __init__(self, env):
        self.env, self.n_envs, self.info = env, env.n_envs, env.info

    def reset_all(self, mask=None):
        return self.env.reset_all(mask)

    def step_all(self, actions):
        return self.env.step_all(actions)


def test_rewards_computed_after_the_collection_equal_the_per_step_ones():
    """Go1Locomotion's split step (advance_all, then rewards_of for the whole collection): the
    dataset, info, episode statistics and normaliser equal, bit for bit, those of the same
    collection through step_all, over falls and resets (a fresh agent falls often)."""
    import torch

    from agents.ppo import PPOConfig, build_ppo_agent
    from environments.locomotion import Go1Locomotion

    results = []
    for split in (True, False):
        torch.manual_seed(0)
        env = Go1Locomotion(n_envs=4, seed=1)
        agent = build_ppo_agent(env.info, PPOConfig())
        core = VectorCore(agent, env if split else StepAllOnly(env))
        collects = [core.collect(30) for _ in range(3)]
        results.append((collects, core.pop_episode_stats(), agent.preprocessors[0].mean))
    (split_collects, split_episodes, split_mean), (step_collects, step_episodes, step_mean) = results
    assert len(split_episodes) >= 3 and split_episodes == step_episodes
    assert np.array_equal(split_mean, step_mean)
    for (d1, i1), (d2, i2) in zip(split_collects, step_collects):
        assert len(d1) == len(d2) == 4 * 30
        for field in range(6):
            assert np.array_equal(np.array([s[field] for s in d1]), np.array([s[field] for s in d2]))
        assert sorted(i1) == sorted(i2) and all(np.array_equal(i1[k], i2[k]) for k in i1)
