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
episode or looks at a method's score.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from environments.navigation_config import NavigationEnvConfig
from foundation.errors import StoredRunsError
from hiqarl.benchmark import PROTOCOLS
from hiqarl.stored_runs import CALIBRATION_DIR, CALIBRATION_LABELS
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
