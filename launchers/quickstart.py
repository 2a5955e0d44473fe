"""The README's main job: one `quick` Hi-QARL run, evaluated on the benchmark, drawn from above.

    python launchers/quickstart.py [--seed 0] [--episodes 10] [--output results/quickstart] \
        [key=value ...]   # overrides of the quick preset, as train.py takes them

1. trains Hi-QARL with the ``quick`` preset for one seed (about 6 minutes on one core) into
   ``<output>/runs/quick/hiqarl/seed-<n>/`` (resumes an interrupted run, skips a finished one);
2. evaluates its protagonist on the benchmark maze against the shipped benchmark adversary
   (``results/pretrained/benchmark_adversary``), ``--episodes`` episodes with the fixed
   evaluation seed, into ``benchmark.json`` in the run folder;
3. draws the first benchmark episode from above into ``<output>/benchmark_episode.png``.

A rerun redoes none of the finished steps.

Each step is the corresponding launcher (``train.py``, ``evaluate.py``, ``play_navigation.py``)
called with these arguments, so the quickstart is also an example of the reproduction commands.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from launchers import evaluate, play_navigation, train

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "quickstart")
    parser.add_argument("overrides", nargs="*", help="quick-preset overrides key=value")
    args = parser.parse_args(argv)
    if args.seed < 0 or args.episodes < 1:
        print(f"error: --seed {args.seed} must be >= 0 and --episodes {args.episodes} >= 1",
              file=sys.stderr)
        return 2
    runs = args.output / "runs"
    picture = args.output / "benchmark_episode.png"
    steps = [
        (train.main, ["--method", "hiqarl", "--seed", str(args.seed), "--config", "quick",
                      "--runs-dir", str(runs), "--quiet", *args.overrides]),
        (evaluate.main, ["--experiment", "quick", "--runs-dir", str(runs), "--methods", "hiqarl",
                         "--episodes", str(args.episodes)]),
        (play_navigation.main, [
            "--benchmark", "--navigation", str(train.run_dir(runs, "quick", "hiqarl", args.seed)),
            "--adversary", str(ROOT / "results" / "pretrained" / "benchmark_adversary"),
            "--output", str(picture)]),
    ]
    for step, step_args in steps:
        if step is play_navigation.main and picture.exists():
            print(f"{picture} exists; nothing to do")
            continue
        code = step(step_args)
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
