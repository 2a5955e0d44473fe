"""An ablation table: experiments that differ by one setting, side by side on one protocol.

    hiqarl ablation-table --experiments nav200 nav200-lanes [--protocol validation]
        [--runs-dir DIR] [--output-dir DIR]

The first experiment is the reference arm (:mod:`hiqarl.ablation_table` says what the table
holds). Writes ``ablation-<protocol>.md`` and ``.json`` into the reference experiment's folder
(``<runs-dir>/<first experiment>/``), or into ``--output-dir``, and prints the table.
"""
from __future__ import annotations

import sys
from pathlib import Path

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.errors import ConfigError, StoredRunsError
from foundation.paths import RUNS_DIR
from hiqarl.ablation_table import ablation, markdown
from hiqarl.benchmark import PROTOCOLS
from hiqarl.command_arguments import CommandParser
from hiqarl.success_statistics import StatsExtraMissing


def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--experiments", nargs="+", required=True,
                        help="the arms, the first being the reference")
    parser.add_argument("--protocol", default="validation",
                        help=f"one of {list(PROTOCOLS)}")
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    parser.add_argument("--output-dir", type=Path, default=None,
                        help="default: the first experiment's folder")
    args = parser.parse_args(argv)
    try:
        if args.protocol not in PROTOCOLS:
            raise ConfigError(f"unknown protocol {args.protocol!r}; allowed: {list(PROTOCOLS)}")
        table = ablation([args.runs_dir / e for e in args.experiments],
                         PROTOCOLS[args.protocol].file)
    except (ConfigError, StoredRunsError, StatsExtraMissing) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = args.output_dir or args.runs_dir / args.experiments[0]
    text = markdown(table)
    atomic_write_text(out / f"ablation-{args.protocol}.md", text)
    atomic_write_json(out / f"ablation-{args.protocol}.json", table)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
