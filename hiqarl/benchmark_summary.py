"""Stored evaluations of an experiment summarised per method: the numbers behind every table.

Reads each run's stored evaluation (``benchmark.json``, or another protocol's file) and gives,
per method, the success rate over seeds with its intervals, each seed's Wilson interval, the
tests against Hi-QARL (:mod:`hiqarl.success_statistics`), the pooled episode outcomes, the
calibration protagonists' rows and the cross-play table. ``hiqarl table`` and
``hiqarl ablation-table`` print these; nothing here trains or evaluates.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from environments.go1_model import Go1SimConfig
from foundation.errors import StoredRunsError
from hiqarl.benchmark import BenchmarkConfig
from hiqarl.stored_runs import (calibration_results, comparable_settings, read_benchmark,
                                 run_folders)
from hiqarl.success_statistics import (interquartile_mean, permutation_test,
                                       probability_of_improvement, rliable_metrics,
                                       stratified_bootstrap_interval, t_interval, welch_test,
                                       wilson_interval)

PAPER = {"static": (0.0, 0.0), "random": (0.0, 0.0), "rarl": (0.13, 0.01), "hiqarl": (0.39, 0.09)}
"""The paper's robustness over 10 seeds, mean and +- (printed with a '%' sign; read as fractions)."""


OUTCOMES = ("reached", "collided", "fell", "timeout")
"""Episode outcomes pooled over the seeds' benchmark episodes (a second, diagnostic table)."""
COLLISIONS = ("moving_obstacle", "static_obstacle", "wall")
"""What the first collision hit (a third table, for episodes evaluated with that record)."""


CI_LEVEL = 0.95
CI_METHOD = "percentile"
CI_RESAMPLES = 10_000
CI_NAME = f"{CI_LEVEL * 100:.0f} % CI ({CI_METHOD} bootstrap)"
"""The interval of the table: its level, scipy's method and resamples, and its column header."""


def bootstrap_ci(values: np.ndarray, seed: int = 0) -> list[float] | None:
    """The table's bootstrap interval (CI_NAME) of the mean over seeds; None for fewer than two
    seeds (no spread to resample)."""
    ci = stratified_bootstrap_interval([values], CI_LEVEL, CI_RESAMPLES, seed)
    return None if ci is None else list(ci)


def seed_statistics(rows: dict[str, dict], reference: str = "hiqarl") -> None:
    """Add to each method's row: the t-interval of its mean (``t_ci95``), rliable's IQM, each
    seed's Wilson interval over its episodes, and, against ``reference``, Welch's test, the
    exact permutation test over seeds and the probability of improvement (the seed is the unit;
    each number's n is the row's ``seeds`` and ``episodes_per_seed``)."""
    ref = rows.get(reference)
    for method, row in rows.items():
        values = np.array(row["per_seed"], dtype=float)
        row["t_ci95"] = None if (ci := t_interval(values, CI_LEVEL)) is None else list(ci)
        row["iqm"] = interquartile_mean(values)
        row["wilson_ci95_per_seed"] = [list(wilson_interval(k, n)) for k, n in
                                       zip(row["successes_per_seed"], row["episodes_per_seed"])]
        if ref is None or method == reference or min(len(values), ref["seeds"]) < 2:
            continue
        row[f"{reference}_vs_this"] = {
            "welch": welch_test(ref["per_seed"], values),
            "permutation_p": permutation_test(ref["per_seed"], values),
            "probability_of_improvement": probability_of_improvement(ref["per_seed"], values)}


def ci_text(ci: list[float] | None, fmt: str = "[{:.2f}, {:.2f}]") -> str:
    """An interval as the tables print it; "-" where there is none."""
    return "-" if ci is None else fmt.format(*ci)


CONTROL_DT = Go1SimConfig().control_dt
"""Seconds per control step of episodes stored with their length alone (no ``duration_s``):
the default, the only control period those runs could use."""
SWITCH_WINDOW_S = 1.0
"""A change of the nearest box this long before an obstacle collision counts as preceding it."""


def nearest_switch_summary(episodes: list[dict]) -> dict[str, float] | None:
    """How often the nearest obstacle box (the one the protagonist observes) changed shortly
    before an obstacle collision, beside how often it changes at all: the episodes ending on an
    obstacle, the fraction of them with a change within :data:`SWITCH_WINDOW_S` before the
    collision, and the changes per second over all episodes. None for episodes stored
    without the record."""
    if not episodes or not all("last_switch_s" in e for e in episodes):
        return None
    hits = [e for e in episodes if e["collided_with"] in ("moving_obstacle", "static_obstacle")]
    seconds = sum(e.get("duration_s", e["length"] * CONTROL_DT) for e in episodes)
    return {"obstacle_collisions": len(hits),
            "switch_before_collision": (float(np.mean([
                e["last_switch_s"] is not None and e["last_switch_s"] <= SWITCH_WINDOW_S
                for e in hits])) if hits else None),
            "switches_per_s": sum(e["nearest_switches"] for e in episodes) / seconds}


def episode_diagnostics(episodes: list[dict]) -> dict[str, Any]:
    """Pooled over ``episodes``: the fraction of each outcome, what the first collisions hit
    (None for episodes stored without it) and :func:`nearest_switch_summary`."""
    return {"outcomes": {k: float(np.mean([bool(e[k]) for e in episodes])) for k in OUTCOMES},
            "collided_with": ({k: float(np.mean([e["collided_with"] == k for e in episodes]))
                               for k in COLLISIONS}
                              if all("collided_with" in e for e in episodes) else None),
            "nearest_switch": nearest_switch_summary(episodes)}


def check_shared_settings(evaluations: list[tuple[Path, dict]], file: str,
                          nested: dict[str, type] | None = None) -> None:
    """Refuse a table whose runs were evaluated under different settings, compared as
    :func:`hiqarl.stored_runs.comparable_settings` (the rule the calibration rows follow)."""
    complete = [(run, comparable_settings(result.get("settings"), BenchmarkConfig, nested) or {})
                for run, result in evaluations]
    if not complete:
        return
    first_run, first = complete[0]
    for run, settings in complete[1:]:
        for key in sorted(set(first) | set(settings)):
            if first.get(key) != settings.get(key):
                raise StoredRunsError(
                    f"{file}: {first_run} and {run} were evaluated with different {key} "
                    f"({first.get(key)!r} and {settings.get(key)!r}); evaluate them again "
                    "with one setting (--force)")


def summarise(group: Path, file: str = "benchmark.json",
              nested: dict[str, type] | None = None) -> dict[str, dict]:
    """Per method, the stored evaluations (``file``: the benchmark's or the validation's) of
    the experiment's runs, with their statistics, the calibration rows and cross-play. Runs
    evaluated under different settings are refused (:func:`check_shared_settings`; ``nested``:
    the configs of settings' other parts, as :func:`comparable_settings` takes them). Without
    rliable (the ``stats`` extra) it refuses before reading anything."""
    rliable_metrics()
    rows, folders = {}, run_folders(group)
    stored = {method: [(run, b) for run in runs if (b := read_benchmark(run, file)) is not None]
              for method, runs in folders.items()}
    check_shared_settings([pair for pairs in stored.values() for pair in pairs], file, nested)
    for method, pairs in stored.items():
        results = [b for _, b in pairs]
        rates = [b["success_rate"] for b in results]
        if not rates:
            continue
        episodes = [e for b in results for e in b["episodes"]]
        values = np.array(rates, dtype=float)
        rows[method] = {"seeds": len(values), "per_seed": rates,
                        "episodes_per_seed": [len(b["episodes"]) for b in results],
                        "successes_per_seed": [int(round(b["success_rate"] * len(b["episodes"])))
                                               for b in results],
                        "mean": float(values.mean()),
                        "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
                        "ci95": bootstrap_ci(values), "ci_method": CI_NAME,
                        "paper": PAPER[method],
                        **episode_diagnostics(episodes)}
    if not rows:
        raise StoredRunsError(f"{group} holds no runs evaluated into {file} (run "
                              "launchers/evaluate.py)")
    seed_statistics(rows)
    calibration = {}
    for name, result in calibration_results(group, folders, file, BenchmarkConfig,
                                            nested).items():
        successes = int(round(result["success_rate"] * len(result["episodes"])))
        calibration[name] = {"success_rate": result["success_rate"],
                             "episodes": len(result["episodes"]),
                             "wilson_ci95": list(wilson_interval(successes,
                                                                 len(result["episodes"]))),
                             **episode_diagnostics(result["episodes"])}
    if calibration:  # the scripted protagonists: how hard this protocol is
        rows["calibration"] = calibration
    cross = group / "cross_play.json"
    if cross.exists() and file == "benchmark.json":
        stored = json.loads(cross.read_text())
        rows["cross_play"] = {pm: {am: {**cell, "episodes": stored["settings"]["episodes"]}
                                   for am, cell in by_a.items()}
                              for pm, by_a in stored["table"].items()}
    return rows
