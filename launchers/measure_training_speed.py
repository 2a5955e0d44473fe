"""Speed measurement (not a test): control steps/s of an adversarial training iteration, stock
against fast.

    hiqarl measure-training-speed [--config quick] [--steps 1500]
        [--rounds 3] [--variants stock lean-inference fastsac fastsac+compile]

Both agents learning as in training, every variant of :mod:`hiqarl.training_speed` side by
side in one run on one core, against MuJoCo alone stepping the same model; prints steps/s and
the ratios (target: the training default, fastsac+compile, at 4x stock or more).
"""
from __future__ import annotations

import sys

from hiqarl.adversarial_training import preset
from hiqarl.command_arguments import CommandParser, reports_refusals
from hiqarl.training_speed import VARIANTS, measure, ratio_table


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--config", default="quick", help="preset whose setup is timed")
    parser.add_argument("--steps", type=int, default=1500, help="control steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    args = parser.parse_args(argv)
    if args.steps < 2 or args.rounds < 1:
        parser.error(f"--steps {args.steps} must be >= 2 and --rounds {args.rounds} >= 1")
    if "stock" not in args.variants:
        parser.error("--variants must include stock (the baseline of the ratios)")
    cfg = preset(args.config)
    rates = measure(cfg, tuple(args.variants), args.steps, args.rounds)
    print(f"control steps/s, {args.config} preset, one environment, one torch thread, "
          f"{args.rounds} rounds of {args.steps} steps (medians)")
    for line in ratio_table(rates):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
