"""Where the repository is: the one place that resolves it.

Shipped artefacts (the pre-trained locomotion policy, the benchmark adversary) and the default
run folders live under the repository root; relative paths in configs are read from there. The
root is the clone the package runs from (``pip install -e .``), or the clone that the
environment variable ``HIQARL_ROOT`` names (for a package installed elsewhere, e.g. ``pip
install .``); :func:`repo_path` says so in one line when neither holds the shipped artefacts.
"""
from __future__ import annotations

import os
from pathlib import Path

from foundation.errors import RepositoryNotFound

ROOT_VARIABLE = "HIQARL_ROOT"
"""The environment variable naming a clone of the repository."""


def _root() -> Path:
    named = os.environ.get(ROOT_VARIABLE)
    return Path(named).expanduser().resolve() if named else Path(__file__).resolve().parent.parent


REPO_ROOT = _root()
"""The repository root (the folder holding ``foundation/``, ``results/``, ``launchers/``)."""

RUNS_DIR = REPO_ROOT / "results" / "runs"
"""Default folder of the run folders ``<experiment>/<method>/seed-<n>/``."""

PRETRAINED_DIR = REPO_ROOT / "results" / "pretrained"
"""The shipped policies and agents."""


def is_clone(root: Path = REPO_ROOT) -> bool:
    """Whether ``root`` holds the repository's shipped artefacts (``results/pretrained``)."""
    return (root / "results" / "pretrained").is_dir()


def require_clone(what: str) -> Path:
    """The repository root, or RepositoryNotFound naming ``what`` needs it and how to give it."""
    if is_clone():
        return REPO_ROOT
    where = (f"{ROOT_VARIABLE}={os.environ[ROOT_VARIABLE]} is not a clone of hiqarl"
             if os.environ.get(ROOT_VARIABLE) else
             f"the package runs from {REPO_ROOT}, not from a clone of hiqarl")
    raise RepositoryNotFound(f"{what} is read from the repository, but {where} (no "
                             "results/pretrained): run from a clone installed with pip install "
                             f"-e ., or set {ROOT_VARIABLE} to a clone")


def repo_path(path: str | os.PathLike) -> Path:
    """``path`` itself if absolute, else read from the repository root (which must then be a
    clone: :func:`require_clone`)."""
    path = Path(path)
    return path if path.is_absolute() else require_clone(str(path)) / path


def shown_path(path: str | os.PathLike) -> str:
    """``path`` relative to the repository when inside it (portable in stored files)."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(REPO_ROOT) if resolved.is_relative_to(REPO_ROOT) else resolved)


def run_dir(runs_dir: str | os.PathLike, experiment: str, method: str, seed: int) -> Path:
    """The run folder ``<runs_dir>/<experiment>/<method>/seed-<seed>/``."""
    return Path(runs_dir) / experiment / method / f"seed-{seed}"
