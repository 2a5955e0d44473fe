"""Evaluate every trained protagonist of an experiment on the benchmark (paper section 5).

    python launchers/evaluate.py --experiment quick [--protocol benchmark|benchmark-pool|...]
        [--episodes N] [--methods ...] [--force] [--jobs 2]
        [--adversary DIR] [--no-calibration | --only-calibration]

For each finished run folder results/<experiment>/<method>/seed-<n>/, loads the protagonist
from its checkpoint, plays the benchmark episodes against the benchmark adversary (fixed
evaluation seed: the same episodes for every run) and writes each episode's outcome to
``benchmark.json`` in the run folder (atomically). Runs already evaluated with the same settings
are skipped unless --force. The protocols (``--protocol``, :data:`hiqarl.benchmark.PROTOCOLS`):

- ``benchmark``: the paper's, against the first benchmark adversary, into ``benchmark.json``;
- ``benchmark-pool``: the same episodes against the second benchmark adversary (trained against a
  pool of protagonists of no reported run), into ``benchmark_pool.json``;
- ``validation``: other episodes of the same room (another seed, 50 by default), into
  ``validation.json``: the episodes on which settings are chosen, so that the benchmark is played
  once, with the chosen ones (docs/evaluation.md); ``validation-pool`` plays them against the
  pool adversary, into ``validation_pool.json``;
- ``validation-still``: the validation's episodes with the box never moving (no adversary),
  into ``validation_still.json``;
- ``validation-read-initial``: the validation's episodes with a Hi-QARL protagonist reading
  the curriculum's initial mean temperature (1) instead of the adversary's (1e-3), into
  ``validation_read_initial.json`` (an ablation of what the protagonist reads; other methods
  read no temperature: ``--methods hiqarl``);
- ``benchmark-greedy``, ``validation-greedy``: the same episodes against the greedy blocker
  (:mod:`agents.greedy_blocker`: full speed towards the robot's y, Table 5's reward maximised
  one decision ahead; no training, any obstacle speed), into ``benchmark_greedy.json`` and
  ``validation_greedy.json``;
- ``benchmark-two-moving``, ``validation-two-moving`` (beyond the paper, docs/many_obstacles.md):
  the benchmark room with two moving boxes, both moved by the first benchmark adversary's
  policy, and two static boxes, episodes of their own seeds, into ``benchmark_two_moving.json``
  and ``validation_two_moving.json``.

``--adversary`` replaces a protocol's adversary. The calibration protagonists (the scripted
straight walker and swerver, over the shipped gait) are played on the same episodes into
results/<experiment>/calibration/<name>/, rows of every table, unless --no-calibration.
``--jobs N`` evaluates N runs at a time in separate processes (each uses one core: the networks
see one sample per call).
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from foundation.errors import ConfigError
from foundation.paths import PRETRAINED_DIR
from hiqarl.benchmark import (
    PROTOCOLS,
    evaluate_calibration,
    evaluate_experiment,
    load_adversary,
)
from hiqarl.command_arguments import (
    add_jobs,
    check_jobs,
    check_methods,
    experiment_parser,
    reports_refusals,
)


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = experiment_parser(__doc__)
    parser.add_argument("--protocol", default="benchmark",
                        help=f"one of {list(PROTOCOLS)}: which episodes, and which file")
    parser.add_argument("--episodes", type=int, default=None,
                        help="episodes per protagonist (default: the protocol's, "
                        f"{ {k: p.cfg.episodes for k, p in PROTOCOLS.items()} })")
    parser.add_argument("--adversary", type=Path, default=None,
                        help="the adversary's folder (default: the protocol's, "
                        f"{ {k: str(p.adversary.name) for k, p in PROTOCOLS.items()} })")
    parser.add_argument("--force", action="store_true")
    parser.add_argument("--no-calibration", action="store_true",
                        help="skip the scripted calibration protagonists")
    parser.add_argument("--only-calibration", action="store_true",
                        help="evaluate the scripted calibration protagonists alone")
    parser.add_argument("--locomotion", type=Path, default=PRETRAINED_DIR / "locomotion",
                        help="the gait of the calibration protagonists")
    parser.add_argument("--obstacle-speed", type=float, default=None,
                        help="the box's speed (m/s) the calibration protagonists meet where "
                        "the experiment holds no finished run (default: the adversary's; "
                        "against a scripted box, the task's)")
    add_jobs(parser, text="runs evaluated in parallel processes")
    args = parser.parse_args(argv)
    check_methods(args.methods)
    check_jobs(args.jobs)
    if args.no_calibration and args.only_calibration:
        raise ConfigError("--no-calibration and --only-calibration exclude each other")
    if args.protocol not in PROTOCOLS:
        raise ConfigError(f"unknown protocol {args.protocol!r}; allowed: {list(PROTOCOLS)}")
    protocol = PROTOCOLS[args.protocol]
    file, cfg = protocol.file, protocol.cfg
    adversary = args.adversary or protocol.adversary
    if args.episodes is not None:
        cfg = dataclasses.replace(cfg, episodes=args.episodes)
    cfg.validate()
    game = None
    if args.obstacle_speed is not None:
        if not args.obstacle_speed > 0:
            raise ConfigError(f"--obstacle-speed {args.obstacle_speed} must be > 0 (m/s)")
        if not args.only_calibration:
            raise ConfigError("--obstacle-speed sets the calibration walkers' game: use it with "
                              "--only-calibration (runs play their training's speed)")
        game = {"obstacle_speed": args.obstacle_speed}
    if cfg.trained_adversary:
        load_adversary(adversary)  # fail before any work
    group = args.runs_dir / args.experiment
    if not args.only_calibration:
        for line in evaluate_experiment(group, args.methods, cfg, adversary, args.force,
                                        args.jobs, file):
            print(line)
    if not args.no_calibration:
        for line in evaluate_calibration(group, cfg, adversary, args.locomotion,
                                         args.force, file, game):
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
