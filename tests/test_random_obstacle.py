"""The Random baseline's obstacle moves across its lane (paper section 5: "random movements")."""
import numpy as np
import pytest

from agents.navigation_agents import build_adversary
from agents.random_obstacle import RandomWaypointPolicy
from environments.navigation import ADV_OBSTACLE_Y, Go1Navigation
from environments.navigation_config import NavigationEnvConfig


def test_it_goes_to_each_drawn_position_at_full_speed_and_draws_the_next_on_arrival():
    policy = RandomWaypointPolicy((-1.5, 1.5), max_step=0.03, y_index=0, seed=3)
    first_goal = float(np.random.default_rng(3).uniform(-1.5, 1.5))  # its own generator
    y, moves = 0.0, []
    for _ in range(400):
        a = float(policy.draw_action(np.array([y]))[0])
        moves.append(a)
        y += a * 0.03
        if len(moves) == 1:
            assert policy.goal == first_goal
    # full speed but for the one decision that lands on a position
    full = np.isclose(np.abs(moves), 1.0)
    assert full.mean() > 0.85 and abs(y) <= 1.5
    assert int(np.ceil(abs(first_goal) / 0.03)) == np.argmax(~full[:200]) + 1
    policy.reset()
    assert policy.goal is None
    with pytest.raises(ValueError, match="max_step"):
        RandomWaypointPolicy((-1, 1), max_step=0.0, y_index=0)


def test_lateral_coverage_over_an_episode_is_at_least_a_metre_rms():
    """100 episodes of 20 s at 10 Hz, 0.3 m/s in the training lane [-1.5, 1.5], the
    environment's kinematics (y += a * speed / nav_hz, clipped to the lane): RMS displacement
    from the episode's start is ~1.05 m for this model (0.17 m for uniform velocities)."""
    rng = np.random.default_rng(0)
    displacement = []
    for episode in range(100):
        policy = RandomWaypointPolicy((-1.5, 1.5), 0.03, 0, seed=episode)
        y0 = y = rng.uniform(-1.5, 1.5)
        for _ in range(200):
            y = float(np.clip(y + policy.draw_action(np.array([y]))[0] * 0.03, -1.5, 1.5))
            displacement.append(y - y0)
    assert np.sqrt(np.mean(np.square(displacement))) >= 1.0


def test_the_environment_moves_the_box_as_the_random_adversary_says():
    env = Go1Navigation(NavigationEnvConfig(episode_s=4.0), n_envs=1, seed=0)
    adversary = build_adversary(env, "random", seed=5)
    obs = env.reset()
    adversary.episode_start()
    ys = [env.obstacle_y[0]]
    for _ in range(env.info.horizon):
        a = adversary.draw_action(obs)
        obs, _, absorbing, _ = env.step(np.concatenate([np.zeros(12), a]))
        assert obs[env.adv_slice][ADV_OBSTACLE_Y] == env.obstacle_y[0]
        ys.append(env.obstacle_y[0])
        if absorbing:
            break
    steps = np.abs(np.diff(ys))
    speed_step = env.nav_cfg.obstacle_speed * env.cfg.sim.control_dt
    assert np.isclose(steps, speed_step).mean() > 0.85  # full speed most of the time
    assert max(ys) - min(ys) > 0.5  # 4 s at 0.3 m/s: at least one long move
