"""Run folders: the saved resolved config, git commit and package versions, log and ``done.json``."""
from __future__ import annotations

import contextlib
import csv
import fcntl
import json
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from foundation.atomic_io import atomic_write, atomic_write_json
from foundation.config import from_dict, to_dict
from foundation.errors import CheckpointError, ConfigError, RunLockedError
from foundation.paths import REPO_ROOT

PACKAGES = ("hiqarl", "mushroom-rl", "mujoco", "mujoco-menagerie", "torch", "numpy", "scipy",
            "gymnasium", "matplotlib")


def git_commit(repo: str | os.PathLike | None = None) -> str:
    """The checked-out commit (with ``-dirty`` when the tree has changes), or ``unknown``."""
    repo = Path(repo) if repo else REPO_ROOT
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo,
                               capture_output=True, text=True, check=True).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def package_versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_run_metadata(folder: str | os.PathLike, config: dict[str, Any],
                       command: list[str] | None = None) -> None:
    """Save ``config.json`` (resolved config) and ``run_info.json`` (commit, versions, command)."""
    folder = Path(folder)
    atomic_write_json(folder / "config.json", config)
    atomic_write_json(folder / "run_info.json", {
        "git_commit": git_commit(),
        "versions": package_versions(),
        "command": command if command is not None else sys.argv,
    })


class RunFolder:
    """One run folder: its config (a run of another config is refused), checkpoint, CSV log
    (rows newer than the checkpoint being resumed are dropped) and ``done.json``."""

    def __init__(self, path: str | os.PathLike, config: Any, log_fields: list[str],
                 extendable: tuple[str, ...] = (), ignore: tuple[str, ...] = ()):
        self.path = Path(path)
        self.ignore = ignore
        """Top-level config keys this run never reads: a stored run may differ there."""
        self.config = config
        self.log_fields = list(log_fields)
        self.checkpoint = self.path / "checkpoint.pkl"
        self.log = self.path / "log.csv"
        self.done = self.path / "done.json"
        self.extendable = extendable
        self.needs_extension = False
        """The stored run has a smaller budget in an extendable key (see :meth:`extend`)."""
        self._refuse_other_config()

    def extend(self, command: list[str] | None = None) -> None:
        """Continue this run to a longer budget: only the ``extendable`` keys may differ from
        the stored config, and only upwards; the stored config is replaced and the run is no
        longer finished (it resumes from its last checkpoint)."""
        saved = self.path / "config.json"
        old = to_dict(from_dict(type(self.config), json.loads(saved.read_text())))
        new = to_dict(self.config)
        for key in self.ignore:
            old[key] = new[key]
        for key in self.extendable:
            if new[key] < old[key]:
                raise ConfigError(f"extending {self.path}: {key}={new[key]} is below the stored "
                                  f"{old[key]}")
            old[key] = new[key]
        if old != new:
            raise ConfigError(f"extending {self.path} may only raise {list(self.extendable)}; "
                              f"other keys differ: {config_diff(old, new)}")
        atomic_write_json(saved, new)
        if self.done.exists():
            self.done.unlink()

    def _refuse_other_config(self) -> None:
        saved = self.path / "config.json"
        if not saved.exists():
            return
        cls = type(self.config)
        try:
            old = from_dict(cls, json.loads(saved.read_text()))
        except (ConfigError, ValueError) as err:
            raise CheckpointError(f"{saved} is not a {cls.__name__}: {err}") from err
        old_d, new_d = to_dict(old), to_dict(self.config)
        for key in self.ignore:
            old_d.pop(key, None)
            new_d.pop(key, None)
        if old_d != new_d:
            if self.extendable and all(old_d[k] <= new_d[k] for k in self.extendable) and \
                    {k: v for k, v in old_d.items() if k not in self.extendable} == \
                    {k: v for k, v in new_d.items() if k not in self.extendable}:
                self.needs_extension = True
                return
            raise ConfigError(f"{self.path} holds a run of another config "
                              f"({config_diff(old_d, new_d)}); use another run folder or the "
                              "same config")

    @contextlib.contextmanager
    def lock(self):
        """Hold the run folder's writer lock (an advisory ``flock`` on ``.lock``, released when
        the block ends or the process dies); a folder another process holds raises
        :class:`RunLockedError` naming that process."""
        self.path.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
                raise RunLockedError(f"{self.path} is being written by another process (pid "
                                     f"{holder}); wait for it to end or stop it") from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            for stale in self.path.glob(".*.tmp"):  # of a writer killed mid-write
                stale.unlink()
            yield self
        finally:
            os.close(fd)  # closing the descriptor releases the lock

    @property
    def locked(self) -> bool:
        """Whether another process holds the writer lock now (a run still training)."""
        if not (self.path / ".lock").exists():
            return False
        try:
            with self.lock():
                return False
        except RunLockedError:
            return True

    @property
    def finished(self) -> bool:
        return self.done.exists()

    def summary(self) -> dict[str, Any]:
        try:
            summary = json.loads(self.done.read_text())
        except (ValueError, UnicodeDecodeError) as err:
            raise CheckpointError(f"{self.done} is corrupt ({err}); delete it to resume the run "
                                  "from its checkpoint") from None
        if not isinstance(summary, dict):
            raise CheckpointError(f"{self.done} is not a run summary; delete it to resume the "
                                  "run from its checkpoint")
        return summary

    def mark_done(self, summary: dict[str, Any]) -> None:
        atomic_write_json(self.done, summary)

    def append_log(self, row: dict[str, Any]) -> None:
        """Append one row, flushed to disk before the checkpoint that follows it."""
        new = not self.log.exists()
        with open(self.log, "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.log_fields, extrasaction="ignore")
            if new:
                writer.writeheader()
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
            fh.flush()
            os.fsync(fh.fileno())

    def truncate_log(self, iteration: int) -> None:
        """Keep the log rows up to ``iteration`` (the checkpoint being resumed redoes the later
        ones; a row cut short by a kill is dropped). The rows kept must be iterations 1 to
        ``iteration``, one each: a log that lacks some is refused as a damaged run folder."""
        rows = []
        if self.log.exists():
            try:
                with open(self.log, newline="") as fh:
                    for r in csv.DictReader(fh):
                        complete = None not in r and None not in r.values() and \
                            (r.get("iteration") or "").isdigit()
                        if complete and int(r["iteration"]) <= iteration:
                            rows.append(r)
            except (UnicodeDecodeError, csv.Error) as err:
                raise CheckpointError(f"{self.log} is not a CSV log ({type(err).__name__}: "
                                      f"{err}): the run folder is damaged; restore its log or "
                                      "start the run in a new folder") from None
        found = [int(r["iteration"]) for r in rows]
        if found != list(range(1, iteration + 1)):
            shown = (f"{found[0]}-{found[-1]} ({len(found)} rows)" if found else "none")
            raise CheckpointError(
                f"{self.log} holds iterations {shown} but the checkpoint is at iteration "
                f"{iteration}: the run folder is damaged; restore its log or start the run in a "
                "new folder")
        if not self.log.exists() and iteration == 0:
            return

        def write(tmp: str) -> None:
            with open(tmp, "w", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=self.log_fields)
                writer.writeheader()
                writer.writerows(rows)
        atomic_write(self.log, write)


def config_diff(a: dict, b: dict, prefix: str = "") -> str:
    """The dotted keys whose values differ between two config dicts, ``key: old -> new``."""
    out = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            sub = config_diff(va, vb, prefix + key + ".")
            if sub:
                out.append(sub)
        elif va != vb:
            out.append(f"{prefix}{key}: {va!r} -> {vb!r}")
    return ", ".join(out)
