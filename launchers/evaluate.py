"""Evaluate every trained protagonist of an experiment on the benchmark (paper section 5).

    python launchers/evaluate.py --experiment quick [--episodes 50] [--methods ...] [--force]
        [--jobs 2]
        [--adversary results/pretrained/benchmark_adversary]

For each finished run folder results/runs/<experiment>/<method>/seed-<n>/, loads the protagonist
from its checkpoint, plays the benchmark episodes against the benchmark adversary (fixed
evaluation seed: the same episodes for every run) and writes each episode's outcome to
``benchmark.json`` in the run folder (atomically). Runs already evaluated with the same settings
are skipped unless --force. ``--jobs N`` evaluates N runs at a time in separate processes (each
uses one core: the networks see one sample per call).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from hiqarl.adversarial_training import METHODS
from hiqarl.benchmark import BenchmarkConfig, evaluate_protagonist, success_rate
from hiqarl.checkpoint import CheckpointError, load_saved_agent
from hiqarl.config import ConfigError, to_dict
from hiqarl.run_folder import atomic_write_json

ROOT = Path(__file__).resolve().parent.parent


def load_adversary(folder: Path):
    if not (folder / "agent.msh").is_file():
        raise CheckpointError(f"benchmark adversary {folder / 'agent.msh'} does not exist: "
                              "train it with launchers/train_benchmark_adversary.py")
    return load_saved_agent(folder, "adversary")


def evaluate_run(run: Path, method: str, cfg: BenchmarkConfig, adversary_path: Path,
                 settings: dict) -> str:
    """Play the benchmark with the run's protagonist; write its ``benchmark.json`` atomically."""
    protagonist = load_saved_agent(run, "protagonist")
    episodes = evaluate_protagonist(protagonist, load_adversary(adversary_path), cfg)
    rate = success_rate(episodes)
    atomic_write_json(run / "benchmark.json", {"settings": settings, "method": method,
                                               "run": run.name, "success_rate": rate,
                                               "episodes": episodes})
    return f"{run}: success rate {rate:.3f} over {len(episodes)} episodes"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--experiment", default="quick")
    parser.add_argument("--runs-dir", type=Path, default=ROOT / "results" / "runs")
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--episodes", type=int, default=BenchmarkConfig().episodes)
    parser.add_argument("--adversary", type=Path,
                        default=ROOT / "results" / "pretrained" / "benchmark_adversary")
    parser.add_argument("--force", action="store_true")
    parser.add_argument("--jobs", type=int, default=1, help="runs evaluated in parallel processes")
    args = parser.parse_args(argv)
    try:
        unknown = sorted(set(args.methods) - set(METHODS))
        if unknown:
            raise ConfigError(f"unknown method(s) {unknown}; allowed: {list(METHODS)}")
        if args.jobs < 1:
            raise ConfigError(f"--jobs {args.jobs} must be >= 1")
        cfg = BenchmarkConfig(episodes=args.episodes)
        cfg.validate()
        adversary_path = args.adversary
        load_adversary(adversary_path)  # fail before any work
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    shown = adversary_path.resolve()  # relative to the repository when inside it: portable
    shown = shown.relative_to(ROOT) if shown.is_relative_to(ROOT) else shown
    settings = {**to_dict(cfg), "adversary": str(shown),
                "adversary_sha256": hashlib.sha256((adversary_path / "agent.msh").read_bytes()
                                                   ).hexdigest()}  # a retrained one re-evaluates
    group = args.runs_dir / args.experiment
    todo = []
    for method in args.methods:
        for run in sorted((group / method).glob("seed-*")):
            out = run / "benchmark.json"
            if not (run / "done.json").exists():
                print(f"{run}: not finished, skipped")
            elif out.exists() and not args.force and \
                    json.loads(out.read_text()).get("settings") == settings:
                print(f"{run}: already evaluated")
            else:
                todo.append((run, method))
    if args.jobs > 1 and len(todo) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            jobs = [pool.submit(evaluate_run, run, method, cfg, adversary_path, settings)
                    for run, method in todo]
            for job in jobs:
                print(job.result())
    else:
        for run, method in todo:
            print(evaluate_run(run, method, cfg, adversary_path, settings))
    return 0


if __name__ == "__main__":
    sys.exit(main())
