"""Evaluate every trained protagonist of an experiment on the benchmark (paper section 5).

    python launchers/evaluate.py --experiment quick [--episodes 50] [--methods ...] [--force]
        [--adversary results/pretrained/benchmark_adversary]

For each finished run folder results/runs/<experiment>/<method>/seed-<n>/, loads the protagonist
from its checkpoint, plays the benchmark episodes against the benchmark adversary (fixed
evaluation seed: the same episodes for every run) and writes each episode's outcome to
``benchmark.json`` in the run folder (atomically). Runs already evaluated with the same settings
are skipped unless --force.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hiqarl.adversarial_training import METHODS
from hiqarl.benchmark import BenchmarkConfig, evaluate_protagonist, success_rate
from hiqarl.checkpoint import CheckpointError, agent_from_bytes, load_checkpoint
from hiqarl.config import ConfigError, to_dict
from hiqarl.run_folder import atomic_write_json

ROOT = Path(__file__).resolve().parent.parent


def load_adversary(folder: Path):
    path = folder / "agent.msh"
    if not path.is_file():
        raise CheckpointError(f"benchmark adversary {path} does not exist: train it with "
                              "launchers/train_benchmark_adversary.py")
    return agent_from_bytes(path.read_bytes())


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
    args = parser.parse_args(argv)
    try:
        unknown = sorted(set(args.methods) - set(METHODS))
        if unknown:
            raise ConfigError(f"unknown method(s) {unknown}; allowed: {list(METHODS)}")
        cfg = BenchmarkConfig(episodes=args.episodes)
        cfg.validate()
        adversary_path = args.adversary
        load_adversary(adversary_path)  # fail before any work
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    settings = {**to_dict(cfg), "adversary": str(adversary_path)}
    group = args.runs_dir / args.experiment
    for method in args.methods:
        for run in sorted((group / method).glob("seed-*")):
            out = run / "benchmark.json"
            if not (run / "done.json").exists():
                print(f"{run}: not finished, skipped")
                continue
            if out.exists() and not args.force:
                import json
                if json.loads(out.read_text()).get("settings") == settings:
                    print(f"{run}: already evaluated")
                    continue
            agents, _ = load_checkpoint(run / "checkpoint.pkl", restore_rng=False)
            episodes = evaluate_protagonist(agents["protagonist"], load_adversary(adversary_path), cfg)
            atomic_write_json(out, {"settings": settings, "method": method, "run": run.name,
                                    "success_rate": success_rate(episodes), "episodes": episodes})
            print(f"{run}: success rate {success_rate(episodes):.3f} over {len(episodes)} episodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
