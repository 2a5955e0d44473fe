"""Evaluate a locomotion policy: fall rate and velocity-tracking errors, plus a velocity plot.

    python launchers/evaluate_locomotion.py --policy results/pretrained/locomotion \
        [--profile default|navigation] [--limit-command-rate] [--episodes N] --seed 0 \
        --output results/pretrained/locomotion/eval.json

Profiles: ``default`` (50 episodes, commands held 4 s) and ``navigation`` (100 episodes, a new
command every 0.1 s, as the navigation level may send them); ``--limit-command-rate`` passes the
commands through the hierarchical agent's rate limiter (agents/command_rate.py).

Writes the JSON (fall_rate, lin_vel_error [m/s], yaw_rate_error [rad/s], ...) and, beside it, a
PNG of commanded against achieved velocities for the first episode.
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from agents.locomotion_policy import LocomotionPolicy
from foundation.atomic_io import atomic_write_json
from foundation.checkpoint import CheckpointError
from foundation.config import ConfigError
from hiqarl.command_arguments import CommandParser
from hiqarl.locomotion_evaluation import PROFILES, evaluate_locomotion, plot_trace


def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--policy", type=Path, required=True, help="policy folder")
    parser.add_argument("--profile", choices=sorted(PROFILES), default="default")
    parser.add_argument("--limit-command-rate", action="store_true")
    parser.add_argument("--episodes", type=int, default=None, help="default: the profile's")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, required=True, help="metrics JSON file")
    parser.add_argument("--episode-s", type=float, default=20.0, help="episode length (s)")
    parser.add_argument("--plot", type=Path, default=None,
                        help="velocity plot PNG (default: next to --output)")
    args = parser.parse_args(argv)
    try:
        if args.output.suffix != ".json":
            raise ConfigError(f"--output {args.output} must be a .json file")
        profile = PROFILES[args.profile]
        cfg = dataclasses.replace(profile, seed=args.seed, episode_s=args.episode_s,
                                  episodes=profile.episodes if args.episodes is None
                                  else args.episodes,
                                  limit_command_rate=args.limit_command_rate)
        cfg.validate()
        policy = LocomotionPolicy.load(args.policy)
        metrics = evaluate_locomotion(policy, cfg)
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    plot = args.plot or args.output.with_suffix(".png")
    trace = metrics.pop("trace")
    metrics.update({"policy": str(args.policy), "seed": args.seed, "plot": str(plot),
                    "profile": args.profile, "limit_command_rate": args.limit_command_rate})
    atomic_write_json(args.output, metrics)
    plot_trace(trace, str(plot))
    print({k: v for k, v in metrics.items() if k not in ("policy", "plot")})
    return 0


if __name__ == "__main__":
    sys.exit(main())
