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
action. The PNG shows walls, static obstacles, the moving obstacle's path, the robot's path, the
target and the outcome. The video is rendered with MuJoCo's offscreen renderer where an offscreen
GL backend (EGL or OSMesa) exists; where none does, the launcher says so and skips it.
"""
from __future__ import annotations

import sys
from pathlib import Path

from agents.locomotion_policy import LocomotionPolicy
from environments.navigation_config import NavigationEnvConfig
from environments.navigation_layouts import LAYOUTS
from foundation.config import override, parse_overrides
from foundation.paths import PRETRAINED_DIR
from hiqarl.benchmark import BenchmarkConfig
from hiqarl.command_arguments import CommandParser, reports_refusals
from hiqarl.episode_playback import draw_episode, film_episode, play_episode


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--layout", default=NavigationEnvConfig().layout,
                        help=f"one of {sorted(LAYOUTS)}")
    parser.add_argument("--benchmark", action="store_true",
                        help="the benchmark's episode: its environment config (maze, strict "
                             "termination), seed and temperature, unless given")
    parser.add_argument("--seed", type=int, default=None, help="default 0 (benchmark: its seed)")
    parser.add_argument("--locomotion", default=str(PRETRAINED_DIR / "locomotion"))
    parser.add_argument("--navigation", default="random")
    parser.add_argument("--adversary", default="random")
    parser.add_argument("--temperature", type=float, default=None,
                        help="adversary temperature appended to the observations (needed by "
                             "Hi-QARL protagonists and the benchmark adversary; e.g. 1e-3)")
    parser.add_argument("--output", type=Path, required=True, help="PNG file")
    parser.add_argument("--video", type=Path, default=None, help="GIF file")
    parser.add_argument("overrides", nargs="*", help="navigation config overrides key=value")
    args = parser.parse_args(argv)
    if args.benchmark:
        bench = BenchmarkConfig()
        cfg = override(bench.env, parse_overrides(args.overrides))
        seed = bench.seed if args.seed is None else args.seed
        temperature = bench.temperature if args.temperature is None else args.temperature
    else:
        cfg = override(NavigationEnvConfig(), {"layout": args.layout,
                                                **parse_overrides(args.overrides)})
        seed = 0 if args.seed is None else args.seed
        temperature = args.temperature
    episode = play_episode(cfg, seed, LocomotionPolicy.load(args.locomotion),
                           args.navigation, args.adversary, temperature)
    record = episode.record
    draw_episode(episode, args.output,
                 title=f"{cfg.layout}, seed {seed}, nav={Path(args.navigation).name}, "
                       f"adversary={Path(args.adversary).name}")
    print(f"wrote {args.output}: {record.length} steps, success={record.success}, "
          f"collided={record.collided}, fell={record.fell}, reached={record.reached}")
    if args.video:
        backend = film_episode(episode, args.video)
        print("no offscreen GL backend (EGL or OSMesa) here: skipping the video" if backend is None
              else f"wrote {args.video} (MuJoCo renderer, MUJOCO_GL={backend})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
