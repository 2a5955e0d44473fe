"""Reward terms of the paper's Table 4 (navigation) and Table 5 (adversary), batched.

Each function returns the unweighted term, shape (N,). The terms are per navigation step; the
environment pays them at every 50 Hz control step scaled by 1/k (k control steps per navigation
step), so that a navigation-level transition's summed reward equals the table's value.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from environments.navigation_config import NavigationEnvConfig


@dataclasses.dataclass
class NavState:
    """Batched quantities the navigation and adversary rewards need (N environments)."""

    position: np.ndarray      # (N, 2) trunk xy, world
    yaw: np.ndarray           # (N,)
    velocity: np.ndarray      # (N, 2) trunk xy velocity, world
    target: np.ndarray        # (N, 2) target xy
    obstacle_y: np.ndarray    # (N,) moving obstacle centre y
    hit_obstacle: np.ndarray  # (N,) bool: robot-obstacle contact this step
    hit_wall: np.ndarray      # (N,) bool: robot-wall contact this step
    to_target: np.ndarray | None = None  # (N, 2) target - position, when the caller has it
    distance: np.ndarray | None = None   # (N,) its norm, likewise


def _to_target(s: NavState) -> np.ndarray:
    return s.target - s.position if s.to_target is None else s.to_target


def _distance(s: NavState) -> np.ndarray:
    return np.linalg.norm(_to_target(s), axis=1) if s.distance is None else s.distance


def wrap_angle(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def moving_to_target(s: NavState, cfg: NavigationEnvConfig) -> np.ndarray:
    unit = _to_target(s) / np.maximum(_distance(s)[:, None], 1e-9)
    return np.sum(unit * s.velocity, axis=1)


def heading(s: NavState, cfg: NavigationEnvConfig) -> np.ndarray:
    to_target = _to_target(s)
    bearing = np.arctan2(to_target[:, 1], to_target[:, 0])
    return np.exp(-np.abs(wrap_angle(s.yaw - bearing)))


def reach_target(s: NavState, cfg: NavigationEnvConfig) -> np.ndarray:
    return (_distance(s) <= cfg.reach_radius).astype(np.float64)


def collision(s: NavState, cfg: NavigationEnvConfig) -> np.ndarray:
    return cfg.obstacle_penalty * s.hit_obstacle + cfg.wall_penalty * s.hit_wall


def stall(s: NavState, cfg: NavigationEnvConfig) -> np.ndarray:
    far = _distance(s) > cfg.reach_radius
    slow = np.linalg.norm(s.velocity, axis=1) < cfg.stall_speed
    return (far & slow).astype(np.float64)


def adversary_tracking(s: NavState, cfg: NavigationEnvConfig) -> np.ndarray:
    return np.exp(-np.abs(s.position[:, 1] - s.obstacle_y))


NAV_TERMS = {f.__name__: f for f in (moving_to_target, heading, reach_target, collision, stall)}
"""Table 4, in the table's order."""


def navigation_terms(s: NavState, cfg: NavigationEnvConfig, scale: float = 1.0
                     ) -> dict[str, np.ndarray]:
    """Weighted Table 4 terms times ``scale``; their sum is the navigation reward."""
    return {name: scale * getattr(cfg.scales, name) * fn(s, cfg) for name, fn in NAV_TERMS.items()}


def adversary_reward(s: NavState, cfg: NavigationEnvConfig, scale: float = 1.0) -> np.ndarray:
    """Table 5 times ``scale``."""
    return scale * cfg.scales.adversary_tracking * adversary_tracking(s, cfg)


def box_rewards(s: NavState, moving_y: np.ndarray, cfg: NavigationEnvConfig,
                scale: float = 1.0) -> np.ndarray:
    """Table 5 times ``scale`` for each moving box at ``moving_y`` (N, n_moving): column j is
    the reward of box j's own transition, exp(-|y_robot - y_j|) weighted; column 0 is
    :func:`adversary_reward` when ``s.obstacle_y`` is box 0's y."""
    return (scale * cfg.scales.adversary_tracking
            * np.exp(-np.abs(s.position[:, 1:2] - moving_y)))
