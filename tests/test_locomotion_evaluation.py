"""The locomotion evaluator on a tiny run, and its metrics on a hand-made dataset."""
import json

import numpy as np
import pytest

from agents.locomotion_policy import export_policy
from agents.ppo import PPOConfig, build_ppo_agent
from environments.locomotion import Go1Locomotion
from environments.locomotion_config import LocomotionEnvConfig
from foundation.config import override
from hiqarl.locomotion_evaluation import tracking_metrics
from launchers import evaluate_locomotion


def test_tracking_metrics_by_hand():
    # one episode of 4 steps (dt 0.5 s, settle 0.5 s): steps with command age 1 are skipped
    dataset = [(None, None, 1.0, None, False, False)] * 3 + [(None, None, 1.0, None, True, True)]
    info = {"lin_vel": [[0.0, 0.0, 0], [1.0, 0.0, 0], [0.5, 0.5, 0], [0.0, 0.0, 0]],
            "ang_vel": [[0, 0, 0.0], [0, 0, 0.5], [0, 0, 1.0], [0, 0, 0.0]],
            "command": [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.0, 0.0]],
            "command_age": [1, 2, 1, 2]}
    m = tracking_metrics(dataset, info, dt=0.5, settle_s=0.5)
    # settled steps: 1 (|v - c| = 0, |w| = 0.5) and 3 (|v - c| = 0.5, |w| = 0)
    assert m["episodes"] == 1 and m["fall_rate"] == 1.0
    assert m["lin_vel_error"] == pytest.approx(0.25)
    assert m["yaw_rate_error"] == pytest.approx(0.25)
    assert m["mean_return"] == pytest.approx(4.0)


def test_evaluator_tiny_run_writes_json_and_plot(tmp_path):
    env = Go1Locomotion(n_envs=1)
    export_policy(build_ppo_agent(env.info, PPOConfig()), env.cfg, tmp_path / "policy")
    out = tmp_path / "eval.json"
    code = evaluate_locomotion.main(["--policy", str(tmp_path / "policy"), "--episodes", "3",
                                     "--seed", "1", "--output", str(out), "--episode-s", "1.5"])
    assert code == 0
    metrics = json.loads(out.read_text())
    assert metrics["episodes"] == 3 and 0.0 <= metrics["fall_rate"] <= 1.0
    assert np.isfinite(metrics["lin_vel_error"]) and np.isfinite(metrics["yaw_rate_error"])
    assert metrics["mean_episode_length_s"] <= 1.5
    assert (tmp_path / "eval.png").stat().st_size > 10_000


def test_evaluator_refuses_a_policy_trained_on_a_narrower_range(tmp_path, capsys):
    narrow = override(LocomotionEnvConfig(), {"commands.vx": "(-0.5, 0.5)"})
    env = Go1Locomotion(narrow, n_envs=1)
    export_policy(build_ppo_agent(env.info, PPOConfig()), narrow, tmp_path / "policy")
    out = tmp_path / "eval.json"
    code = evaluate_locomotion.main(["--policy", str(tmp_path / "policy"), "--episodes", "2",
                                     "--output", str(out)])
    assert code == 2 and "exceeds the range" in capsys.readouterr().err
    assert not out.exists()


def test_evaluator_refuses_missing_policy(tmp_path, capsys):
    code = evaluate_locomotion.main(["--policy", str(tmp_path / "none"), "--episodes", "2",
                                     "--output", str(tmp_path / "e.json")])
    assert code == 2 and "lacks policy.msh" in capsys.readouterr().err


def test_the_navigation_profile_limits_the_commands_the_policy_sees():
    """Commands drawn every 0.1 s; the observation's command moves towards the drawn one by at
    most (0.04, 0.04, 0.08) per 0.02-s step, from rest."""
    import dataclasses

    from environments.locomotion import COMMAND_SLICE
    from hiqarl.locomotion_evaluation import PROFILES, _RateLimitedCommands
    cfg = PROFILES["navigation"]
    assert cfg.command_interval_s == 0.1 and cfg.episodes == 100
    loco = dataclasses.replace(LocomotionEnvConfig(), randomization=dataclasses.replace(
        LocomotionEnvConfig().randomization, command_interval_s=0.1, push_velocity=0.0))
    env = _RateLimitedCommands(loco, (2.0, 2.0, 4.0), n_envs=2, seed=0)
    obs = env.reset_all()
    step = np.array([0.04, 0.04, 0.08])
    seen = [obs[:, COMMAND_SLICE]]
    assert np.all(np.abs(seen[0]) <= step + 1e-12)
    for _ in range(12):
        obs, _, _, _ = env.step_all(np.zeros((2, 12)))
        seen.append(obs[:, COMMAND_SLICE])
        assert np.all(np.abs(seen[-1] - seen[-2]) <= step + 1e-12)
    assert not np.array_equal(seen[-1], env.command)  # lagging behind draws every 5 steps
