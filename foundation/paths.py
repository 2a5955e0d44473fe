"""Where the repository is: the one place that resolves it.

Shipped artefacts (the pre-trained locomotion policy, the benchmark adversary) and the default
run folders live under the repository root; relative paths in configs are read from there. The
root is the clone the package runs from (``pip install -e .``), or the clone that the
environment variable ``HIQARL_ROOT`` names.

A package installed elsewhere (``pip install .``) with no ``HIQARL_ROOT`` runs without a clone:
the shipped gait and benchmark adversary are read from acting-only copies installed with the
package (:data:`PACKAGE_DATA_DIR`), each standing for the folder of ``results/pretrained`` it was
made from, and run folders go to ``./runs`` of the working directory (:data:`RUNS_DIR`). What
only a clone holds (the paper's stored results, the other shipped folders) is refused in one
line (:func:`require_clone`).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from foundation.errors import CheckpointError, ConfigError, RepositoryNotFound

ROOT_VARIABLE = "HIQARL_ROOT"
"""The environment variable naming a clone of the repository."""


def _root() -> Path:
    named = os.environ.get(ROOT_VARIABLE)
    return Path(named).expanduser().resolve() if named else Path(__file__).resolve().parent.parent


REPO_ROOT = _root()
"""The repository root (the folder holding ``foundation/``, ``results/``, ``launchers/``)."""

PRETRAINED_DIR = REPO_ROOT / "results" / "pretrained"
"""The shipped policies and agents."""

PACKAGE_DATA_DIR = Path(__file__).resolve().parent / "pretrained"
"""Acting-only copies of ``results/pretrained/locomotion`` and
``results/pretrained/benchmark_adversary``, installed with the package (package data of
``foundation``, the layer every other one may read, beside the one module that resolves them):
what a package installed without a clone reads in their place (:func:`packaged_copy`). Each
holds the files that acting needs and :data:`SOURCE_FILE`; ``COMMAND`` says how they are made."""

SOURCE_FILE = "SOURCE.json"
"""An acting-only copy's record of the folder it was made from (:func:`copy_source`)."""


def is_clone(root: Path = REPO_ROOT) -> bool:
    """Whether ``root`` holds the repository's shipped artefacts (``results/pretrained``)."""
    return (root / "results" / "pretrained").is_dir()


def reads_package_data() -> bool:
    """Whether the package runs without a clone: it is not run from one and ``HIQARL_ROOT``
    names none (a ``HIQARL_ROOT`` that is not a clone is refused, never replaced)."""
    return not is_clone() and not os.environ.get(ROOT_VARIABLE)


RUNS_DIR = Path.cwd() / "runs" if reads_package_data() else REPO_ROOT / "results"
"""Default folder of the experiments: each experiment's folder ``<experiment>/`` holds its run
folders ``<method>/seed-<n>/`` beside its tables and figures. ``results`` of the clone (indexed
by ``results/README.md``), or, without a clone, ``runs`` of the working directory the command
started in."""

RESERVED_EXPERIMENTS = ("pretrained",)
"""Names of folders beside the experiments that no experiment may take: ``pretrained`` holds
the shipped policies and agents (:data:`PRETRAINED_DIR`)."""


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
    clone: :func:`require_clone`); without a clone, a shipped folder the package holds a copy
    of is that copy (:func:`packaged_copy`)."""
    path = Path(path)
    copy = packaged_copy(path)
    if copy is not None:
        return copy
    return path if path.is_absolute() else require_clone(str(path)) / path


def packaged_copy(path: str | os.PathLike) -> Path | None:
    """The acting-only copy in :data:`PACKAGE_DATA_DIR` that stands for ``path`` when the package
    runs without a clone (:func:`reads_package_data`) and ``path`` names a shipped folder
    ``results/pretrained/<name>`` (relative to the repository, or under :data:`PRETRAINED_DIR`)
    of which the package holds one; None otherwise (always in a clone)."""
    if not reads_package_data():
        return None
    named = Path(os.path.normpath(REPO_ROOT / path))
    copy = PACKAGE_DATA_DIR / named.name
    return copy if named.parent == PRETRAINED_DIR and (copy / SOURCE_FILE).is_file() else None


def shipped_folder(path: str | os.PathLike) -> Path:
    """``path`` as given (relative to the working directory), or its acting-only copy where
    :func:`packaged_copy` finds one."""
    return packaged_copy(path) or Path(path)


def copy_source(folder: str | os.PathLike) -> dict[str, Any] | None:
    """What an acting-only copy records of the folder it was made from: ``made_from`` (its
    path in the repository) and ``sha256`` (the hash by which references and stored settings
    name that folder); None for a folder that is no such copy. A copy whose files are not the
    ones it was made with raises :class:`CheckpointError`."""
    record = Path(folder) / SOURCE_FILE
    if not record.is_file():
        return None
    source = json.loads(record.read_text())
    for name, sha in source["files"].items():
        path = Path(folder) / name
        if not path.is_file() or hashlib.sha256(path.read_bytes()).hexdigest() != sha:
            raise CheckpointError(f"{path} is not the file the acting-only copy of "
                                  f"{source['made_from']} was made with: reinstall hiqarl (in "
                                  "a clone, rerun foundation/pretrained/COMMAND)")
    return source


def shown_path(path: str | os.PathLike) -> str:
    """``path`` relative to the repository when inside it (portable in stored files)."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(REPO_ROOT) if resolved.is_relative_to(REPO_ROOT) else resolved)


def run_dir(runs_dir: str | os.PathLike, experiment: str, method: str, seed: int) -> Path:
    """The run folder ``<runs_dir>/<experiment>/<method>/seed-<seed>/``; an experiment named
    for a reserved folder (:data:`RESERVED_EXPERIMENTS`) raises :class:`ConfigError`."""
    if experiment in RESERVED_EXPERIMENTS:
        raise ConfigError(f"--experiment {experiment!r} names the folder of the shipped "
                          f"artefacts; choose another name (not one of {list(RESERVED_EXPERIMENTS)})")
    return Path(runs_dir) / experiment / method / f"seed-{seed}"
