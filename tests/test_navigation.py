"""The navigation world: layouts, placements, rewards, collisions, observations, bad input."""
import copy
import dataclasses
import math

import numpy as np
import pytest

from environments.navigation import FRAME_DIM, Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from environments.navigation_layouts import LAYOUTS, get_layout
from environments.navigation_rewards import NavState, adversary_reward, navigation_terms
from foundation.config import ConfigError, override


def test_layouts_build_and_differ():
    for name in LAYOUTS:
        env = Go1Navigation(NavigationEnvConfig(layout=name), n_envs=2, seed=0)
        obs = env.reset_all()
        assert obs.shape == (2, env.adv_slice.stop)
        assert env.info.action_space.shape == (13,)
        assert env._model.body("walls").id > 0
    assert LAYOUTS["training"].walls != LAYOUTS["benchmark"].walls
    assert LAYOUTS["benchmark"].n_static == 2 and LAYOUTS["training"].n_static == 0


@pytest.mark.parametrize("n_static", [2, 4])
def test_random_static_placements_never_overlap(n_static):
    layout = get_layout("benchmark", n_static)
    keep_out = [layout.start.box(), layout.target.box(), layout.moving_lane(), *layout.walls]
    for seed in range(300):
        boxes = layout.place_static(np.random.default_rng(seed))
        assert len(boxes) == n_static
        for i, box in enumerate(boxes):
            assert not any(box.overlaps(other) for other in keep_out)
            assert not any(box.overlaps(other) for other in boxes[i + 1:])


def test_bad_input_is_refused():
    with pytest.raises(ConfigError, match="unknown layout 'maze9'"):
        override(NavigationEnvConfig(), {"layout": "maze9"})
    with pytest.raises(ConfigError, match="can place 0..4 static obstacles, not n_static=7"):
        override(NavigationEnvConfig(), {"layout": "benchmark", "n_static": 7})
    with pytest.raises(ConfigError, match="nav_hz=7.0 must divide the control rate 50 Hz"):
        override(NavigationEnvConfig(), {"nav_hz": 7})
    with pytest.raises(ConfigError, match="can place 0..0"):
        get_layout("training", 1)


def test_navigation_and_adversary_rewards_by_hand():
    cfg = NavigationEnvConfig()
    s = NavState(position=np.array([[0.0, 0.0], [2.9, 0.0]]), yaw=np.array([0.3, 0.0]),
                 velocity=np.array([[0.6, 0.8], [0.05, 0.0]]),
                 target=np.array([[3.0, 4.0], [3.0, 0.0]]), obstacle_y=np.array([1.0, -0.5]),
                 hit_obstacle=np.array([True, False]), hit_wall=np.array([True, False]))
    t = navigation_terms(s, cfg, scale=0.2)
    # env 0: unit vector to target (0.6, 0.8): progress 0.6*0.6 + 0.8*0.8 = 1.0
    assert t["moving_to_target"] == pytest.approx([0.2 * 1.0, 0.2 * 0.05])
    bearing = math.atan2(4.0, 3.0)
    assert t["heading"][0] == pytest.approx(0.2 * 0.5 * math.exp(-abs(0.3 - bearing)))
    assert t["heading"][1] == pytest.approx(0.2 * 0.5 * 1.0)
    assert t["reach_target"] == pytest.approx([0.0, 0.2 * 10.0])  # env 1 is 0.1 m away
    assert t["collision"] == pytest.approx([0.2 * (-10.0 - 5.0), 0.0])
    # env 0 moves at 1 m/s: no stall; env 1 is at the target: no stall
    assert t["stall"] == pytest.approx([0.0, 0.0])
    s.position[1] = [1.0, 0.0]  # far from the target and slow: stall
    assert navigation_terms(s, cfg)["stall"][1] == pytest.approx(-10.0)
    assert adversary_reward(s, cfg) == pytest.approx([math.exp(-1.0), math.exp(-0.5)])


def place_robot(env, x, y, yaw=0.0):
    env._qpos[0, 0:2] = (x, y)
    env._qpos[0, 3:7] = (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))
    env._qvel[0] = 0.0
    env.batch.forward()


def test_obstacle_pushed_into_robot_is_a_contact_collision():
    cfg = override(NavigationEnvConfig(), {"terminate_on_collision": "true", "obstacle_speed": 1.0})
    env = Go1Navigation(cfg, n_envs=1, seed=0)
    env.reset()
    env.obstacle_y[0] = -1.0
    place_robot(env, 0.0, 0.0)  # in the obstacle's lane, 1 m away
    hits = []
    for _ in range(60):  # the obstacle slides towards +y at 1 m/s
        _, _, absorbing, step = env.step(np.concatenate([np.zeros(12), [1.0]]))
        hits.append(step.hit_obstacle)
        if absorbing:
            break
    assert any(hits) and absorbing and not step.hit_wall and step.hit_moving_obstacle
    # the boxes' edges met between ~0.45 s and ~0.7 s: geometry, not a distance threshold
    assert 20 <= len(hits) <= 40
    assert not step.success


def test_walking_into_a_wall_and_reaching_the_target():
    env = Go1Navigation(NavigationEnvConfig(), n_envs=1, seed=0)
    env.reset()
    place_robot(env, 3.85, 0.0)  # trunk front 0.1 m from the right wall's inner face (x = 4)
    hit_wall = False
    for _ in range(30):
        _, _, _, step = env.step(np.concatenate([np.zeros(12), [0.0]]))
        place_robot(env, env._qpos[0, 0] + 0.01, 0.0)  # scripted push towards the wall
        hit_wall |= bool(step.hit_wall)
        assert not step.hit_moving_obstacle
    assert hit_wall
    env.reset()
    place_robot(env, *env.target[0])
    _, reward, absorbing, step = env.step(np.concatenate([np.zeros(12), [0.0]]))
    assert step.reached and step.success and not absorbing  # training: reaching goes on
    assert step.reward_terms[step.TERM_NAMES.index("reach_target")] == pytest.approx(10.0 / env.k)


def test_fall_ends_the_episode():
    env = Go1Navigation(NavigationEnvConfig(), n_envs=1, seed=0)
    env.reset()
    env._qpos[0, 3:7] = (0.0, 1.0, 0.0, 0.0)
    env.batch.forward()
    _, _, absorbing, step = env.step(np.zeros(13))
    assert absorbing and step.fell and not step.success


def test_observation_history_shape_and_order():
    cfg = override(NavigationEnvConfig(), {"history": 3, "nav_hz": 10})
    env = Go1Navigation(cfg, n_envs=1, seed=0)
    obs = env.reset()
    k = env.k
    assert k == 5 and env.nav_slice.stop - env.nav_slice.start == 3 * FRAME_DIM
    frames = [obs[env.nav_slice][:FRAME_DIM]]
    xs = []
    for t in range(2 * k):
        place_robot(env, -3.0 + 0.1 * (t + 1), 0.0)
        obs, _, _, _ = env.step(np.zeros(13))
        xs.append(env._qpos[0, 0])
    nav = obs[env.nav_slice].reshape(3, FRAME_DIM)
    # current frame first, then one and two navigation steps (k control steps) back
    assert nav[0, 0] == pytest.approx(xs[-1], abs=0.02)
    assert nav[1, 0] == pytest.approx(xs[-1 - k], abs=0.02)
    assert nav[2, 0] == pytest.approx(frames[0][0], abs=0.02)
    assert np.allclose(nav[:, 2] ** 2 + nav[:, 3] ** 2, 1.0)  # cos, sin of yaw


def test_nearest_obstacle_vector_by_hand():
    env = Go1Navigation(NavigationEnvConfig(layout="benchmark"), n_envs=1, seed=0)
    env.reset()
    env.obstacle_y[0] = 0.0
    env.static_xy[0] = [[2.0, 1.0], [-2.0, -1.0]]
    # moving box at x=0, half (0.25, 0.4): from (-1, 0.2) the closest point is (-0.25, 0.2)
    vec = env.nearest_obstacle_vector(np.array([[-1.0, 0.2]]))
    assert vec[0] == pytest.approx([0.75, 0.0])
    # static box at (2, 1), half 0.25: from (2.5, 2) the closest point is (2.25, 1.25)
    vec = env.nearest_obstacle_vector(np.array([[2.5, 2.0]]))
    assert vec[0] == pytest.approx([-0.25, -0.75])


@pytest.mark.parametrize("layout", ["training", "benchmark"])
def test_position_frames_by_hand(layout):
    """The frame's first two entries for a known pose in each position frame: world x, y;
    relative to the room's centre over its half sizes (training 8 x 4 m, benchmark 10 x 5 m,
    both centred at the origin); relative to the episode's start."""
    pose = (1.0, -0.5)
    half = {"training": (4.0, 2.0), "benchmark": (5.0, 2.5)}[layout]
    expected = {"world": pose, "room": (pose[0] / half[0], pose[1] / half[1])}
    frames = {}
    for frame in ("world", "room", "start"):
        env = Go1Navigation(NavigationEnvConfig(layout=layout, position_frame=frame), seed=3)
        obs = env.reset()
        start = env.start_xy[0].copy()
        if frame == "start":
            assert obs[env.nav_slice][:2] == pytest.approx([0.0, 0.0], abs=1e-12)
            expected["start"] = (pose[0] - start[0], pose[1] - start[1])
        place_robot(env, *pose)
        env.step(np.zeros(13))
        current = env._frames[0, 0]
        assert current[:2] == pytest.approx(env.observed_position(env._qpos[:, 0:2])[0])
        moved = env._qpos[0, 0:2] - np.array(pose)  # one control step of drift from the pose
        assert np.abs(moved).max() < 0.02
        frames[frame] = current
        assert env.observed_position(np.array([pose]))[0] == pytest.approx(expected[frame])
    # every other entry is the same whatever the position frame (same seed, same steps)
    assert frames["world"][2:] == pytest.approx(frames["room"][2:])
    assert frames["world"][2:] == pytest.approx(frames["start"][2:])


@pytest.mark.parametrize("pose, yaw, wall_in_body", [
    ((1.0, -1.5), 0.0, (0.0, -0.5)),          # 0.5 m above the wall at y = -2, facing +x
    ((1.0, -1.5), math.pi / 2, (-0.5, 0.0)),  # the same, facing +y: the wall behind the robot
    ((3.7, 1.9), 0.0, (0.0, 0.1)),            # the y = 2 wall (0.1 m) nearer than x = 4 (0.3 m)
    ((-3.5, 0.2), math.pi, (0.5, 0.0)),       # 0.5 m from x = -4, facing it
])
def test_wall_vector_by_hand(pose, yaw, wall_in_body):
    """With ``observe_walls`` each frame ends with the body-frame vector to the closest point
    of the nearest wall: the training room's walls are the lines x = +-4, y = +-2."""
    env = Go1Navigation(NavigationEnvConfig(observe_walls=True), seed=3)
    obs = env.reset()
    assert env.frame_dim == FRAME_DIM + 2 and len(obs[env.nav_slice]) == 3 * (FRAME_DIM + 2)
    place_robot(env, *pose, yaw=yaw)
    frame = env._frame()[0]
    assert frame[FRAME_DIM:] == pytest.approx(wall_in_body, abs=1e-9)
    plain = Go1Navigation(NavigationEnvConfig(), seed=3)
    plain.reset()
    place_robot(plain, *pose, yaw=yaw)
    assert frame[:FRAME_DIM] == pytest.approx(plain._frame()[0])  # the other entries unchanged


def test_unknown_position_frame_is_refused():
    with pytest.raises(ConfigError, match="position_frame='body' is not a frame; allowed: "
                                          r"\['world', 'room', 'start'\]"):
        override(NavigationEnvConfig(), {"position_frame": "body"})


def test_wide_training_room_draws_within_its_regions():
    wide, room = LAYOUTS["training_wide"], LAYOUTS["training"]
    assert wide.walls == room.walls and wide.room == room.room
    assert wide.moving_obstacle_y == room.moving_obstacle_y
    env = Go1Navigation(NavigationEnvConfig(layout="training_wide"), n_envs=64, seed=0)
    env.reset_all()
    x, y = env.start_xy[:, 0], env.start_xy[:, 1]
    assert ((-3.5 <= x) & (x <= -2.0)).all() and ((-1.5 <= y) & (y <= 1.5)).all()
    assert x.min() < -3.3 and y.max() > 1.0  # beyond the training room's start region
    tx, ty = env.target[:, 0], env.target[:, 1]
    assert ((2.0 <= tx) & (tx <= 3.5)).all() and ((-1.5 <= ty) & (ty <= 1.5)).all()
    yaw = np.arctan2(env._qpos[:, 6], env._qpos[:, 3]) * 2
    assert (np.abs(yaw) <= np.pi / 2 + 1e-9).all() and np.abs(yaw).max() > np.pi / 4


def test_lanes_training_room_draws_the_lane_and_every_view_of_the_box_follows_it():
    lanes, room = LAYOUTS["training_lanes"], LAYOUTS["training"]
    assert dataclasses.replace(lanes, name="training", moving_obstacle_x_range=None) == room
    env = Go1Navigation(NavigationEnvConfig(layout="training_lanes"), n_envs=64, seed=0)
    env.reset_all()
    lane = env.obstacle_x
    assert ((-1.5 <= lane) & (lane <= 1.5)).all() and np.ptp(lane) > 2.0
    assert np.array_equal(env._mocap[:, env._obstacle_mocap[0], 0], lane)  # the simulated box
    # by hand: the lane at x = 1, the box at y = 0 (half sizes 0.25 x 0.4), the robot at (0, 0)
    env = Go1Navigation(NavigationEnvConfig(layout="training_lanes"), seed=0)
    obs = env.reset()
    env.obstacle_x[0], env.obstacle_y[0] = 1.0, 0.0
    place_robot(env, 0.0, 0.0)
    assert env.nearest_obstacle_vector(np.array([[0.0, 0.0]]))[0] == pytest.approx([0.75, 0.0])
    obs, _, _, step = env.step(np.zeros(13))
    assert obs[env.adv_slice][:2] == pytest.approx(env._qpos[0, :2] - [1.0, 0.0])
    assert step.obstacle_x == 1.0
    assert env.obstacle_boxes()[0][0] == LAYOUTS["training"].moving_obstacle_box(0.0, 1.0)
    assert lanes.moving_lane() == type(lanes.moving_lane())(0.0, 0.0, 1.75, 1.9)


@pytest.mark.parametrize("layout", ["training", "training_lanes"])
def test_episode_draws_by_hand(layout):
    """Each episode draws start x, y, heading, target x, y, then (only where the layout has a
    lane range) the lane, then the box's y: a layout without a range draws what it drew before
    the range existed. Replayed here from the generator's state at the start of the draws."""
    class Probe(Go1Navigation):
        def _reset_task(self, idx):
            self.entry = copy.deepcopy(self._rng.bit_generator.state)
            super()._reset_task(idx)

    env = Probe(NavigationEnvConfig(layout=layout), n_envs=4, seed=5)
    env.reset_all()
    lay = LAYOUTS[layout]
    rng = np.random.Generator(np.random.PCG64())
    rng.bit_generator.state = env.entry
    for i in range(4):
        start = [rng.uniform(lay.start.x0, lay.start.x1), rng.uniform(lay.start.y0, lay.start.y1)]
        yaw = rng.uniform(*lay.start_yaw)
        target = [rng.uniform(lay.target.x0, lay.target.x1),
                  rng.uniform(lay.target.y0, lay.target.y1)]
        lane = rng.uniform(-1.5, 1.5) if layout == "training_lanes" else 0.0
        assert list(env.start_xy[i]) == start and list(env.target[i]) == target
        assert env._qpos[i, 6] == pytest.approx(math.sin(yaw / 2))
        assert env.obstacle_x[i] == lane and env.obstacle_y[i] == rng.uniform(-1.5, 1.5)
