"""The Gymnasium environments hiqarl/Go1Locomotion-v0 and hiqarl/Go1Navigation-v0: gymnasium's
checker, step-for-step equality with the MushroomRL tasks and agents they wrap, the locomotion
task's normalised actions, seeding, frames, no deprecated TorchScript."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo picks its OpenGL backend

import dataclasses
import functools
import subprocess
import sys
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import hiqarl  # noqa: F401  (registers both environments)
from agents.hierarchical import JOINTS, NAV_ACTION
from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from environments.locomotion import COMMAND_SLICE, Go1Locomotion
from environments.locomotion_config import LocomotionEnvConfig, RandomizationConfig
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from hiqarl.benchmark import BENCHMARK_ADVERSARY
from hiqarl.navigation_gymnasium import LOCOMOTION_POLICY

LOCO, NAV = "hiqarl/Go1Locomotion-v0", "hiqarl/Go1Navigation-v0"
LOCO_CFG = LocomotionEnvConfig(horizon=40,
                               randomization=RandomizationConfig(command_interval_s=0.3))
"""40-step episodes whose command changes every 15 steps."""
NAV_CFG = dataclasses.replace(NavigationEnvConfig(), episode_s=1.0)
"""50 control steps: 10 navigation steps of k = 5."""
CONFIGS = {LOCO: LOCO_CFG, NAV: NAV_CFG}
EXPECTED_WARNINGS = ("space minimum value is -infinity", "space maximum value is infinity")
"""What gymnasium's checker says of unbounded observations."""


@functools.cache
def offscreen_gl_error() -> str | None:
    """Why MuJoCo cannot render offscreen here, or None."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody>"
                                               "</mujoco>")
        with mujoco.Renderer(model, 8, 8) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as err:  # no display, no EGL/OSMesa library, backend chosen earlier
        return f"{type(err).__name__}: {err}"
    return None


@pytest.mark.parametrize("env_id", [LOCO, NAV])
def test_gymnasium_checker_passes(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array", config=CONFIGS[env_id])
    no_gl = offscreen_gl_error()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=no_gl is not None)
    env.close()
    unexpected = [str(w.message) for w in caught
                  if not any(text in str(w.message) for text in EXPECTED_WARNINGS)]
    assert unexpected == []
    if no_gl:
        pytest.skip(f"API checked; render check skipped: no offscreen OpenGL "
                    f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {no_gl}")


@pytest.fixture(scope="module")
def locomotion():
    return LocomotionPolicy.load(LOCOMOTION_POLICY)


def test_locomotion_env_steps_as_go1locomotion(locomotion):
    """The shipped gait walks both for 100 steps (two full episodes and a half), in the MDP's
    own actions."""
    env = gymnasium.make(LOCO, config=LOCO_CFG, normalized_actions=False)
    mdp = Go1Locomotion(LOCO_CFG, n_envs=1)
    obs, _ = env.reset(seed=7)
    mdp.seed(7)
    expected = mdp.reset()
    assert obs.dtype == np.float32 and np.array_equal(obs, expected.astype(np.float32))
    t, episodes, commands = 0, 0, [obs[COMMAND_SLICE]]
    for _ in range(100):
        action = locomotion.act(expected).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        expected, expected_reward, absorbing, mdp_info = mdp.step(action.astype(np.float64))
        t += 1
        assert np.array_equal(obs, expected.astype(np.float32))
        assert reward == expected_reward and terminated == absorbing
        assert truncated == (t == LOCO_CFG.horizon and not absorbing)
        assert np.array_equal(info["command"], mdp_info["command"])
        assert np.array_equal(info["command"].astype(np.float32), commands[-1])  # as observed
        commands.append(obs[COMMAND_SLICE])
        if terminated or truncated:
            if episodes == 0:  # the environment resampled its command within the episode
                assert len({tuple(c) for c in commands}) >= 3
            episodes, t = episodes + 1, 0
            obs, _ = env.reset()
            expected = mdp.reset()
            assert np.array_equal(obs, expected.astype(np.float32))
            commands = [obs[COMMAND_SLICE]]
    assert episodes == 2


def test_normalized_actions_span_the_actuators_control_ranges():
    """[-1, 1] onto each joint's control range (Menagerie's Go1: hip -0.863 to 0.863, thigh
    -0.686 to 4.501, calf -2.818 to -0.888 rad): -1 its low end, 0 its middle, 1 its high end."""
    env = gymnasium.make(LOCO, config=LOCO_CFG)
    own = gymnasium.make(LOCO, config=LOCO_CFG, normalized_actions=False)
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (12,), np.float32)
    assert own.action_space.low[1] == np.float32((-0.686 - 0.9) / 0.5)  # thigh: home 0.9
    ctrl = env.unwrapped.mdp.batch.bind("ctrl")
    for action, targets in [((-1, -1, -1), (-0.863, -0.686, -2.818)),
                            ((0, 0, 0), (0.0, (-0.686 + 4.501) / 2, (-2.818 - 0.888) / 2)),
                            ((1, 1, 1), (0.863, 4.501, -0.888)),
                            ((1, -0.5, 0), (0.863, -0.686 + 0.25 * 5.187, (-2.818 - 0.888) / 2))]:
        env.reset(seed=2)
        obs, *_ = env.step(np.tile(action, 4).astype(np.float32))
        assert np.allclose(ctrl[0], np.tile(targets, 4), rtol=0, atol=1e-9)
        own.reset(seed=2)  # the same targets as the MDP's own actions: the same step
        expected, *_ = own.step(env.unwrapped.mdp_action(np.tile(action, 4).astype(np.float32)))
        assert np.array_equal(obs, expected)
    with pytest.raises(ValueError, match="normalized_actions='yes' must be True or False"):
        gymnasium.make(LOCO, normalized_actions="yes")


def test_navigation_env_is_the_hierarchical_agent_over_k_control_steps(locomotion):
    env = gymnasium.make(NAV, config=NAV_CFG, adversary="still")
    mdp = Go1Navigation(NAV_CFG, n_envs=1)
    protagonist = build_protagonist(mdp, locomotion, "random", seed=11)
    adversary = build_adversary(mdp, "still")
    mdp.seed(5)
    state = mdp.reset()
    protagonist.episode_start()
    adversary.episode_start()
    obs, _ = env.reset(seed=5)
    assert np.array_equal(obs, state[mdp.nav_slice].astype(np.float32))
    start = state[mdp.nav_slice][:2].copy()
    for _ in range(4):
        rewards = []
        for i in range(mdp.k):
            a_p, a_a = protagonist.draw_action(state), adversary.draw_action(state)
            if i == 0:  # the decision the navigation step holds for its k control steps
                nav_action = a_p[NAV_ACTION]
            state, reward, absorbing, record = mdp.step(np.concatenate([a_p[JOINTS], a_a]))
            rewards.append(reward)
            assert not absorbing
        obs, reward, terminated, truncated, info = env.step(nav_action)
        assert np.array_equal(obs, state[mdp.nav_slice].astype(np.float32))
        assert reward == sum(rewards)
        assert not terminated and not truncated
        assert info["distance"] == record.distance and info["reached"] == bool(record.reached)
        assert np.array_equal(env.unwrapped.protagonist.command, protagonist.command)
    assert np.linalg.norm(state[mdp.nav_slice][:2] - start) > 0.01  # the robot walked


@pytest.mark.parametrize("env_id,kwargs", [(LOCO, {"normalized_actions": False}),
                                            (NAV, {"adversary": "random"})])
def test_the_same_seed_gives_the_same_episode(env_id, kwargs):
    env = gymnasium.make(env_id, config=CONFIGS[env_id], **kwargs)
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, (100,) + env.action_space.shape)

    def episode(seed):
        steps = [env.reset(seed=seed)[0]]
        for action in actions:
            obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
            steps.append((obs, reward, terminated, truncated, info,
                          env.unwrapped.mdp.batch.bind("mocap_pos").copy()))
            if terminated or truncated:
                return steps

    first, again = episode(3), episode(3)
    assert data_equivalence(first, again, exact=True)
    length = LOCO_CFG.horizon if env_id == LOCO else NAV_CFG.horizon // NAV_CFG.decimation
    assert len(first) - 1 == length and first[-1][3]  # truncated at the horizon
    assert not np.array_equal(first[0], episode(4)[0])
    if env_id == NAV:  # the random adversary moved the box
        assert len({float(step[5][0, 0, 1]) for step in first[1:]}) > 1


@pytest.mark.parametrize("env_id", [LOCO, NAV])
def test_frames_show_the_current_state(env_id):
    if offscreen_gl_error():
        pytest.skip(f"no offscreen OpenGL: {offscreen_gl_error()}")
    env = gymnasium.make(env_id, render_mode="rgb_array", config=CONFIGS[env_id], width=160,
                         height=120)
    env.reset(seed=3)
    frame, again = env.render(), env.render()
    env.reset(seed=4)  # another start pose (and, navigating, another target)
    other = env.render()
    env.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.min() < frame.max()

    def changed(a, b):  # share of pixels changed by more than a renderer's rounding
        return np.mean(np.abs(a.astype(int) - b).max(axis=2) > 30)
    assert changed(frame, again) == 0 and changed(again, other) > 0.002


def test_a_saved_adversary_moves_the_box_and_reads_its_temperature():
    env = gymnasium.make(NAV, config=NAV_CFG, adversary=BENCHMARK_ADVERSARY, temperature=1e-3)
    env.reset(seed=0)
    y = [float(env.unwrapped.mdp.obstacle_y[0])]
    for _ in range(3):
        env.step(np.zeros(3, dtype=np.float32))
        y.append(float(env.unwrapped.mdp.obstacle_y[0]))
    assert env.unwrapped.temperature == 1e-3 and len(set(y)) > 1
    # two frames: the navigation block is 11 entries shorter, and so is where the box's is read
    short = gymnasium.make(NAV, config=dataclasses.replace(NAV_CFG, history=2),
                           adversary=BENCHMARK_ADVERSARY)
    mdp = short.unwrapped.mdp
    assert short.unwrapped.adversary.obs_slice.tolist() == list(range(
        mdp.adv_slice.start, mdp.adv_slice.stop)) + [mdp.info.observation_space.shape[0]]
    with pytest.raises(ValueError, match="decides every 5 control steps; this environment's "
                       "navigation step is 10"):
        gymnasium.make(NAV, config=dataclasses.replace(NAV_CFG, nav_hz=5),
                       adversary=BENCHMARK_ADVERSARY)


def test_making_the_navigation_task_warns_nothing_of_torch_jit():
    """torch.jit.script is deprecated: nothing the task imports compiles with it (a fresh
    interpreter, where every module of the package is imported for the first time)."""
    code = ("import warnings; warnings.simplefilter('always'); import dataclasses, gymnasium, "
            "hiqarl; from environments.navigation_config import NavigationEnvConfig; "
            "env = gymnasium.make('hiqarl/Go1Navigation-v0', config=dataclasses.replace("
            "NavigationEnvConfig(), episode_s=1.0)); env.reset(seed=0); env.step(env.action_space"
            ".sample()); print('stepped')")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=600, env={**os.environ, "PYTHONWARNINGS": "always"})
    assert result.returncode == 0 and result.stdout.strip() == "stepped", result.stderr
    assert "torch.jit" not in result.stderr
