"""What an experiment's trainings cost, from their stored records.

Each finished run's ``done.json`` holds its training wall time (``train_wall_s``, the sum over
the attempts of a resumed run) and its environment steps. A run trains on one core, so its wall
time is its core time. ``hiqarl table`` writes the table beside the robustness tables
(``cost.md``, ``cost.json``) with the SLURM array command that reruns every run of the table
(:func:`slurm_command`, from the runs' own commands in ``run_info.json``); nothing here trains
or times anything.
"""
from __future__ import annotations

import json
import math
import shlex
from pathlib import Path
from typing import Any

from foundation.errors import StoredRunsError
from hiqarl.stored_runs import LABELS, METHOD_ORDER, run_folders, seed_of

TIME_MARGIN = 1.5
"""A SLURM task's time limit in :func:`slurm_command`: this many times the longest run of the
table, rounded up to 10 minutes (a task stopped at its limit is requeued and resumes)."""
VALUED = ("--method", "--seed", "--config", "--experiment", "--runs-dir")
"""``launchers/train.py``'s options that take a value."""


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


def train_arguments(command: list[str]) -> tuple[dict[str, str], list[str]]:
    """A run's stored ``launchers/train.py`` command as its valued options and its overrides
    (``key=value``)."""
    options, overrides, i = {}, [], 0
    while i < len(command):
        token = command[i]
        if token in VALUED and i + 1 < len(command):
            options[token] = command[i + 1]
            i += 1
        elif "=" in token and not token.startswith("-"):
            overrides.append(token)
        i += 1
    return options, overrides


def slurm_command(group: Path, folders: dict[str, list[Path]],
                  costs: dict[str, dict[str, Any]]) -> str | None:
    """``hiqarl sweep --backend slurm`` over the methods and seeds of ``folders``, with the
    runs' preset, experiment and overrides (their ``run_info.json``), one core per task and
    :data:`TIME_MARGIN` x the longest run as its time limit; None where a run holds no stored
    command or two runs differ beyond method and seed."""
    shared = set()
    for runs in folders.values():
        for run in runs:
            try:
                command = json.loads((run / "run_info.json").read_text())["command"]
            except (OSError, ValueError, KeyError):
                return None
            options, overrides = train_arguments(command)
            shared.add((options.get("--config", "paper"), options.get("--experiment"),
                        tuple(overrides)))
    if len(shared) != 1:
        return None
    preset, experiment, overrides = shared.pop()
    methods = [m for m in METHOD_ORDER if m in folders]
    seeds = sorted({seed_of(run) for runs in folders.values() for run in runs})
    most_h = max(c["most_h"] for m, c in costs.items() if m != "all")
    minutes = int(math.ceil(most_h * 60 * TIME_MARGIN / 10) * 10)
    words = ["hiqarl", "sweep", "--backend", "slurm", "--config", preset,
             "--experiment", experiment or group.name, "--methods", *methods,
             "--seeds", *map(str, seeds), "--partition", "PARTITION", "--time", str(minutes),
             "--cpus", "1", "--mem", "8G", *overrides]
    return shlex.join(words)


def cost_markdown(costs: dict[str, dict[str, Any]], experiment: str,
                  command: str | None = None) -> str:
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
    if command:
        lines += ["", "Every run of the table again, as one SLURM job array of one core per task "
                  f"(PARTITION: the cluster's; the time limit is {TIME_MARGIN:g} x the longest "
                  "run here, a task stopped at it is requeued and resumes):", "",
                  f"    {command}"]
    return "\n".join(lines) + "\n"
