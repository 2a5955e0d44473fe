"""Train the benchmark adversary: a highly rational obstacle, trained against a reference walker
(the shipped one) or a pool of protagonists that belong to no reported run.

    hiqarl train-benchmark-adversary --episodes 150 --seed 0
    hiqarl train-benchmark-adversary --episodes 600 --pool straight swerve \
        results/pool/hiqarl/seed-100 results/pool/rarl/seed-100 --output adversary-pool
    hiqarl train-benchmark-adversary --obstacle-speed 0.4 --output adversary-speed-0.4
    hiqarl train-benchmark-adversary --n-moving 2 --output adversary-two-moving

How it is trained: :mod:`hiqarl.benchmark_adversary`. Writes ``agent.msh``, ``config.json``,
``train_log.csv`` and ``COMMAND`` into the output folder: by default ``benchmark_adversary`` in
the runs folder (the clone's ``results/``, or ``./runs`` without a clone). A folder that already
holds an adversary is refused, the shipped ones included (stored evaluations name them by their
hash): to retrain a shipped adversary as its ``COMMAND`` says, remove its ``agent.msh`` first.

``--n-moving N`` (beyond the paper, docs/many_obstacles.md) trains it with N moving boxes in the
two-moving-box protocols' room (lanes drawn per episode), one policy shared by the boxes; the
default, 1, is the paper's room and the shipped adversaries' training.
"""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

import numpy as np

from agents.locomotion_policy import LocomotionPolicy
from foundation.atomic_io import atomic_write_text
from foundation.errors import ConfigError
from foundation.paths import PRETRAINED_DIR, RUNS_DIR
from hiqarl.benchmark_adversary import (
    BenchmarkAdversaryConfig,
    train_benchmark_adversary,
)
from hiqarl.command_arguments import CommandParser, reports_refusals


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--episodes", type=int, default=BenchmarkAdversaryConfig.episodes)
    parser.add_argument("--seed", type=int, default=BenchmarkAdversaryConfig.seed)
    parser.add_argument("--episode-s", type=float, default=BenchmarkAdversaryConfig.episode_s)
    parser.add_argument("--obstacle-speed", type=float,
                        default=BenchmarkAdversaryConfig.obstacle_speed,
                        help="the box's lateral speed in m/s (env.obstacle_speed); it plays "
                             "only runs trained at the same speed")
    parser.add_argument("--n-moving", type=int, default=BenchmarkAdversaryConfig.n_moving,
                        help="moving boxes, moved by one shared policy: 1 (the paper's room) "
                             "or 2..5 (lanes drawn per episode)")
    parser.add_argument("--locomotion", default=str(PRETRAINED_DIR / "locomotion"))
    parser.add_argument("--output", type=Path, default=RUNS_DIR / "benchmark_adversary")
    parser.add_argument("--pool", nargs="+", default=list(BenchmarkAdversaryConfig.pool),
                        help="protagonists trained against in turn: straight, swerve and run "
                             "folders of seeds no reported table holds")
    args = parser.parse_args(argv)
    cfg = BenchmarkAdversaryConfig(episodes=args.episodes, seed=args.seed,
                                   episode_s=args.episode_s, pool=tuple(args.pool),
                                   obstacle_speed=args.obstacle_speed, n_moving=args.n_moving)
    cfg.validate()
    if (args.output / "agent.msh").exists():
        raise ConfigError(f"--output {args.output} already holds a trained adversary (agent.msh); "
                          "name another folder, or remove its agent.msh to train it again")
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
