"""Where the repository is: the one place that resolves it.

Shipped artefacts (the pre-trained locomotion policy, the benchmark adversary) and the default
run folders live under the repository root; relative paths in configs are read from there.
"""
from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
"""The repository root (the folder holding ``foundation/``, ``results/``, ``launchers/``)."""

RUNS_DIR = REPO_ROOT / "results" / "runs"
"""Default folder of the run folders ``<experiment>/<method>/seed-<n>/``."""

PRETRAINED_DIR = REPO_ROOT / "results" / "pretrained"
"""The shipped policies and agents."""


def repo_path(path: str | os.PathLike) -> Path:
    """``path`` itself if absolute, else read from the repository root."""
    path = Path(path)
    return path if path.is_absolute() else REPO_ROOT / path


def shown_path(path: str | os.PathLike) -> str:
    """``path`` relative to the repository when inside it (portable in stored files)."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(REPO_ROOT) if resolved.is_relative_to(REPO_ROOT) else resolved)


def run_dir(runs_dir: str | os.PathLike, experiment: str, method: str, seed: int) -> Path:
    """The run folder ``<runs_dir>/<experiment>/<method>/seed-<seed>/``."""
    return Path(runs_dir) / experiment / method / f"seed-{seed}"
