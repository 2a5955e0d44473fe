"""Train one navigation policy: one method, one seed (Hi-QARL or a baseline).

    python launchers/train.py --method {hiqarl,rarl,static,random} --seed N --config {quick,paper}
        [key=value ...] [--experiment NAME] [--runs-dir results]

Writes results/<experiment>/<method>/seed-<n>/ (config.json, run_info.json with the git
commit and package versions, log.csv, checkpoint.pkl, done.json); the experiment defaults to the
preset's name. Rerunning resumes an interrupted run and skips a finished one. Bad input (an
unknown method or key, a negative seed, a run folder of another config, no Menagerie model,
unstable simulation options, a missing or damaged locomotion policy) is refused before anything
is written.
"""
from __future__ import annotations

import sys
from pathlib import Path

from agents.locomotion_policy import LocomotionPolicy
from environments.navigation import Go1Navigation
from foundation.config import parse_seed
from foundation.paths import RUNS_DIR
from hiqarl.adversarial_training import PRESETS, trainer_for
from hiqarl.command_arguments import CommandParser, reports_refusals, train_in_folder
from hiqarl.methods import METHODS


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--method", required=True, help=f"one of {list(METHODS)}")
    parser.add_argument("--seed", default="0")
    parser.add_argument("--config", default="quick", help=f"preset: {sorted(PRESETS)}")
    parser.add_argument("--experiment", default=None, help="run-folder group (default: preset)")
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value")
    args = parser.parse_args(argv)
    trainer = trainer_for(args.method, parse_seed(args.seed), args.config, args.overrides,
                          args.experiment, args.runs_dir)
    if trainer.finished:
        print(f"{trainer.run.path} is finished; nothing to do")
    else:  # the Menagerie model, the simulation options and the gait, before the run folder
        cfg = trainer.cfg
        env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
        LocomotionPolicy.load(cfg.locomotion_path).check_compatible(env.cfg.sim, cfg.env.commands)
    command = ["python", "launchers/train.py"] + (argv if argv is not None else sys.argv[1:])
    summary = train_in_folder(trainer, trainer.run.path, args.quiet, command)
    if summary is None:
        return 2
    print(f"{trainer.run.path}: {summary}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
