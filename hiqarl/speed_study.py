"""The obstacle-speed study: how hard the game is at each speed, from stored outcomes only.

The paper is silent on the moving box's speed (docs/deviations.md). At each speed the
scripted walkers (:mod:`agents.scripted_navigator`) play the fixed benchmark's episodes
against the benchmark adversary trained at that speed (``hiqarl train-benchmark-adversary
--obstacle-speed V``; protocol ``benchmark``) and against the greedy blocker at that speed
(protocol ``benchmark-greedy``), each experiment's ``calibration/<walker>/`` outcomes. The
speed of a row is the one its outcomes were played at (their stored settings).

:func:`chosen_speed` applies the rule fixed before any method was trained at another speed
(docs/reproduction.md, "Obstacle speed"): the highest speed at which the swerver still
succeeds in at least :data:`SWERVER_FLOOR` of the episodes against the adversary trained at
that speed; :data:`FALLBACK_SPEED` when none above the default does. Nothing here plays an
episode, and the rule looks at no method's score.

:func:`method_rows` then reports what the rule was for: the methods' stored outcomes on the same
two protocols at each speed whose experiment holds evaluated runs (mean over seeds with its
95 % t-interval), and their ordering by mean.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from environments.navigation_config import NavigationEnvConfig
from foundation.errors import StoredRunsError
from hiqarl.benchmark import PROTOCOLS
from hiqarl.benchmark_summary import summarise
from hiqarl.stored_runs import (CALIBRATION_DIR, CALIBRATION_LABELS, LABELS, METHOD_ORDER,
                                read_benchmark, run_folders)
from hiqarl.success_statistics import wilson_interval

OPPONENTS = {"benchmark": "trained adversary", "benchmark-greedy": "greedy blocker"}
"""The protocols a speed is measured with, and how the table names their box."""
SWERVER_FLOOR = 0.2
"""The rule's least swerver success against the adversary trained at the speed."""
FALLBACK_SPEED = 0.35
"""The rule's speed where no speed above the default passes the floor."""
DEFAULT_SPEED = NavigationEnvConfig().obstacle_speed
"""The task's default speed (:class:`NavigationEnvConfig`), which the rule looks above."""


def walker_outcomes(group: Path) -> list[dict[str, Any]]:
    """One row per walker and opponent that ``group/calibration`` holds: speed, walker,
    opponent, successes, episodes, rate and Wilson interval."""
    rows = []
    for protocol, opponent in OPPONENTS.items():
        for walker in CALIBRATION_LABELS:
            path = Path(group) / CALIBRATION_DIR / walker / PROTOCOLS[protocol].file
            if not path.is_file():
                continue
            try:
                stored = json.loads(path.read_text())
                speed = float(stored["settings"]["env"]["obstacle_speed"])
                wins = sum(bool(e["success"]) for e in stored["episodes"])
            except (ValueError, KeyError, TypeError) as err:
                raise StoredRunsError(f"{path} holds no walker outcomes ({err!r})") from None
            n = len(stored["episodes"])
            rows.append({"experiment": Path(group).name, "speed": speed, "walker": walker,
                         "opponent": opponent, "successes": wins, "episodes": n,
                         "rate": wins / n, "wilson95": list(wilson_interval(wins, n))})
    return rows


def study_rows(groups: list[Path]) -> list[dict[str, Any]]:
    """The rows of every experiment of ``groups``, by speed, opponent and walker; refused in
    one line where one holds none, or two hold the same speed and opponent."""
    rows = []
    for group in groups:
        found = walker_outcomes(group)
        if not found:
            raise StoredRunsError(f"{group} holds no calibration outcomes of "
                                  f"{[PROTOCOLS[p].file for p in OPPONENTS]}")
        rows += found
    keys = [(r["speed"], r["opponent"], r["walker"]) for r in rows]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise StoredRunsError(f"two experiments hold the walkers at the same speed and "
                              f"opponent: {twice[0]}")
    order = {name: i for i, name in enumerate(CALIBRATION_LABELS)}
    return sorted(rows, key=lambda r: (r["speed"], r["opponent"], order[r["walker"]]))


def chosen_speed(rows: list[dict[str, Any]]) -> float:
    """The rule of the module docstring over ``rows``."""
    passing = [r["speed"] for r in rows
               if r["walker"] == "swerve" and r["opponent"] == OPPONENTS["benchmark"]
               and r["speed"] > DEFAULT_SPEED and r["rate"] >= SWERVER_FLOOR]
    return max(passing, default=FALLBACK_SPEED)


def study_markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["The scripted walkers on the fixed benchmark's episodes at each obstacle speed: "
             "success (Wilson 95 % interval), successes / episodes.", "",
             "| speed (m/s) | opponent | straight walker | swerver | experiment |",
             "| --- | --- | --- | --- | --- |"]
    cells: dict[tuple, dict[str, str]] = {}
    for r in rows:
        low, high = r["wilson95"]
        cell = cells.setdefault((r["speed"], r["opponent"], r["experiment"]), {})
        cell[r["walker"]] = (f"{r['rate']:.2f} [{low:.2f}, {high:.2f}], "
                             f"{r['successes']}/{r['episodes']}")
    for (speed, opponent, experiment), cell in cells.items():
        lines.append(f"| {speed:g} | {opponent} | {cell.get('straight', '-')} | "
                     f"{cell.get('swerve', '-')} | `{experiment}` |")
    lines += ["", f"The rule (highest speed above {DEFAULT_SPEED:g} m/s with the swerver at "
              f"{SWERVER_FLOOR:g} or more against the adversary trained at it, else "
              f"{FALLBACK_SPEED:g}) gives {chosen_speed(rows):g} m/s."]
    return "\n".join(lines) + "\n"


def method_rows(groups: list[Path]) -> list[dict[str, Any]]:
    """Per experiment of ``groups`` holding runs evaluated on a protocol of :data:`OPPONENTS`:
    one row per method with its speed (the stored settings'), opponent, seeds, per-seed rates,
    mean and 95 % t-interval (:func:`hiqarl.benchmark_summary.summarise`, which refuses runs
    evaluated under different settings)."""
    rows = []
    for group in groups:
        folders = run_folders(Path(group))
        for protocol, opponent in OPPONENTS.items():
            file = PROTOCOLS[protocol].file
            stored = [b for runs in folders.values() for run in runs
                      if (b := read_benchmark(run, file)) is not None]
            if not stored:
                continue
            speed = float(stored[0]["settings"]["env"]["obstacle_speed"])
            summary = summarise(Path(group), file)
            for method in METHOD_ORDER:
                if method in summary:
                    row = summary[method]
                    rows.append({"experiment": Path(group).name, "speed": speed,
                                 "opponent": opponent, "method": method, "seeds": row["seeds"],
                                 "per_seed": row["per_seed"], "mean": row["mean"],
                                 "t_ci95": row["t_ci95"]})
    return sorted(rows, key=lambda r: (r["speed"], r["opponent"]))


def methods_markdown(rows: list[dict[str, Any]]) -> str:
    """The methods at each speed and opponent, and their ordering by mean success."""
    lines = ["The methods at each speed: success on the fixed benchmark's episodes, mean over "
             "seeds [95 % t-interval] (seeds), and their ordering by mean.", "",
             "| speed (m/s) | opponent | " + " | ".join(LABELS[m] for m in METHOD_ORDER)
             + " | ordering | experiment |", "|---" * (len(METHOD_ORDER) + 4) + "|"]
    groups: dict[tuple, dict[str, dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["speed"], r["opponent"], r["experiment"]), {})[r["method"]] = r
    for (speed, opponent, experiment), by_method in groups.items():
        cells = []
        for m in METHOD_ORDER:
            r = by_method.get(m)
            ci = r and r["t_ci95"]
            cells.append("-" if r is None else f"{r['mean']:.2f}" + (
                f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else "") + f" ({r['seeds']})")
        order = " > ".join(LABELS[m] for m in sorted(by_method, key=lambda m: -by_method[m]["mean"]))
        lines.append(f"| {speed:g} | {opponent} | " + " | ".join(cells)
                     + f" | {order} | `{experiment}` |")
    return "\n".join(lines) + "\n"
