"""The obstacle-speed study's table: the scripted walkers at each speed, and the rule's speed.

    hiqarl speed-study --experiments paper speed-0.35 speed-0.4 speed-0.45 speed-0.6 \
        [--runs-dir DIR] [--output-dir DIR]

Reads each experiment's ``calibration/<walker>/benchmark.json`` (against the benchmark
adversary trained at the speed) and ``benchmark_greedy.json`` (against the greedy blocker),
made by ``hiqarl evaluate --experiment E --only-calibration --adversary DIR`` and
``--protocol benchmark-greedy --only-calibration --obstacle-speed V``; writes
``speed_study.md`` and ``.json`` into ``--output-dir`` (default ``<runs-dir>/speed-study``)
and prints the table (:mod:`hiqarl.speed_study`). Where an experiment holds runs evaluated on
those protocols, a second table gives the methods' success at its speed and their ordering.
"""
from __future__ import annotations

import sys
from pathlib import Path

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.paths import RUNS_DIR
from hiqarl.command_arguments import CommandParser, reports_refusals
from hiqarl.speed_study import (chosen_speed, method_rows, methods_markdown, study_markdown,
                                study_rows)


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--experiments", nargs="+", required=True)
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    parser.add_argument("--output-dir", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = study_rows([args.runs_dir / e for e in args.experiments])
    out = args.output_dir or args.runs_dir / "speed-study"
    methods = method_rows([args.runs_dir / e for e in args.experiments])
    text = study_markdown(rows) + ("\n" + methods_markdown(methods) if methods else "")
    atomic_write_text(out / "speed_study.md", text)
    atomic_write_json(out / "speed_study.json", {"rows": rows, "chosen_speed": chosen_speed(rows),
                                                 "methods": methods})
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
