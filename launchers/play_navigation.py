"""Play one navigation episode and draw it from above (and, with --video, film it).

    python launchers/play_navigation.py --layout training --seed 0 --output episode.png \
        [--locomotion results/pretrained/locomotion] [--navigation DIR|random] \
        [--adversary DIR|random] [--temperature 1e-3] [--video episode.gif] [key=value ...]
    python launchers/play_navigation.py --benchmark --navigation RUN_DIR \
        --adversary results/pretrained/benchmark_adversary --output episode.png

--navigation / --adversary take a folder holding ``agent.msh`` (a saved navigation or adversary
agent), a training run folder (its checkpoint's protagonist or adversary), or ``random``
(uniform actions at the navigation rate). ``--temperature`` is appended to the observations, as
Hi-QARL protagonists and the benchmark adversary expect; saved agents act with their mean
action. The PNG shows walls, static obstacles,
the moving obstacle's path, the robot's path, the target and the outcome. The video is rendered
with MuJoCo's offscreen renderer where an offscreen GL backend (EGL or OSMesa) exists; where none
does, the launcher says so and skips it.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from environments.navigation_layouts import LAYOUTS
from hiqarl.benchmark import BenchmarkConfig
from hiqarl.checkpoint import CheckpointError, load_saved_agent
from hiqarl.config import ConfigError, override, parse_overrides, to_dict
from hiqarl.navigation_plot import offscreen_gl_available, plot_episode
from hiqarl.two_agent_core import TwoAgentCore

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--layout", default="training", help=f"one of {sorted(LAYOUTS)}")
    parser.add_argument("--benchmark", action="store_true",
                        help="the benchmark's episode: its environment config (maze, strict "
                             "termination), seed and temperature, unless given")
    parser.add_argument("--seed", type=int, default=None, help="default 0 (benchmark: its seed)")
    parser.add_argument("--locomotion", default=str(ROOT / "results" / "pretrained" / "locomotion"))
    parser.add_argument("--navigation", default="random")
    parser.add_argument("--adversary", default="random")
    parser.add_argument("--temperature", type=float, default=None,
                        help="adversary temperature appended to the observations (needed by "
                             "Hi-QARL protagonists and the benchmark adversary; e.g. 1e-3)")
    parser.add_argument("--output", type=Path, required=True, help="PNG file")
    parser.add_argument("--video", type=Path, default=None, help="GIF file")
    parser.add_argument("overrides", nargs="*", help="navigation config overrides key=value")
    args = parser.parse_args(argv)
    try:
        if args.benchmark:
            bench = BenchmarkConfig()
            cfg = override(bench.env, parse_overrides(args.overrides))
            args.layout = cfg.layout
            args.seed = bench.seed if args.seed is None else args.seed
            args.temperature = bench.temperature if args.temperature is None else args.temperature
        else:
            cfg = override(NavigationEnvConfig(), {"layout": args.layout,
                                                    **parse_overrides(args.overrides)})
            args.seed = 0 if args.seed is None else args.seed
        locomotion = LocomotionPolicy.load(args.locomotion)
        if args.temperature is not None and not args.temperature > 0:
            raise ConfigError(f"--temperature {args.temperature} must be > 0")
        env = Go1Navigation(cfg, n_envs=1, seed=args.seed)
        protagonist = (build_protagonist(env, locomotion, "random", seed=args.seed)
                       if args.navigation == "random" else load_saved_agent(args.navigation, "protagonist"))
        adversary = (build_adversary(env, "random", seed=args.seed + 1)
                     if args.adversary == "random" else load_saved_agent(args.adversary, "adversary"))
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    torch.manual_seed(args.seed)
    for name, agent in (("navigation", protagonist), ("adversary", adversary)):
        if getattr(args, name) != "random":
            agent.deterministic = True  # saved agents act with their mean action, as benchmarked
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = args.temperature
    record = core.run(n_episodes=1, record_trajectory=True)[0]
    target, statics = env.target[0].copy(), env.obstacle_boxes()[0][1:]  # kept until next reset
    plot_episode(env.layout, record, target, statics, args.output,
                 title=f"{args.layout}, seed {args.seed}, nav={Path(args.navigation).name}, "
                       f"adversary={Path(args.adversary).name}")
    print(f"wrote {args.output}: {record.length} steps, success={record.success}, "
          f"collided={record.collided}, fell={record.fell}, reached={record.reached}")
    if args.video:
        backend = offscreen_gl_available()
        if backend is None:
            print("no offscreen GL backend (EGL or OSMesa) here: skipping the video")
            return 0
        with tempfile.TemporaryDirectory() as tmp:
            episode = Path(tmp) / "episode.json"
            episode.write_text(json.dumps({
                "config": to_dict(cfg), "seed": args.seed, "qpos": record.trajectory["qpos"],
                "obstacle_y": record.trajectory["obstacle_y"], "target": target.tolist(),
                "statics": [[b.x, b.y] for b in statics]}))
            subprocess.run([sys.executable, str(ROOT / "launchers" / "render_navigation_video.py"),
                            str(episode), str(args.video)], check=True,
                           env={**os.environ, "MUJOCO_GL": backend})
        print(f"wrote {args.video} (MuJoCo renderer, MUJOCO_GL={backend})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
