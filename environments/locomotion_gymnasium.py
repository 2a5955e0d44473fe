"""The Go1 locomotion task (paper section 4.1) as the Gymnasium environment
``hiqarl/Go1Locomotion-v0``: one :class:`environments.locomotion.Go1Locomotion` robot, its
physics, observations, rewards, command resampling and pushes, with float32 spaces; and what
both Gymnasium tasks share: their render modes, the frame renderer and float32 boxes."""
from __future__ import annotations

from typing import Any, Callable

import gymnasium
import mujoco
import numpy as np

from environments.locomotion import OBS_DIM, Go1Locomotion
from environments.locomotion_config import LocomotionEnvConfig

RENDER_MODES = ["rgb_array"]
"""The render modes of the package's Gymnasium environments."""


class BatchFrameRenderer:
    """RGB frames of simulation 0 of a Go1 environment (its ``mujoco.batch.Batch``), drawn by
    :class:`mujoco.Renderer` (offscreen: run with ``MUJOCO_GL=egl`` where there is no display)."""

    def __init__(self, env: Go1Locomotion, width: int, height: int):
        self._batch = env.batch
        self._model = env.batch.get_model(0)
        self._data = mujoco.MjData(self._model)
        self._renderer = mujoco.Renderer(self._model, height, width)

    def render(self, camera: mujoco.MjvCamera) -> np.ndarray:
        """The current state (positions, velocities, mocap bodies) seen by ``camera``:
        an (height, width, 3) uint8 array."""
        self._batch.get_model(0, self._model)  # per-episode masses and friction, if drawn
        self._batch.get_data(0, self._data)
        mujoco.mj_forward(self._model, self._data)
        self._renderer.update_scene(self._data, camera)
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()


class TaskFrames:
    """The frames a Gymnasium task's ``render()`` returns: its renderer made on the first frame
    and closed with the task; without a render mode, Gymnasium's warning and no frame."""

    def __init__(self, render_mode: str | None, width: int, height: int):
        self.render_mode = render_mode
        self._size = (int(width), int(height))
        self._renderer: BatchFrameRenderer | None = None

    def frame(self, env: Go1Locomotion, camera: Callable[[], mujoco.MjvCamera]
              ) -> np.ndarray | None:
        """Simulation 0 of ``env`` seen by the camera ``camera()`` sets up."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() needs a render_mode, e.g. "
                                  "gymnasium.make(id, render_mode='rgb_array')")
            return None
        if self._renderer is None:
            self._renderer = BatchFrameRenderer(env, *self._size)
        return self._renderer.render(camera())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def check_render_mode(render_mode: str | None) -> None:
    """Refuse render modes other than ``rgb_array`` (or none)."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode={render_mode!r} is not supported; allowed: {RENDER_MODES}")


def float32_box(low: np.ndarray, high: np.ndarray) -> gymnasium.spaces.Box:
    """A float32 Box with the given bounds."""
    return gymnasium.spaces.Box(np.asarray(low, dtype=np.float32),
                                np.asarray(high, dtype=np.float32), dtype=np.float32)


class Go1LocomotionEnv(gymnasium.Env):
    """Velocity-command tracking with the Go1 (section 4.1, Table 3 rewards).

    Action (float32; cast to float64 for the simulation): with ``normalized_actions`` (the
    default) 12 values in [-1, 1], mapped linearly onto the bounds of :class:`Go1Locomotion`'s
    action, which are the actuators' control ranges (-1 and 1 the ends of each joint's range, 0
    its middle, as Gymnasium's MuJoCo tasks and its ``RescaleAction`` wrapper do); without it
    :class:`Go1Locomotion`'s own action, ``home + action_scale * a`` within those bounds (0 the
    home pose: what the package's locomotion policies output). Observation: the 57 values of
    :data:`environments.locomotion.OBS_LAYOUT` as float32. The environment draws the velocity
    commands itself (at reset and every ``randomization.command_interval_s``); ``info`` holds
    the MushroomRL step's values: ``command`` (the command this step's reward tracked; the
    observation carries the one to follow next), ``command_age``, ``fell``, ``lin_vel``,
    ``ang_vel`` and each weighted reward term as ``reward_<term>``. Episodes are truncated
    after ``config.horizon`` steps. The penalty factor of the reward schedule follows
    ``mdp.env_steps``, which a trainer sets (zero, the schedule's start, by default).
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 50}

    def __init__(self, config: LocomotionEnvConfig = LocomotionEnvConfig(), seed: int = 0,
                 render_mode: str | None = None, width: int = 640, height: int = 480,
                 normalized_actions: bool = True):
        check_render_mode(render_mode)
        if not isinstance(normalized_actions, bool):
            raise ValueError(f"normalized_actions={normalized_actions!r} must be True or False")
        self.mdp = Go1Locomotion(config, n_envs=1, seed=seed)
        """The MushroomRL environment stepped."""
        info = self.mdp.info
        self.horizon = int(info.horizon)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / info.dt)}
        self.render_mode = render_mode
        low, high = info.action_space.low, info.action_space.high
        self.normalized_actions = normalized_actions
        """Whether actions are in [-1, 1] (mapped onto the control ranges) or the MDP's own."""
        self._action_middle, self._action_half_range = (high + low) / 2, (high - low) / 2
        self.action_space = (float32_box(-np.ones_like(low), np.ones_like(high))
                             if normalized_actions else float32_box(low, high))
        self.observation_space = float32_box(np.full(OBS_DIM, -np.inf), np.full(OBS_DIM, np.inf))
        self._frames = TaskFrames(render_mode, width, height)
        self._steps = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode; with ``seed``, the environment's generator starts from it (the same
        seed gives the same episode for the same actions)."""
        super().reset(seed=seed)
        if seed is not None:
            self.mdp.seed(seed)
        self._steps = 0
        return self.mdp.reset().astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, absorbing, info = self.mdp.step(self.mdp_action(action))
        self._steps += 1
        truncated = self._steps >= self.horizon and not absorbing
        info = {k: np.array(v) if isinstance(v, np.ndarray) else v for k, v in info.items()}
        return obs.astype(np.float32), float(reward), bool(absorbing), truncated, info

    def mdp_action(self, action: np.ndarray) -> np.ndarray:
        """``action`` as :class:`Go1Locomotion` takes it (float64; mapped from [-1, 1] with
        ``normalized_actions``)."""
        action = np.asarray(action, dtype=np.float64)
        if self.normalized_actions:
            return self._action_middle + self._action_half_range * action
        return action

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the robot seen by a camera following its trunk."""
        return self._frames.frame(self.mdp, self._camera)

    def _camera(self) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        camera.trackbodyid = self.mdp.batch.model.body("trunk").id
        camera.distance, camera.elevation, camera.azimuth = 1.6, -20.0, 135.0
        return camera

    def close(self) -> None:
        self._frames.close()
        self.mdp.close()
