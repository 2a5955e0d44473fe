"""The paper's robustness table (Table in section 5) from stored benchmark results.

    python results/make_table.py --experiment quick [--runs-dir results/runs] [--output-dir DIR]

Reads each run's ``benchmark.json`` (written by launchers/evaluate.py) and writes
``table.md``, ``table.tex`` and ``table.json`` (default: results/<experiment>/): the success rate
per method as mean +- std over seeds (sample std) with a 95 % percentile bootstrap confidence
interval of the mean (``scipy.stats.bootstrap``, 10,000 resamples of the seeds; percentile rather
than BCa, whose jackknife acceleration is unreliable with a handful of seeds; no interval for a
single seed), the paper's numbers beside ours; a second table of statistics over seeds (the
95 % t-interval, rliable's interquartile mean, and Hi-QARL against each method: Welch's t test,
the exact permutation test over seeds, the probability of improvement;
:mod:`hiqarl.success_statistics`), and each seed's Wilson interval in ``table.json``. Reads
stored results only.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.errors import StoredRunsError
from hiqarl.success_statistics import (interquartile_mean, permutation_test,
                                       probability_of_improvement, stratified_bootstrap_interval,
                                       t_interval, welch_test, wilson_interval)
from hiqarl.stored_runs import (CALIBRATION_LABELS, LABELS, METHOD_ORDER, calibration_results,
                                experiment_arguments, read_benchmark, run_folders)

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


def summarise(group: Path) -> dict[str, dict]:
    rows = {}
    for method, runs in run_folders(group).items():
        results = [b for b in map(read_benchmark, runs) if b is not None]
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
                        "outcomes": {k: float(np.mean([bool(e[k]) for e in episodes]))
                                     for k in OUTCOMES},
                        "collided_with": ({k: float(np.mean([e["collided_with"] == k
                                                             for e in episodes]))
                                           for k in COLLISIONS}
                                          if all("collided_with" in e for e in episodes) else None)}
    if not rows:
        raise StoredRunsError(f"{group} holds no evaluated runs (run launchers/evaluate.py)")
    seed_statistics(rows)
    calibration = {}
    for name, result in calibration_results(group, run_folders(group)).items():
        successes = int(round(result["success_rate"] * len(result["episodes"])))
        calibration[name] = {"success_rate": result["success_rate"],
                             "episodes": len(result["episodes"]),
                             "wilson_ci95": list(wilson_interval(successes,
                                                                 len(result["episodes"])))}
    if calibration:  # the scripted protagonists: how hard this protocol is
        rows["calibration"] = calibration
    cross = group / "cross_play.json"
    if cross.exists():
        stored = json.loads(cross.read_text())
        rows["cross_play"] = {pm: {am: {**cell, "episodes": stored["settings"]["episodes"]}
                                   for am, cell in by_a.items()}
                              for pm, by_a in stored["table"].items()}
    return rows


def cross_episodes(cross: dict[str, dict]) -> str:
    """The episodes per pair of a cross-play table, as its heading says it."""
    counts = {c["episodes"] for by_a in cross.values() for c in by_a.values()}
    return f"{'/'.join(map(str, sorted(counts)))} episodes per pair, mean over seeds"


def markdown(rows: dict[str, dict], experiment: str) -> str:
    lines = [f"Robustness on the benchmark maze (success rate), experiment `{experiment}`",
             "", f"| Algorithm | seeds | ours: mean +- std | ours: {CI_NAME} | paper (10 seeds) |",
             "|---|---|---|---|---|"]
    for m in METHOD_ORDER:
        if m in rows:
            r = rows[m]
            lines.append(f"| {LABELS[m]} | {r['seeds']} | {r['mean']:.2f} +- {r['std']:.2f} | "
                         f"{ci_text(r['ci95'])} | "
                         f"{r['paper'][0]:.2f} +- {r['paper'][1]:.2f} |")
    for name, c in rows.get("calibration", {}).items():
        lines.append(f"| {CALIBRATION_LABELS[name]} | - | {c['success_rate']:.2f} "
                     f"({c['episodes']} episodes) | {ci_text(c['wilson_ci95'])} (Wilson) | - |")
    lines += ["", "Statistics over seeds (the seed is the unit; n = seeds, each of the episodes "
              "named): 95 % t-interval, rliable's interquartile mean, Hi-QARL against each "
              "method (Welch's t test, exact permutation test over seeds, probability of "
              "improvement)", "",
              "| Algorithm | seeds x episodes | 95 % t-interval | IQM | Welch p | permutation p | "
              "P(Hi-QARL > it) |", "|---|---|---|---|---|---|---|"]
    for m in METHOD_ORDER:
        if m in rows:
            r, vs = rows[m], rows[m].get("hiqarl_vs_this")
            episodes = sorted(set(r["episodes_per_seed"]))
            lines.append(f"| {LABELS[m]} | {r['seeds']} x {'/'.join(map(str, episodes))} | "
                         f"{ci_text(r['t_ci95'])} | {r['iqm']:.2f} | "
                         + (" | ".join([f"{vs['welch']['p']:.2f}", f"{vs['permutation_p']:.2f}",
                                        f"{vs['probability_of_improvement']:.2f}"])
                            if vs else "- | - | -") + " |")
    cross = rows.get("cross_play")
    if cross:
        adversaries = [m for m in METHOD_ORDER if any(m in by_a for by_a in cross.values())]
        lines += ["", "Cross-play: success rate of each method's protagonists (rows) against "
                  "other seeds' final training adversaries (columns), training room, "
                  f"{cross_episodes(cross)}", "",
                  "| Protagonist | " + " | ".join(LABELS[m] + " adversary" for m in adversaries)
                  + " |", "|---" * (1 + len(adversaries)) + "|"]
        for m in [m for m in METHOD_ORDER if m in cross]:
            lines.append(f"| {LABELS[m]} | " + " | ".join(
                f"{cross[m][a]['mean']:.2f} ({cross[m][a]['seeds']} seeds)" if a in cross[m]
                else "-" for a in adversaries) + " |")
    lines += ["", "Benchmark episode outcomes, pooled over seeds (fraction of episodes)", "",
              "| Algorithm | " + " | ".join(OUTCOMES) + " |", "|---" * (1 + len(OUTCOMES)) + "|"]
    for m in METHOD_ORDER:
        if m in rows:
            lines.append(f"| {LABELS[m]} | " + " | ".join(
                f"{rows[m]['outcomes'][k]:.2f}" for k in OUTCOMES) + " |")
    hit = [m for m in METHOD_ORDER if m in rows and rows[m]["collided_with"] is not None]
    if hit:
        lines += ["", "What the collisions hit first (fraction of episodes)", "",
                  "| Algorithm | " + " | ".join(k.replace("_", " ") for k in COLLISIONS) + " |",
                  "|---" * (1 + len(COLLISIONS)) + "|"]
        lines += [f"| {LABELS[m]} | " + " | ".join(
            f"{rows[m]['collided_with'][k]:.2f}" for k in COLLISIONS) + " |" for m in hit]
    return "\n".join(lines) + "\n"


def latex(rows: dict[str, dict]) -> str:
    lines = [r"\begin{tabular}{l|c|cc|c}", r"\hline",
             "Algorithm & seeds & ours & " + CI_NAME.replace(" %", r"\%") + r" & paper \\",
             r"\hline"]
    for m in METHOD_ORDER:
        if m in rows:
            r = rows[m]
            name = r"\textbf{Hi-QARL (ours)}" if m == "hiqarl" else LABELS[m]
            lines.append(f"{name} & {r['seeds']} & ${r['mean']:.2f}\\pm{r['std']:.2f}$ & "
                         f"{ci_text(r['ci95'], '$[{:.2f}, {:.2f}]$')} & "
                         f"${r['paper'][0]:.2f}\\pm{r['paper'][1]:.2f}$ \\\\")
    for name, c in rows.get("calibration", {}).items():
        lines.append(f"{CALIBRATION_LABELS[name]} & -- & ${c['success_rate']:.2f}$ & "
                     f"{ci_text(c['wilson_ci95'], '$[{:.2f}, {:.2f}]$')} (Wilson) & -- \\\\")
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    group, experiment, out = experiment_arguments(__doc__, argv)
    try:
        rows = summarise(group)
    except StoredRunsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    atomic_write_text(out / "table.md", markdown(rows, experiment))
    atomic_write_text(out / "table.tex", latex(rows))
    atomic_write_json(out / "table.json", rows)
    print(markdown(rows, experiment))
    return 0


if __name__ == "__main__":
    sys.exit(main())
