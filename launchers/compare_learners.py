"""Two experiments' learning, seed by seed (:mod:`hiqarl.learner_comparison`).

    hiqarl compare --experiments nav200 nav200-lanes [--runs-dir DIR] [--last 10]
        [--output FILE.json]

Prints the comparison as markdown; with ``--output`` also writes it as JSON.
"""
from __future__ import annotations

import sys
from pathlib import Path

from foundation.atomic_io import atomic_write_json
from foundation.errors import StoredRunsError
from foundation.paths import RUNS_DIR
from hiqarl.command_arguments import CommandParser
from hiqarl.learner_comparison import compare, difference_markdown, differences, markdown


def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--experiments", nargs=2, required=True)
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    parser.add_argument("--last", type=int, default=10)
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.last < 1:
        parser.error(f"--last {args.last} must be >= 1")
    try:
        result = compare(args.runs_dir, args.experiments, args.last)
    except StoredRunsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    diffs = differences(result)
    print("\n".join(markdown(result, args.last) + [""]
                    + difference_markdown(diffs, args.experiments)))
    if args.output is not None:
        atomic_write_json(args.output, {"last_iterations": args.last, "runs": {
            m: {e: {str(s): v for s, v in d.items()} for e, d in r.items()}
            for m, r in result.items()}, "differences": diffs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
