"""Several moving boxes and the K nearest boxes in the protagonist's frame (beyond the paper:
section 6's future work; docs/many_obstacles.md): the shared adversary's per-box transitions on
a small fake environment, the K-nearest ordering and padding by hand, the lanes, the per-box
scripted and trained adversaries, the two-moving-box protocols and a tiny training run."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from mushroom_rl.core import Agent, Environment, MDPInfo
from mushroom_rl.policy import Policy
from mushroom_rl.utils.spaces import Box

from agents.decimated import DecimatedAgent, SharedAdversary, mean_action
from environments.navigation_step import NavigationStep
from foundation.config import ConfigError
from hiqarl.two_agent_core import TwoAgentCore

N_TERMS = len(NavigationStep.TERM_NAMES)


class TwoBoxEnv(Environment):
    """Observation (t, 10 + t, 20 + t): the step count, then box 0's and box 1's one-entry
    blocks; box j's Table 5 reward at step t is (j + 1) t; never absorbing."""

    n_moving = 2

    def __init__(self, horizon=6, k=2):
        self.k = k
        self.actions = []
        super().__init__(MDPInfo(Box(-np.inf, np.inf, (3,)), Box(-1, 1, (14,)), 0.9, horizon,
                                 0.02))

    def reset(self, state=None):
        self.t = 0
        return np.array([0.0, 10.0, 20.0])

    def step(self, action):
        self.actions.append(np.asarray(action).copy())
        self.t += 1
        t = float(self.t)
        b = np.bool_(False)
        step = NavigationStep(
            reached=b, hit_obstacle=b, hit_moving_obstacle=b, hit_wall=b, fell=b, timeout=b,
            success=b, distance=np.float64(1.0), adversary_reward=np.float64(t),
            reward_terms=np.zeros(N_TERMS), position=np.zeros(2), obstacle_x=np.float64(0.0),
            obstacle_y=np.float64(0.0), nearest_obstacle=np.int64(0), qpos=np.zeros(3),
            moving_x=np.zeros(2), moving_y=np.zeros(2), moving_rewards=np.array([t, 2 * t]))
        return np.array([t, 10.0 + t, 20.0 + t]), 0.0, False, step


class _Unused(Policy):
    def draw_action(self, state):
        raise RuntimeError


class ScaledInner(Agent):
    """The shared policy: action 0.01 x its observation, row by row; records its fits."""

    def __init__(self):
        super().__init__(MDPInfo(Box(-np.inf, np.inf, (1,)), Box(-1, 1, (1,)), 0.9, 10),
                         _Unused())
        self.fits, self.stores, self.asked = [], [], []

    def draw_action(self, state):
        self.asked.append(np.asarray(state).copy())
        return 0.01 * np.asarray(state)

    def fit(self, dataset, **info):
        self.fits.append(list(dataset))

    def store(self, dataset):
        self.stores.append(list(dataset))


class StillProtagonist(Agent):
    def __init__(self):
        super().__init__(MDPInfo(Box(-np.inf, np.inf, (3,)), Box(-1, 1, (12,)), 0.9, 10),
                         _Unused())
        self.env_action_slot = slice(0, 12)

    def draw_action(self, state):
        return np.zeros(12)

    def fit(self, dataset, **info):
        pass


def test_the_shared_adversary_books_one_transition_per_box_and_decision_with_its_reward():
    env = TwoBoxEnv(horizon=6, k=2)
    inner = ScaledInner()
    adversary = SharedAdversary(env.info, inner, 2, np.array([[1], [2]]))
    core = TwoAgentCore(StillProtagonist(), adversary, env)
    [record] = core.run(n_episodes=1, learners=("adversary",), n_steps_per_fit=4)
    # each decision asks the shared policy once, for both boxes' observations
    assert [a.tolist() for a in inner.asked] == [[[10.0], [20.0]], [[12.0], [22.0]],
                                                 [[14.0], [24.0]]]
    assert env.actions[0][12:].tolist() == [0.1, 0.2]  # box j gets the policy's action j
    # 6 steps, k = 2: 3 decisions x 2 boxes = 6 transitions; fits after steps 4 (2 decisions)
    # and the tail (1 decision) stored; box j's reward sums (j + 1) t over its block
    transitions = [s for fit in inner.fits for s in fit] + [s for d in inner.stores for s in d]
    assert [len(f) for f in inner.fits] == [4] and [len(d) for d in inner.stores] == [2]
    assert [(s[0][0], s[2], s[3][0]) for s in transitions] == [
        (10.0, 3.0, 12.0), (20.0, 6.0, 22.0), (12.0, 7.0, 14.0), (22.0, 14.0, 24.0),
        (14.0, 11.0, 16.0), (24.0, 22.0, 26.0)]
    assert [s[1].tolist() for s in transitions[:2]] == [[0.1], [0.2]]
    assert [s[5] for s in transitions] == [False] * 4 + [True] * 2  # the episode's last
    # the adversary's return: the mean of the boxes' returns, 21 and 42
    assert record.adversary_return == 31.5


def test_the_core_refuses_an_adversary_of_another_box_count():
    env = TwoBoxEnv()
    single = DecimatedAgent(env.info, ScaledInner(), 2, np.array([1]))
    with pytest.raises(ValueError, match="moves 1 box.*n_moving=2"):
        TwoAgentCore(StillProtagonist(), single, env)


def test_the_k_nearest_boxes_sorted_and_padded_by_hand():
    from environments.navigation import nearest_obstacle, nearest_obstacles
    position = np.array([[0.0, 0.0]])
    centres = np.array([[[3.0, 0.0], [0.0, -2.0], [1.0, 1.0]]])
    halves = np.array([[0.5, 0.5], [0.25, 0.25], [0.25, 0.25]])
    # closest points: (2.5, 0) at 2.5 m, (0, -1.75) at 1.75 m, (0.75, 0.75) at 1.06 m
    vectors, order = nearest_obstacles(position, centres, halves, 4)
    assert order.tolist() == [[2, 1, 0, 0]]  # nearest first; the 4th slot repeats the farthest
    assert vectors[0].tolist() == [[0.75, 0.75], [0.0, -1.75], [2.5, 0.0], [2.5, 0.0]]
    # K = 1 is the nearest box of section 4.1, ties to the lower index, on any input
    rng = np.random.default_rng(0)
    position = rng.uniform(-2, 2, (200, 2))
    centres = rng.uniform(-2, 2, (200, 5, 2)).round(1)
    halves = np.full((5, 2), 0.25)
    centres[:, 1] = centres[:, 0]  # boxes 0 and 1 tie everywhere
    vec, index = nearest_obstacle(position, centres, halves)
    vectors, order = nearest_obstacles(position, centres, halves, 1)
    assert np.array_equal(vectors[:, 0], vec) and np.array_equal(order[:, 0], index)
    assert not np.any(order[:, 0] == 1)


def _env(cfg=None, **kw):
    from environments.navigation import Go1Navigation
    from environments.navigation_config import NavigationEnvConfig
    env = Go1Navigation(cfg or NavigationEnvConfig(**kw), n_envs=1, seed=3)
    env.reset()
    return env


def test_the_frame_holds_the_k_nearest_boxes_with_their_extents_by_hand():
    env = _env(n_moving=2, observed_obstacles=3, observe_extent=True)
    assert env.frame_dim == 9 + 3 * 4 and env.info.observation_space.shape[0] == (
        57 + 3 * env.frame_dim + 2 * 6)
    env._qpos[0, 0:2] = (0.0, 0.0)
    env._qpos[0, 3:7] = (1.0, 0.0, 0.0, 0.0)  # yaw 0: the body frame is the world's
    env.moving_x[0] = (-1.0, 1.0)
    env.moving_y[0] = (0.0, 1.0)
    frame = env._frame()[0]
    # box 0 (0.25 x 0.4 half sizes) at (-1, 0): closest point (-0.75, 0), 0.75 m; box 1 at
    # (1, 1): (0.75, 0.6), 0.96 m; no static box, so the third slot repeats box 1
    assert frame[9:].tolist() == pytest.approx([-0.75, 0.0, 0.25, 0.4, 0.75, 0.6, 0.25, 0.4,
                                                0.75, 0.6, 0.25, 0.4])
    assert env.nearest_index[0] == 0
    env.moving_y[0] = (0.0, 0.1)  # box 1 now nearer: (0.75, 0) against (-0.75, 0), a tie
    assert env._frame()[0][9:13].tolist() == pytest.approx([-0.75, 0.0, 0.25, 0.4])


def test_lanes_are_drawn_apart_and_static_boxes_keep_out_of_them():
    from environments.navigation_layouts import LAYOUTS
    lanes = LAYOUTS["training_lanes"]
    assert lanes.lane_spacing == pytest.approx(0.95) and lanes.max_moving == 4
    assert LAYOUTS["training"].max_moving == 1 and LAYOUTS["benchmark_lanes"].max_moving == 5
    # one box: one uniform draw of the range (today's lane); two: sorted uniforms in the range
    # shortened by one spacing, the second moved up by it
    assert lanes.draw_lanes(np.random.default_rng(5), 1) == [
        np.random.default_rng(5).uniform(-1.5, 1.5)]
    free = np.sort(np.random.default_rng(5).uniform(-1.5, 1.5 - 0.95, 2))
    assert lanes.draw_lanes(np.random.default_rng(5), 2) == pytest.approx(
        [free[0], free[1] + 0.95])
    env = _env(layout="benchmark_lanes", n_moving=2)
    for _ in range(15):
        env.reset()
        boxes = env.obstacle_boxes()[0]
        x = env.moving_x[0]
        assert x[1] - x[0] >= 0.95 - 1e-12 and -2.0 <= x[0] and x[1] <= 2.0
        assert len(boxes) == 4 and not boxes[0].overlaps(boxes[1])
        for static in boxes[2:]:
            assert all(not static.overlaps(env.layout.lane_box(lane), 0.45) for lane in x)


def test_bad_box_counts_are_refused_in_one_line():
    from environments.navigation_config import NavigationEnvConfig
    with pytest.raises(ConfigError, match=r"layout 'training' can move 1\.\.1 boxes.*not "
                       r"n_moving=2; layouts that draw lanes: benchmark_lanes, training_lanes"):
        NavigationEnvConfig(layout="training", n_moving=2).validate()
    with pytest.raises(ConfigError, match=r"1\.\.4 boxes .*not n_moving=5"):
        NavigationEnvConfig(n_moving=5).validate()
    with pytest.raises(ConfigError, match="observed_obstacles=0 must be >= 1"):
        NavigationEnvConfig(observed_obstacles=0).validate()


def test_a_stored_environment_without_the_fields_has_one_box_and_observes_the_nearest():
    from environments.navigation_config import NavigationEnvConfig
    from foundation.config import from_dict
    old = from_dict(NavigationEnvConfig, {"layout": "training_lanes"})
    assert (old.n_moving, old.observed_obstacles, old.observe_extent) == (1, 1, False)


def test_scripted_adversaries_move_or_hold_each_box_on_its_own():
    from agents.navigation_agents import build_adversary
    env = _env(n_moving=2)
    env.moving_y[0] = (-1.0, 0.02)
    env._qpos[0, 1] = 0.0
    state = env._observe()[0]
    step = env.nav_cfg.obstacle_speed / env.nav_cfg.nav_hz  # 0.03 m per decision
    greedy = build_adversary(env, "greedy")
    assert isinstance(greedy, SharedAdversary) and greedy.boxes == 2
    assert greedy.draw_action(state).tolist() == pytest.approx([1.0, -0.02 / step])
    assert build_adversary(env, "still").draw_action(state).tolist() == [0.0, 0.0]
    random = build_adversary(env, "random", seed=9)
    goals = np.random.default_rng(9).uniform(-1.5, 1.5, 2)  # one goal per box, box after box
    assert random.draw_action(state).tolist() == pytest.approx(
        np.clip((goals - [-1.0, 0.02]) / step, -1, 1).tolist())


def test_the_benchmark_adversary_moves_each_box_with_its_own_observation():
    from agents.navigation_agents import adversary_for, protagonist_for
    from foundation.checkpoint import load_saved_agent
    from hiqarl.benchmark import BENCHMARK_ADVERSARY, TWO_MOVING_ENV, load_adversary
    single = load_adversary(BENCHMARK_ADVERSARY)
    env = _env(TWO_MOVING_ENV)
    shared = adversary_for(single, env)
    assert shared.boxes == 2 and shared.inner is single.inner
    dim = env.info.observation_space.shape[0]  # 102: the temperature slot after it
    assert shared.obs_slice.tolist() == [list(range(90, 96)) + [dim],
                                         list(range(96, 102)) + [dim]]
    state = np.append(env._observe()[0], 1e-3)
    shared.deterministic = True
    per_box = [mean_action(single.inner, state[row]) for row in shared.obs_slice]
    assert shared.draw_action(state) == pytest.approx(np.ravel(per_box), abs=1e-6)
    # a Hi-QARL protagonist trained with one box reads the slot where this room puts it
    run = "results/runs/nav200-lanes/hiqarl/seed-100"
    protagonist = protagonist_for(load_saved_agent(run, "protagonist"), env)
    assert protagonist.obs_slice.tolist() == list(range(57, 90)) + [dim]
    with pytest.raises(ValueError, match="reads 34 entries.*holds 51"):
        protagonist_for(protagonist, _env(observed_obstacles=4))


def test_the_two_moving_protocols_and_a_zero_shot_episode(tmp_path):
    from agents.locomotion_policy import LocomotionPolicy
    from agents.navigation_agents import build_protagonist
    from environments.navigation import Go1Navigation
    from foundation.checkpoint import load_saved_agent
    from foundation.paths import PRETRAINED_DIR
    from hiqarl.benchmark import (BENCHMARK_ADVERSARY, PROTOCOLS, as_played_by,
                                  evaluate_protagonist, load_adversary)
    seeds = {p.cfg.seed for name, p in PROTOCOLS.items() if "two-moving" not in name}
    bench, val = PROTOCOLS["benchmark-two-moving"], PROTOCOLS["validation-two-moving"]
    assert (bench.file, val.file) == ("benchmark_two_moving.json", "validation_two_moving.json")
    assert bench.cfg.seed != val.cfg.seed and not {bench.cfg.seed, val.cfg.seed} & seeds
    assert (bench.cfg.episodes, val.cfg.episodes) == (100, 50)
    for p in (bench, val):
        assert (p.cfg.env.layout, p.cfg.env.n_moving, p.adversary) == (
            "benchmark_lanes", 2, BENCHMARK_ADVERSARY)
    short = dataclasses.replace(val.cfg, episodes=1,
                                env=dataclasses.replace(val.cfg.env, episode_s=1.0))
    run = "results/runs/nav200-lanes/hiqarl/seed-100"  # trained with one box, K = 1
    played = dataclasses.replace(short, env=as_played_by(short.env, Path(run)))
    [episode] = evaluate_protagonist(load_saved_agent(run, "protagonist"),
                                     load_adversary(BENCHMARK_ADVERSARY), played)
    assert episode["length"] == 50 or episode["collided"] or episode["fell"]
    walker = build_protagonist(Go1Navigation(short.env), LocomotionPolicy.load(
        PRETRAINED_DIR / "locomotion"), "swerve")
    [episode] = evaluate_protagonist(walker, load_adversary(BENCHMARK_ADVERSARY), short)
    assert episode["length"] >= 1 and isinstance(episode["success"], bool)


def test_a_tiny_run_trains_a_shared_adversary_over_two_boxes(train_tiny):
    import csv
    from foundation.checkpoint import load_saved_agent
    run = train_tiny("hiqarl", 0, "env.n_moving=2", "env.observed_obstacles=2")
    adversary = load_saved_agent(run, "adversary")
    assert isinstance(adversary, SharedAdversary) and adversary.boxes == 2
    [row] = list(csv.DictReader(open(run / "log.csv")))
    # Table 5 pays at most 1 per navigation step and box; 0.4-s episodes hold 4 of them
    assert 0 < float(row["adversary_return"]) <= 4.0 and math.isfinite(
        float(row["protagonist_return"]))
