"""Top-down pictures of navigation episodes and, where an offscreen GL exists, videos."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from environments.navigation_layouts import Box2D, Layout
from hiqarl.two_agent_core import EpisodeRecord


def outcome_text(record: EpisodeRecord) -> str:
    if record.success:
        return "success"
    parts = [name for name, flag in (("reached", record.reached), ("collided", record.collided),
                                     ("fell", record.fell), ("timed out", record.timeout)) if flag]
    return ", ".join(parts) or "running"


def plot_episode(layout: Layout, record: EpisodeRecord, target: np.ndarray,
                 static_boxes: list[Box2D], path: str | os.PathLike, title: str = "") -> None:
    """Walls, static obstacles, the moving obstacle's path, the robot's path, target, outcome."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    def rect(box: Box2D, **kw):
        return Rectangle((box.x - box.hx, box.y - box.hy), 2 * box.hx, 2 * box.hy, **kw)

    traj = record.trajectory or {"position": [], "obstacle_y": []}
    pos = np.array(traj["position"]).reshape(-1, 2)
    obs_y = np.array(traj["obstacle_y"])
    lane = float(traj["obstacle_x"][0]) if traj.get("obstacle_x") else layout.moving_obstacle_x
    fig, ax = plt.subplots(figsize=(9, 5))
    for wall in layout.walls:
        ax.add_patch(rect(wall, color="0.45"))
    for box in static_boxes:
        ax.add_patch(rect(box, color="tab:blue", alpha=0.8, label="static obstacle"))
    paths = [(lane, obs_y)]
    if traj.get("moving_y"):  # several moving boxes: each one's lane and path
        ys, xs = np.array(traj["moving_y"]), np.array(traj["moving_x"])
        paths = [(float(xs[0, j]), ys[:, j]) for j in range(ys.shape[1])]
    for x, y in paths:
        if len(y):
            ax.plot(np.full_like(y, x), y, color="goldenrod", lw=6,
                    alpha=0.25, solid_capstyle="butt", label="moving obstacle path")
            ax.add_patch(rect(layout.moving_obstacle_box(float(y[-1]), x), color="gold",
                              label="moving obstacle (end)"))
    ax.add_patch(Circle(tuple(target), 0.5, color="red", alpha=0.3, label="target (0.5 m)"))
    ax.plot(*target, "r*", ms=12)
    if len(pos):
        ax.plot(pos[:, 0], pos[:, 1], color="black", lw=1.5, label="robot path")
        ax.plot(*pos[0], "ko", ms=6, label="start")
        ax.plot(*pos[-1], "kx", ms=9)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_aspect("equal")
    xs = [w.x - w.hx for w in layout.walls] + [w.x + w.hx for w in layout.walls]
    ys = [w.y - w.hy for w in layout.walls] + [w.y + w.hy for w in layout.walls]
    ax.set_xlim(min(xs) - 0.2, max(xs) + 0.2)
    ax.set_ylim(min(ys) - 0.2, max(ys) + 0.2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}  outcome: {outcome_text(record)}, {record.length * 0.02:.1f} s")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def offscreen_gl_available() -> str | None:
    """The MuJoCo GL backend that can render offscreen here (egl, osmesa), or None."""
    import subprocess
    import sys
    for backend in ("egl", "osmesa"):
        code = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); "
                "mujoco.Renderer(m, 8, 8)")
        env = dict(os.environ, MUJOCO_GL=backend)
        if subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          timeout=60).returncode == 0:
            return backend
    return None
