"""What one control step of the navigation task tells the core: a typed record, not ``info`` keys.

:meth:`environments.navigation.Go1Navigation.step_all` returns one :class:`NavigationStep` whose
fields hold every environment's values (first axis: environment); the single-environment
``step`` returns :meth:`NavigationStep.row` of it.
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from environments.navigation_rewards import NAV_TERMS


@dataclasses.dataclass(frozen=True)
class NavigationStep:
    """Outcome flags, rewards and poses of one control step (batched, or one row)."""

    TERM_NAMES: ClassVar[tuple[str, ...]] = tuple(NAV_TERMS)
    """Column order of :attr:`reward_terms`: the weighted terms of Table 4."""

    reached: np.ndarray
    """The trunk is within the reach radius of the target."""
    hit_obstacle: np.ndarray
    """The robot touches an obstacle (moving or static)."""
    hit_moving_obstacle: np.ndarray
    """The robot touches the moving (adversary's) obstacle, or one of them."""
    hit_wall: np.ndarray
    """The robot touches a wall."""
    fell: np.ndarray
    """The robot fell (height or tilt): the episode ends."""
    timeout: np.ndarray
    """The horizon is reached without an absorbing state."""
    success: np.ndarray
    """Reached the target at some step of the episode, with no collision and no fall so far."""
    distance: np.ndarray
    """Distance from the trunk to the target (m)."""
    adversary_reward: np.ndarray
    """The adversary's reward (Table 5) for the first moving box, scaled as the protagonist's
    (1/k per control step); every box's is in :attr:`moving_rewards`."""
    reward_terms: np.ndarray
    """The protagonist's weighted Table 4 terms, :attr:`TERM_NAMES` order (last axis)."""
    position: np.ndarray
    """Trunk x, y in the world frame."""
    obstacle_x: np.ndarray
    """The (first) moving obstacle's lane (its centre x)."""
    obstacle_y: np.ndarray
    """The (first) moving obstacle's centre y."""
    nearest_obstacle: np.ndarray
    """Which box the navigation frame observes as the nearest: 0 the moving one (0 ..
    n_moving - 1 the moving ones), then the static ones in placement order."""
    qpos: np.ndarray
    """The robot's generalised positions (for replay and video)."""
    moving_x: np.ndarray | None = None
    """Every moving box's lane (last axis: box; column 0 is :attr:`obstacle_x`); None in
    records built without it (single-box test doubles)."""
    moving_y: np.ndarray | None = None
    """Every moving box's centre y (column 0 is :attr:`obstacle_y`)."""
    moving_rewards: np.ndarray | None = None
    """Every moving box's Table 5 reward, scaled as :attr:`adversary_reward` (column 0 is it):
    the shared adversary learns from each box's own transition (docs/many_obstacles.md)."""

    @property
    def collided(self) -> np.ndarray:
        """Any collision: an obstacle or a wall."""
        return self.hit_obstacle | self.hit_wall

    @property
    def collision_kind(self) -> str:
        """Of one row: ``moving_obstacle``, ``static_obstacle`` or ``wall`` (several at once: the
        first of these), empty without a collision."""
        return ("moving_obstacle" if self.hit_moving_obstacle else
                "static_obstacle" if self.hit_obstacle else "wall" if self.hit_wall else "")

    def row(self, i: int) -> NavigationStep:
        """The record of environment ``i`` alone."""
        return NavigationStep(**{f.name: None if getattr(self, f.name) is None
                                 else getattr(self, f.name)[i] for f in dataclasses.fields(self)})
