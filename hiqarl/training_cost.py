"""What an experiment's trainings cost, from their stored records.

Each finished run's ``done.json`` holds its training wall time (``train_wall_s``, the sum over
the attempts of a resumed run) and its environment steps. A run trains on one core, so its wall
time is its core time. ``hiqarl table`` writes the table beside the robustness tables
(``cost.md``, ``cost.json``); nothing here trains or times anything.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from foundation.errors import StoredRunsError
from hiqarl.stored_runs import LABELS, run_folders


def training_costs(group: Path, folders: dict[str, list[Path]] | None = None
                   ) -> dict[str, dict[str, Any]]:
    """{method: runs, core-hours in all, per run (mean, least, most), environment steps}, and
    ``all`` over the methods, of the finished runs of ``group``."""
    folders = run_folders(group) if folders is None else folders
    costs: dict[str, dict[str, Any]] = {}
    every: list[float] = []
    for method, runs in folders.items():
        hours = []
        steps = 0
        for run in runs:
            try:
                done = json.loads((run / "done.json").read_text())
                hours.append(float(done["train_wall_s"]) / 3600)
                steps += int(done["env_steps"])
            except (ValueError, KeyError, TypeError) as err:
                raise StoredRunsError(f"{run / 'done.json'} holds no training time ({err!r})") \
                    from None
        every += hours
        costs[method] = {"runs": len(hours), "core_hours": sum(hours),
                         "hours_per_run": sum(hours) / len(hours), "least_h": min(hours),
                         "most_h": max(hours), "env_steps": steps}
    if not every:
        raise StoredRunsError(f"{group} holds no finished run")
    costs["all"] = {"runs": len(every), "core_hours": sum(every)}
    return costs


def cost_markdown(costs: dict[str, dict[str, Any]], experiment: str) -> str:
    lines = [f"Training cost of `{experiment}`: each run on one core, its wall time from "
             "`done.json`.", "",
             "| method | runs | core-hours | hours per run (least-most) | environment steps |",
             "| --- | --- | --- | --- | --- |"]
    for method, c in costs.items():
        if method == "all":
            continue
        lines.append(f"| {LABELS[method]} | {c['runs']} | {c['core_hours']:.1f} | "
                     f"{c['hours_per_run']:.2f} ({c['least_h']:.2f}-{c['most_h']:.2f}) | "
                     f"{c['env_steps']:,} |")
    total = costs["all"]
    lines.append(f"| all | {total['runs']} | {total['core_hours']:.1f} | | |")
    return "\n".join(lines) + "\n"
