"""Ship an experiment's protagonist of the median seed: the one the quickstart plays.

    hiqarl ship-protagonist [--experiment paper] [--method hiqarl] [--protocol benchmark] \
        [--output results/pretrained/hiqarl_protagonist]

Reads every finished run's stored outcomes of ``--protocol`` (``hiqarl evaluate`` writes
them), picks the run of the median success rate (:func:`hiqarl.shipped_protagonist.median_run`:
the lower middle run for an even count, ties to the lower seed) and copies its protagonist,
config and run record into ``--output`` with ``SHIPPED.json`` (where it came from, every
seed's success rate) and ``COMMAND``. Nothing is trained or played.
"""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

from foundation.errors import ConfigError
from hiqarl.benchmark import PROTOCOLS
from hiqarl.command_arguments import experiment_parser, reports_refusals
from hiqarl.methods import METHODS
from hiqarl.shipped_protagonist import SHIPPED_PROTAGONIST, median_run, ship_run
from hiqarl.stored_runs import seed_of


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = experiment_parser(__doc__, methods=False)
    parser.set_defaults(experiment="paper")
    parser.add_argument("--method", default="hiqarl", help=f"one of {list(METHODS)}")
    parser.add_argument("--protocol", default="benchmark",
                        help=f"whose stored outcomes rank the runs: one of {list(PROTOCOLS)}")
    parser.add_argument("--output", type=Path, default=SHIPPED_PROTAGONIST)
    args = parser.parse_args(argv)
    if args.method not in METHODS:
        raise ConfigError(f"--method {args.method!r} is not a method; allowed: {list(METHODS)}")
    if args.protocol not in PROTOCOLS:
        raise ConfigError(f"unknown protocol {args.protocol!r}; allowed: {list(PROTOCOLS)}")
    file = PROTOCOLS[args.protocol].file
    run, rates = median_run(args.runs_dir / args.experiment, args.method, file)
    argv = sys.argv[1:] if argv is None else argv
    ship_run(run, args.output, rates, file,
             shlex.join(["python", "launchers/ship_protagonist.py", *argv]))
    print(f"{args.output}: {run} (success {rates[seed_of(run)]:.2f} in {file}; the median "
          f"of {len(rates)} seeds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
