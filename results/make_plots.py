"""The paper's three figures from stored training logs (PNG and PDF).

    python results/make_plots.py --experiment quick [--runs-dir results/runs] [--output-dir DIR]

1. online success rate of RARL vs Hi-QARL against their own adversaries (Fig. F:exp_perf);
2. the adversary's policy entropy, RARL vs Hi-QARL (Fig. F:exp_ent);
3. Hi-QARL's mean sampled temperature (Fig. F:exp_temp);
each against training iterations: the mean over seeds and a band of +- one standard deviation.
Reads stored results only (each run's ``log.csv``).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from foundation.atomic_io import atomic_write
from foundation.errors import StoredRunsError
from hiqarl.stored_runs import LABELS, experiment_arguments, read_log, run_folders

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


def figure(group: Path, key: str, out_dir: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    name, ylabel, methods, log_y = FIGURES[key]
    folders = run_folders(group)
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    plotted = False
    for method in methods:
        x, values = curves(folders.get(method, []), key)
        if values.size == 0:
            continue
        mean, std = np.nanmean(values, axis=0), np.nanstd(values, axis=0)
        n = len(values)
        ax.plot(x, mean, label=f"{LABELS[method]} ({n} seed{'' if n == 1 else 's'})")
        ax.fill_between(x, mean - std, mean + std, alpha=0.25)
        plotted = True
    if not plotted:
        plt.close(fig)
        raise StoredRunsError(f"{group} has no logs of {list(methods)} for {key}")
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("training iteration")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths = []
    for ext in ("png", "pdf"):
        path = out_dir / f"{name}.{ext}"
        atomic_write(path, lambda tmp, e=ext: fig.savefig(tmp, format=e, dpi=130))
        paths.append(path)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    group, experiment, out = experiment_arguments(__doc__, argv)
    try:
        for key in FIGURES:
            for path in figure(group, key, out):
                print(f"wrote {path}")
    except StoredRunsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
