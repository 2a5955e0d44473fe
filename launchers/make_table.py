"""Every protocol's robustness table of an experiment, from its stored results.

    hiqarl table --experiment quick [--runs-dir DIR] [--output-dir DIR]

Reads the experiment's folder ``<runs-dir>/<experiment>/`` (the clone's ``results/`` by default,
or ``./runs`` without a clone) and writes the tables there, or into ``--output-dir``
(:mod:`hiqarl.robustness_table` says what they hold), and the trainings' cost (``cost.md``,
``cost.json``: :mod:`hiqarl.training_cost`). Prints the paper's protocol's table.
"""
from __future__ import annotations

import sys

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.errors import StoredRunsError
from hiqarl.command_arguments import experiment_arguments
from hiqarl.robustness_table import markdown, stored_tables, write_tables
from hiqarl.stored_runs import finished_runs
from hiqarl.success_statistics import StatsExtraMissing
from hiqarl.training_cost import cost_markdown, slurm_command, training_costs


def main(argv: list[str] | None = None) -> int:
    group, experiment, out = experiment_arguments(__doc__, argv)
    try:
        tables = stored_tables(group)
    except (StoredRunsError, StatsExtraMissing) as err:  # one line, the runs left out counted in it
        print(f"error: {err}", file=sys.stderr)
        return 2
    written = write_tables(tables, experiment, out)
    folders = finished_runs(group)[0]
    costs = training_costs(group, folders)
    command = slurm_command(group, folders, costs)
    atomic_write_text(out / "cost.md", cost_markdown(costs, experiment, command))
    atomic_write_json(out / "cost.json", {**costs, "slurm_command": command})
    written.append(out / "cost.md")
    first = next(iter(tables))  # the paper's protocol where it was played
    print(markdown(tables[first], experiment, first))
    if len(written) > 1:
        print(f"also wrote {', '.join(p.name for p in written[1:])} in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
