"""Single-file, atomic checkpoints of a MushroomRL agent plus the trainer's own state."""
from __future__ import annotations

import copy

import contextlib
import functools
import io
import os
import pickle
import random
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
from mushroom_rl.core import Agent

from foundation.atomic_io import atomic_write
from foundation.errors import CheckpointError


def agent_to_bytes(agent: Agent, full_save: bool = True) -> bytes:
    """The agent's MushroomRL zip archive as bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "agent.msh"
        agent.save(path, full_save=full_save)
        return path.read_bytes()


@contextlib.contextmanager
def _pickled_torch_objects():
    """MushroomRL 1.10 stores whole torch modules and optimisers and loads them with a plain
    ``torch.load``, which torch >= 2.6 refuses by default (weights_only). Allow full unpickling
    while one of our own archives is read: like any pickle, only load checkpoints you trust."""
    original = torch.load
    torch.load = functools.partial(original, weights_only=False)
    try:
        yield
    finally:
        torch.load = original


def agent_from_bytes(blob: bytes) -> Agent:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "agent.msh"
        path.write_bytes(blob)
        with _pickled_torch_objects():
            return Agent.load(path)


def rng_state() -> dict[str, Any]:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(),
            "python": random.getstate()}


def set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def save_checkpoint(path: str | os.PathLike, agents: dict[str, Agent], state: dict[str, Any]) -> None:
    """Write agents (full MushroomRL saves) and ``state`` to one file, atomically."""
    payload = {"agents": {name: agent_to_bytes(a) for name, a in agents.items()},
               "state": state, "rng": rng_state()}

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            pickle.dump(payload, fh, protocol=pickle.HIGHEST_PROTOCOL)
    atomic_write(path, write)


def load_checkpoint(path: str | os.PathLike, restore_rng: bool = True
                    ) -> tuple[dict[str, Agent], dict[str, Any]]:
    """Read a checkpoint written by :func:`save_checkpoint`; a damaged file raises CheckpointError."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        with open(path, "rb") as fh:
            payload = pickle.load(fh)
        shape = _not_a_checkpoint(payload)
        if shape:
            raise CheckpointError(f"checkpoint {path} is not a hiqarl checkpoint: {shape}")
        agents = _Contents(path, "agent", {name: agent_from_bytes(blob)
                                           for name, blob in payload["agents"].items()})
        state = _Contents(path, "state entry", payload["state"])
        if restore_rng:
            set_rng_state(payload["rng"])
    except (pickle.UnpicklingError, EOFError, KeyError, zipfile.BadZipFile, ValueError,
            AttributeError, TypeError, IndexError, io.UnsupportedOperation) as err:
        raise CheckpointError(f"checkpoint {path} is corrupt or not a hiqarl checkpoint: "
                              f"{type(err).__name__}: {err}") from err
    return agents, state


def _not_a_checkpoint(payload: Any) -> str:
    """What keeps an unpickled ``payload`` from being one :func:`save_checkpoint` wrote, or ''."""
    if not isinstance(payload, dict):
        return f"it holds a {type(payload).__name__}, not a dict"
    if not isinstance(payload.get("agents"), dict) or not payload["agents"]:
        return "it holds no agents"
    if not all(isinstance(blob, bytes) for blob in payload["agents"].values()):
        return "its agents are not saved agents"
    if not isinstance(payload.get("state"), dict):
        return "it holds no trainer state"
    rng = payload.get("rng")
    if not (isinstance(rng, dict) and {"torch", "numpy", "python"} <= set(rng)):
        return "it holds no random-generator state"
    return ""


class _Contents(dict):
    """A checkpoint's agents or state: a name it lacks raises CheckpointError naming the file
    (a checkpoint of another kind of run), not KeyError."""

    def __init__(self, path: Path, what: str, items: dict):
        super().__init__(items)
        self._path, self._what = path, what

    def __missing__(self, key: str):
        raise CheckpointError(f"checkpoint {self._path} holds no {self._what} {key!r} (it holds "
                              f"{sorted(self)}): it is not a checkpoint of this run")


def save_agent(path: str | os.PathLike, agent: Agent) -> None:
    """An agent as MushroomRL saves it without ``full_save`` (no replay memory's contents),
    atomically."""
    blob = agent_to_bytes(agent, full_save=False)
    atomic_write(path, lambda tmp: Path(tmp).write_bytes(blob))


def load_saved_agent(folder: str | os.PathLike, role: str) -> Agent:
    """The agent saved in ``folder``: its ``agent.msh`` (an exported agent, e.g. the benchmark
    adversary); or, of a training run, its ``<role>.msh`` (``role``: 'protagonist' or
    'adversary', saved when the run finished), else its ``checkpoint.pkl``'s ``role``."""
    path = Path(folder)
    for name in ("agent.msh", f"{role}.msh"):
        if (path / name).is_file():
            try:
                return agent_from_bytes((path / name).read_bytes())
            except (pickle.UnpicklingError, EOFError, KeyError, zipfile.BadZipFile, ValueError,
                    AttributeError, TypeError) as err:
                raise CheckpointError(f"{path / name} is corrupt or not a saved agent: "
                                      f"{type(err).__name__}: {err}") from err
    if (path / "checkpoint.pkl").is_file():
        return load_checkpoint(path / "checkpoint.pkl", restore_rng=False)[0][role]
    raise CheckpointError(f"{folder} holds neither agent.msh, {role}.msh nor a run's "
                          "checkpoint.pkl")


def copy_without(obj: Any, names: tuple[str, ...]) -> Any:
    """A deep copy of ``obj`` whose attributes ``names`` are None; they are never copied (a
    replay memory of a million rows costs nothing here)."""
    held = {n: obj.__dict__[n] for n in names if n in obj.__dict__}
    obj.__dict__.update(dict.fromkeys(held))
    try:
        return copy.deepcopy(obj)
    finally:
        obj.__dict__.update(held)
