"""The paper's robustness table (Table in section 5) from stored benchmark results.

    python results/make_table.py --experiment quick [--runs-dir results/runs] [--output-dir DIR]

Reads each run's ``benchmark.json`` (written by launchers/evaluate.py) and writes
``table.md``, ``table.tex`` and ``table.json`` (default: results/<experiment>/): the success rate
per method as mean +- std over seeds (sample std) with a 95 % bootstrap confidence interval of the
mean (10,000 resamples of the seeds), the paper's numbers beside ours. Reads stored results only.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.errors import StoredRunsError
from hiqarl.stored_runs import LABELS, METHOD_ORDER, experiment_arguments, read_benchmark, run_folders

PAPER = {"static": (0.0, 0.0), "random": (0.0, 0.0), "rarl": (0.13, 0.01), "hiqarl": (0.39, 0.09)}
"""The paper's robustness over 10 seeds, mean and +- (printed with a '%' sign; read as fractions)."""


OUTCOMES = ("reached", "collided", "fell", "timeout")
"""Episode outcomes pooled over the seeds' benchmark episodes (a second, diagnostic table)."""
COLLISIONS = ("moving_obstacle", "static_obstacle", "wall")
"""What the first collision hit (a third table, for episodes evaluated with that record)."""


def bootstrap_ci(values: np.ndarray, n: int = 10_000, seed: int = 0) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the mean over seeds."""
    rng = np.random.default_rng(seed)
    means = rng.choice(values, size=(n, len(values)), replace=True).mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def summarise(group: Path) -> dict[str, dict]:
    rows = {}
    for method, runs in run_folders(group).items():
        results = [b for b in map(read_benchmark, runs) if b is not None]
        rates = [b["success_rate"] for b in results]
        if not rates:
            continue
        episodes = [e for b in results for e in b["episodes"]]
        values = np.array(rates, dtype=float)
        lo, hi = bootstrap_ci(values)
        rows[method] = {"seeds": len(values), "per_seed": rates, "mean": float(values.mean()),
                        "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
                        "ci95": [lo, hi], "paper": PAPER[method],
                        "outcomes": {k: float(np.mean([bool(e[k]) for e in episodes]))
                                     for k in OUTCOMES},
                        "collided_with": ({k: float(np.mean([e["collided_with"] == k
                                                             for e in episodes]))
                                           for k in COLLISIONS}
                                          if all("collided_with" in e for e in episodes) else None)}
    if not rows:
        raise StoredRunsError(f"{group} holds no evaluated runs (run launchers/evaluate.py)")
    return rows


def markdown(rows: dict[str, dict], experiment: str) -> str:
    lines = [f"Robustness on the benchmark maze (success rate), experiment `{experiment}`",
             "", "| Algorithm | seeds | ours: mean +- std | ours: 95 % CI | paper (10 seeds) |",
             "|---|---|---|---|---|"]
    for m in METHOD_ORDER:
        if m in rows:
            r = rows[m]
            lines.append(f"| {LABELS[m]} | {r['seeds']} | {r['mean']:.2f} +- {r['std']:.2f} | "
                         f"[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}] | "
                         f"{r['paper'][0]:.2f} +- {r['paper'][1]:.2f} |")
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
             r"Algorithm & seeds & ours & 95\% CI & paper \\", r"\hline"]
    for m in METHOD_ORDER:
        if m in rows:
            r = rows[m]
            name = r"\textbf{Hi-QARL (ours)}" if m == "hiqarl" else LABELS[m]
            lines.append(f"{name} & {r['seeds']} & ${r['mean']:.2f}\\pm{r['std']:.2f}$ & "
                         f"$[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]$ & "
                         f"${r['paper'][0]:.2f}\\pm{r['paper'][1]:.2f}$ \\\\")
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
