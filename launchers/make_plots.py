"""The paper's figures of an experiment, from its stored training logs and evaluations.

    hiqarl plots --experiment quick [--runs-dir DIR] [--output-dir DIR]

Reads the experiment's folder ``<runs-dir>/<experiment>/`` (the clone's ``results/`` by default,
or ``./runs`` without a clone) and writes the figures there, or into ``--output-dir``
(:mod:`hiqarl.training_plots` says what they show).
"""
from __future__ import annotations

import sys

from foundation.errors import StoredRunsError
from hiqarl.command_arguments import experiment_arguments
from hiqarl.training_plots import write_figures


def main(argv: list[str] | None = None) -> int:
    group, _, out = experiment_arguments(__doc__, argv)
    try:
        written = write_figures(group, out)
    except StoredRunsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
