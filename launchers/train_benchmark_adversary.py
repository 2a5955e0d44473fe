"""Train the benchmark adversary: a highly rational obstacle, trained against a reference walker
(the shipped one) or a pool of protagonists that belong to no reported run.

    python launchers/train_benchmark_adversary.py --episodes 150 --seed 0 \
        --output results/pretrained/benchmark_adversary
    python launchers/train_benchmark_adversary.py --episodes 600 --pool straight swerve \
        results/runs/pool/hiqarl/seed-100 results/runs/pool/rarl/seed-100 \
        --output results/pretrained/benchmark_adversary_v2
    python launchers/train_benchmark_adversary.py --obstacle-speed 0.4 \
        --output results/pretrained/benchmark_adversary-speed-0.4

How it is trained: :mod:`hiqarl.benchmark_adversary`. Writes ``agent.msh``, ``config.json``,
``train_log.csv`` and ``COMMAND`` into the output folder.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

import numpy as np

from agents.locomotion_policy import LocomotionPolicy
from foundation.atomic_io import atomic_write_text
from foundation.paths import PRETRAINED_DIR
from hiqarl.benchmark import BENCHMARK_ADVERSARY
from hiqarl.benchmark_adversary import (
    BenchmarkAdversaryConfig,
    train_benchmark_adversary,
)
from hiqarl.command_arguments import reports_refusals


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=BenchmarkAdversaryConfig.episodes)
    parser.add_argument("--seed", type=int, default=BenchmarkAdversaryConfig.seed)
    parser.add_argument("--episode-s", type=float, default=BenchmarkAdversaryConfig.episode_s)
    parser.add_argument("--obstacle-speed", type=float,
                        default=BenchmarkAdversaryConfig.obstacle_speed,
                        help="the box's lateral speed in m/s (env.obstacle_speed); it plays "
                             "only runs trained at the same speed")
    parser.add_argument("--locomotion", default=str(PRETRAINED_DIR / "locomotion"))
    parser.add_argument("--output", type=Path, default=BENCHMARK_ADVERSARY)
    parser.add_argument("--pool", nargs="+", default=list(BenchmarkAdversaryConfig.pool),
                        help="protagonists trained against in turn: straight, swerve and run "
                             "folders of seeds no reported table holds")
    args = parser.parse_args(argv)
    cfg = BenchmarkAdversaryConfig(episodes=args.episodes, seed=args.seed,
                                   episode_s=args.episode_s, pool=tuple(args.pool),
                                   obstacle_speed=args.obstacle_speed)
    cfg.validate()
    locomotion = LocomotionPolicy.load(args.locomotion)
    rows = train_benchmark_adversary(cfg, locomotion, args.output)
    command = ["python", "launchers/train_benchmark_adversary.py"] + (
        argv if argv is not None else sys.argv[1:])
    atomic_write_text(args.output / "COMMAND", " ".join(shlex.quote(c) for c in command) + "\n")
    last = rows[-20:]
    print(f"wrote {args.output}; last {len(last)} episodes: reference protagonist success "
          f"{np.mean([r['protagonist_success'] for r in last]):.2f}, collisions "
          f"{np.mean([r['collided'] for r in last]):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
