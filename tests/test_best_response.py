"""A best-response adversary learns against a frozen protagonist, which it leaves unchanged."""
import dataclasses

import numpy as np
import pytest

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_protagonist
from agents.sac_config import SACConfig
from environments.navigation import Go1Navigation
from hiqarl.benchmark import BENCHMARK_ADVERSARY, BENCHMARK_ENV, BenchmarkConfig, load_adversary
from hiqarl.benchmark_adversary import plateau_episode
from hiqarl.best_response import BestResponseConfig, best_response_outcome, train_best_response

SMALL = SACConfig(batch_size=8, initial_replay_size=8, warmup_transitions=8, hidden=(16,))
SHORT = dataclasses.replace(BenchmarkConfig(), episodes=1,
                            env=dataclasses.replace(BENCHMARK_ENV, episode_s=0.4))


def frozen_protagonist(locomotion_dir):
    env = Go1Navigation(SHORT.env, n_envs=1)
    return build_protagonist(env, LocomotionPolicy.load(locomotion_dir), "sac", SMALL,
                             with_temperature=True)


def test_the_best_responder_learns_and_the_protagonist_does_not(locomotion_dir):
    protagonist = frozen_protagonist(locomotion_dir)
    weights, memory = protagonist.inner.policy.get_weights().copy(), protagonist.inner.replay_size
    cfg = BestResponseConfig(episodes=3, episode_s=0.4, fit_every=1, sac=SMALL)
    out = best_response_outcome(protagonist, cfg, SHORT)
    assert np.array_equal(protagonist.inner.policy.get_weights(), weights)  # frozen
    assert protagonist.inner.replay_size == memory == 0
    assert len(out["learning_curve"]) == 3 and len(out["episodes"]) == 1
    assert 0.0 <= out["success_rate"] <= 1.0 and out["plateau_episode"] is None  # too short


def test_a_best_responder_can_start_from_the_benchmark_adversary(locomotion_dir):
    protagonist = frozen_protagonist(locomotion_dir)
    no_update = dataclasses.replace(SACConfig(), initial_replay_size=1000)  # never fits
    with pytest.raises(ValueError, match="give the saved adversary's network sizes"):
        train_best_response(protagonist, BestResponseConfig(episodes=1, start="benchmark",
                                                            sac=SMALL), SHORT, BENCHMARK_ADVERSARY)
    cfg = BestResponseConfig(episodes=1, episode_s=0.4, start="benchmark", sac=no_update)
    adversary, curve = train_best_response(protagonist, cfg, SHORT, BENCHMARK_ADVERSARY)
    saved = load_adversary(BENCHMARK_ADVERSARY)
    assert np.array_equal(adversary.inner.policy.get_weights(), saved.inner.policy.get_weights())
    assert adversary.inner.replay_size == 4 and len(curve) == 1  # 0.4 s: 4 decisions stored


def test_plateau_episode_by_hand():
    # returns 0 for 30 episodes, then 10: the first 10-episode window wholly at 10 is 31..40
    assert plateau_episode([0.0] * 30 + [10.0] * 30, window=10) == 40
    assert plateau_episode([1.0] * 25, window=20) is None  # shorter than two windows
    with pytest.raises(ValueError, match="start='warm'"):
        BestResponseConfig(start="warm").validate()


def test_best_response_command_writes_each_runs_outcome_once(train_tiny, tmp_path, capsys):
    import json

    from launchers import best_response
    train_tiny("static")
    args = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--methods", "static",
            "--episodes", "1", "--benchmark-episodes", "1", "--no-calibration"]
    assert best_response.main(args) == 0
    stored = json.loads((tmp_path / "exp" / "static" / "seed-0" / "best_response.json")
                        .read_text())
    assert len(stored["episodes"]) == 1 and len(stored["learning_curve"]) == 1
    assert stored["settings"]["best_response"]["episodes"] == 1
    capsys.readouterr()
    assert best_response.main(args) == 0
    assert "best response already evaluated" in capsys.readouterr().out
    assert best_response.main(args + ["--jobs", "0"]) == 2


def test_a_benchmark_adversary_trains_against_a_pool_in_turn(tmp_path):
    import csv
    import json

    from hiqarl.benchmark_adversary import BenchmarkAdversaryConfig, train_benchmark_adversary
    locomotion = LocomotionPolicy.load(BENCHMARK_ADVERSARY.parent / "locomotion")
    cfg = BenchmarkAdversaryConfig(episodes=3, episode_s=0.4, pool=("straight", "swerve"))
    rows = train_benchmark_adversary(cfg, locomotion, tmp_path, quiet=True)
    assert [r["protagonist"] for r in rows] == ["straight", "swerve", "straight"]
    with open(tmp_path / "train_log.csv") as fh:
        assert [r["protagonist"] for r in csv.DictReader(fh)] == ["straight", "swerve", "straight"]
    stored = json.loads((tmp_path / "config.json").read_text())
    assert stored["reference_protagonist"] == ["straight", "swerve"]
    assert stored["plateau_episode"] is None  # 3 episodes: too short to tell
    assert type(load_adversary(tmp_path).inner).__name__ == "TemperatureSAC"  # loadable
    with pytest.raises(ValueError, match="pool member 'zigzag' is neither"):
        BenchmarkAdversaryConfig(pool=("zigzag",)).validate()


def test_the_zero_sum_task_pays_the_adversary_minus_the_protagonists_reward():
    from hiqarl.best_response import ZeroSumNavigation
    cfg = dataclasses.replace(BENCHMARK_ENV, episode_s=0.4)
    plain, zero_sum = Go1Navigation(cfg, n_envs=1, seed=3), ZeroSumNavigation(cfg, n_envs=1, seed=3)
    plain.reset(), zero_sum.reset()
    action = np.zeros(13)
    action[12] = 1.0  # the box moves at full speed
    for _ in range(plain.k):  # one navigation step of control steps
        _, r_plain, _, s_plain = plain.step(action)
        _, r_zero, _, s_zero = zero_sum.step(action)
        assert r_zero == r_plain  # the protagonist's reward (Table 4) is untouched
        assert float(s_zero.adversary_reward) == -r_plain
        # Table 5 in the plain task, by hand: exp(-|y_robot - y_box|), per control step 1/k
        dy = abs(float(s_plain.position[1]) - float(s_plain.obstacle_y))
        assert float(s_plain.adversary_reward) == pytest.approx(np.exp(-dy) / plain.k)
    assert np.array_equal(s_plain.qpos, s_zero.qpos)  # the same simulation
    with pytest.raises(ValueError,
                       match="objective='minimax' unknown; allowed: table5, zero_sum, collision"):
        BestResponseConfig(objective="minimax").validate()


def test_the_collision_task_pays_its_bonus_once_when_the_episode_fails_by_a_collision():
    from environments.navigation_config import NavigationEnvConfig
    from foundation.config import override
    from hiqarl.best_response import CollisionNavigation
    from test_navigation import place_robot  # pytest puts tests/ on the import path
    cfg = override(NavigationEnvConfig(), {"obstacle_speed": 1.0})  # goes on after collisions
    push = np.concatenate([np.zeros(12), [1.0]])  # the box slides towards +y at 1 m/s

    def bonuses(reach_first: bool) -> list[float]:
        plain, task = Go1Navigation(cfg, n_envs=1, seed=0), CollisionNavigation(cfg, bonus=7.0,
                                                                                seed=0)
        out = []
        for env in (plain, task):
            env.reset()
            if reach_first:  # a collision after the target was reached fails nothing
                place_robot(env, *env.target[0])
                assert env.step(np.zeros(13))[3].reached
            env.obstacle_y[0] = -1.0
            place_robot(env, 0.0, 0.0)  # in the box's lane, 1 m away
        hits = 0
        for _ in range(45):  # contact begins between ~0.45 s and ~0.7 s and lasts
            _, r_plain, _, s_plain = plain.step(push)
            _, r_task, _, s_task = task.step(push)
            assert r_task == r_plain  # the protagonist's reward is untouched
            hits += bool(s_task.hit_obstacle)
            out.append(float(s_task.adversary_reward) - float(s_plain.adversary_reward))
        assert hits >= 2  # contact on several steps, the bonus on the first only
        return out

    failed = bonuses(reach_first=False)
    assert sorted(failed)[-1] == pytest.approx(7.0) and sorted(failed)[-2] == 0.0
    assert failed.index(max(failed)) >= 20  # at the first contact, not before
    assert bonuses(reach_first=True) == [0.0] * 45
    with pytest.raises(ValueError, match="collision_bonus=-1.0 must be >= 0"):
        BestResponseConfig(objective="collision", collision_bonus=-1.0).validate()


def test_a_zero_sum_best_response_has_its_own_file_and_old_outcomes_stay_valid(
        train_tiny, tmp_path, capsys):
    import json

    from launchers import best_response
    train_tiny("static")
    run = tmp_path / "exp" / "static" / "seed-0"
    args = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--methods", "static",
            "--episodes", "1", "--benchmark-episodes", "1", "--no-calibration"]
    assert best_response.main(args) == 0
    table5 = json.loads((run / "best_response.json").read_text())
    del table5["settings"]["best_response"]["objective"]  # as stored before the field existed
    (run / "best_response.json").write_text(json.dumps(table5))
    assert best_response.main(args + ["--objective", "zero_sum"]) == 0
    zero_sum = json.loads((run / "best_response_zero_sum.json").read_text())
    assert zero_sum["settings"]["best_response"]["objective"] == "zero_sum"
    assert best_response.main(args + ["--objective", "collision"]) == 0
    collision = json.loads((run / "best_response_collision.json").read_text())
    assert collision["settings"]["best_response"]["collision_bonus"] == 10.0
    assert json.loads((run / "best_response.json").read_text()) == table5  # untouched
    capsys.readouterr()
    assert best_response.main(args) == 0  # the old file counts as Table 5's
    assert "best response already evaluated" in capsys.readouterr().out
    assert best_response.main(args + ["--objective", "minimax"]) == 2
    assert best_response.main(args + ["--objective", "collision", "--collision-bonus", "-1"]) == 2
    assert "collision_bonus=-1.0 must be >= 0" in capsys.readouterr().err


def test_training_a_benchmark_adversary_never_overwrites_one(tmp_path, capsys):
    """A folder that holds an adversary (the shipped one, or one trained before) is refused in
    one line before any episode, and nothing in it changes."""
    from hiqarl.benchmark import BENCHMARK_ADVERSARY
    from launchers import train_benchmark_adversary
    for folder in (BENCHMARK_ADVERSARY, tmp_path):
        (tmp_path / "agent.msh").write_bytes(b"trained before")
        before = (folder / "agent.msh").read_bytes()
        assert train_benchmark_adversary.main(["--episodes", "1", "--output", str(folder)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"error: --output {folder} already holds a trained adversary (agent.msh); "
                       "name another folder, or remove its agent.msh to train it again"]
        assert (folder / "agent.msh").read_bytes() == before
        assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.msh"]
