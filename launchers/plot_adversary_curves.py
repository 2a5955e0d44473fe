"""Learning curves of the benchmark adversaries and the best responders.

    hiqarl adversary-curves results/pretrained/benchmark_adversary \
        results/pretrained/benchmark_adversary_pool [results/E/<method>/seed-<n> ...] \
        [--window 20] [--output-dir results/pretrained] [--name adversary_curves]

:mod:`hiqarl.adversary_curves` says what each panel shows. Writes ``<name>.png`` and ``.pdf``
into ``--output-dir`` (default: the shipped adversaries' folder).
"""
from __future__ import annotations

import sys
from pathlib import Path

from foundation.errors import ConfigError
from foundation.paths import PRETRAINED_DIR
from hiqarl.adversary_curves import curves_figure
from hiqarl.command_arguments import CommandParser, reports_refusals


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("sources", nargs="+", type=Path,
                        help="training folders whose log.csv to draw, one or more")
    parser.add_argument("--window", type=int, default=20)
    parser.add_argument("--output-dir", type=Path, default=PRETRAINED_DIR)
    parser.add_argument("--name", default="adversary_curves")
    args = parser.parse_args(argv)
    if args.window < 1:
        raise ConfigError(f"--window {args.window} must be >= 1")
    for path in curves_figure(args.sources, args.window, args.output_dir, args.name):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
