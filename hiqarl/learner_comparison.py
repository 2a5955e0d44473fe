"""Learning of two experiments that differ in one setting (e.g. the SAC learner), seed by seed
(``hiqarl compare``, :mod:`launchers.compare_learners`).

For each method run in both experiments and each seed finished in both: the online success rate
and the protagonist's discounted return, each averaged over the last ``--last`` training
iterations of the log. Printed as a markdown table with each experiment's mean and seed range
(min to max), then the difference of the means (second experiment minus first) with two tests
over seeds (the seed is the unit): Welch's t and the exact permutation test. Reads stored
results only.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from foundation.errors import StoredRunsError
from hiqarl.stored_runs import METHOD_ORDER, read_log, run_folders
from hiqarl.success_statistics import permutation_test, welch_test

COLUMNS = ("success_rate", "protagonist_discounted_return")


def late_means(run: Path, last: int) -> dict[str, float]:
    """Each column's mean over the last ``last`` iterations of a run's log."""
    rows = read_log(run)[-last:]
    return {c: float(np.mean([r[c] for r in rows])) for c in COLUMNS}


def compare(runs_dir: Path, experiments: list[str], last: int) -> dict[str, dict]:
    """{method: {experiment: {seed: late means}}} over the seeds finished in every experiment."""
    found = {}
    for name in experiments:
        folder = runs_dir / name
        if not folder.is_dir():
            raise StoredRunsError(f"--experiments {name}: no folder {folder}")
        found[name] = {m: {int(r.name.split("-")[1]): r for r in runs}
                       for m, runs in run_folders(folder).items()}
    out = {}
    for method in [m for m in METHOD_ORDER if all(m in f for f in found.values())]:
        seeds = sorted(set.intersection(*(set(f[method]) for f in found.values())))
        if seeds:
            out[method] = {name: {s: late_means(found[name][method][s], last) for s in seeds}
                           for name in experiments}
    if not out:
        raise StoredRunsError(f"no method has a seed finished in all of {experiments}")
    return out


def differences(result: dict[str, dict]) -> dict[str, dict[str, dict[str, float]]]:
    """{method: {column: difference of the means (second experiment minus first), Welch's p,
    the permutation test's p}}; the tests need two or more seeds."""
    out = {}
    for method, by_experiment in result.items():
        first, second = by_experiment.values()
        out[method] = {}
        for column in COLUMNS:
            a = [m[column] for m in first.values()]
            b = [m[column] for m in second.values()]
            row = {"difference": float(np.mean(b) - np.mean(a)), "seeds": len(a)}
            if len(a) >= 2:
                row["welch_p"] = welch_test(b, a)["p"]
                row["permutation_p"] = permutation_test(b, a)
            out[method][column] = row
    return out


def difference_markdown(diffs: dict[str, dict], names: list[str]) -> list[str]:
    lines = [f"| method | seeds | success rate, {names[1]} minus {names[0]} (Welch p, "
             "permutation p) | discounted return, likewise |", "| --- " * 4 + "|"]
    for method, by_column in diffs.items():
        cells = []
        for column in COLUMNS:
            d = by_column[column]
            digits = 2 if column == "success_rate" else 1
            tests = (f" ({d['welch_p']:.3f}, {d['permutation_p']:.3f})" if "welch_p" in d
                     else "")
            cells.append(f"{d['difference']:+.{digits}f}{tests}")
        lines.append(f"| {method} | {by_column[COLUMNS[0]]['seeds']} | {cells[0]} | {cells[1]} |")
    return lines


def markdown(result: dict[str, dict], last: int) -> list[str]:
    lines = [f"| method | experiment | seeds | success rate (last {last} iterations) | "
             "discounted return | per seed (success / return) |", "| --- " * 6 + "|"]
    for method, by_experiment in result.items():
        for name, by_seed in by_experiment.items():
            cells = []
            for column in COLUMNS:
                v = np.array([m[column] for m in by_seed.values()])
                digits = 2 if column == "success_rate" else 1
                cells.append(f"{v.mean():.{digits}f} ({v.min():.{digits}f} to {v.max():.{digits}f})")
            per_seed = ", ".join(f"{s}: {m['success_rate']:.2f} / "
                                 f"{m['protagonist_discounted_return']:.1f}"
                                 for s, m in by_seed.items())
            lines.append(f"| {method} | {name} | {len(by_seed)} | {cells[0]} | {cells[1]} | "
                         f"{per_seed} |")
    return lines
