"""SAC hyper-parameters (Table 2) and the choice of implementation that learns with them."""
from __future__ import annotations

import dataclasses
import math
import os
import shutil
from typing import ClassVar, Literal

from foundation.config import require

LEARNERS = ("fast", "stock")
"""``fast``: :class:`agents.fast_sac.FastSAC`; ``stock``: MushroomRL's SAC (:mod:`agents.sac`)."""


@dataclasses.dataclass(frozen=True)
class SACConfig:
    """SAC hyper-parameters; Table 2 values where the paper gives them."""

    batch_size: int = 256
    """Table 2 'batch'."""
    max_replay_size: int = 1_000_000
    """Table 2 'max replay buffer'."""
    warmup_transitions: int = 3000
    """Table 2 'warmup transitions': the actor is trained once this many are stored."""
    initial_replay_size: int = 1000
    """Transitions stored before the critic starts fitting (not in the paper)."""
    tau: float = 0.005
    """Table 2 Polyak coefficient."""
    lr_alpha: float = 3e-4
    """Table 2 'learning rate entropy' (the temperature is learned: Table 2 'learned entropy')."""
    actor_lr: float = 3e-4
    """Table 2 'learning rate policy'."""
    critic_lr: float = 3e-4
    """Table 2 'learning rate critic'."""
    log_std_min: float = -20.0
    """Table 2 policy log-std bounds."""
    log_std_max: float = 2.0
    """Table 2 policy log-std bounds."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden layers of actor and critics (not in the paper)."""
    learner: Literal["fast", "stock"] = "stock"
    """Implementation: ``fast`` (FastSAC, the same update in fused networks) or ``stock``
    (MushroomRL's SAC). Training runs default to ``fast`` (their configs set it; learning
    parity on this task: docs/performance.md); the best response and the benchmark adversary
    keep this default, with which their stored results were made."""
    compile: bool = True
    """FastSAC only: its update through ``torch.compile`` (needs a C++ compiler)."""
    bf16: bool = False
    """FastSAC only: hidden layers in bfloat16 (fast only on CPUs with AMX)."""

    STORED_WITHOUT: ClassVar[dict[str, str]] = {"learner": "stock"}
    """A stored config without ``learner`` predates the field: its run used stock SAC."""

    def validate(self) -> None:
        require(self.batch_size >= 1, f"batch_size={self.batch_size} must be >= 1")
        require(1 <= self.initial_replay_size <= self.max_replay_size,
                "initial_replay_size must be in [1, max_replay_size]")
        require(0 < self.tau <= 1, f"tau={self.tau} must be in (0, 1]")
        require(self.log_std_min < self.log_std_max, "log_std_min must be < log_std_max")
        for name in ("actor_lr", "critic_lr", "lr_alpha"):
            value = getattr(self, name)
            require(math.isfinite(value) and value > 0,
                    f"{name}={value} must be a finite positive learning rate")
        require(self.learner in LEARNERS,
                f"learner={self.learner!r} unknown; allowed: {', '.join(LEARNERS)}")
        require(not (self.learner == "fast" and self.compile) or _has_cxx_compiler(),
                "compile=true needs a C++ compiler (torch.compile builds CPU kernels with it); "
                "install g++ or set protagonist.compile=false adversary.compile=false")


def _has_cxx_compiler() -> bool:
    """A compiler torch.compile's CPU backend can call (``CXX``, else g++, c++ or clang++)."""
    return any(shutil.which(n) for n in (os.environ.get("CXX", ""), "g++", "c++", "clang++") if n)
