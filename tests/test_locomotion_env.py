"""The Go1 model, the locomotion environment's spaces, observation, determinism and bad input."""

import numpy as np
import pytest

from environments.go1_model import FEET, Go1ModelNotFound, Go1SimConfig, build_go1_model, go1_spec
from environments.locomotion import OBS_DIM, Go1Locomotion, obs_slice, projected_gravity
from environments.locomotion_config import LocomotionEnvConfig
from foundation.config import ConfigError, override


def test_go1_loads_with_sim_options_and_sensors():
    sim = Go1SimConfig()
    model = build_go1_model(sim)
    assert (model.nq, model.nv, model.nu) == (19, 18, 12)
    assert model.opt.timestep == pytest.approx(0.004) and sim.n_substeps == 5
    assert np.allclose(model.actuator_gainprm[:, 0], sim.kp)
    for name in ("velocimeter", "gyro", "self_contact") + tuple(f"{f}_touch" for f in FEET):
        assert model.sensor(name).id >= 0
    colliding = {model.geom(g).name for g in range(model.ngeom) if model.geom_contype[g]}
    assert colliding == set(FEET) | {"floor"}


def test_missing_model_names_menagerie_root(monkeypatch, tmp_path):
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    with pytest.raises(Go1ModelNotFound, match="MENAGERIE_ROOT"):
        go1_spec()


def test_spaces_and_bounds():
    env = Go1Locomotion(n_envs=1)
    obs = env.reset()
    assert obs.shape == (OBS_DIM,) == env.info.observation_space.shape == (57,)
    low, high = env.info.action_space.low, env.info.action_space.high
    assert low.shape == high.shape == (12,) and np.all(low < 0) and np.all(high > 0)
    # the bounds are the actuator control range expressed around the home pose
    sim = env.cfg.sim
    assert np.allclose(env.ix.home_ctrl + sim.action_scale * high, env.ix.ctrl_high)
    obs, reward, absorbing, info = env.step(np.full(12, 100.0))  # clipped to the bounds
    assert np.allclose(obs[obs_slice("last_action")], high)
    assert np.isfinite(reward) and reward >= 0.0 and isinstance(absorbing, bool)
    assert env.info.horizon == 1000 and env.info.gamma == 0.99
    assert env.info.dt == pytest.approx(0.02)


def test_observation_of_a_constructed_state():
    env = Go1Locomotion(n_envs=1)
    env.reset()
    env._qpos[0] = env.ix.home_qpos
    env._qpos[0, 2] = 0.3
    env._qvel[0] = 0.0
    env.batch.forward()
    env._read()
    obs = env._observe()[0]
    assert np.allclose(obs[obs_slice("gravity")], [0, 0, -1])
    assert obs[obs_slice("height")][0] == pytest.approx(0.3)
    assert np.allclose(obs[obs_slice("joint_pos")], 0.0)
    assert np.allclose(obs[obs_slice("command")], env.command[0])


def test_projected_gravity_of_a_90_degree_roll():
    half = np.pi / 4
    quat = np.array([[np.cos(half), np.sin(half), 0.0, 0.0]])  # +90 deg about x
    assert np.allclose(projected_gravity(quat), [[0.0, -1.0, 0.0]], atol=1e-12)


def test_projected_gravity_equals_the_formula_written_out():
    quat = np.random.default_rng(0).standard_normal((1000, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    w, x, y, z = quat.T
    written_out = -np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1)
    assert np.array_equal(projected_gravity(quat), written_out)


def test_rewards_of_steps_with_different_penalty_factors():
    """rewards_of over steps taken under two penalty factors (the schedule moving within a
    batch) gives each step the rewards step_all gives it."""
    stepped, split = Go1Locomotion(n_envs=2, seed=3), Go1Locomotion(n_envs=2, seed=3)
    actions = 0.3 * np.random.default_rng(0).standard_normal((2, 2, 12))
    expected, inputs = [], []
    for factor, action in zip((0.2, 1.0), actions):
        stepped.penalty_factor_override = split.penalty_factor_override = factor
        _, reward, _, info = stepped.step_all(action)
        expected.append((reward, info["reward_terms"]))
        inputs.append(split.advance_all(action)[3])
    reward, info = split.rewards_of(inputs)
    assert np.array_equal(reward, np.concatenate([r for r, _ in expected]))
    assert np.array_equal(info["reward_terms"], np.concatenate([t for _, t in expected]))
    # ... and the factor mattered: the first step under the second factor has other rewards
    assert not np.array_equal(split.rewards_of([(inputs[0][0], 1.0)])[0], expected[0][0])


def test_fall_terminates():
    env = Go1Locomotion(n_envs=1)
    env.reset()
    env._qpos[0, 3:7] = [0.0, 1.0, 0.0, 0.0]  # upside down
    env.batch.forward()
    _, _, absorbing, info = env.step(np.zeros(12))
    assert absorbing and info["fell"]


def test_same_seed_same_rollout_any_thread_count():
    def rollout(seed, threads):
        env = Go1Locomotion(n_envs=3, seed=seed, n_threads=threads)
        rng = np.random.default_rng(1)
        obs = [env.reset_all()]
        for _ in range(40):
            o, r, ab, _ = env.step_all(0.3 * rng.standard_normal((3, 12)))
            obs.append(o)
        return np.array(obs)
    a, b, c = rollout(7, 1), rollout(7, 2), rollout(8, 2)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_commands_resampled_and_range_checked():
    cfg = override(LocomotionEnvConfig(), {"randomization.command_interval_s": 0.1,
                                           "randomization.zero_command_prob": 0.0})
    env = Go1Locomotion(cfg, n_envs=2)
    first = env.command.copy()
    for _ in range(5):
        env.step_all(np.zeros((2, 12)))
    assert not np.allclose(first, env.command)
    c = cfg.commands
    assert np.all(env.command[:, 0] >= c.vx[0]) and np.all(env.command[:, 0] <= c.vx[1])
    with pytest.raises(ValueError, match=r"vx=1\.500 is outside"):
        env.set_commands(np.array([1.5, 0.0, 0.0]))


def test_friction_and_mass_randomisation():
    cfg = override(LocomotionEnvConfig(), {"randomization.randomize_friction": "true",
                                           "randomization.randomize_mass": "true"})
    env = Go1Locomotion(cfg, n_envs=4)
    friction = env._friction[:, env.ix.floor_geom, 0]
    assert np.all((friction >= 0.4) & (friction <= 1.0)) and np.ptp(friction) > 0
    ratio = env._mass[:, 1:] / env._nominal_mass[1:]
    assert np.all((ratio >= 0.9) & (ratio <= 1.1))


def test_unknown_config_key_is_refused():
    with pytest.raises(ConfigError, match="reward.scales.bogus"):
        override(LocomotionEnvConfig(), {"reward.scales.bogus": 1})
    with pytest.raises(ConfigError, match="not a number"):
        override(LocomotionEnvConfig(), {"sim.kp": "stiff"})
    with pytest.raises(ConfigError, match="control_dt"):
        override(LocomotionEnvConfig(), {"sim.control_dt": 0.021})
