"""Atomic writes: a reader never sees a partial file or folder, a crash leaves the old one."""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable


def atomic_write(path: str | os.PathLike, writer: Callable[[str], None]) -> None:
    """Call ``writer(tmp_path)`` then rename onto ``path``: readers never see a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        writer(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would create it, not mkstemp's 0600
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    def write(tmp: str) -> None:
        with open(tmp, "w") as fh:
            fh.write(text)
    atomic_write(path, write)


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def atomic_write_folder(path: str | os.PathLike, writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_folder)`` on a new, empty sibling folder of ``path``, then put that
    folder in place of ``path``: a crash, a full disk or any error while ``writer`` runs leaves
    ``path`` as it was (absent, or the complete former folder), never half-written, and no
    temporary folder behind. The files of a former ``path`` that ``writer`` does not write stay
    (hard-linked, or copied, into the new folder before the swap).

    The swap is two renames, the former folder aside and the new one in its place; a crash
    between them leaves both complete as hidden siblings, and the next call puts the former one
    back before it starts. Temporaries of a writer killed earlier (``.<name>.*.tmp``) go."""
    path = Path(path)
    parent = path.parent
    parent.mkdir(parents=True, exist_ok=True)
    aside = sorted(parent.glob(f".{path.name}.*.old"))
    if aside and not path.exists():  # killed between the two renames
        os.rename(aside.pop(), path)
    for stale in aside + sorted(parent.glob(f".{path.name}.*.tmp")):
        shutil.rmtree(stale, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # as mkdir would create it, not mkdtemp's 0700
        writer(tmp)
        if path.is_dir():
            _keep_others(path, tmp)
        for folder, _, files in os.walk(tmp):
            for name in files:
                with open(os.path.join(folder, name), "rb") as fh:
                    os.fsync(fh.fileno())
        if path.exists():
            old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.", suffix=".old"))
            os.rename(path, old)  # onto the empty folder mkdtemp made
            os.rename(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _keep_others(former: Path, new: Path) -> None:
    """Link (or copy) into ``new`` every file of ``former`` that ``new`` lacks."""
    for folder, _, files in os.walk(former):
        target = new / Path(folder).relative_to(former)
        for name in files:
            if not (target / name).exists():
                target.mkdir(parents=True, exist_ok=True)
                try:
                    os.link(Path(folder) / name, target / name)
                except OSError:
                    shutil.copy2(Path(folder) / name, target / name)


def atomic_save_figure(fig: Any, out_dir: str | os.PathLike, name: str) -> list[Path]:
    """Write the matplotlib figure ``fig`` as ``name``.png and .pdf in ``out_dir`` (each
    atomically), close it, return the paths."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    paths = []
    for ext in ("png", "pdf"):
        path = Path(out_dir) / f"{name}.{ext}"
        atomic_write(path, lambda tmp, e=ext: fig.savefig(tmp, format=e, dpi=130))
        paths.append(path)
    plt.close(fig)
    return paths


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
