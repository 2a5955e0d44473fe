"""Velocity-tracking evaluation of a locomotion policy: fall rate and tracking errors.

Episodes of 20 s (1000 steps at 50 Hz); commands resampled every 4 s uniformly in the range the
navigation level commands; no pushes; errors measured from 0.5 s after each command change, against
the command drawn. The ``navigation`` profile draws a command every 0.1 s (the navigation level's
rate) and passes it through the hierarchical agent's rate limiter (:mod:`agents.command_rate`).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from agents.command_rate import CommandRateLimiter
from agents.locomotion_policy import LocomotionPolicy
from environments.locomotion import COMMAND_SLICE, Go1Locomotion
from environments.locomotion_config import CommandRange
from environments.navigation_config import COMMAND_RATE_LIMIT
from foundation.config import ConfigError, require
from hiqarl.vector_core import VectorCore


@dataclasses.dataclass(frozen=True)
class LocomotionEvalConfig:
    """How a locomotion policy is evaluated."""

    episodes: int = 50
    """Number of 20 s episodes."""
    seed: int = 0
    """Seed of the evaluation environments."""
    episode_s: float = 20.0
    """Episode length (s)."""
    command_interval_s: float = 4.0
    """Commands are resampled every this many seconds."""
    settle_s: float = 0.5
    """Errors are measured from this long after each command change."""
    commands: CommandRange = CommandRange()
    """Command range: vx in [-0.8, 0.8] m/s, vy in [-0.4, 0.4] m/s, wz in [-1, 1] rad/s."""
    pushes: bool = False
    """Whether the training pushes stay on during evaluation."""
    max_envs: int = 64
    """Episodes run in parallel."""
    limit_command_rate: bool = False
    """Pass the commands through the rate limiter before the policy sees them."""
    command_rate_limit: tuple[float, float, float] = COMMAND_RATE_LIMIT
    """The limiter's vx, vy (m/s^2) and wz (rad/s^2) rates."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.episode_s > 0 and self.command_interval_s > 0 and self.settle_s >= 0,
                "episode_s and command_interval_s must be > 0, settle_s >= 0")


def evaluate_locomotion(policy: LocomotionPolicy, cfg: LocomotionEvalConfig) -> dict[str, Any]:
    """Run the evaluation; returns the metrics and the first episode's velocity traces."""
    cfg.validate()
    trained = policy.env_config
    if not trained.commands.contains(cfg.commands):
        raise ConfigError(f"evaluation command range {cfg.commands} exceeds the range the policy "
                          f"was trained for {trained.commands}")
    rand = dataclasses.replace(trained.randomization, command_interval_s=cfg.command_interval_s,
                               zero_command_prob=0.0,
                               push_velocity=trained.randomization.push_velocity if cfg.pushes else 0.0)
    dt = trained.sim.control_dt
    env_cfg = dataclasses.replace(trained, commands=cfg.commands, randomization=rand,
                                  horizon=int(round(cfg.episode_s / dt)))
    n_envs = min(cfg.episodes, cfg.max_envs)
    env = (_RateLimitedCommands(env_cfg, cfg.command_rate_limit, n_envs=n_envs, seed=cfg.seed)
           if cfg.limit_command_rate else Go1Locomotion(env_cfg, n_envs=n_envs, seed=cfg.seed))
    env.penalty_factor_override = 1.0
    core = VectorCore(policy, env)
    dataset, info = core.evaluate(n_episodes=cfg.episodes, get_env_info=True)
    return tracking_metrics(dataset, info, dt, cfg.settle_s)


PROFILES: dict[str, LocomotionEvalConfig] = {
    "default": LocomotionEvalConfig(),
    # the commands the navigation level can send: a new one every 0.1 s (its 10 Hz)
    "navigation": LocomotionEvalConfig(episodes=100, command_interval_s=0.1, settle_s=0.0),
}
"""Command schedules; either may go through the rate limiter (``limit_command_rate``)."""


class _RateLimitedCommands(Go1Locomotion):
    """The locomotion task whose observation carries the drawn commands after the rate limiter
    (the metrics compare with the drawn ones)."""

    def __init__(self, config, rate: tuple[float, float, float], n_envs: int, seed: int):
        self._limiter = CommandRateLimiter(rate, config.sim.control_dt, n_envs)
        super().__init__(config, n_envs=n_envs, seed=seed)

    def reset_all(self, mask: np.ndarray | None = None) -> np.ndarray:
        rows = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self._limiter.command[rows] = 0.0  # from rest
        return super().reset_all(mask)

    def _observe(self) -> np.ndarray:
        obs = super()._observe()
        obs[:, COMMAND_SLICE] = self._limiter(self.command)
        return obs


def tracking_metrics(dataset: list[tuple], info: dict[str, list], dt: float,
                     settle_s: float) -> dict[str, Any]:
    """Fall rate and tracking errors from an evaluation dataset (episodes contiguous)."""
    last = np.array([s[5] for s in dataset])
    absorbing = np.array([s[4] for s in dataset])
    ends = np.flatnonzero(last)
    lin_vel, ang_vel = np.array(info["lin_vel"]), np.array(info["ang_vel"])
    command, age = np.array(info["command"]), np.array(info["command_age"])
    settled = age * dt > settle_s + 1e-9
    lin_err = np.linalg.norm(lin_vel[:, :2] - command[:, :2], axis=1)
    yaw_err = np.abs(ang_vel[:, 2] - command[:, 2])
    starts = np.concatenate([[0], ends[:-1] + 1])
    first = slice(starts[0], ends[0] + 1)
    return {
        "episodes": int(len(ends)),
        "fall_rate": float(np.mean(absorbing[ends])),
        "lin_vel_error": float(lin_err[settled].mean()),
        "yaw_rate_error": float(yaw_err[settled].mean()),
        "vx_error": float(np.abs(lin_vel[settled, 0] - command[settled, 0]).mean()),
        "vy_error": float(np.abs(lin_vel[settled, 1] - command[settled, 1]).mean()),
        "mean_episode_length_s": float(np.mean(ends - starts + 1) * dt),
        "mean_return": float(np.mean([sum(s[2] for s in dataset[a:b + 1])
                                      for a, b in zip(starts, ends)])),
        "trace": {"t": (np.arange(ends[0] + 1) * dt).tolist(),
                  "command": command[first].tolist(), "lin_vel": lin_vel[first].tolist(),
                  "ang_vel": ang_vel[first].tolist()},
    }


def plot_trace(trace: dict[str, list], path: str) -> None:
    """Commanded against achieved vx, vy and wz for one episode."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.array(trace["t"])
    cmd, v, w = np.array(trace["command"]), np.array(trace["lin_vel"]), np.array(trace["ang_vel"])
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for ax, label, achieved, commanded in ((axes[0], "vx [m/s]", v[:, 0], cmd[:, 0]),
                                           (axes[1], "vy [m/s]", v[:, 1], cmd[:, 1]),
                                           (axes[2], "wz [rad/s]", w[:, 2], cmd[:, 2])):
        ax.plot(t, achieved, lw=1.0, label="achieved")
        ax.plot(t, commanded, lw=1.5, ls="--", color="k", label="commanded")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Go1 locomotion policy: commanded vs achieved velocity (one episode)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
