"""The paper's three figures from stored training logs (PNG and PDF; ``hiqarl plots``,
:mod:`launchers.make_plots`).

1. online success rate of RARL vs Hi-QARL against their own adversaries (Fig. F:exp_perf);
2. the adversary's policy entropy, RARL vs Hi-QARL (Fig. F:exp_ent);
3. Hi-QARL's mean sampled temperature (Fig. F:exp_temp);
each against training iterations: the mean over seeds and its 95 % t-interval across seeds
(:func:`seed_band`; none for one seed);
and, where the runs were evaluated, 4. the success rate per method and protocol (the fixed
benchmark against each benchmark adversary, the best response): the mean over seeds with its
95 % t-interval and each seed as a dot, the calibration protagonists with their Wilson intervals
(``success_by_protocol``); beside them, the paper's claims about the first three as numbers
over seeds (``training_claims.md``, ``.json``: :mod:`hiqarl.training_claims`).
Reads stored results only (each run's ``log.csv``, ``benchmark.json``, ``benchmark_pool.json``,
``best_response.json``).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from foundation.atomic_io import atomic_save_figure, atomic_write_json, atomic_write_text
from foundation.errors import StoredRunsError
from hiqarl.benchmark import BenchmarkConfig
from hiqarl.best_response import LABELS as BEST_RESPONSE_LABELS, NESTED_SETTINGS, RESULT_FILES
from hiqarl.stored_runs import (CALIBRATION_LABELS, LABELS, calibration_results,
                                finished_runs, read_log, run_folders)
from hiqarl.success_statistics import t_interval, wilson_interval
from hiqarl.training_claims import LEARNING, claims, markdown

FIGURES = {
    "success_rate": ("online_success_rate", "online success rate", ("rarl", "hiqarl"), False),
    "adversary_entropy": ("adversary_entropy", "adversary policy entropy", ("rarl", "hiqarl"), False),
    "temperature_mean": ("hiqarl_temperature", "mean sampled temperature", ("hiqarl",), True),
}


def curves(runs: list[Path], key: str) -> tuple[np.ndarray, np.ndarray]:
    """Iterations and the (seeds, iterations) values of ``key``, truncated to the shortest."""
    logs = [read_log(r) for r in runs]
    logs = [log for log in logs if log]
    if not logs:
        return np.array([]), np.zeros((0, 0))
    n = min(len(log) for log in logs)
    return (np.array([row["iteration"] for row in logs[0][:n]]),
            np.array([[row[key] for row in log[:n]] for log in logs]))


def seed_band(values: np.ndarray, level: float = 0.95
              ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Per iteration, the mean over the seeds (the rows of ``values``) and Student's t interval
    of that mean at ``level`` (seeds as independent runs); None bounds for one seed."""
    from scipy import stats
    n = values.shape[0]
    mean = np.nanmean(values, axis=0)
    if n < 2:
        return mean, None, None
    half = stats.t.ppf(0.5 + level / 2, n - 1) * np.nanstd(values, axis=0, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


def figure(group: Path, key: str, out_dir: Path,
           folders: dict[str, list[Path]] | None = None) -> list[Path]:
    """Figure ``key`` of :data:`FIGURES` from the finished runs ``folders`` of ``group``
    (:func:`run_folders` when not given)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    name, ylabel, methods, log_y = FIGURES[key]
    folders = run_folders(group) if folders is None else folders
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    plotted = False
    for method in methods:
        x, values = curves(folders.get(method, []), key)
        if values.size == 0:
            continue
        mean, low, high = seed_band(values)
        n = len(values)
        ax.plot(x, mean, label=f"{LABELS[method]} ({n} seed{'' if n == 1 else 's'})")
        if low is not None:
            ax.fill_between(x, low, high, alpha=0.25)
        plotted = True
    if not plotted:
        plt.close(fig)
        raise StoredRunsError(f"{group} has no logs of {list(methods)} for {key}")
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("training iteration")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="mean, 95 % t-interval over seeds", title_fontsize=7)
    return atomic_save_figure(fig, out_dir, name)


PROTOCOLS = {"benchmark.json": "fixed benchmark", "benchmark_pool.json": "pool adversary",
             **{RESULT_FILES[o]: label for o, label in BEST_RESPONSE_LABELS.items()}}
"""Each protocol's result file in a run folder, and its label."""


def protocol_results(group: Path, folders: dict[str, list[Path]] | None = None
                     ) -> dict[str, dict[str, list[float]]]:
    """{protocol label: {method or calibration label: success rates (one per seed)}}."""
    out: dict[str, dict[str, list[float]]] = {}
    folders = run_folders(group) if folders is None else folders
    for file, label in PROTOCOLS.items():
        for method, runs in folders.items():
            rates = [json.loads((r / file).read_text())["success_rate"] for r in runs
                     if (r / file).exists()]
            if rates:
                out.setdefault(label, {})[LABELS[method]] = rates
        for name, stored in calibration_results(group, folders, file, BenchmarkConfig,
                                                NESTED_SETTINGS).items():
            out.setdefault(label, {})[CALIBRATION_LABELS[name]] = [stored["success_rate"],
                                                                   len(stored["episodes"])]
    return out


def protocol_figure(group: Path, out_dir: Path,
                    folders: dict[str, list[Path]] | None = None) -> list[Path]:
    """Figure 4 (see the module docstring); nothing when no run was evaluated."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    results = protocol_results(group, folders)
    if not results:
        return []
    entries = list(dict.fromkeys(k for by in results.values() for k in by))
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(entries), 3.4))
    width = 0.8 / len(results)
    for j, (protocol, by_entry) in enumerate(results.items()):
        for i, entry in enumerate(entries):
            if entry not in by_entry:
                continue
            x = i - 0.4 + width * (j + 0.5)
            values = by_entry[entry]
            if entry in CALIBRATION_LABELS.values():  # (rate, episodes): a Wilson interval
                rate, n = values
                low, high = wilson_interval(int(round(rate * n)), int(n))
            else:
                rate = float(np.mean(values))
                low, high = t_interval(values) or (rate, rate)
                ax.plot([x] * len(values), values, ".", color="k", ms=3, zorder=3)
            ax.bar(x, rate, width * 0.9, color=f"C{j}", label=protocol if i == next(
                k for k, e in enumerate(entries) if e in by_entry) else None)
            ax.errorbar(x, rate, [[rate - low], [high - rate]], color="k", capsize=3, lw=1)
    ax.set_xticks(range(len(entries)), [e.replace(" (", "\n(") for e in entries], fontsize=7)
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return atomic_save_figure(fig, out_dir, "success_by_protocol")


def write_figures(group: Path, out_dir: Path) -> list[Path]:
    """Every figure of the module docstring that the experiment folder ``group`` has data for,
    written into ``out_dir``; its finished runs are read once (unfinished ones named in one
    line on stderr)."""
    folders, left_out = finished_runs(group)
    try:
        written = [path for key in FIGURES for path in figure(group, key, out_dir, folders)]
    except StoredRunsError as err:  # one line, the runs left out named in it
        raise StoredRunsError(f"{err}" + (f"; {left_out}" if left_out else "")) from None
    if left_out:
        print(left_out, file=sys.stderr)
    return written + protocol_figure(group, out_dir, folders) + write_claims(group, out_dir,
                                                                             folders)


def write_claims(group: Path, out_dir: Path, folders: dict[str, list[Path]]) -> list[Path]:
    """The paper's training claims as numbers over seeds (:mod:`hiqarl.training_claims`),
    beside the figures: ``training_claims.md`` and ``.json``; none without RARL or Hi-QARL."""
    if not any(m in folders for m in LEARNING):
        return []
    numbers = claims(group, folders)
    paths = [Path(out_dir) / "training_claims.json", Path(out_dir) / "training_claims.md"]
    atomic_write_json(paths[0], numbers)
    atomic_write_text(paths[1], markdown(numbers))
    return paths
