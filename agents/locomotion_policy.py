"""The frozen low-level locomotion policy: export after training, load for evaluation/navigation.

A policy folder holds ``policy.msh`` (the MushroomRL PPO agent with its observation normaliser),
``env_config.json`` (the :class:`LocomotionEnvConfig` it was trained with: simulation options and
command range, checked at deployment) and ``train_log.csv``. The package's acting-only copy of
the shipped folder (:data:`foundation.paths.PACKAGE_DATA_DIR`, read where no clone is) holds the
two files with the PPO agent's value network and optimiser left out: it acts as the shipped
folder does, and is named by that folder's path and hash.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import torch
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy

from environments.go1_model import Go1SimConfig
from environments.locomotion_config import CommandRange, LocomotionEnvConfig
from foundation.atomic_io import atomic_write, atomic_write_json
from foundation.checkpoint import CheckpointError, agent_from_bytes, agent_to_bytes
from foundation.config import ConfigError, from_dict, to_dict
from foundation.paths import (
    PRETRAINED_DIR,
    copy_source,
    repo_path,
    require_clone,
    shipped_folder,
    shown_path,
)

POLICY_FILE = "policy.msh"
CONFIG_FILE = "env_config.json"


def export_policy(agent: Agent, env_cfg: LocomotionEnvConfig, directory: str | Path,
                  train_log: str | Path | None = None) -> Path:
    """Write a policy folder (each file atomically) and return its path."""
    directory = Path(directory)
    blob = agent_to_bytes(agent, full_save=False)

    def write_blob(tmp: str) -> None:
        Path(tmp).write_bytes(blob)
    atomic_write(directory / POLICY_FILE, write_blob)
    atomic_write_json(directory / CONFIG_FILE, to_dict(env_cfg))
    if train_log is not None and Path(train_log).exists():
        atomic_write(directory / "train_log.csv", lambda tmp: shutil.copyfile(train_log, tmp))
    return directory


class _MeanPolicy(Policy):
    """The mean action of a Gaussian torch policy (deterministic deployment)."""

    def __init__(self, gaussian_policy):
        self._gaussian = gaussian_policy
        self._add_save_attr(_gaussian="mushroom")

    def draw_action(self, state: np.ndarray) -> np.ndarray:
        mean = self.__dict__.get("_mean") or self._mean_function()
        with torch.inference_mode():
            mu = mean(torch.as_tensor(np.asarray(state), dtype=torch.float32))
        return mu.numpy().astype(np.float64)

    def _mean_function(self):
        """The policy network's pass (found once). nn.Linear's ops, not MLP.act: navigation
        calls it with 1 row, where MKL's transposed-weight kernel rounds differently."""
        network = getattr(getattr(getattr(self._gaussian, "_mu", None), "model", None),
                          "network", None)
        if hasattr(network, "infer"):  # the same ops without nn.Module's call machinery
            mean = network.infer
        elif hasattr(self._gaussian, "mean_t"):  # the network alone, no covariance factor
            mean = self._gaussian.mean_t
        else:
            mean = self._mean_of_distribution
        self.__dict__["_mean"] = mean  # a bound method: copies of the policy rebind it
        return mean

    def _mean_of_distribution(self, s: torch.Tensor) -> torch.Tensor:
        return self._gaussian.get_mean_and_chol(s)[0]

    def reset(self) -> None:
        pass


@dataclasses.dataclass(frozen=True)
class PolicyReference:
    """Where a loaded policy folder is, and a hash of its content: what an agent that drives
    the gait stores in place of a copy of it (:class:`agents.hierarchical.HierarchicalNavigationAgent`)."""

    path: str
    """The folder, relative to the repository when inside it (else absolute)."""
    sha256: str
    """SHA-256 of the folder's ``policy.msh`` and ``env_config.json`` (:func:`folder_hash`)."""

    @classmethod
    def of(cls, directory: str | Path) -> "PolicyReference":
        """The reference to ``directory``; an acting-only copy is named by the folder it was
        made from (it acts as that folder does), so agents that drive it load in a clone too."""
        source = copy_source(directory)
        if source is not None:
            return cls(source["made_from"], source["sha256"])
        return cls(shown_path(directory), folder_hash(directory))

    def load(self) -> "LocomotionPolicy":
        """The policy the reference names (without a clone, the package's acting-only copy of a
        shipped folder, accepted when the hash it records of that folder is the reference's); a
        missing folder, or one whose content has changed since the agent was saved, raises
        :class:`CheckpointError`."""
        directory = repo_path(self.path)
        if not (directory / POLICY_FILE).is_file():
            raise CheckpointError(f"the agent drives the locomotion policy {self.path}, which "
                                  f"holds no {POLICY_FILE}")
        found = PolicyReference.of(directory).sha256
        if found != self.sha256:
            raise CheckpointError(f"the locomotion policy {self.path} has changed since the agent "
                                  f"was saved (sha256 {found[:12]}, saved with {self.sha256[:12]})")
        return LocomotionPolicy.load(directory)


def folder_hash(directory: str | Path) -> str:
    """SHA-256 over a policy folder's ``policy.msh`` and ``env_config.json``, each file's name
    and length first (so no two folders hash alike by moving bytes between files)."""
    digest = hashlib.sha256()
    for name in (POLICY_FILE, CONFIG_FILE):
        blob = (Path(directory) / name).read_bytes()
        digest.update(f"{name}:{len(blob)}:".encode())
        digest.update(blob)
    return digest.hexdigest()


class LocomotionPolicy(Agent):
    """Deterministic, frozen PPO locomotion policy as a MushroomRL ``Agent`` (``fit`` refuses).

    ``draw_action`` takes preprocessed observations (as a ``Core`` gives them); :meth:`act` takes
    raw observations of :class:`Go1Locomotion` (``(57,)`` or ``(N, 57)``), as the navigation level
    calls it.
    """

    reference: PolicyReference | None = None
    """The folder it was loaded from (:meth:`load`); None for a policy built in memory."""

    def __init__(self, ppo_agent: Agent, env_config: LocomotionEnvConfig):
        super().__init__(ppo_agent.mdp_info, _MeanPolicy(ppo_agent.policy))
        self.env_config = env_config
        self._add_save_attr(env_config="pickle", reference="pickle")
        for pre in ppo_agent.preprocessors:
            if hasattr(pre, "learning"):
                pre.learning = False
            self.add_preprocessor(pre)

    def fit(self, dataset, **info):
        raise RuntimeError("LocomotionPolicy is frozen; train with launchers/train_locomotion.py")

    def act(self, raw_obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(raw_obs, dtype=np.float64)
        for pre in self.preprocessors:
            obs = pre(obs)
        return self.draw_action(obs)

    @classmethod
    def load(cls, directory: str | Path) -> "LocomotionPolicy":
        """Load a policy folder (without a clone, a shipped one from the package's acting-only
        copy); a missing or damaged file raises :class:`CheckpointError`."""
        directory = shipped_folder(directory)
        policy = cls(*load_trained_agent(directory))
        policy.reference = PolicyReference.of(directory)
        return policy

    def check_compatible(self, sim: Go1SimConfig, commands: CommandRange | None = None) -> None:
        """Refuse deployment with other simulation options or a wider command range."""
        if sim != self.env_config.sim:
            diffs = [f"{k}: policy {v!r} vs env {getattr(sim, k)!r}"
                     for k, v in to_dict(self.env_config.sim).items()
                     if to_dict(sim)[k] != v]
            raise ConfigError("locomotion policy was trained with other simulation options: "
                              + ", ".join(diffs))
        if commands is not None and not self.env_config.commands.contains(commands):
            raise ConfigError(f"command range {commands} exceeds the range the locomotion policy "
                              f"was trained for {self.env_config.commands}")


def load_trained_agent(directory: str | Path) -> tuple[Agent, LocomotionEnvConfig]:
    """The PPO agent of a policy folder as trained (stochastic policy, normaliser still
    learning) and its environment config; a missing or damaged file raises
    :class:`CheckpointError`. The agent of an acting-only copy (:func:`shipped_folder`) acts
    and cannot learn: it has no value network."""
    directory = shipped_folder(directory)
    if not directory.is_dir() and directory.resolve().is_relative_to(PRETRAINED_DIR):
        require_clone(f"the shipped locomotion policy {directory.name}")
    policy_path, config_path = directory / POLICY_FILE, directory / CONFIG_FILE
    for path in (policy_path, config_path):
        if not path.is_file():
            raise CheckpointError(f"locomotion policy folder {directory} lacks {path.name} "
                                  f"(expected {POLICY_FILE} and {CONFIG_FILE})")
    try:
        env_cfg = from_dict(LocomotionEnvConfig, json.loads(config_path.read_text()))
    except (ValueError, ConfigError) as err:
        raise CheckpointError(f"{config_path} is not a locomotion config: {err}") from err
    try:
        agent = agent_from_bytes(policy_path.read_bytes())
    except Exception as err:  # zipfile / pickle / torch errors of a corrupt file
        raise CheckpointError(f"{policy_path} is corrupt or not a MushroomRL agent: "
                              f"{type(err).__name__}: {err}") from err
    return agent, env_cfg
