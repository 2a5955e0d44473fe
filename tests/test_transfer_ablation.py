"""The validation protocol, evaluation in a run's own observation frame, the nearest-box
record of benchmark episodes and the ablation table, against values worked out by hand."""
import dataclasses
import json

import numpy as np
import pytest

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_protagonist
from environments.navigation import Go1Navigation
from foundation.errors import ConfigError
from hiqarl.benchmark import (BENCHMARK_ADVERSARY, BENCHMARK_ENV, BenchmarkConfig, as_played_by,
                              evaluate_protagonist, load_adversary, nearest_switches)
from hiqarl.benchmark_summary import nearest_switch_summary
from hiqarl.two_agent_core import TwoAgentCore
from test_navigation import place_robot  # pytest puts tests/ on the import path
from launchers import evaluate, make_ablation_table, train

SHORT_ENV = dataclasses.replace(BENCHMARK_ENV, episode_s=1.0)


def test_nearest_box_of_each_step_and_its_changes_by_hand():
    env = Go1Navigation(BENCHMARK_ENV, n_envs=1, seed=0)
    env.reset()
    env.static_xy[0] = [[-2.0, 1.0], [2.0, -1.0]]  # half sizes 0.25; the moving box 0.25 x 0.4
    xs = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]  # along y = 0
    # moving box at y = 2: nearest is static 1 (0.75 .. 1.06 m) up to x = -1; at x = 0 the
    # moving box (1.6 m, the statics 1.90 m); from x = 1 static 2 (1.06 m, the moving box 1.77 m).
    # At y = -2 the distances to the moving box are the same, mirrored: the same indices.
    for obstacle_y in (2.0, -2.0):
        env.obstacle_y[0] = obstacle_y
        nearest = []
        for x in xs:
            place_robot(env, x, 0.0)
            nearest.append(int(env.step(np.zeros(13))[3].nearest_obstacle))
        assert nearest == [1, 1, 1, 0, 2, 2, 2]
    assert nearest_switches({"nearest_obstacle": nearest}) == [3, 4]
    assert nearest_switches({"nearest_obstacle": [1, 1, 1]}) == []


def test_nearest_switch_summary_by_hand():
    episodes = [  # two obstacle collisions, one with a change 0.5 s before it, one 2 s before
        {"collided_with": "static_obstacle", "last_switch_s": 0.5, "nearest_switches": 2,
         "length": 500},
        {"collided_with": "moving_obstacle", "last_switch_s": 2.0, "nearest_switches": 1,
         "length": 250},
        {"collided_with": "wall", "last_switch_s": 0.1, "nearest_switches": 1, "length": 250},
        {"collided_with": "", "last_switch_s": None, "nearest_switches": 0, "length": 1000}]
    out = nearest_switch_summary(episodes)
    # 4 changes over 2000 control steps of 0.02 s = 40 s
    assert out == {"obstacle_collisions": 2, "switch_before_collision": 0.5,
                   "switches_per_s": pytest.approx(0.1)}
    assert nearest_switch_summary([{"collided_with": "", "length": 10}]) is None
    # episodes stored with their duration: seconds from it, not from the default control period
    timed = [dict(e, duration_s=e["length"] * 0.04) for e in episodes]  # 80 s
    assert nearest_switch_summary(timed)["switches_per_s"] == pytest.approx(0.05)


def test_episodes_played_one_at_a_time_are_the_episodes_of_one_call(locomotion_dir):
    cfg = dataclasses.replace(BenchmarkConfig(), episodes=3, env=SHORT_ENV)
    gait = LocomotionPolicy.load(locomotion_dir)
    env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
    out = evaluate_protagonist(build_protagonist(env, gait, "swerve"),
                               load_adversary(BENCHMARK_ADVERSARY), cfg)
    env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
    adversary = load_adversary(BENCHMARK_ADVERSARY)
    adversary.deterministic = True
    core = TwoAgentCore(build_protagonist(env, gait, "swerve"), adversary, env)
    core.temperature = cfg.temperature
    whole = core.run(n_episodes=3, record_trajectory=True)
    assert [e["length"] for e in out] == [r.length for r in whole]
    assert [e["return"] for e in out] == [r.protagonist_return for r in whole]
    assert [e["nearest_switches"] for e in out] == [
        len(nearest_switches(r.trajectory)) for r in whole]


def test_the_still_box_protocol_never_moves_the_box(locomotion_dir):
    """``still_obstacle``: the episodes are those of a still adversary, whichever adversary is
    passed, and the box stays where each episode put it (the benchmark adversary moves it)."""
    from agents.navigation_agents import build_adversary
    from hiqarl.benchmark import PROTOCOLS, benchmark_settings
    cfg = dataclasses.replace(PROTOCOLS["validation-still"].cfg, episodes=2, env=SHORT_ENV)
    gait = LocomotionPolicy.load(locomotion_dir)
    env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
    out = evaluate_protagonist(build_protagonist(env, gait, "swerve"),
                               load_adversary(BENCHMARK_ADVERSARY), cfg)
    env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
    still = evaluate_protagonist(build_protagonist(env, gait, "swerve"),
                                 build_adversary(env, "still"),
                                 dataclasses.replace(cfg, still_obstacle=False))
    assert out == still
    for adversary, moves in ((build_adversary(env, "still"), False),
                             (load_adversary(BENCHMARK_ADVERSARY), True)):
        env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
        adversary.deterministic = True
        core = TwoAgentCore(build_protagonist(env, gait, "swerve"), adversary, env)
        core.temperature = cfg.temperature
        y = core.run(n_episodes=1, record_trajectory=True)[0].trajectory["obstacle_y"]
        assert (np.ptp(y) > 0.01) == moves
    settings = benchmark_settings(cfg, BENCHMARK_ADVERSARY)
    assert settings["adversary"] is None and settings["still_obstacle"] is True


def test_a_run_is_evaluated_in_its_own_position_frame(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"env": {"position_frame": "room",
                                                         "layout": "training"}}))
    seen = as_played_by(BENCHMARK_ENV, run)
    assert seen.position_frame == "room" and seen.layout == "benchmark"
    assert seen.terminate_on_collision  # the protocol's rules stay
    (run / "config.json").write_text(json.dumps({"env": {"layout": "training"}}))
    assert as_played_by(BENCHMARK_ENV, run).position_frame == "world"  # stored before it


def test_validation_protocol_end_to_end(tmp_path, capsys):
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8,
             "hidden": "(16,)", "compile": "false"}
    overrides = ["iterations=1", "env.episode_s=0.4", "env.position_frame=start"] + [
        f"protagonist.{k}={v}" for k, v in small.items()]
    assert train.main(["--method", "static", "--config", "quick", "--runs-dir", str(tmp_path),
                       "--experiment", "exp", "--quiet", *overrides]) == 0
    base = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--episodes", "1",
            "--no-calibration", "--methods", "static"]
    assert evaluate.main(base + ["--protocol", "validation"]) == 0
    run = tmp_path / "exp" / "static" / "seed-0"
    stored = json.loads((run / "validation.json").read_text())
    assert stored["settings"]["seed"] == 10007 != BenchmarkConfig().seed
    assert stored["observation"] == {"position_frame": "start", "observe_walls": False,
                                     "history": 3, "nav_hz": 10.0, "observed_obstacles": 1,
                                     "observe_extent": False}
    assert not (run / "benchmark.json").exists()
    capsys.readouterr()
    assert evaluate.main(base + ["--protocol", "validation"]) == 0
    assert "already evaluated" in capsys.readouterr().out
    # the pool protocol plays another adversary into its own file, the validation's untouched
    other = tmp_path / "adv"
    other.mkdir()
    for name in ("agent.msh", "config.json"):
        (other / name).write_bytes((BENCHMARK_ADVERSARY / name).read_bytes())
    assert evaluate.main(base + ["--protocol", "validation-pool", "--adversary", str(other)]) == 0
    pool = json.loads((run / "validation_pool.json").read_text())
    assert pool["settings"]["adversary"] == str(other.resolve()) and pool["settings"]["seed"] == 10007
    assert json.loads((run / "validation.json").read_text()) == stored
    assert evaluate.main(base + ["--protocol", "validation-pool"]) == 0  # its own adversary
    pool = json.loads((run / "validation_pool.json").read_text())
    assert pool["settings"]["adversary"] == "results/pretrained/benchmark_adversary_pool"
    capsys.readouterr()
    assert evaluate.main(base + ["--protocol", "test"]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: unknown protocol 'test'; allowed: "
        "['benchmark', 'benchmark-pool', 'validation', 'validation-pool', 'validation-still', "
        "'validation-read-initial', 'benchmark-greedy', 'validation-greedy', 'benchmark-two-moving', "
        "'validation-two-moving']")


def write_arm(root, name, frame, rates, train_success):
    for seed, rate in enumerate(rates):
        run = root / name / "static" / f"seed-{seed}"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps(
            {"method": "static", "seed": seed, "env": {"position_frame": frame, **(
                {} if frame == "world" else {"observe_walls": False})}}))  # as it ran: no change
        wins = round(rate * 10)
        episodes = [{"success": i < wins, "reached": i < wins, "collided": i >= wins,
                     "collided_with": "" if i < wins else "static_obstacle", "fell": False,
                     "timeout": False, "length": 100, "nearest_switches": 1,
                     "last_switch_s": 0.5 if i >= wins else None} for i in range(10)]
        (run / "validation.json").write_text(json.dumps({"success_rate": rate,
                                                         "episodes": episodes}))
        rows = ["iteration,success_rate"] + [f"{i},{train_success if i > 2 else 0.0}"
                                             for i in range(1, 13)]
        (run / "log.csv").write_text("\n".join(rows) + "\n")
        (run / "done.json").write_text("{}")


def test_ablation_table_by_hand(tmp_path):
    write_arm(tmp_path, "arm-world", "world", [0.2, 0.4], 0.9)
    write_arm(tmp_path, "arm-room", "room", [0.6, 0.8], 0.8)
    main = make_ablation_table.main
    assert main(["--experiments", "arm-world", "arm-room", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    table = json.loads((tmp_path / "out" / "ablation-validation.json").read_text())
    world, room = table["arms"]
    assert world["differs_by"] == {} and room["differs_by"] == {"env.position_frame": "room"}
    r = room["methods"]["static"]
    # the last 10 of 12 iterations: 10 at 0.8
    assert r["training_success"] == pytest.approx(0.8) and r["mean"] == pytest.approx(0.7)
    # t-interval: 0.7 +- t(0.975, 1) * 0.1 = 0.7 +- 1.2706
    assert r["t_ci95"] == pytest.approx([0.7 - 1.2706, 0.7 + 1.2706], abs=1e-4)
    # Welch, means 0.7 and 0.3, each variance 0.02 over 2 seeds: t = 0.4 / 0.1414 = 2.828 with
    # 2 degrees of freedom, p = 2 (1 - (1/2 + t / (2 sqrt(2 + t^2)))) = 0.1056; exact
    # permutation: 2 of the 6 splits of 4 seeds are as extreme, p = 1/3
    assert r["vs_first_arm"]["welch"]["p"] == pytest.approx(0.1056, abs=1e-4)
    assert r["vs_first_arm"]["permutation_p"] == pytest.approx(1 / 3)
    # 6 of the 20 room episodes fail, each on a static box with the nearest box changed 0.5 s
    # before; changes per s: 20 changes over 20 x 100 steps of 0.02 s
    assert r["nearest_switch"] == {"obstacle_collisions": 6, "switch_before_collision": 1.0,
                                   "switches_per_s": pytest.approx(0.5)}
    md = (tmp_path / "out" / "ablation-validation.md").read_text()
    assert "| `arm-room` | env.position_frame=room | Static | 2 x 10 | 0.80 | 0.70 |" in md
    assert "| `arm-room` | Static | 0.00 / 0.30 / 0.00 | 1.00 (6) | 0.50 | 0.00 | 0.00 |" in md


def test_ablation_table_says_when_each_hiqarl_curriculum_reached_its_target(tmp_path):
    def arm(name, xi, reached):  # seed n's KL to the target falls below 1 nat at reached[n]
        write_arm(tmp_path, name, "world", [0.2, 0.4], 0.5)
        for seed, at in enumerate(reached):
            static = tmp_path / name / "static" / f"seed-{seed}"
            run = tmp_path / name / "hiqarl" / f"seed-{seed}"
            run.parent.mkdir(parents=True, exist_ok=True)
            static.rename(run)
            config = json.loads((run / "config.json").read_text())
            (run / "config.json").write_text(json.dumps({**config, "method": "hiqarl",
                                                         "spdl": {"xi": xi}}))
            rows = ["iteration,success_rate,temperature_mean,spdl_mean,spdl_status,"
                    "spdl_kl_to_target,spdl_performance_active,spdl_trust_active"]
            rows += [f"{i},0.5,0.1,{1.0 if i < 3 else 0.5},{'solved' if i % 3 == 0 else ''},"
                     f"{0.5 if at is not None and i >= at else 900},0,1" for i in range(1, 13)]
            (run / "log.csv").write_text("\n".join(rows) + "\n")
    arm("xi-default", 237.1, [7, 9])
    arm("xi-150", 150.0, [4, None])
    assert make_ablation_table.main(["--experiments", "xi-default", "xi-150", "--runs-dir",
                                     str(tmp_path), "--output-dir", str(tmp_path / "out")]) == 0
    table = json.loads((tmp_path / "out" / "ablation-validation.json").read_text())
    assert [a["methods"]["hiqarl"]["curriculum_at_target_per_seed"] for a in table["arms"]] == [
        [7, 9], [4, None]]
    md = (tmp_path / "out" / "ablation-validation.md").read_text()
    assert "| `xi-default` | 7, 9 |" in md and "| `xi-150` | 4, - |" in md


def test_ablation_table_refuses_bad_input(tmp_path, capsys):
    main = make_ablation_table.main
    write_arm(tmp_path, "arm-world", "world", [0.2, 0.4], 0.9)
    args = ["--experiments", "arm-world", "--runs-dir", str(tmp_path)]
    assert main(args + ["--protocol", "benchmark"]) == 2  # its runs hold validation.json only
    assert "holds no runs evaluated into benchmark.json" in capsys.readouterr().err
    assert main(args + ["--protocol", "exam"]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: unknown protocol 'exam'; allowed: "
        "['benchmark', 'benchmark-pool', 'validation', 'validation-pool', 'validation-still', "
        "'validation-read-initial', 'benchmark-greedy', 'validation-greedy', 'benchmark-two-moving', "
        "'validation-two-moving']")
    assert main(["--experiments", "nothing", "--runs-dir", str(tmp_path)]) == 2
    assert "is not a results folder of an experiment" in capsys.readouterr().err


def test_evaluations_stored_before_a_new_environment_field_still_count_as_done():
    """A committed validation (stored before ``observe_walls`` existed) compares equal to
    today's settings of the same protocol, so ``hiqarl evaluate`` does not play it again."""
    from foundation.paths import RUNS_DIR
    from hiqarl.benchmark import BENCHMARK_ADVERSARY, PROTOCOLS, benchmark_settings
    from hiqarl.stored_runs import comparable_settings
    stored = json.loads((RUNS_DIR / "nav-world" / "static" / "seed-100" / "validation.json")
                        .read_text())["settings"]
    assert "observe_walls" not in stored["env"]
    today = benchmark_settings(PROTOCOLS["validation"].cfg, BENCHMARK_ADVERSARY)
    assert stored != today and comparable_settings(stored, BenchmarkConfig) == today
    completed = comparable_settings(stored, BenchmarkConfig)
    assert completed["env"]["observe_walls"] is False and completed["still_obstacle"] is False
    assert comparable_settings(None, BenchmarkConfig) is None


def test_an_adversary_plays_only_runs_of_its_own_obstacle_speed(tmp_path, capsys):
    """A run trained at 0.4 m/s is played at 0.4 m/s, and the shipped adversary (trained at 0.3)
    is refused for it in one line before any episode; an adversary folder whose game is not
    stored is refused too."""
    from hiqarl.benchmark import check_same_game, stored_env
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8,
             "hidden": "(16,)", "compile": "false"}
    overrides = ["iterations=1", "env.episode_s=0.4", "env.obstacle_speed=0.4"] + [
        f"protagonist.{k}={v}" for k, v in small.items()]
    assert train.main(["--method", "static", "--config", "quick", "--runs-dir", str(tmp_path),
                       "--experiment", "fast", "--quiet", *overrides]) == 0
    run = tmp_path / "fast" / "static" / "seed-0"
    assert as_played_by(BENCHMARK_ENV, run).obstacle_speed == 0.4
    assert stored_env(BENCHMARK_ADVERSARY).obstacle_speed == 0.3
    capsys.readouterr()
    assert evaluate.main(["--experiment", "fast", "--runs-dir", str(tmp_path), "--episodes", "1",
                          "--methods", "static"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "obstacle_speed=0.4" in err and "0.3" in err
    assert not (run / "benchmark.json").exists()
    # the still-box protocol has no adversary: nothing to refuse
    assert evaluate.main(["--experiment", "fast", "--runs-dir", str(tmp_path), "--episodes", "1",
                          "--methods", "static", "--protocol", "validation-still",
                          "--no-calibration"]) == 0
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "agent.msh").write_bytes((BENCHMARK_ADVERSARY / "agent.msh").read_bytes())
    with pytest.raises(ConfigError, match="holds no config.json"):
        check_same_game(bare, BENCHMARK_ENV, "a run")
    # the scripted walkers meet the greedy blocker at a speed asked for, where no run fixes one
    walkers = ["--experiment", "walkers", "--runs-dir", str(tmp_path), "--episodes", "1",
               "--protocol", "benchmark-greedy", "--only-calibration"]
    assert evaluate.main([*walkers, "--obstacle-speed", "0.45"]) == 0
    for name in ("straight", "swerve"):
        stored = json.loads((tmp_path / "walkers" / "calibration" / name /
                             "benchmark_greedy.json").read_text())
        assert stored["settings"]["env"]["obstacle_speed"] == 0.45
        assert len(stored["episodes"]) == 1
    capsys.readouterr()
    refused = [  # each one line before any episode: another game than the runs', a bad speed,
        ["--experiment", "fast", "--runs-dir", str(tmp_path), "--episodes", "1",  # runs' speed
         "--protocol", "benchmark-greedy", "--only-calibration", "--obstacle-speed", "0.45"],
        [*walkers, "--obstacle-speed", "0"],
        [*walkers[:-1], "--obstacle-speed", "0.45"]]  # the runs play their training's speed
    for argv in refused:
        assert evaluate.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "error:" in err, argv
    assert not (tmp_path / "fast" / "calibration").exists()
