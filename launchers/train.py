"""Train one navigation policy: one method, one seed (Hi-QARL or a baseline).

    python launchers/train.py --method {hiqarl,rarl,static,random} --seed N --config {quick,paper}
        [key=value ...] [--experiment NAME] [--runs-dir results/runs]

Writes results/runs/<experiment>/<method>/seed-<n>/ (config.json, run_info.json with the git
commit and package versions, log.csv, checkpoint.pkl, done.json); the experiment defaults to the
preset's name. Rerunning resumes an interrupted run and skips a finished one. Bad input (an
unknown method or key, a negative seed, a run folder of another config) is refused before
anything is written.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hiqarl.adversarial_training import METHODS, PRESETS, AdversarialTrainer, check_method, preset
from hiqarl.checkpoint import CheckpointError
from hiqarl.config import ConfigError, override, parse_overrides

ROOT = Path(__file__).resolve().parent.parent


def run_dir(runs_dir: Path, experiment: str, method: str, seed: int) -> Path:
    return runs_dir / experiment / method / f"seed-{seed}"


def parse_seed(text: str) -> int:
    try:
        seed = int(text)
    except ValueError:
        raise ConfigError(f"seed {text!r} is not a non-negative integer") from None
    if seed < 0 or str(seed) != text.strip():
        raise ConfigError(f"seed {text!r} is not a non-negative integer")
    return seed


def make_trainer(method: str, seed: int, config: str, overrides: list[str],
                 experiment: str | None, runs_dir: Path) -> AdversarialTrainer:
    check_method(method)
    cfg = override(preset(config), {**parse_overrides(overrides), "method": method, "seed": seed})
    return AdversarialTrainer(cfg, run_dir(runs_dir, experiment or config, method, seed))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", required=True, help=f"one of {list(METHODS)}")
    parser.add_argument("--seed", default="0")
    parser.add_argument("--config", default="quick", help=f"preset: {sorted(PRESETS)}")
    parser.add_argument("--experiment", default=None, help="run-folder group (default: preset)")
    parser.add_argument("--runs-dir", type=Path, default=ROOT / "results" / "runs")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value")
    args = parser.parse_args(argv)
    try:
        trainer = make_trainer(args.method, parse_seed(args.seed), args.config, args.overrides,
                               args.experiment, args.runs_dir)
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if trainer.finished:
        print(f"{trainer.run.path} is finished; nothing to do")
    command = ["python", "launchers/train.py"] + (argv if argv is not None else sys.argv[1:])
    summary = trainer.train(quiet=args.quiet, command=command)
    print(f"{trainer.run.path}: {summary}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
