"""Train the Go1 low-level locomotion policy with PPO (paper section 4.1, Tables 1 and 3).

    python launchers/train_locomotion.py --config paper --seed 0 [key=value ...]
        [--run-dir DIR] [--export results/pretrained/locomotion]

Writes the run folder ``locomotion/ppo/seed-<n>/`` of the runs folder (the clone's ``results/``,
or ``./runs`` without a clone), or ``--run-dir``: config.json, run_info.json, log.csv,
checkpoint.pkl, policy/. Rerunning the same command resumes a killed run and skips a finished one.
Bad input (an unknown key, a seed that is not a non-negative integer, no Menagerie model, unstable
simulation options) is refused in one line before anything is written.
"""
from __future__ import annotations

import argparse
import shlex
import shutil
import sys
from pathlib import Path

from environments.locomotion import Go1Locomotion
from foundation.atomic_io import atomic_write_folder
from foundation.config import override, parse_overrides, parse_seed
from foundation.paths import RUNS_DIR
from hiqarl.command_arguments import CommandParser, reports_refusals, train_in_folder
from hiqarl.locomotion_training import (
    PRESETS,
    LocomotionTrainConfig,
    LocomotionTrainer,
    preset,
)


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(__doc__)
    parser.add_argument("--config", default="quick", help=f"preset: {sorted(PRESETS)}")
    parser.add_argument("--seed", default="0", help="a non-negative integer")
    parser.add_argument("--run-dir", type=Path, default=None)
    parser.add_argument("--export", type=Path, default=None,
                        help="copy the finished policy folder here (with the command)")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--extend", action="store_true",
                        help="continue a run (finished or not) to a larger total_env_steps")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value, e.g. ppo.actor_lr=3e-4")
    return parser


def resolve_config(args: argparse.Namespace) -> LocomotionTrainConfig:
    """The experiment config that parsed arguments ask for; bad values raise ConfigError."""
    return override(preset(args.config), {**parse_overrides(args.overrides),
                                          "seed": parse_seed(str(args.seed))})


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cfg = resolve_config(args)
    run_dir = args.run_dir or RUNS_DIR / "locomotion" / "ppo" / f"seed-{cfg.seed}"
    if args.extend or not (Path(run_dir) / "done.json").exists():
        # the Menagerie model and the simulation options, before the run folder is created
        Go1Locomotion(cfg.env, n_envs=1, seed=cfg.seed)
    trainer = LocomotionTrainer(cfg, run_dir, extend=args.extend)
    command = ["python", "launchers/train_locomotion.py"] + (argv if argv is not None else sys.argv[1:])
    if trainer.finished:
        print(f"{run_dir} is finished; nothing to do")
    summary = train_in_folder(trainer, run_dir, args.quiet, command)
    if summary is None:
        return 2
    print(f"done: {summary}")
    if args.export:
        def write(folder: Path) -> None:
            shutil.copytree(run_dir / "policy", folder, dirs_exist_ok=True)
            for name in ("config.json", "run_info.json"):
                shutil.copyfile(run_dir / name, folder / f"train_{name}")
            (folder / "COMMAND").write_text(" ".join(shlex.quote(c) for c in command) + "\n")
        try:  # into a sibling folder, renamed into place: never a half-copied export
            atomic_write_folder(args.export, write)
        except OSError as err:
            print(f"error: cannot export the policy to {args.export}: {err}", file=sys.stderr)
            return 2
        print(f"exported the policy to {args.export}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
