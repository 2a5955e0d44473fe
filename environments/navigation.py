"""The Go1 navigation task with an adversarial moving obstacle (paper sections 4 and 4.1).

A MushroomRL ``Environment`` at the 50 Hz control rate, derived from :class:`Go1Locomotion` (same
robot, simulation options and batched stepping), in a walled room with a target marker, one
moving box whose lateral velocity is the adversary's action, and static boxes. With
``n_moving`` > 1, several moving boxes, each in a lane of its own (docs/many_obstacles.md).

Action (12 + n_moving; 13): the 12 normalised joint targets of the low-level policy, then each
moving box's velocity in [-1, 1] (times ``obstacle_speed`` m/s).

Observation, three blocks (slices :attr:`loco_slice`, :attr:`nav_slice`, :attr:`adv_slice`):
  * locomotion (57): as :class:`Go1Locomotion`; its command slot is zero here and is filled by the
    hierarchical agent with the command it sends;
  * navigation (history x 11): per frame, current first, frames one navigation step apart:
    trunk x, y (in the frame ``position_frame`` names), cos yaw, sin yaw, body-frame velocity
    vx, vy, yaw rate, target position in the body frame (2), vector to the closest point of the
    nearest obstacle box in the body frame (2); with ``observe_walls`` also the vector to the
    closest point of the nearest wall in the body frame (2; history x 13 then). With
    ``observed_obstacles`` K > 1 the nearest K boxes' vectors, nearest first, and with
    ``observe_extent`` each one's half sizes after its vector;
  * adversary (6 per moving box, box after box): robot position relative to the obstacle (2),
    obstacle y and y-velocity, target position relative to the obstacle (2).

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
from environments.navigation_rewards import (NavState, adversary_reward, box_rewards,
                                             navigation_terms)
from environments.navigation_step import NavigationStep

FRAME_DIM = 11
"""Values per navigation frame (:data:`WALL_DIM` more with ``observe_walls``; with
``observed_obstacles`` K and ``observe_extent``, :data:`BOX_DIM` per box beyond the first)."""
BOX_DIM = 2
"""Values per observed box: its closest-point vector (its half sizes add 2 more)."""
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
        n_moving = self.nav_cfg.n_moving  # obstacle_0 .. the moving boxes, then the static ones
        for i in range(n_moving + layout.max_static):
            moving = i < n_moving
            half = layout.moving_obstacle_half if moving else layout.static_half
            body = world.add_body(name=f"obstacle_{i}", mocap=True, pos=[0, 0, PARKED_Z])
            body.add_geom(name=f"obstacle_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half),
                          contype=0, conaffinity=ROBOT_BIT,
                          rgba=[0.95, 0.8, 0.1, 1] if moving else [0.35, 0.45, 0.8, 1])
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
        self.n_moving = n_moving = self.nav_cfg.n_moving
        """Moving boxes (each moved by the adversary's action for it)."""
        self._mocap = self.batch.bind("mocap_pos")
        self._obstacle_mocap = [int(m.body_mocapid[m.body(f"obstacle_{i}").id])
                                for i in range(n_moving + layout.max_static)]
        self._target_mocap = int(m.body_mocapid[m.body("target").id])
        self._hit_obstacle_adr = np.array([m.sensor(f"hit_obstacle_{i}").adr[0]
                                           for i in range(n_moving + layout.max_static)])
        self._hit_wall_adr = int(m.sensor("hit_wall").adr[0])
        self.target = np.zeros((n, 2))
        self.start_xy = np.zeros((n, 2))
        self.moving_x = np.full((n, n_moving), float(layout.moving_obstacle_x))
        """Each environment's lanes of the moving boxes (drawn at reset where the layout says)."""
        self.moving_y = np.zeros((n, n_moving))
        """Each moving box's centre y."""
        self.moving_v = np.zeros((n, n_moving))
        """Each moving box's y-velocity (m/s)."""
        self.static_xy = np.zeros((n, layout.n_static, 2))
        room = layout.room
        self._room_frame = (np.array([(room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2]),
                            np.array([(room.x1 - room.x0) / 2, (room.y1 - room.y0) / 2]))
        """The room's centre and half sizes (``position_frame="room"``)."""
        self.nearest_index = np.zeros(n, dtype=np.int64)
        """The box each environment's latest frame observes as the nearest."""
        cfg = self.nav_cfg
        self.frame_dim = (FRAME_DIM + (cfg.observed_obstacles - 1) * BOX_DIM
                          + cfg.observed_obstacles * BOX_DIM * cfg.observe_extent
                          + (WALL_DIM if cfg.observe_walls else 0))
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
        adv = LOCO_OBS_DIM + nav_dim
        self.adv_slices = tuple(slice(adv + j * ADV_OBS_DIM, adv + (j + 1) * ADV_OBS_DIM)
                                for j in range(n_moving))
        """Each moving box's adversary block, box after box."""
        self.adv_slice = self.adv_slices[0]
        """The first moving box's adversary block (the only one with ``n_moving`` = 1)."""
        high = np.full(self.adv_slices[-1].stop, np.inf)
        act_low = np.concatenate([self._act_low, [-1.0] * n_moving])
        act_high = np.concatenate([self._act_high, [1.0] * n_moving])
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
            # a fixed lane draws nothing (layouts without lanes keep their streams); each box's
            # y after the lanes, one draw per box; the static boxes keep out of the lanes drawn
            self.moving_x[i] = lanes = layout.draw_lanes(rng, self.n_moving)
            self.moving_y[i] = [rng.uniform(*layout.moving_obstacle_y)
                                for _ in range(self.n_moving)]
            statics = layout.place_static(rng, lanes=lanes)
            for j in range(layout.max_static):
                mocap = self._obstacle_mocap[self.n_moving + j]
                if j < len(statics):
                    b = statics[j]
                    self._mocap[i, mocap] = (b.x, b.y, layout.static_half[2])
                    self.static_xy[i, j] = (b.x, b.y)
                else:
                    self._mocap[i, mocap] = (0.0, 0.0, PARKED_Z)
        self.moving_v[idx] = 0.0
        self.command[idx] = 0.0  # the hierarchical agent's command goes into the observation
        self._place_moving_obstacle(idx)
        self._mocap[idx, self._target_mocap, 0:2] = self.target[idx]
        self._mocap[idx, self._target_mocap, 2] = 0.005

    def _place_moving_obstacle(self, idx) -> None:
        for j, mocap in enumerate(self._obstacle_mocap[:self.n_moving]):
            self._mocap[idx, mocap, 0] = self.moving_x[idx, j]
            self._mocap[idx, mocap, 1] = self.moving_y[idx, j]
            self._mocap[idx, mocap, 2] = self.layout.moving_obstacle_half[2]

    @property
    def obstacle_x(self) -> np.ndarray:
        """The first moving box's lane per environment (a view of :attr:`moving_x`)."""
        return self.moving_x[:, 0]

    @property
    def obstacle_y(self) -> np.ndarray:
        """The first moving box's centre y per environment (a view of :attr:`moving_y`)."""
        return self.moving_y[:, 0]

    @property
    def obstacle_v(self) -> np.ndarray:
        """The first moving box's y-velocity per environment (a view of :attr:`moving_v`)."""
        return self.moving_v[:, 0]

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
        action = np.asarray(action, dtype=np.float64).reshape(self.n_envs, 12 + self.n_moving)
        lo, hi = self.layout.moving_obstacle_y
        self.moving_v[:] = np.clip(action[:, 12:], -1.0, 1.0) * self.nav_cfg.obstacle_speed
        self.moving_y[:] = np.clip(self.moving_y + self.moving_v * self._dt, lo, hi)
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
            hit_moving_obstacle=np.any(
                self._sensors[:, self._hit_obstacle_adr[:self.n_moving]] > 0, axis=1),
            hit_wall=state.hit_wall, fell=fell, timeout=timeout,
            success=self.reached_ever & ~self.collided_ever & ~fell, distance=distance,
            adversary_reward=adversary_reward(state, cfg, 1.0 / self.k), reward_terms=terms,
            position=state.position, obstacle_x=self.obstacle_x.copy(),
            obstacle_y=self.obstacle_y.copy(),
            nearest_obstacle=self.nearest_index.copy(), qpos=self._qpos.copy(),
            moving_x=self.moving_x.copy(), moving_y=self.moving_y.copy(),
            moving_rewards=box_rewards(state, self.moving_y, cfg, 1.0 / self.k))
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
        """Per environment: the moving boxes (:attr:`n_moving` of them), then the static ones."""
        layout = self.layout
        hx, hy, _ = layout.static_half
        return [[layout.moving_obstacle_box(float(y), float(x))
                 for x, y in zip(self.moving_x[i], self.moving_y[i])]
                + [Box2D(float(x), float(y), hx, hy) for x, y in self.static_xy[i]]
                for i in range(self.n_envs)]

    def nearest_obstacle_vector(self, position: np.ndarray) -> np.ndarray:
        """World-frame vector from each robot to the closest point of its nearest obstacle."""
        return nearest_obstacle(position, self._obstacle_centres(), self.obstacle_halves)[0]

    def _obstacle_centres(self) -> np.ndarray:
        """(N, n_moving + n_static, 2): the moving boxes' centres, then the static ones'."""
        n = self.n_moving
        centres = self.__dict__.get("_centres")
        if centres is None or centres.shape[0] != self.n_envs:
            centres = self._centres = np.zeros((self.n_envs, n + self.layout.n_static, 2))
        centres[:, :n, 0] = self.moving_x
        centres[:, :n, 1] = self.moving_y
        centres[:, n:] = self.static_xy
        return centres

    @property
    def obstacle_halves(self) -> np.ndarray:
        """(n_moving + n_static, 2): the half sizes of the moving boxes, then of the static
        ones."""
        halves = self.__dict__.get("_halves")
        if halves is None:
            layout = self.layout
            halves = self._halves = np.array([layout.moving_obstacle_half[:2]] * self.n_moving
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
        cfg = self.nav_cfg
        halves = self.obstacle_halves
        nearest, order = nearest_obstacles(position, self._obstacle_centres(), halves,
                                           cfg.observed_obstacles)
        self.nearest_index = order[:, 0]
        parts = [self.observed_position(position), c[:, None], s[:, None], self._lin_vel[:, :2],
                 self._ang_vel[:, 2:3], to_body(self.target - position)]
        # section 4.1's nearest box, then (K > 1) the next ones; a box's "relative position" read
        # as its closest-point vector, its extent optional so that K = 1 is section 4.1's frame
        for j in range(cfg.observed_obstacles):  # (docs/deviations.md)
            parts.append(to_body(nearest[:, j]))
            if cfg.observe_extent:  # boxes are axis-aligned in the world: their half sizes
                parts.append(halves[order[:, j]])  # along its axes (cos/sin yaw relate them)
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
        adv = []
        for j in range(self.n_moving):  # each box's block, as the single box's (shared policy)
            obstacle = np.stack([self.moving_x[:, j], self.moving_y[:, j]], axis=1)
            adv.append(np.concatenate([position - obstacle, self.moving_y[:, j, None],
                                       self.moving_v[:, j, None], self.target - obstacle],
                                      axis=1))
        return np.concatenate([loco, nav, *adv], axis=1)


def nearest_obstacle(position: np.ndarray, centres: np.ndarray, halves: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``position`` (N, 2): the world-frame vector to the closest point of the
    nearest of the boxes ``centres`` (N, M, 2) with half sizes ``halves`` (M, 2), and that
    box's index (0: the moving box; with several, the moving boxes, then the static ones)."""
    vec = _closest_point_vectors(position, centres, halves)
    nearest = np.argmin(np.linalg.norm(vec, axis=2), axis=1)
    return vec[np.arange(len(position)), nearest], nearest


def _closest_point_vectors(position: np.ndarray, centres: np.ndarray, halves: np.ndarray
                           ) -> np.ndarray:
    """(N, M, 2): from each robot to the closest point of each box (zero inside one)."""
    closest = np.minimum(np.maximum(position[:, None], centres - halves), centres + halves)
    return closest - position[:, None]


def nearest_obstacles(position: np.ndarray, centres: np.ndarray, halves: np.ndarray,
                      count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` nearest boxes of :func:`nearest_obstacle`'s inputs, nearest first (ties:
    the lower index first, as :func:`nearest_obstacle`'s): their world-frame closest-point
    vectors (N, count, 2) and indices (N, count). Where fewer than ``count`` boxes exist, the
    farthest one fills the remaining slots: a padded slot repeats a real box, so it holds no
    invented geometry and never reads as a contact (docs/many_obstacles.md)."""
    vec = _closest_point_vectors(position, centres, halves)
    order = np.argsort(np.linalg.norm(vec, axis=2), axis=1, kind="stable")[:, :count]
    if order.shape[1] < count:
        order = np.concatenate([order, np.repeat(order[:, -1:], count - order.shape[1], 1)], 1)
    return vec[np.arange(len(position))[:, None], order], order


def _yaw(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _subtree_geoms(body) -> list:
    out = list(body.geoms)
    for child in body.bodies:
        out.extend(_subtree_geoms(child))
    return out
