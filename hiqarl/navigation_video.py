"""Render a recorded navigation episode with MuJoCo's offscreen renderer into an animated GIF.

    MUJOCO_GL=egl python -m hiqarl.navigation_video EPISODE.json OUT.gif

Run by :func:`hiqarl.episode_playback.film_episode` in a process of its own, because MUJOCO_GL
must be set before MuJoCo is imported. EPISODE.json holds the navigation config, the seed and the
per-step qpos, obstacle positions and target of a played episode.
"""
from __future__ import annotations

import json
import sys

import mujoco
from PIL import Image

from environments.navigation import PARKED_Z, Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.config import from_dict


def main(episode_path: str, out_path: str, every: int = 5, size=(400, 260)) -> None:
    episode = json.loads(open(episode_path).read())
    cfg = from_dict(NavigationEnvConfig, episode["config"])
    env = Go1Navigation(cfg, n_envs=1, seed=episode["seed"], n_threads=1)
    model = env.batch.get_model(0)
    data = mujoco.MjData(model)
    layout = env.layout
    mocap = env._obstacle_mocap
    lane = episode.get("obstacle_x") or [layout.moving_obstacle_x] * len(episode["qpos"])
    lanes = episode.get("moving_x") or [[x] for x in lane]  # per step, each moving box's
    ys = episode.get("moving_y") or [[y] for y in episode["obstacle_y"]]
    n = env.n_moving
    for j in range(n, len(mocap)):
        xy = episode["statics"][j - n] if j - n < len(episode["statics"]) else None
        data.mocap_pos[mocap[j]] = ([*xy, layout.static_half[2]] if xy else [0, 0, PARKED_Z])
    data.mocap_pos[env._target_mocap] = [*episode["target"], 0.005]
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (0.0, 0.0, 0.0)
    camera.distance = 1.6 * max(abs(w.x) + w.hx for w in layout.walls) + 2.0
    camera.elevation, camera.azimuth = -60.0, 90.0
    frames = []
    with mujoco.Renderer(model, size[1], size[0]) as renderer:
        for t in range(0, len(episode["qpos"]), every):
            data.qpos[:] = episode["qpos"][t]
            for j in range(n):
                data.mocap_pos[mocap[j]] = [lanes[t][j], ys[t][j],
                                            layout.moving_obstacle_half[2]]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            frames.append(Image.fromarray(renderer.render()))
    frames[0].save(out_path, save_all=True, append_images=frames[1:],
                   duration=int(1000 * cfg.locomotion.sim.control_dt * every), loop=0)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
