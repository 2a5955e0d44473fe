"""The two-agent core's scheduling on a small fake environment (no MuJoCo): who acts, what each
agent is fitted with and when, the temperature slot, and the episode records."""
import numpy as np
import pytest
from mushroom_rl.core import Agent, Environment, MDPInfo
from mushroom_rl.policy import Policy
from mushroom_rl.utils.spaces import Box

from environments.navigation_step import NavigationStep
from hiqarl.two_agent_core import TwoAgentCore

N_TERMS = len(NavigationStep.TERM_NAMES)


class CountingEnv(Environment):
    """Observation (t, 1): the step count; reward 1 and adversary reward 0.5 per step, one unit
    in the first Table 4 term; falls at step ``fall_at``; reached from step ``reach_at`` on."""

    def __init__(self, horizon=7, fall_at=None, reach_at=None, k=2, gamma=0.9):
        self.k, self.fall_at, self.reach_at = k, fall_at, reach_at
        self.actions = []
        super().__init__(MDPInfo(Box(-np.inf, np.inf, (2,)), Box(-1, 1, (3,)), gamma, horizon,
                                 0.02))

    def reset(self, state=None):
        self.t = 0
        return np.array([0.0, 1.0])

    def step(self, action):
        self.actions.append(np.asarray(action).copy())
        self.t += 1
        fell = self.t == self.fall_at
        reached = self.reach_at is not None and self.t >= self.reach_at
        terms = np.zeros(N_TERMS)
        terms[0] = 1.0
        b = lambda v: np.bool_(v)  # noqa: E731
        step = NavigationStep(
            reached=b(reached), hit_obstacle=b(False), hit_moving_obstacle=b(False),
            hit_wall=b(False), fell=b(fell), timeout=b(False), success=b(reached and not fell),
            distance=np.float64(0.0), adversary_reward=np.float64(0.5), reward_terms=terms,
            position=np.zeros(2), obstacle_x=np.float64(0.0), obstacle_y=np.float64(0.0),
            nearest_obstacle=np.int64(0),
            qpos=np.zeros(3))
        return np.array([float(self.t), 1.0]), 1.0, bool(fell), step


class _Fixed(Policy):
    def draw_action(self, state):
        raise RuntimeError


class RecordingAgent(Agent):
    """Returns ``action`` (the environment receives ``action[env_action_slot]``); records the
    states it saw, its episode starts, every dataset it is fitted with and every one it is given
    to store without a fit."""

    def __init__(self, action, env_action_slot):
        super().__init__(MDPInfo(Box(-np.inf, np.inf, (3,)), Box(-1, 1, (2,)), 0.9, 10), _Fixed())
        self.action, self.env_action_slot = np.asarray(action, dtype=float), env_action_slot
        self.seen, self.fits, self.stores, self.starts = [], [], [], 0

    def draw_action(self, state):
        self.seen.append(np.asarray(state).copy())
        return self.action

    def episode_start(self):
        self.starts += 1

    def fit(self, dataset, **info):
        self.fits.append(list(dataset))

    def store(self, dataset):
        self.stores.append(list(dataset))


def make(**env_kw):
    env = CountingEnv(**env_kw)
    protagonist = RecordingAgent([9.0, 8.0, 7.0, 0.3], slice(0, 3))  # 3 for the env, 1 kept
    adversary = RecordingAgent([0.25], slice(0, None))
    return env, protagonist, adversary, TwoAgentCore(protagonist, adversary, env)


def test_the_environment_gets_each_agents_env_slot_and_the_learner_its_samples_per_fit():
    env, protagonist, adversary, core = make(horizon=7)
    [record] = core.run(n_episodes=1, learners=("protagonist",), n_steps_per_fit=3)
    assert len(env.actions) == 7 and np.array_equal(env.actions[0], [9.0, 8.0, 7.0, 0.25])
    # fits after control steps 3 and 6, each with the samples since the previous fit; the tail
    # (step 7, the episode's last) is stored unfitted; the idle adversary gets nothing
    assert [len(f) for f in protagonist.fits] == [3, 3] and adversary.fits == []
    assert [len(d) for d in protagonist.stores] == [1] and adversary.stores == []
    assert protagonist.stores[0][0][0][0] == 6.0 and protagonist.stores[0][0][5]  # last
    state, action, reward, next_state, absorbing, last = protagonist.fits[1][0]
    assert state[0] == 3.0 and next_state[0] == 4.0 and reward == 1.0 and not absorbing
    assert np.array_equal(action, [9.0, 8.0, 7.0, 0.3])  # the whole action, for learning
    assert record.length == 7 and record.timeout and not record.fell
    assert record.protagonist_return == 7.0 and record.adversary_return == 3.5
    # gamma per navigation step: control step t is discounted by 0.9 ** (t / k), k = 2
    assert record.protagonist_discounted_return == pytest.approx(sum(0.9 ** (t / 2) for t in range(7)))
    assert record.reward_terms[NavigationStep.TERM_NAMES[0]] == 7.0
    assert protagonist.starts == adversary.starts == 1


def test_the_adversary_learns_with_its_own_reward_and_a_fall_ends_the_episode():
    env, protagonist, adversary, core = make(horizon=50, fall_at=5)
    [record] = core.run(n_episodes=1, learners=("adversary",), n_steps_per_fit=2)
    assert record.fell and not record.timeout and record.length == 5
    assert [len(f) for f in adversary.fits] == [2, 2] and protagonist.fits == []
    [tail] = adversary.stores
    assert len(tail) == 1 and tail[0][4] and tail[0][5]  # the fall: absorbing and last
    assert all(sample[2] == 0.5 for fit in adversary.fits for sample in fit)
    assert np.array_equal(adversary.fits[0][0][1], [0.25])


def test_the_temperature_is_appended_to_both_agents_states_and_recorded():
    env, protagonist, adversary, core = make(horizon=3, reach_at=2)
    core.temperature = 0.125
    [record] = core.run(n_episodes=1)
    for agent in (protagonist, adversary):
        assert [list(s) for s in agent.seen] == [[0.0, 1.0, 0.125], [1.0, 1.0, 0.125],
                                                 [2.0, 1.0, 0.125]]
    assert record.temperature == 0.125 and record.reached and record.success


def test_the_protagonist_can_read_another_temperature_than_the_adversary_plays():
    env, protagonist, adversary, core = make(horizon=2)
    core.temperature, core.protagonist_temperature = 0.001, 1.0
    core.run(n_episodes=1, learners=("protagonist", "adversary"), n_steps_per_fit=10)
    assert [list(s) for s in protagonist.seen] == [[0.0, 1.0, 1.0], [1.0, 1.0, 1.0]]
    assert [list(s) for s in adversary.seen] == [[0.0, 1.0, 0.001], [1.0, 1.0, 0.001]]
    # each agent's samples hold the states it read
    [p_tail], [a_tail] = protagonist.stores, adversary.stores
    assert list(p_tail[0][0]) == [0.0, 1.0, 1.0] and list(p_tail[0][3]) == [1.0, 1.0, 1.0]
    assert list(a_tail[0][0]) == [0.0, 1.0, 0.001]
    core.protagonist_temperature = 0.5
    core.temperature = None  # no temperature appended: nothing to read instead
    protagonist.seen.clear()
    core.run(n_episodes=1)
    assert [list(s) for s in protagonist.seen] == [[0.0, 1.0], [1.0, 1.0]]


def test_n_steps_runs_across_episodes_and_resets_between_them():
    env, protagonist, adversary, core = make(horizon=4)
    finished = core.run(n_steps=10, learners=("protagonist",), n_steps_per_fit=3)
    assert [r.length for r in finished] == [4, 4] and protagonist.starts == 3
    # the count restarts with each episode: a fit after its 3rd step, its 4th stored; the third
    # episode's two steps are stored when the call returns
    assert [len(f) for f in protagonist.fits] == [3, 3]
    assert [len(d) for d in protagonist.stores] == [1, 1, 2]
    with pytest.raises(ValueError, match="unknown learner"):
        core.run(n_steps=1, learners=("obstacle",))
    with pytest.raises(ValueError, match="exactly one"):
        core.run(n_steps=1, n_episodes=1)


@pytest.mark.parametrize("fall_at", [1, 6, 11])
def test_an_episode_ending_in_a_fall_leaves_all_its_transitions_in_the_replay_memory(fall_at):
    """A SAC adversary deciding every k = 2 control steps and fitted every 3 of its decisions:
    the memory holds exactly the episode's ceil(fall_at / 2) decisions, the last one absorbing."""
    from agents.decimated import DecimatedAgent
    from agents.sac import build_stock_sac
    from agents.sac_config import SACConfig
    env = CountingEnv(horizon=50, fall_at=fall_at, k=2)
    info = MDPInfo(Box(-np.inf, np.inf, (2,)), Box(-1, 1, (1,)), 0.9, 25, 0.04)
    sac = build_stock_sac(info, SACConfig(hidden=(8,), batch_size=2, initial_replay_size=2,
                                    warmup_transitions=2))
    adversary = DecimatedAgent(env.info, sac, k=2, obs_slice=slice(0, 2))
    protagonist = RecordingAgent([0.0, 0.0, 0.0], slice(0, 3))
    core = TwoAgentCore(protagonist, adversary, env)
    [record] = core.run(n_episodes=1, learners=("adversary",), n_steps_per_fit=3 * 2)
    assert record.fell and record.length == fall_at
    memory = sac._replay_memory  # in insertion order
    n = -(-fall_at // 2)
    assert memory.size == n
    assert [float(x[0]) for x in memory._states[:n]] == [2.0 * j for j in range(n)]
    assert [bool(x) for x in memory._absorbing[:n]] == [False] * (n - 1) + [True]
    assert [bool(x) for x in memory._last[:n]] == [False] * (n - 1) + [True]
    # block rewards: 0.5 per control step, the last block cut short by the fall
    assert list(memory._rewards[:n]) == [1.0] * (n - 1) + [0.5 * (fall_at - 2 * (n - 1))]
