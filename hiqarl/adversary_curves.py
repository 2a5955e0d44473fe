"""Learning curves of trained adversaries: the benchmark adversaries and the best responders
(``hiqarl adversary-curves``, :mod:`launchers.plot_adversary_curves`).

Each source is a benchmark adversary's folder (its ``train_log.csv`` and ``config.json``,
written by launchers/train_benchmark_adversary.py), a folder holding ``best_response.json``
(written by launchers/best_response.py) or a best response's file itself
(``.../best_response_zero_sum.json`` or ``..._collision.json`` for the other objectives). One
panel per source: the adversary's return per training episode, its moving average over
``--window`` episodes (one per pool protagonist where it trained against a pool) and the episode
where the return plateaus (:func:`hiqarl.benchmark_adversary.plateau_episode`). Writes
``<name>.png`` and ``.pdf``. Reads stored results only.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from foundation.atomic_io import atomic_save_figure
from foundation.errors import StoredRunsError
from hiqarl.best_response import LABELS, RESULT_FILE as BEST_RESPONSE_FILE, RESULT_FILES


def moving_average(values: list[float], window: int) -> np.ndarray:
    """The mean of each ``window`` consecutive values (shorter input: its mean alone)."""
    x = np.asarray(values, dtype=float)
    window = min(window, x.size)
    return np.convolve(x, np.ones(window) / window, mode="valid")


def adversary_curve(source: Path) -> dict:
    """{"label", "rows" (one per training episode), "plateau_episode"} of one source."""
    if (source / "train_log.csv").is_file():
        with open(source / "train_log.csv", newline="") as fh:
            rows = [{k: (v if k == "protagonist" else float(v)) for k, v in row.items()}
                    for row in csv.DictReader(fh)]
        config = json.loads((source / "config.json").read_text())
        return {"label": f"benchmark adversary {source.name}", "rows": rows,
                "plateau_episode": config.get("plateau_episode")}
    file = source if source.is_file() else source / BEST_RESPONSE_FILE
    if file.is_file() and file.name in RESULT_FILES.values():
        stored = json.loads(file.read_text())
        kind = next(LABELS[o] for o, name in RESULT_FILES.items() if name == file.name)
        return {"label": f"{kind} to {file.parent.parent.name} {file.parent.name}",
                "rows": stored["learning_curve"], "plateau_episode": stored["plateau_episode"]}
    raise StoredRunsError(f"{source} holds neither train_log.csv (a benchmark adversary) nor "
                          f"{BEST_RESPONSE_FILE} (a best response), and is no best-response "
                          f"file ({', '.join(RESULT_FILES.values())})")


def curves_figure(sources: list[Path], window: int, out_dir: Path, name: str) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    curves = [adversary_curve(s) for s in sources]
    fig, axes = plt.subplots(len(curves), 1, figsize=(6.4, 2.4 * len(curves)), squeeze=False)
    for ax, curve in zip(axes[:, 0], curves):
        rows = curve["rows"]
        episode = np.array([r["episode"] for r in rows])
        ret = [r["adversary_return"] for r in rows]
        ax.plot(episode, ret, color="0.8", lw=0.6, label="per episode")
        members = list(dict.fromkeys(r.get("protagonist", "") for r in rows))
        for j, member in enumerate(members):
            mine = [i for i, r in enumerate(rows) if r.get("protagonist", "") == member]
            avg = moving_average([ret[i] for i in mine], window)
            ax.plot(episode[mine][len(mine) - avg.size:], avg, color=f"C{j}", lw=1.2,
                    label=(Path(member).parent.name + " " + Path(member).name).strip()
                    if member else f"{window}-episode mean")
        if curve["plateau_episode"] is not None:
            ax.axvline(curve["plateau_episode"], color="k", ls="--", lw=0.8, label="plateau")
        ax.set_title(curve["label"], fontsize=9)
        ax.set_ylabel("adversary return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    axes[-1, 0].set_xlabel("training episode")
    return atomic_save_figure(fig, out_dir, name)
