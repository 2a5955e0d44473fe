"""Cross-play: each method's protagonists against other seeds' final training adversaries.

    python launchers/cross_play.py --experiment quick [--episodes 50] [--jobs 2] [--force]

Plays every (protagonist, adversary) pair of the experiment's finished runs in the training room
of the runs' own config, strict success (:mod:`hiqarl.cross_play`), and writes
results/<experiment>/cross_play.json; ``hiqarl table`` prints it as a method x method table.
"""
from __future__ import annotations

import dataclasses
import json
import sys

from environments.navigation_config import NavigationEnvConfig
from foundation.config import from_dict
from foundation.errors import StoredRunsError
from hiqarl.command_arguments import (
    add_jobs,
    check_jobs,
    experiment_parser,
    reports_refusals,
)
from hiqarl.cross_play import CrossPlayConfig, cross_play
from hiqarl.stored_runs import run_folders


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = experiment_parser(__doc__, methods=False)
    parser.add_argument("--episodes", type=int, default=CrossPlayConfig.episodes)
    parser.add_argument("--force", action="store_true")
    add_jobs(parser)
    args = parser.parse_args(argv)
    check_jobs(args.jobs)
    group = args.runs_dir / args.experiment
    runs = run_folders(group)
    if not runs:
        raise StoredRunsError(f"{group} holds no finished runs")
    first = next(r for method_runs in runs.values() for r in method_runs)
    trained = from_dict(NavigationEnvConfig, json.loads((first / "config.json").read_text())["env"])
    env = dataclasses.replace(trained, terminate_on_collision=True, terminate_on_reach=True)
    cfg = CrossPlayConfig(episodes=args.episodes, env=env)
    cfg.validate()
    for line in cross_play(group, runs, cfg, args.force, args.jobs):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
