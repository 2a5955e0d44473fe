"""Reward terms of the paper's Table 3, each a small function of a batched :class:`LocoState`.

Every function returns the *unweighted* term, shape (N,); :func:`reward_terms` applies the weights
of :class:`RewardScales`, the penalty schedule and the overall 0.02 scale, and returns every weighted
term by name so that each one can be logged.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from environments.locomotion_config import RewardConfig


@dataclasses.dataclass
class LocoState:
    """Batched quantities the reward needs (N environments)."""

    lin_vel: np.ndarray        # (N, 3) trunk velocity in the body frame (velocimeter)
    ang_vel: np.ndarray        # (N, 3) trunk angular velocity in the body frame (gyro)
    gravity: np.ndarray        # (N, 3) gravity direction in the body frame
    height: np.ndarray         # (N,) trunk height above the floor
    joint_pos: np.ndarray      # (N, 12)
    joint_acc: np.ndarray      # (N, 12)
    torques: np.ndarray        # (N, 12) actuator forces
    action: np.ndarray         # (N, 12) current normalised action
    last_action: np.ndarray    # (N, 12) previous normalised action
    first_contact: np.ndarray  # (N, 4) bool: touch-down this step
    air_time: np.ndarray       # (N, 4) swing time (s) so far, read at touch-down
    contact: np.ndarray        # (N, 4) bool, order FR, FL, RR, RL
    self_collision: np.ndarray  # (N,) bool
    command: np.ndarray        # (N, 3) vx, vy, wz
    joint_low: np.ndarray      # (12,) joint range
    joint_high: np.ndarray     # (12,)

    @classmethod
    def concatenate(cls, states: "list[LocoState] | tuple[LocoState, ...]") -> "LocoState":
        """The states of many batches as one batch, rows in order (joint ranges are shared)."""
        shared = ("joint_low", "joint_high")
        return cls(**{f.name: (getattr(states[0], f.name) if f.name in shared else
                               np.concatenate([getattr(s, f.name) for s in states]))
                      for f in dataclasses.fields(cls)})


def _row_norm(x: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(x, axis=1)`` bit for bit, without its dispatch (called every step)."""
    return np.sqrt(np.add.reduce(x * x, axis=1))


def tracking_lin_vel(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    err = _row_norm(s.lin_vel[:, :2] - s.command[:, :2])
    return np.exp(-err / cfg.sigma_xy)


def tracking_ang_vel(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.exp(-np.abs(s.ang_vel[:, 2] - s.command[:, 2]) / cfg.sigma_z)


def height(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.abs(s.height - cfg.target_height)


def self_collision(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return s.self_collision.astype(np.float64)


def joint_limit(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return ((s.joint_pos > s.joint_high) | (s.joint_pos < s.joint_low)).sum(axis=1, dtype=np.float64)


def orientation(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.sum(s.gravity[:, :2] ** 2, axis=1)


def ang_vel_xy(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.sum(s.ang_vel[:, :2] ** 2, axis=1)


def lin_vel_z(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return s.lin_vel[:, 2] ** 2


def torques(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.sum(s.torques ** 2, axis=1)


def dof_acc(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.sum(s.joint_acc ** 2, axis=1)


def action_rate(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    return np.sum((s.last_action - s.action) ** 2, axis=1)


def feet_air_time(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    # Resolves the table's sign: rewards swings longer than the target at touch-down (legged_gym).
    rew = np.sum((s.air_time - cfg.air_time_target) * s.first_contact, axis=1)
    moving = _row_norm(s.command[:, :2]) > cfg.min_command_for_air_time
    return rew * moving


def feet_symmetry(s: LocoState, cfg: RewardConfig) -> np.ndarray:
    c = s.contact.astype(np.float64)  # FR, FL, RR, RL
    return np.abs(c[:, 1] - c[:, 2]) + np.abs(c[:, 0] - c[:, 3])


TERMS = {f.__name__: f for f in (tracking_lin_vel, tracking_ang_vel, height, self_collision,
                                  joint_limit, orientation, ang_vel_xy, lin_vel_z, torques, dof_acc,
                                  action_rate, feet_air_time, feet_symmetry)}
"""Table 3, in the table's order."""


def reward_terms(s: LocoState, cfg: RewardConfig, penalty_factor: float = 1.0) -> dict[str, np.ndarray]:
    """Weighted, scheduled and 0.02-scaled terms; their sum is the reward (Table 3)."""
    out = {}
    for name, fn in TERMS.items():
        weight = getattr(cfg.scales, name)
        if weight == 0.0:
            out[name] = np.zeros(len(s.height))
            continue
        factor = penalty_factor if weight < 0 else 1.0
        out[name] = cfg.total_scale * factor * weight * fn(s, cfg)
    return out
