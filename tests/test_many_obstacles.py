"""Several moving boxes and the K nearest boxes in the protagonist's frame (beyond the paper:
section 6's future work; docs/many_obstacles.md): the shared adversary's per-box transitions on
a small fake environment, the K-nearest ordering and padding by hand, the lanes, the per-box
scripted and trained adversaries, the two-moving-box protocols and a tiny training run; the best
response, the benchmark adversary's training and the Gymnasium task with several boxes (each
box's transitions and rewards), each of them with one box as the single-box code gave it, and a
saved adversary pointed at the blocks of a room observed otherwise."""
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
    run = "results/nav200-lanes/hiqarl/seed-100"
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
    run = "results/nav200-lanes/hiqarl/seed-100"  # trained with one box, K = 1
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


# ---------------------------------------------------------------- the best response, per box

SMALL_SAC = dict(batch_size=8, initial_replay_size=8, warmup_transitions=8, hidden=(16,))
"""tests/conftest.py's TINY_SAC as SACConfig fields (the stock learner)."""


def _gait():
    from agents.locomotion_policy import LocomotionPolicy
    from foundation.paths import PRETRAINED_DIR
    return LocomotionPolicy.load(PRETRAINED_DIR / "locomotion")


def _two_moving(episode_s=0.4):
    """The benchmark-two-moving protocol's room and rules, one short episode."""
    from hiqarl.benchmark import PROTOCOLS
    cfg = PROTOCOLS["benchmark-two-moving"].cfg
    return dataclasses.replace(cfg, episodes=1,
                               env=dataclasses.replace(cfg.env, episode_s=episode_s))


def test_each_objective_pays_each_box_its_own_reward_by_hand():
    from environments.navigation import Go1Navigation
    from hiqarl.best_response import CollisionNavigation, ZeroSumNavigation
    from test_navigation import place_robot  # pytest puts tests/ on the import path
    cfg = _two_moving().env
    envs = (Go1Navigation(cfg, n_envs=1, seed=3), ZeroSumNavigation(cfg, n_envs=1, seed=3),
            CollisionNavigation(cfg, bonus=7.0, seed=3))
    for env in envs:
        env.reset()
        place_robot(env, env.moving_x[0, 1], env.moving_y[0, 1] - 0.4)  # against box 1
    action = np.concatenate([np.zeros(12), [1.0, -1.0]])
    for t in range(3):
        (_, r, _, plain), (_, r_zero, _, zero), (_, r_hit, _, hit) = [e.step(action) for e in envs]
        assert r_zero == r_hit == r  # the protagonist's reward (Table 4) is untouched
        # Table 5 by hand, box by box: exp(-|y_robot - y_box|), per control step 1/k
        dy = np.abs(plain.position[1] - plain.moving_y)
        assert plain.moving_rewards == pytest.approx(np.exp(-dy) / envs[0].k, rel=1e-12)
        assert zero.moving_rewards.tolist() == [-r, -r]  # each box: minus the protagonist's
        assert float(zero.adversary_reward) == -r
        # the collision's bonus, on each box, at the control step the episode fails only
        assert bool(plain.hit_obstacle) or t > 0
        assert (hit.moving_rewards - plain.moving_rewards).tolist() == [7.0 * (t == 0)] * 2
        assert float(hit.adversary_reward) - float(plain.adversary_reward) == 7.0 * (t == 0)


def test_the_best_responder_is_shared_by_the_boxes_each_storing_its_own_transitions(
        monkeypatch):
    from agents.navigation_agents import build_protagonist
    from agents.sac_config import SACConfig
    from environments.navigation import ADV_OBSTACLE_Y, Go1Navigation
    from hiqarl import best_response
    steps = []

    class Recorded(best_response.ZeroSumNavigation):
        def step(self, action):
            out = super().step(action)
            steps.append(out)
            return out

    monkeypatch.setattr(best_response, "_task",
                        lambda cfg, env_cfg: Recorded(env_cfg, n_envs=1, seed=cfg.seed))
    room = _two_moving()
    walker = build_protagonist(Go1Navigation(room.env), _gait(), "scripted")
    never_fits = SACConfig(**{**SMALL_SAC, "initial_replay_size": 100})
    cfg = best_response.BestResponseConfig(episodes=1, episode_s=0.4, fit_every=1,
                                           objective="zero_sum", sac=never_fits)
    adversary, [row] = best_response.train_best_response(walker, cfg, room)
    assert isinstance(adversary, SharedAdversary) and adversary.boxes == 2
    # 0.4 s: 4 decisions of k = 5 control steps, each stored once per box (box after box)
    memory = adversary.inner._replay_memory
    assert memory.size == len(steps) // 5 * 2 == 8
    # zero-sum by hand: each box's transition pays minus the protagonist's reward summed over
    # its decision's control steps
    paid = [-sum(r for _, r, _, _ in steps[5 * j:5 * j + 5]) for j in range(4)]
    assert memory._rewards[:8] == pytest.approx([p for p in paid for _ in range(2)], rel=1e-12)
    # each transition starts from its own box's observation: its box's y, then alpha = 1e-3
    for j in range(1, 4):
        y = steps[5 * j - 1][3].moving_y
        assert [memory._states[2 * j + b][ADV_OBSTACLE_Y] for b in (0, 1)] == y.tolist()
    assert {float(s[-1]) for s in memory._states[:8]} == {1e-3}
    assert row["adversary_return"] == round(sum(paid), 4)  # the mean of the boxes' returns


@pytest.mark.parametrize("objective,returns", [("table5", [1.0205, 2.0716, 2.1828]),
                                               ("zero_sum", [38.6988, 38.789, 7.1667])])
def test_the_one_box_best_response_is_the_single_box_codes(objective, returns):
    """A tiny one-box best response's learning curve and evaluation, as the single-box code
    gave them (recorded before the objectives paid each box)."""
    import torch

    from agents.navigation_agents import build_protagonist
    from agents.sac_config import SACConfig
    from environments.navigation import Go1Navigation
    from hiqarl.benchmark import BENCHMARK_ENV, BenchmarkConfig, evaluate_protagonist
    from hiqarl.best_response import BestResponseConfig, train_best_response
    short = dataclasses.replace(BenchmarkConfig(), episodes=1,
                                env=dataclasses.replace(BENCHMARK_ENV, episode_s=0.4))
    torch.manual_seed(5)
    protagonist = build_protagonist(Go1Navigation(short.env, n_envs=1), _gait(), "sac",
                                    SACConfig(**SMALL_SAC), with_temperature=True)
    cfg = BestResponseConfig(episodes=3, episode_s=0.4, fit_every=1, objective=objective,
                             sac=SACConfig(**SMALL_SAC))
    adversary, curve = train_best_response(protagonist, cfg, short)
    assert type(adversary) is DecimatedAgent and adversary.inner.replay_size == 12
    # recorded on one CPU; another CPU's vector kernels round differently (docs/reproduction.md)
    assert [r["adversary_return"] for r in curve] == pytest.approx(returns, rel=1e-3)
    [episode] = evaluate_protagonist(protagonist, adversary, short)
    assert episode["return"] == pytest.approx(-8.932708599662536, rel=1e-4)


def test_best_responses_in_the_two_moving_room_have_their_own_files():
    from hiqarl.best_response import RESULT_FILES, ROOMS, result_file
    from hiqarl.robustness_table import protocol_files
    assert ROOMS == ("benchmark", "benchmark-two-moving")
    assert [result_file(o) for o in RESULT_FILES] == list(RESULT_FILES.values())
    assert [result_file(o, "benchmark-two-moving") for o in RESULT_FILES] == [
        "best_response_two_moving.json", "best_response_zero_sum_two_moving.json",
        "best_response_collision_two_moving.json"]
    files = protocol_files()
    assert files["best-response"] == "best_response.json"
    assert files["best-response-collision-two-moving"] == "best_response_collision_two_moving.json"
    with pytest.raises(ConfigError, match="protocol 'validation' has no best response; "
                       "allowed: benchmark, benchmark-two-moving"):
        result_file("table5", "validation")


def test_a_one_box_run_meets_its_best_response_zero_shot_in_the_two_moving_room(tmp_path,
                                                                              capsys):
    import json
    import shutil

    from agents.sac_config import SACConfig
    from foundation.paths import PRETRAINED_DIR
    from hiqarl.benchmark import BENCHMARK_ADVERSARY
    from hiqarl.best_response import BestResponseConfig, evaluate_best_responses
    from launchers import best_response
    trained = Path("results/nav200-lanes/hiqarl/seed-100")  # one box, K = 1, reads alpha
    run = tmp_path / "exp" / "hiqarl" / "seed-100"
    run.mkdir(parents=True)
    for name in ("protagonist.msh", "config.json", "done.json"):
        shutil.copy(trained / name, run / name)
    cfg = BestResponseConfig(episodes=1, episode_s=0.4, sac=SACConfig(**SMALL_SAC))
    [line] = evaluate_best_responses(tmp_path / "exp", ["hiqarl"], cfg, _two_moving(),
                                     BENCHMARK_ADVERSARY, PRETRAINED_DIR / "locomotion",
                                     calibration=False, protocol="benchmark-two-moving")
    assert "success rate" in line
    stored = json.loads((run / "best_response_two_moving.json").read_text())
    assert stored["settings"]["env"]["n_moving"] == 2 and len(stored["episodes"]) == 1
    assert len(stored["learning_curve"]) == 1 and not (run / "best_response.json").exists()
    assert best_response.main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                               "--protocol", "validation"]) == 2
    assert "protocol 'validation' has no best response" in capsys.readouterr().err


# ---------------------------------------------------------------- the benchmark adversary

def test_a_benchmark_adversary_trains_over_two_boxes_with_a_shared_policy(tmp_path,
                                                                         monkeypatch):
    import json

    from agents.sac_config import SACConfig
    from hiqarl import benchmark_adversary
    from hiqarl.benchmark import load_adversary
    from hiqarl.benchmark_adversary import BenchmarkAdversaryConfig, train_benchmark_adversary
    trained, save = [], benchmark_adversary.save_agent
    monkeypatch.setattr(benchmark_adversary, "save_agent",
                        lambda path, agent: (trained.append(agent), save(path, agent)))
    cfg = BenchmarkAdversaryConfig(episodes=2, episode_s=0.4, n_moving=2,
                                   sac=SACConfig(**SMALL_SAC))
    rows = train_benchmark_adversary(cfg, _gait(), tmp_path, quiet=True)
    # Table 5 pays at most 1 per navigation step and box: 4 steps, the boxes' mean
    assert len(rows) == 2 and all(0 < r["adversary_return"] <= 4.0 for r in rows)
    # 2 episodes of 4 decisions, one transition per box and decision
    assert trained[0].inner.replay_size == 16
    stored = json.loads((tmp_path / "config.json").read_text())
    assert (stored["env"]["layout"], stored["env"]["n_moving"]) == ("benchmark_lanes", 2)
    adversary = load_adversary(tmp_path)
    assert isinstance(adversary, SharedAdversary) and adversary.boxes == 2
    with pytest.raises(ConfigError, match=r"n_moving=6: the benchmark room holds 1 moving box "
                       r"in its fixed lane, or 2\.\.5 in lanes of their own"):
        BenchmarkAdversaryConfig(n_moving=6).validate()
    with pytest.raises(ConfigError, match="n_moving=0"):
        BenchmarkAdversaryConfig(n_moving=0).validate()


def test_the_benchmark_adversary_command_takes_the_box_count(tmp_path, capsys):
    import json

    from launchers import train_benchmark_adversary
    out = tmp_path / "two"
    assert train_benchmark_adversary.main(["--n-moving", "2", "--episodes", "1",
                                           "--episode-s", "0.4", "--output", str(out)]) == 0
    assert json.loads((out / "config.json").read_text())["env"]["n_moving"] == 2
    assert "--n-moving 2" in (out / "COMMAND").read_text()
    capsys.readouterr()
    assert train_benchmark_adversary.main(["--n-moving", "6", "--output",
                                           str(tmp_path / "six")]) == 2
    assert "error: n_moving=6: the benchmark room holds" in capsys.readouterr().err
    assert not (tmp_path / "six").exists()


def test_the_one_box_benchmark_adversary_trains_as_the_single_box_code(tmp_path):
    """A tiny one-box training's log, as the single-box code gave it (recorded before the
    box count and the SAC settings were fields), in the paper's benchmark room."""
    import json

    from agents.sac_config import SACConfig
    from hiqarl.benchmark_adversary import BenchmarkAdversaryConfig, train_benchmark_adversary
    assert BenchmarkAdversaryConfig().sac == dataclasses.replace(
        SACConfig(), initial_replay_size=256, warmup_transitions=500)
    assert BenchmarkAdversaryConfig().n_moving == 1
    cfg = BenchmarkAdversaryConfig(episodes=3, episode_s=0.4, sac=SACConfig(**SMALL_SAC))
    rows = train_benchmark_adversary(cfg, _gait(), tmp_path, quiet=True)
    # recorded on one CPU; another CPU's vector kernels round differently (docs/reproduction.md)
    assert [r["adversary_return"] for r in rows] == pytest.approx([0.9797, 2.1392, 2.3221],
                                                                  rel=1e-3)
    stored = json.loads((tmp_path / "config.json").read_text())
    assert (stored["env"]["layout"], stored["env"]["n_moving"]) == ("benchmark", 1)


# ---------------------------------------------------------------- the Gymnasium task

def test_the_gymnasium_task_moves_two_boxes_with_the_benchmark_adversary():
    import gymnasium

    import hiqarl  # noqa: F401  (registers the task)
    from environments.navigation_config import NavigationEnvConfig
    from hiqarl.benchmark import BENCHMARK_ADVERSARY
    config = dataclasses.replace(NavigationEnvConfig(), episode_s=1.0, n_moving=2,
                                 observed_obstacles=2)
    env = gymnasium.make("hiqarl/Go1Navigation-v0", config=config,
                         adversary=BENCHMARK_ADVERSARY)
    adversary = env.unwrapped.adversary
    assert isinstance(adversary, SharedAdversary) and adversary.boxes == 2
    assert env.unwrapped.temperature == 1e-3
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (3 * (11 + 2),)  # 3 frames, K = 2
    y = [env.unwrapped.mdp.moving_y[0].copy()]
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
        y.append(env.unwrapped.mdp.moving_y[0].copy())
        assert obs.shape == (39,) and math.isfinite(reward)
        assert info["adversary_rewards"].shape == (2,)
        assert info["adversary_reward"] == pytest.approx(np.mean(info["adversary_rewards"]))
    assert all(len({float(v[b]) for v in y}) > 1 for b in (0, 1))  # both boxes moved
    env.close()


def test_the_one_box_gymnasium_task_steps_as_the_single_box_code():
    """The default task with the benchmark adversary: rewards and Table 5 rewards of its first
    steps as the single-box code gave them (recorded before several boxes were accepted)."""
    import gymnasium

    import hiqarl  # noqa: F401
    from environments.navigation_config import NavigationEnvConfig
    from hiqarl.benchmark import BENCHMARK_ADVERSARY, load_adversary
    env = gymnasium.make("hiqarl/Go1Navigation-v0", config=dataclasses.replace(
        NavigationEnvConfig(), episode_s=1.0), adversary=BENCHMARK_ADVERSARY)
    assert np.array_equal(env.unwrapped.adversary.obs_slice,
                          load_adversary(BENCHMARK_ADVERSARY).obs_slice)  # as saved
    env.reset(seed=4)
    actions = np.random.default_rng(0).uniform(-1, 1, (3, 3)).astype(np.float32)
    steps = [env.step(a) for a in actions]
    # recorded on one CPU; another CPU's vector kernels round differently (docs/reproduction.md)
    assert [s[1] for s in steps] == pytest.approx([float.fromhex(h) for h in (
        "-0x1.c580940cee4b4p+1", "-0x1.ed13631d67b57p+2", "-0x1.ec7cccf389859p+2")], rel=1e-6)
    assert [s[4]["adversary_reward"] for s in steps] == pytest.approx([float.fromhex(h) for h in (
        "0x1.135d49b7ea13cp-1", "0x1.1cead2fd6bb1dp-1", "0x1.255443d924015p-1")], rel=1e-6)
    assert sorted(steps[0][4]) == ["adversary_reward", "collided", "distance", "fell",
                                   "reached", "success"]
    env.close()


# ---------------------------------------------------------------- a saved adversary's entries

def test_a_saved_adversary_reads_its_box_wherever_the_protagonists_observation_puts_it():
    from agents.navigation_agents import adversary_for, build_adversary
    from hiqarl.benchmark import BENCHMARK_ADVERSARY, BENCHMARK_ENV, load_adversary
    saved = load_adversary(BENCHMARK_ADVERSARY)
    assert adversary_for(saved, _env(BENCHMARK_ENV)) is saved  # the room it was trained in
    # K = 2: the navigation block is 6 entries wider, so the box's block starts at 96
    env = _env(dataclasses.replace(BENCHMARK_ENV, observed_obstacles=2))
    played = adversary_for(saved, env)
    assert type(played) is DecimatedAgent and played.inner is saved.inner
    assert played.obs_slice.tolist() == list(range(96, 102)) + [102]
    # a shared adversary of two boxes moves one box, or three
    shared = build_adversary(_env(n_moving=2), "greedy")
    one = adversary_for(shared, env)
    assert type(one) is DecimatedAgent and one.obs_slice.tolist() == list(range(96, 102))
    three = adversary_for(shared, _env(n_moving=3))
    assert three.boxes == 3 and three.inner is shared.inner
    with pytest.raises(ValueError, match="reading 34 entries per box"):
        adversary_for(DecimatedAgent(env.info, shared.inner, 5, np.arange(57, 91)), env)
