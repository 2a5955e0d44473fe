"""The Go1 navigation task with an adversarial moving obstacle (paper sections 4 and 4.1).

A MushroomRL ``Environment`` at the 50 Hz control rate, derived from :class:`Go1Locomotion` (same
robot, simulation options and batched stepping), in a walled room with a target marker, one
moving box whose lateral velocity is the adversary's action, and static boxes.

Action (13): the 12 normalised joint targets of the low-level policy, then the adversary's
obstacle velocity in [-1, 1] (times ``obstacle_speed`` m/s).

Observation, three blocks (slices :attr:`loco_slice`, :attr:`nav_slice`, :attr:`adv_slice`):
  * locomotion (57): as :class:`Go1Locomotion`; its command slot is zero here and is filled by the
    hierarchical agent with the command it sends;
  * navigation (history x 11): per frame, current first, frames one navigation step apart:
    trunk x, y (in the frame ``position_frame`` names), cos yaw, sin yaw, body-frame velocity
    vx, vy, yaw rate, target position in the body frame (2), vector to the closest point of the
    nearest obstacle box in the body frame (2); with ``observe_walls`` also the vector to the
    closest point of the nearest wall in the body frame (2; history x 13 then);
  * adversary (6): robot position relative to the obstacle (2), obstacle y and y-velocity, target
    position relative to the obstacle (2).

Reward: the navigation reward of Table 4 (the protagonist's); the adversary's (Table 5) is in the
step's record (:class:`environments.navigation_step.NavigationStep`). Both are paid per control
step scaled by 1/k (k control steps per navigation step). Collisions come from MuJoCo contact sensors between the robot's subtree and the
obstacle or wall bodies.
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from environments.go1_model import FEET, add_contact_sensor
from environments.locomotion import OBS_DIM as LOCO_OBS_DIM
from environments.locomotion import Go1Locomotion
from environments.navigation_config import NavigationEnvConfig
from environments.navigation_layouts import Box2D, get_layout
from environments.navigation_rewards import NavState, adversary_reward, navigation_terms
from environments.navigation_step import NavigationStep

FRAME_DIM = 11
"""Values per navigation frame (:data:`WALL_DIM` more with ``observe_walls``)."""
WALL_DIM = 2
ADV_OBS_DIM = 6
ADV_OBSTACLE_Y = 2
"""Where the obstacle's y lies in the adversary's block of the observation."""
ADV_ROBOT_DY = 1
"""Where the robot's y relative to the obstacle lies in the adversary's block."""
ROBOT_BIT = 4
"""Contact bit shared by the robot's collision geoms and the walls/obstacles' affinity."""
PARKED_Z = -10.0
"""Height of unused static obstacles (out of reach)."""


class Go1Navigation(Go1Locomotion):
    """Navigation with a moving adversarial obstacle; see the module docstring."""

    def __init__(self, config: NavigationEnvConfig = NavigationEnvConfig(), n_envs: int = 1,
                 seed: int = 0, n_threads: int | None = None):
        config.validate()
        self.nav_cfg = config
        self.layout = get_layout(config.layout, None if config.n_static < 0 else config.n_static)
        self.k = config.decimation
        loco = dataclasses.replace(config.locomotion, horizon=config.horizon)
        super().__init__(loco, n_envs=n_envs, seed=seed, n_threads=n_threads)

    # ------------------------------------------------------------------ world
    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        layout = self.layout
        # The robot's collision geoms (and feet) also collide with walls and obstacles, whatever
        # contact set the locomotion options use; robot-robot and robot-floor pairs are unchanged.
        trunk = spec.body("trunk")
        for geom in _subtree_geoms(trunk):
            if geom.group == 3 or geom.name in FEET:
                geom.contype = int(geom.contype) | ROBOT_BIT
        world = spec.worldbody
        walls = world.add_body(name="walls")
        h = layout.wall_height / 2
        for i, w in enumerate(layout.walls):
            walls.add_geom(name=f"wall_{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                           size=[w.hx, w.hy, h], pos=[w.x, w.y, h], contype=0,
                           conaffinity=ROBOT_BIT, rgba=[0.55, 0.55, 0.6, 1])
        n_obstacles = 1 + layout.max_static
        for i in range(n_obstacles):
            half = layout.moving_obstacle_half if i == 0 else layout.static_half
            body = world.add_body(name=f"obstacle_{i}", mocap=True, pos=[0, 0, PARKED_Z])
            body.add_geom(name=f"obstacle_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half),
                          contype=0, conaffinity=ROBOT_BIT,
                          rgba=[0.95, 0.8, 0.1, 1] if i == 0 else [0.35, 0.45, 0.8, 1])
            add_contact_sensor(spec, f"hit_obstacle_{i}", "trunk", mujoco.mjtObj.mjOBJ_XBODY,
                               f"obstacle_{i}", mujoco.mjtObj.mjOBJ_BODY)
        target = world.add_body(name="target", mocap=True, pos=[0, 0, 0.05])
        target.add_geom(name="target", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                        size=[self.nav_cfg.reach_radius, 0.005, 0], contype=0, conaffinity=0,
                        rgba=[0.9, 0.1, 0.1, 0.5])
        add_contact_sensor(spec, "hit_wall", "trunk", mujoco.mjtObj.mjOBJ_XBODY,
                           "walls", mujoco.mjtObj.mjOBJ_BODY)

    def _init_task(self) -> None:
        m, n, layout = self._model, self.n_envs, self.layout
        self._mocap = self.batch.bind("mocap_pos")
        self._obstacle_mocap = [int(m.body_mocapid[m.body(f"obstacle_{i}").id])
                                for i in range(1 + layout.max_static)]
        self._target_mocap = int(m.body_mocapid[m.body("target").id])
        self._hit_obstacle_adr = np.array([m.sensor(f"hit_obstacle_{i}").adr[0]
                                           for i in range(1 + layout.max_static)])
        self._hit_wall_adr = int(m.sensor("hit_wall").adr[0])
        self.target = np.zeros((n, 2))
        self.start_xy = np.zeros((n, 2))
        self.obstacle_x = np.full(n, float(layout.moving_obstacle_x))
        """Each environment's lane of the moving box (drawn at reset where the layout says)."""
        self.obstacle_y = np.zeros(n)
        self.obstacle_v = np.zeros(n)
        self.static_xy = np.zeros((n, layout.n_static, 2))
        room = layout.room
        self._room_frame = (np.array([(room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2]),
                            np.array([(room.x1 - room.x0) / 2, (room.y1 - room.y0) / 2]))
        """The room's centre and half sizes (``position_frame="room"``)."""
        self.nearest_index = np.zeros(n, dtype=np.int64)
        """The box each environment's latest frame observes as the nearest."""
        self.frame_dim = FRAME_DIM + (WALL_DIM if self.nav_cfg.observe_walls else 0)
        """Values per navigation frame."""
        self._wall_boxes = (np.array([[w.x, w.y] for w in layout.walls]),
                            np.array([[w.hx, w.hy] for w in layout.walls]))
        """The walls' centres and half sizes (``observe_walls``)."""
        self._frames = np.zeros((n, (self.nav_cfg.history - 1) * self.k + 1, self.frame_dim))
        self.episode_steps = np.zeros(n, dtype=np.int64)
        self.reached_ever = np.zeros(n, dtype=bool)
        self.collided_ever = np.zeros(n, dtype=bool)
        nav_dim = self.nav_cfg.history * self.frame_dim
        self.loco_slice = slice(0, LOCO_OBS_DIM)
        self.nav_slice = slice(LOCO_OBS_DIM, LOCO_OBS_DIM + nav_dim)
        self.adv_slice = slice(LOCO_OBS_DIM + nav_dim, LOCO_OBS_DIM + nav_dim + ADV_OBS_DIM)
        high = np.full(self.adv_slice.stop, np.inf)
        act_low = np.concatenate([self._act_low, [-1.0]])
        act_high = np.concatenate([self._act_high, [1.0]])
        self._mdp_info = MDPInfo(Box(-high, high), Box(act_low, act_high), self.nav_cfg.gamma,
                                 self.nav_cfg.horizon, self._dt)

    def _reset_task(self, idx: np.ndarray) -> None:
        layout, rng = self.layout, self._rng
        for i in idx:
            x, y = layout.start.sample(rng)
            yaw = rng.uniform(*layout.start_yaw)
            self._qpos[i, 0:2] = self.start_xy[i] = (x, y)
            self._qpos[i, 3:7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
            self.target[i] = layout.target.sample(rng)
            if layout.moving_obstacle_x_range is not None:  # drawn only then: other layouts
                self.obstacle_x[i] = rng.uniform(*layout.moving_obstacle_x_range)  # keep
            self.obstacle_y[i] = rng.uniform(*layout.moving_obstacle_y)    # their streams
            statics = layout.place_static(rng)
            for j in range(1, 1 + layout.max_static):
                mocap = self._obstacle_mocap[j]
                if j <= len(statics):
                    b = statics[j - 1]
                    self._mocap[i, mocap] = (b.x, b.y, layout.static_half[2])
                    self.static_xy[i, j - 1] = (b.x, b.y)
                else:
                    self._mocap[i, mocap] = (0.0, 0.0, PARKED_Z)
        self.obstacle_v[idx] = 0.0
        self.command[idx] = 0.0  # the hierarchical agent's command goes into the observation
        self._place_moving_obstacle(idx)
        self._mocap[idx, self._target_mocap, 0:2] = self.target[idx]
        self._mocap[idx, self._target_mocap, 2] = 0.005

    def _place_moving_obstacle(self, idx) -> None:
        mocap = self._obstacle_mocap[0]
        self._mocap[idx, mocap, 0] = self.obstacle_x[idx]
        self._mocap[idx, mocap, 1] = self.obstacle_y[idx]
        self._mocap[idx, mocap, 2] = self.layout.moving_obstacle_half[2]

    def _after_reset(self, idx: np.ndarray) -> None:
        self.episode_steps[idx] = 0
        self.reached_ever[idx] = False
        self.collided_ever[idx] = False
        frame = self._frame()
        self._frames[idx] = frame[idx, None, :]

    # ------------------------------------------------------------------ stepping
    advance_all = None
    """Not split into advance and rewards (locomotion's collection split): the navigation step's
    rewards and outcomes come with :meth:`step_all`."""

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, NavigationStep]:
        """The single-environment step: observation, reward, absorbing, the step's record."""
        self._require_single("step")
        obs, reward, absorbing, record = self.step_all(np.asarray(action)[None])
        return obs[0], float(reward[0]), bool(absorbing[0]), record.row(0)

    def step_all(self, action: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, NavigationStep]:
        """Joint targets and obstacle velocities for every environment; one control step."""
        action = np.asarray(action, dtype=np.float64).reshape(self.n_envs, 13)
        lo, hi = self.layout.moving_obstacle_y
        self.obstacle_v = np.clip(action[:, 12], -1.0, 1.0) * self.nav_cfg.obstacle_speed
        self.obstacle_y = np.clip(self.obstacle_y + self.obstacle_v * self._dt, lo, hi)
        self._place_moving_obstacle(slice(None))
        fell, _ = self._proprioception_step(action[:, :12], reward_state=False)

        yaw = _yaw(self._qpos[:, 3:7])  # once per step: the rewards' and the frame's
        state = self._nav_state(yaw)
        cfg = self.nav_cfg
        terms = np.stack(list(navigation_terms(state, cfg, 1.0 / self.k).values()), axis=1)
        reward = terms.sum(axis=1)
        distance = state.distance
        reached = distance <= cfg.reach_radius
        collided = state.hit_obstacle | state.hit_wall
        self.reached_ever |= reached
        self.collided_ever |= collided
        self.episode_steps += 1
        absorbing = (fell | (cfg.terminate_on_collision & collided)
                     | (cfg.terminate_on_reach & reached))
        timeout = (self.episode_steps >= cfg.horizon) & ~absorbing
        self._frames[:, 1:] = self._frames[:, :-1]  # np.roll's result, in place (the wrapped
        self._frames[:, 0] = self._frame(yaw)       # oldest frame is overwritten here)
        record = NavigationStep(
            reached=reached, hit_obstacle=state.hit_obstacle,
            hit_moving_obstacle=self._sensors[:, self._hit_obstacle_adr[0]] > 0,
            hit_wall=state.hit_wall, fell=fell, timeout=timeout,
            success=self.reached_ever & ~self.collided_ever & ~fell, distance=distance,
            adversary_reward=adversary_reward(state, cfg, 1.0 / self.k), reward_terms=terms,
            position=state.position, obstacle_x=self.obstacle_x.copy(),
            obstacle_y=self.obstacle_y.copy(),
            nearest_obstacle=self.nearest_index.copy(), qpos=self._qpos.copy())
        return self._observe(), reward, absorbing, record

    # ------------------------------------------------------------------ observation
    def _nav_state(self, yaw: np.ndarray) -> NavState:
        qpos = self._qpos
        hits = self._sensors[:, self._hit_obstacle_adr] > 0
        position = qpos[:, 0:2].copy()
        to_target = self.target - position  # once per step: the rewards' and the outcome's
        return NavState(
            position=position, yaw=yaw, velocity=self._qvel[:, 0:2].copy(),
            target=self.target, obstacle_y=self.obstacle_y, hit_obstacle=hits.any(axis=1),
            hit_wall=self._sensors[:, self._hit_wall_adr] > 0, to_target=to_target,
            distance=np.linalg.norm(to_target, axis=1))

    def obstacle_boxes(self) -> list[list[Box2D]]:
        """Per environment: the moving obstacle's box, then the static boxes."""
        layout = self.layout
        hx, hy, _ = layout.static_half
        return [[layout.moving_obstacle_box(float(self.obstacle_y[i]), float(self.obstacle_x[i]))]
                + [Box2D(float(x), float(y), hx, hy) for x, y in self.static_xy[i]]
                for i in range(self.n_envs)]

    def nearest_obstacle_vector(self, position: np.ndarray) -> np.ndarray:
        """World-frame vector from each robot to the closest point of its nearest obstacle."""
        return nearest_obstacle(position, self._obstacle_centres(), self.obstacle_halves)[0]

    def _obstacle_centres(self) -> np.ndarray:
        """(N, 1 + n_static, 2): the moving obstacle's centre, then the static ones'."""
        centres = self.__dict__.get("_centres")
        if centres is None or centres.shape[0] != self.n_envs:
            centres = self._centres = np.zeros((self.n_envs, 1 + self.layout.n_static, 2))
        centres[:, 0, 0] = self.obstacle_x
        centres[:, 0, 1] = self.obstacle_y
        centres[:, 1:] = self.static_xy
        return centres

    @property
    def obstacle_halves(self) -> np.ndarray:
        """(1 + n_static, 2): the half sizes of the moving box, then of the static ones."""
        halves = self.__dict__.get("_halves")
        if halves is None:
            layout = self.layout
            halves = self._halves = np.array([layout.moving_obstacle_half[:2]]
                                             + [layout.static_half[:2]] * layout.n_static)
        return halves

    def observed_position(self, position: np.ndarray) -> np.ndarray:
        """The trunk position as the navigation frame holds it (``position_frame``)."""
        frame = self.nav_cfg.position_frame
        if frame == "room":  # the walls at +-1 whatever the room's size
            centre, half = self._room_frame
            return (position - centre) / half
        if frame == "start":
            return position - self.start_xy
        return position.copy()

    def _frame(self, yaw: np.ndarray | None = None) -> np.ndarray:
        position = self._qpos[:, 0:2]
        yaw = _yaw(self._qpos[:, 3:7]) if yaw is None else yaw
        c, s = np.cos(yaw), np.sin(yaw)
        to_body = lambda v: np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], 1)
        nearest, self.nearest_index = nearest_obstacle(position, self._obstacle_centres(),
                                                       self.obstacle_halves)
        parts = [self.observed_position(position), c[:, None], s[:, None], self._lin_vel[:, :2],
                 self._ang_vel[:, 2:3], to_body(self.target - position), to_body(nearest)]
        if self.nav_cfg.observe_walls:  # the walls as boxes: outside each, the closest point
            centres, halves = self._wall_boxes  # of a box is on its face towards the robot
            wall = nearest_obstacle(position, np.broadcast_to(centres, (len(position),) +
                                                              centres.shape), halves)[0]
            parts.append(to_body(wall))
        return np.concatenate(parts, axis=1)

    def _observe(self) -> np.ndarray:
        loco = super()._observe()
        nav = self._frames[:, ::self.k][:, :self.nav_cfg.history].reshape(self.n_envs, -1)
        position = self._qpos[:, 0:2]
        obstacle = np.stack([self.obstacle_x, self.obstacle_y], axis=1)
        adv = np.concatenate([position - obstacle, self.obstacle_y[:, None],
                              self.obstacle_v[:, None], self.target - obstacle], axis=1)
        return np.concatenate([loco, nav, adv], axis=1)


def nearest_obstacle(position: np.ndarray, centres: np.ndarray, halves: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``position`` (N, 2): the world-frame vector to the closest point of the
    nearest of the boxes ``centres`` (N, M, 2) with half sizes ``halves`` (M, 2), and that
    box's index (0: the moving box, then the static ones)."""
    closest = np.minimum(np.maximum(position[:, None], centres - halves), centres + halves)
    vec = closest - position[:, None]
    nearest = np.argmin(np.linalg.norm(vec, axis=2), axis=1)
    return vec[np.arange(len(position)), nearest], nearest


def _yaw(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _subtree_geoms(body) -> list:
    out = list(body.geoms)
    for child in body.bodies:
        out.extend(_subtree_geoms(child))
    return out
