"""The README's main job: one `quick` Hi-QARL run, evaluated on the benchmark, drawn from above.

    hiqarl quickstart [--seed 0] [--episodes 10] [--output DIR] \
        [key=value ...]   # overrides of the quick preset, as train.py takes them

``--output`` defaults to ``quickstart`` in the runs folder (the clone's ``results/``, or
``./runs`` without a clone).

1. trains Hi-QARL with the ``quick`` preset for one seed into
   ``<output>/runs/quick/hiqarl/seed-<n>/`` (resumes an interrupted run, skips a finished one);
2. evaluates its protagonist on the benchmark maze against the shipped benchmark adversary
   (``results/pretrained/benchmark_adversary``), ``--episodes`` episodes with the fixed
   evaluation seed, into ``benchmark.json`` in the run folder;
3. draws the first benchmark episode from above into ``<output>/benchmark_episode.png``.

A rerun redoes none of the finished steps. The steps are those of ``train.py``, ``evaluate.py``
and ``play_navigation.py --benchmark``.
"""
from __future__ import annotations

import sys
from pathlib import Path

from agents.locomotion_policy import LocomotionPolicy
from foundation.errors import ConfigError
from foundation.paths import RUNS_DIR
from hiqarl.adversarial_training import trainer_for
from hiqarl.benchmark import (
    BENCHMARK_ADVERSARY,
    BenchmarkConfig,
    evaluate_experiment,
    load_adversary,
)
from hiqarl.command_arguments import CommandParser, reports_refusals
from hiqarl.episode_playback import draw_episode, play_episode


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--output", type=Path, default=RUNS_DIR / "quickstart")
    parser.add_argument("overrides", nargs="*", help="quick-preset overrides key=value")
    args = parser.parse_args(argv)
    runs = args.output / "runs"
    picture = args.output / "benchmark_episode.png"
    if args.seed < 0 or args.episodes < 1:
        raise ConfigError(f"--seed {args.seed} must be >= 0 and --episodes {args.episodes} >= 1")
    trainer = trainer_for("hiqarl", args.seed, "quick", args.overrides, None, runs)
    bench = BenchmarkConfig(episodes=args.episodes)
    load_adversary(BENCHMARK_ADVERSARY)
    if trainer.finished:
        print(f"{trainer.run.path} is finished; nothing to do")
    trainer.train(quiet=True, command=["python", "launchers/quickstart.py"] + (
        argv if argv is not None else sys.argv[1:]))
    for line in evaluate_experiment(runs / "quick", ["hiqarl"], bench, BENCHMARK_ADVERSARY):
        print(line)
    if picture.exists():
        print(f"{picture} exists; nothing to do")
        return 0
    cfg = trainer.cfg
    episode = play_episode(bench.env, bench.seed, LocomotionPolicy.load(cfg.locomotion_path),
                           str(trainer.run.path), str(BENCHMARK_ADVERSARY), bench.temperature)
    draw_episode(episode, picture, title=f"benchmark, seed {bench.seed}, "
                                         f"nav={trainer.run.path.name}, adversary=benchmark")
    record = episode.record
    print(f"wrote {picture}: {record.length} steps, success={record.success}, "
          f"collided={record.collided}, fell={record.fell}, reached={record.reached}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
