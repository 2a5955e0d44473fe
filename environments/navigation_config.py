"""The one config of the navigation task: layout, rates, obstacle, rewards (Tables 4 and 5)."""
from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from environments.locomotion_config import CommandRange, LocomotionEnvConfig, RandomizationConfig
from environments.navigation_layouts import LAYOUTS

COMMAND_RATE_LIMIT = (2.0, 2.0, 4.0)
"""The default rate limit between the levels: vx, vy in m/s^2, wz in rad/s^2."""
from foundation.config import require

POSITION_FRAMES = ("world", "room", "start")
"""Allowed :attr:`NavigationEnvConfig.position_frame` values."""


@dataclasses.dataclass(frozen=True)
class NavigationRewardScales:
    """Weights of Table 4 (navigation) and Table 5 (adversary)."""

    moving_to_target: float = 1.0
    """Table 4 'Moving to target' heading . velocity: here the robot's velocity (m/s) projected
    on the unit vector towards the target."""
    heading: float = 0.5
    """Table 4 'Heading reward' exp(-|yaw - yaw_target|); the table prints exp(+|.|), a sign
    typo (docs/deviations.md)."""
    reach_target: float = 10.0
    """Table 4 'Reach target bonus' 1{d <= reach_radius}, paid while at the target."""
    collision: float = 1.0
    """Table 4 'Collision penalty' -10 * 1{obstacle contact} - 5 * 1{wall contact}."""
    stall: float = -10.0
    """Table 4 'Stall penalty' 1{d > reach_radius and |v_xy| < 0.1}."""
    adversary_tracking: float = 1.0
    """Table 5 'Antagonist position tracking' exp(-|y_robot - y_obstacle|)."""


@dataclasses.dataclass(frozen=True)
class NavigationEnvConfig:
    """The Go1 navigation task with a moving adversarial obstacle."""

    STORED_WITHOUT: ClassVar[dict[str, object]] = {"position_frame": "world",
                                                   "limit_command_rate": False,
                                                   "observe_walls": False,
                                                   "n_moving": 1, "observed_obstacles": 1,
                                                   "observe_extent": False}
    """What runs stored before these fields existed used: world positions, commands passed
    to the gait without the rate limiter, no wall in the observation, one moving box and the
    nearest box alone observed, without its extent."""

    locomotion: LocomotionEnvConfig = LocomotionEnvConfig(
        randomization=RandomizationConfig(push_velocity=0.0, command_interval_s=1e9))
    """The low-level task whose simulation options and command range the navigation level
    uses; pushes and automatic command changes are off (the navigation policy commands)."""
    layout: str = "training_lanes"
    """Layout name (environments/navigation_layouts.py). Training draws the moving box's lane at
    each episode (``training_lanes``; the paper gives no lane; ``training`` fixes it at x = 0).
    Chosen on validation: docs/transfer.md."""
    n_static: int = -1
    """Static obstacles placed each episode (-1: the layout's default)."""
    nav_hz: float = 10.0
    """Rate of the navigation and adversary policies (Hz); must divide the 50 Hz control rate."""
    history: int = 3
    """Navigation frames in the observation (current first), spaced one navigation step apart."""
    position_frame: str = "world"
    """The frame of the trunk position in each navigation frame (section 4.1 says 'a history of
    the robot's position', no frame): world (x, y as simulated), room (relative to the room's
    centre, divided by its half sizes: the walls at +-1 in every room) or start (relative to
    where the episode started). Chosen on validation: docs/transfer.md."""
    observe_walls: bool = False
    """Add to each navigation frame the body-frame vector to the closest point of the nearest
    wall (2 values). Off by default: section 4.1's state has no walls (docs/deviations.md)."""
    n_moving: int = 1
    """Moving adversarial boxes, each in its own lane, all moved by one shared adversary policy
    (1: the paper's task; more: the future work of section 6, docs/many_obstacles.md). More
    than one needs a layout that draws lanes (``moving_obstacle_x_range``)."""
    observed_obstacles: int = 1
    """K: the nearest K boxes (moving and static) in each navigation frame, sorted by distance,
    padded with the farthest one where fewer exist (1: section 4.1's nearest box alone)."""
    observe_extent: bool = False
    """Add each observed box's half sizes along the world axes (2 values per box) after its
    closest-point vector; off by default, so that K = 1 is section 4.1's frame."""
    limit_command_rate: bool = False
    """Pass the hierarchical agent's commands to the locomotion policy through a rate limiter
    (agents/command_rate.py). Off by default: with it the navigation policy learnt far slower;
    without it the shipped gait falls more often under commands changed every 0.1 s
    (docs/transfer.md, docs/locomotion.md)."""
    command_rate_limit: tuple[float, float, float] = COMMAND_RATE_LIMIT
    """The limiter's rates: vx, vy in m/s^2, wz in rad/s^2."""
    obstacle_speed: float = 0.3
    """Adversary action 1 moves the obstacle at this lateral speed (m/s). The paper is silent.
    0.3 m/s leaves a rational blocker beatable: its 0.8-m box can cover the lane up to 0.1 m
    from the walls, so at 0.6 m/s (faster than the robot's ~0.4-0.6 m/s sideways) it could
    shadow every feint (docs/deviations.md)."""
    reach_radius: float = 0.5
    """Target reached within this distance (m), Table 4."""
    stall_speed: float = 0.1
    """Table 4 stall threshold on |v_xy| (m/s)."""
    obstacle_penalty: float = -10.0
    """Table 4 collision penalty for an obstacle contact."""
    wall_penalty: float = -5.0
    """Table 4 collision penalty for a wall contact."""
    scales: NavigationRewardScales = NavigationRewardScales()
    """Reward weights."""
    terminate_on_collision: bool = False
    """End the episode at the first collision (the benchmark's strict definition uses True)."""
    terminate_on_reach: bool = False
    """End the episode when the target is reached (False: the bonus pays for staying there)."""
    episode_s: float = 20.0
    """Episode length (s). Table 2's horizon 1000 read as low-level steps: 20 s at 50 Hz."""
    gamma: float = 0.99
    """Discount per navigation step (Table 2)."""

    def validate(self) -> None:
        require(self.layout in LAYOUTS, f"unknown layout {self.layout!r}; allowed: {sorted(LAYOUTS)}")
        control_hz = 1.0 / self.locomotion.sim.control_dt
        ratio = control_hz / self.nav_hz if self.nav_hz > 0 else 0.0
        require(self.nav_hz > 0 and abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1,
                f"nav_hz={self.nav_hz} must divide the control rate {control_hz:g} Hz "
                f"(allowed e.g. {[control_hz / k for k in (1, 2, 5, 10)]})")
        require(self.history >= 1, f"history={self.history} must be >= 1")
        require(self.position_frame in POSITION_FRAMES, f"position_frame="
                f"{self.position_frame!r} is not a frame; allowed: {list(POSITION_FRAMES)}")
        require(len(self.command_rate_limit) == 3 and all(
            math.isfinite(r) and r > 0 for r in self.command_rate_limit),
            f"command_rate_limit={self.command_rate_limit} must be three positive numbers")
        require(self.obstacle_speed >= 0, f"obstacle_speed={self.obstacle_speed} must be >= 0")
        require(self.reach_radius > 0, f"reach_radius={self.reach_radius} must be > 0")
        require(self.episode_s * self.nav_hz >= 1 - 1e-9, f"episode_s={self.episode_s} must "
                f"hold at least one navigation step ({1 / self.nav_hz:g} s)")
        layout = LAYOUTS[self.layout]
        require(self.n_static == -1 or 0 <= self.n_static <= layout.max_static,
                f"layout {self.layout!r} can place 0..{layout.max_static} static obstacles, "
                f"not n_static={self.n_static}")
        require(self.observed_obstacles >= 1,
                f"observed_obstacles={self.observed_obstacles} must be >= 1 (the nearest K boxes)")
        most = layout.max_moving
        require(1 <= self.n_moving <= most, f"layout {self.layout!r} can move 1..{most} boxes "
                f"in lanes of their own, not n_moving={self.n_moving}" + (
                    "" if most > 1 else "; layouts that draw lanes: " + ", ".join(
                        sorted(n for n, l in LAYOUTS.items() if l.max_moving > 1))))

    @property
    def decimation(self) -> int:
        """Low-level control steps per navigation step (k)."""
        return int(round(1.0 / (self.locomotion.sim.control_dt * self.nav_hz)))

    @property
    def horizon(self) -> int:
        """Episode length in low-level control steps."""
        return int(round(self.episode_s / self.locomotion.sim.control_dt))

    @property
    def commands(self) -> CommandRange:
        return self.locomotion.commands
