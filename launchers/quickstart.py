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
3. draws the first benchmark episode from above into ``<output>/benchmark_episode.png``;
4. plays the shipped Hi-QARL protagonist (``--shipped``, default
   ``results/pretrained/hiqarl_protagonist``: the median seed of the paper experiment,
   :mod:`hiqarl.shipped_protagonist`) on the same ``--episodes`` benchmark episodes into
   ``<output>/shipped_protagonist/benchmark.json``, prints its success with the episode count,
   and draws its first episode from above (``shipped_episode.png``) and as an animated GIF
   (``shipped_episode.gif``, where MuJoCo finds an offscreen GL backend).

A rerun redoes none of the finished steps. The steps are those of ``train.py``, ``evaluate.py``
and ``play_navigation.py --benchmark``.
"""
from __future__ import annotations

import sys
from pathlib import Path

from agents.locomotion_policy import LocomotionPolicy
from foundation.errors import ConfigError
from foundation.paths import RUNS_DIR, shipped_folder, shown_path
from hiqarl.adversarial_training import trainer_for
from hiqarl.benchmark import (
    BENCHMARK_ADVERSARY,
    BenchmarkConfig,
    evaluate_experiment,
    load_adversary,
)
from hiqarl.benchmark import as_played_by
from hiqarl.command_arguments import CommandParser, reports_refusals
from hiqarl.episode_playback import (PlayedEpisode, draw_episode, film_episode,
                                     offscreen_gl_available, play_episode)
from hiqarl.shipped_protagonist import SHIPPED_PROTAGONIST, evaluate_shipped, shipped_record


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--output", type=Path, default=RUNS_DIR / "quickstart")
    parser.add_argument("--shipped", type=Path, default=SHIPPED_PROTAGONIST,
                        help="the shipped protagonist's folder, played after the quick run")
    parser.add_argument("overrides", nargs="*", help="quick-preset overrides key=value")
    args = parser.parse_args(argv)
    runs = args.output / "runs"
    picture = args.output / "benchmark_episode.png"
    if args.seed < 0 or args.episodes < 1:
        raise ConfigError(f"--seed {args.seed} must be >= 0 and --episodes {args.episodes} >= 1")
    shipped = shipped_folder(args.shipped)
    # before any work; the default folder may not be shipped yet in a clone
    record = (None if args.shipped == SHIPPED_PROTAGONIST and not shipped.exists()
              else shipped_record(shipped))
    trainer = trainer_for("hiqarl", args.seed, "quick", args.overrides, None, runs)
    bench = BenchmarkConfig(episodes=args.episodes)
    load_adversary(BENCHMARK_ADVERSARY)
    if trainer.finished:
        print(f"{trainer.run.path} is finished; nothing to do")
    trainer.train(quiet=True, command=["python", "launchers/quickstart.py"] + (
        argv if argv is not None else sys.argv[1:]))
    for line in evaluate_experiment(runs / "quick", ["hiqarl"], bench, BENCHMARK_ADVERSARY):
        print(line)
    gait = LocomotionPolicy.load(trainer.cfg.locomotion_path)
    if picture.exists():
        print(f"{picture} exists; nothing to do")
    else:
        episode = play_episode(bench.env, bench.seed, gait, str(trainer.run.path),
                               str(BENCHMARK_ADVERSARY), bench.temperature)
        draw_episode(episode, picture, title=f"benchmark, seed {bench.seed}, "
                                             f"nav={trainer.run.path.name}, adversary=benchmark")
        print(f"wrote {picture}: {outcome(episode)}")
    if record is None:
        print(f"no shipped protagonist in {shown_path(shipped)}: hiqarl ship-protagonist "
              "makes it from an evaluated experiment")
        return 0
    # the method shown working: the shipped protagonist on the same episodes
    stored = evaluate_shipped(shipped, bench, BENCHMARK_ADVERSARY,
                              args.output / "shipped_protagonist")
    episodes = stored["episodes"]
    print(f"the shipped Hi-QARL protagonist ({record['made_from']}, the median of "
          f"{len(record['success_rates'])} seeds): success rate {stored['success_rate']:.2f} "
          f"over {len(episodes)} benchmark episodes")
    shown, film = args.output / "shipped_episode.png", args.output / "shipped_episode.gif"
    gl = offscreen_gl_available()
    if shown.exists() and (film.exists() or gl is None):
        print(f"{shown} {'and its GIF exist' if gl else 'exists'}; nothing to do")
        return 0
    episode = play_episode(as_played_by(bench.env, shipped), bench.seed, gait, str(shipped),
                           str(BENCHMARK_ADVERSARY), bench.temperature)
    draw_episode(episode, shown, title=f"benchmark, seed {bench.seed}, shipped Hi-QARL "
                                       f"protagonist, adversary=benchmark")
    print(f"wrote {shown}: {outcome(episode)}")
    backend = film_episode(episode, film)
    print(f"wrote {film} (MUJOCO_GL={backend})" if backend else
          f"no GIF: MuJoCo finds no offscreen GL backend (EGL or OSMesa) here")
    return 0


def outcome(episode: PlayedEpisode) -> str:
    record = episode.record
    return (f"{record.length} steps, success={record.success}, collided={record.collided}, "
            f"fell={record.fell}, reached={record.reached}")


if __name__ == "__main__":
    sys.exit(main())
