"""Best response (worst case): train an adversary against each frozen protagonist, then play it.

    python launchers/best_response.py --experiment quick [--methods ...] [--episodes 150]
        [--start scratch|benchmark] [--objective table5|zero_sum|collision]
        [--collision-bonus 10] [--protocol benchmark|benchmark-two-moving]
        [--benchmark-episodes 100] [--jobs 2] [--no-calibration] [--force]

For each finished run folder results/<experiment>/<method>/seed-<n>/ (and the calibration
protagonists), trains an adversary against its kept protagonist on the benchmark room
(:mod:`hiqarl.best_response`), plays it on the fixed benchmark episodes and writes
``best_response.json`` (``best_response_<objective>.json`` with ``--objective zero_sum`` or
``collision``: success rate, episodes, the best responder's learning curve and where it
plateaus). Outcomes stored with the same settings are kept unless --force.

``--protocol benchmark-two-moving`` (beyond the paper, docs/many_obstacles.md) trains and plays
the best response in that protocol's room and on its episodes: two moving boxes moved by one
shared best responder, each box learning from its own reward under the objective, and the
benchmark's two static boxes; each protagonist plays as its run observes (a run trained with one
box and the nearest box alone plays it zero-shot). Its outcomes go to
``best_response_two_moving.json`` (``best_response_<objective>_two_moving.json``).
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from foundation.paths import PRETRAINED_DIR
from hiqarl.benchmark import PROTOCOLS, load_adversary
from hiqarl.best_response import ROOMS, BestResponseConfig, evaluate_best_responses, result_file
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
    parser.add_argument("--episodes", type=int, default=BestResponseConfig.episodes,
                        help="training episodes of each best response")
    parser.add_argument("--start", default=BestResponseConfig.start,
                        help="scratch, or benchmark (from the fixed benchmark adversary)")
    parser.add_argument("--objective", default=BestResponseConfig.objective,
                        help="the best responder's reward: table5 (the paper's adversary "
                        "reward), zero_sum (minus the protagonist's reward) or collision "
                        "(table5 plus a bonus when the protagonist collides)")
    parser.add_argument("--collision-bonus", type=float, default=BestResponseConfig.collision_bonus,
                        help="the collision objective's bonus for a failure by collision")
    parser.add_argument("--protocol", default="benchmark",
                        help=f"the room, rules and episodes trained and played in: one of "
                        f"{', '.join(ROOMS)}")
    parser.add_argument("--benchmark-episodes", type=int, default=None,
                        help="episodes played (default: the protocol's, 100)")
    parser.add_argument("--adversary", type=Path, default=None,
                        help="the benchmark adversary's folder (--start benchmark starts from "
                        "it; default: the protocol's, results/pretrained/benchmark_adversary)")
    parser.add_argument("--locomotion", type=Path, default=PRETRAINED_DIR / "locomotion",
                        help="the gait of the calibration protagonists")
    parser.add_argument("--no-calibration", action="store_true")
    parser.add_argument("--force", action="store_true")
    add_jobs(parser)
    args = parser.parse_args(argv)
    check_methods(args.methods)
    check_jobs(args.jobs)
    cfg = BestResponseConfig(episodes=args.episodes, start=args.start, objective=args.objective,
                             collision_bonus=args.collision_bonus)
    cfg.validate()
    result_file(cfg.objective, args.protocol)  # an unknown protocol is refused here
    protocol = PROTOCOLS[args.protocol]
    benchmark = dataclasses.replace(protocol.cfg, episodes=(
        protocol.cfg.episodes if args.benchmark_episodes is None else args.benchmark_episodes))
    benchmark.validate()
    adversary = args.adversary or protocol.adversary
    load_adversary(adversary)  # fail before any work
    for line in evaluate_best_responses(args.runs_dir / args.experiment, args.methods, cfg,
                                        benchmark, adversary, args.locomotion,
                                        not args.no_calibration, args.force, args.jobs,
                                        args.protocol):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
