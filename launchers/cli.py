"""The ``hiqarl`` command: one entry point with a subcommand for each job.

    hiqarl quickstart
    hiqarl train --method hiqarl --seed 0 --config quick [key=value ...]
    hiqarl sweep --methods hiqarl rarl static random --seeds 0 1 2 --config quick
    hiqarl evaluate --experiment quick
    hiqarl table --experiment quick
    hiqarl plots --experiment quick
    hiqarl <command> --help        (the command's own options)

Each subcommand runs the ``main`` of its launcher (``launchers/<name>.py``, which also runs as a
script). Only the chosen subcommand's module is imported.
"""
from __future__ import annotations

import importlib
import sys
from typing import Callable

from foundation.errors import HiqarlError

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "quickstart": ("launchers.quickstart", "train, evaluate and draw one quick Hi-QARL run"),
    "train": ("launchers.train", "one adversarial training run (a method and a seed)"),
    "sweep": ("launchers.sweep", "methods x seeds, in local processes or as a SLURM array "
              "(--status: each task's state)"),
    "evaluate": ("launchers.evaluate", "the benchmark of an experiment's finished runs"),
    "best-response": ("launchers.best_response", "each protagonist against an adversary "
                      "trained against it"),
    "cross-play": ("launchers.cross_play", "each method's protagonists against the other "
                   "methods' adversaries"),
    "table": ("launchers.make_table", "every protocol's robustness table from stored results"),
    "plots": ("launchers.make_plots", "the training plots from stored logs"),
    "ablation-table": ("launchers.make_ablation_table", "experiments that differ by one "
                       "setting, side by side on one protocol"),
    "adversary-curves": ("launchers.plot_adversary_curves", "the learning curves of the "
                         "benchmark adversaries and best responders"),
    "speed-study": ("launchers.speed_study", "the scripted walkers at each obstacle speed, "
                    "and the speed study's rule"),
    "compare": ("launchers.compare_learners", "two experiments' learning, seed by seed"),
    "ship-protagonist": ("launchers.ship_protagonist", "ship the protagonist of an "
                         "experiment's median seed (the one the quickstart plays)"),
    "play": ("launchers.play_navigation", "play (and film) navigation episodes"),
    "train-locomotion": ("launchers.train_locomotion", "train the PPO locomotion policy"),
    "evaluate-locomotion": ("launchers.evaluate_locomotion", "velocity tracking and falls"),
    "train-benchmark-adversary": ("launchers.train_benchmark_adversary",
                                  "the benchmark's rational adversary"),
    "measure-training-speed": ("launchers.measure_training_speed",
                               "speed: control steps/s of training, stock against fast"),
    "measure-sac-speed": ("launchers.measure_sac_speed",
                          "speed: SAC updates/s, FastSAC against stock"),
    "measure-locomotion-speed": ("launchers.measure_locomotion_speed",
                                 "speed: locomotion collection against physics alone"),
    "measure-navigation-speed": ("launchers.measure_navigation_speed",
                                 "speed: the navigation layer against locomotion alone"),
}
"""Subcommand -> (module, one-line description)."""


def usage() -> str:
    width = max(map(len, SUBCOMMANDS))
    lines = ["usage: hiqarl <command> [options]   (hiqarl <command> --help: its options)", "",
             "commands:"]
    lines += [f"  {name:{width}s}  {text}" for name, (_, text) in SUBCOMMANDS.items()]
    return "\n".join(lines)


def command_main(name: str) -> Callable[[list[str]], int | None]:
    """The ``main(argv)`` of subcommand ``name``."""
    return importlib.import_module(SUBCOMMANDS[name][0]).main


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"error: unknown command {name!r}; allowed: {', '.join(SUBCOMMANDS)}",
              file=sys.stderr)
        return 2
    program = sys.argv[0]
    sys.argv[0] = f"hiqarl {name}"  # argparse names the program after it in usage and errors
    try:
        return int(command_main(name)(rest) or 0)
    except HiqarlError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    finally:
        sys.argv[0] = program


if __name__ == "__main__":
    sys.exit(main())
