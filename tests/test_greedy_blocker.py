"""The greedy blocker: full speed towards the robot's y, no overshoot (Table 5 one decision
ahead), on real MuJoCo steps; and its protocol."""
import json

import numpy as np
import pytest

from agents.greedy_blocker import GreedyBlockerPolicy
from agents.navigation_agents import build_adversary
from environments.navigation import ADV_ROBOT_DY, Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from hiqarl.benchmark import PROTOCOLS, BenchmarkConfig, benchmark_settings


def test_the_action_is_the_clipped_lateral_gap_over_one_decisions_travel():
    policy = GreedyBlockerPolicy(max_step=0.03, dy_index=0)
    assert policy.draw_action(np.array([0.015]))[0] == pytest.approx(0.5)   # lands on it
    assert policy.draw_action(np.array([-0.009]))[0] == pytest.approx(-0.3)
    assert policy.draw_action(np.array([2.0]))[0] == 1.0                   # full speed
    assert policy.draw_action(np.array([-0.5]))[0] == -1.0
    with pytest.raises(ValueError, match="max_step"):
        GreedyBlockerPolicy(max_step=0.0, dy_index=0)


@pytest.mark.parametrize("speed", [0.3, 0.6])
def test_it_closes_the_gap_at_full_speed_and_then_tracks_the_robot(speed):
    """A still robot: the box covers speed / nav_hz per decision until it is level with the
    robot (the lane permitting), then stays there: the next-step maximiser of exp(-|dy|)."""
    cfg = NavigationEnvConfig(episode_s=6.0, obstacle_speed=speed, layout="training")
    env = Go1Navigation(cfg, n_envs=1, seed=1)
    blocker = build_adversary(env, "greedy")
    obs = env.reset()
    blocker.episode_start()
    lo, hi = env.layout.moving_obstacle_y
    robot_y = float(np.clip(env._qpos[0, 1], lo, hi))  # where the box can best get
    start = float(env.obstacle_y[0])
    gaps = []
    for step in range(30 * env.k):  # 30 decisions (3 s); the joints held at their default
        action = blocker.draw_action(obs)
        obs, _, absorbing, _ = env.step(np.concatenate([np.zeros(12), action]))
        if (step + 1) % env.k == 0:
            gaps.append(abs(float(env.obstacle_y[0]) - robot_y))
        if absorbing:
            break
    per_decision = speed / cfg.nav_hz
    expected = [max(abs(robot_y - start) - (i + 1) * per_decision, 0.0) for i in range(len(gaps))]
    # the robot sways a little while standing: a few centimetres at most
    assert np.allclose(gaps, expected, atol=0.05), (gaps[:5], expected[:5])
    assert obs[env.adv_slice][ADV_ROBOT_DY] == pytest.approx(env._qpos[0, 1] - env.obstacle_y[0])


def test_the_greedy_protocols_need_no_adversary_folder():
    for name in ("benchmark-greedy", "validation-greedy"):
        cfg = PROTOCOLS[name].cfg
        assert cfg.greedy_blocker and not cfg.trained_adversary
        settings = benchmark_settings(cfg, "/nonexistent")
        assert settings["adversary"] is None and settings["greedy_blocker"] is True
    assert PROTOCOLS["benchmark-greedy"].cfg.seed == BenchmarkConfig().seed
    with pytest.raises(Exception, match="exclude each other"):
        BenchmarkConfig(still_obstacle=True, greedy_blocker=True).validate()
    stored = json.loads(json.dumps(BenchmarkConfig.STORED_WITHOUT))
    assert stored == {"still_obstacle": False, "greedy_blocker": False,
                      "protagonist_temperature": None}


def test_a_run_is_played_against_the_greedy_blocker_at_its_own_speed(train_tiny, capsys):
    """``--protocol benchmark-greedy`` plays a run trained at 0.45 m/s against the blocker at
    0.45 m/s (no adversary folder to match), into its own file; the walkers too."""
    from launchers import evaluate
    run = train_tiny("static", 0, "env.obstacle_speed=0.45")
    group = run.parent.parent
    assert evaluate.main(["--experiment", group.name, "--runs-dir", str(group.parent),
                          "--episodes", "1", "--protocol", "benchmark-greedy",
                          "--methods", "static"]) == 0
    stored = json.loads((run / "benchmark_greedy.json").read_text())
    assert stored["game"] == {"obstacle_speed": 0.45} and stored["settings"]["adversary"] is None
    walker = json.loads((group / "calibration" / "swerve" / "benchmark_greedy.json").read_text())
    assert walker["settings"]["env"]["obstacle_speed"] == 0.45
    assert not (run / "benchmark.json").exists()
