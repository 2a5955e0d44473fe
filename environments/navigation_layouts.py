"""Room and maze layouts of the navigation task as data, and the random placement of obstacles.

All geometry is in the world frame, metres; boxes are axis-aligned and given by centre and half
sizes. A layout is frozen data: walls, the start and target regions, the moving obstacle's lane
and the regions where static obstacles may be placed. The paper gives no geometry (docs/deviations.md); these are the package's choices.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from foundation.config import ConfigError


@dataclasses.dataclass(frozen=True)
class Box2D:
    """An axis-aligned box: centre (x, y) and half sizes (hx, hy)."""

    x: float
    y: float
    hx: float
    hy: float

    def overlaps(self, other: "Box2D", margin: float = 0.0) -> bool:
        return (abs(self.x - other.x) < self.hx + other.hx + margin
                and abs(self.y - other.y) < self.hy + other.hy + margin)


@dataclasses.dataclass(frozen=True)
class Region:
    """A rectangle x in [x0, x1], y in [y0, y1] from which positions are drawn uniformly."""

    x0: float
    x1: float
    y0: float
    y1: float

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(self.x0, self.x1), rng.uniform(self.y0, self.y1)])

    def box(self, margin: float = 0.0) -> Box2D:
        return Box2D((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2,
                     (self.x1 - self.x0) / 2 + margin, (self.y1 - self.y0) / 2 + margin)


@dataclasses.dataclass(frozen=True)
class Layout:
    """One navigation world."""

    name: str
    walls: tuple[Box2D, ...]
    """Wall boxes (outer walls and inner maze walls)."""
    start: Region
    """Where the robot's trunk starts."""
    start_yaw: tuple[float, float]
    """Initial heading range (rad); 0 faces +x, towards the targets."""
    target: Region
    """Where the target marker is placed."""
    moving_obstacle_x: float
    """The moving obstacle slides along y at this x (its lane)."""
    moving_obstacle_y: tuple[float, float]
    """Range of the moving obstacle's centre y (kept inside the room)."""
    moving_obstacle_half: tuple[float, float, float]
    """Half sizes of the moving box (x, y, z)."""
    room: Region
    """The floor inside the outer walls (what ``position_frame="room"`` normalises by)."""
    static_region: Region | None = None
    """Where static obstacles' centres may be drawn (None: the layout holds none)."""
    static_half: tuple[float, float, float] = (0.25, 0.25, 0.3)
    """Half sizes of each static box."""
    n_static: int = 0
    """Static obstacles placed at random each episode."""
    max_static: int = 0
    """The most static obstacles the layout can place."""
    moving_obstacle_x_range: tuple[float, float] | None = None
    """Draw the lane's x uniformly from this range at each episode's start (None: always
    :attr:`moving_obstacle_x`)."""
    clearance: float = 0.45
    """Minimum gap (m) between a static obstacle and the start or target region, another
    obstacle, a wall, or the moving obstacle's lane (about one Go1 body length)."""

    @property
    def wall_height(self) -> float:
        return 0.5

    def moving_obstacle_box(self, y: float, x: float | None = None) -> Box2D:
        """The moving box at ``y`` in the lane at ``x`` (default: :attr:`moving_obstacle_x`)."""
        hx, hy, _ = self.moving_obstacle_half
        return Box2D(self.moving_obstacle_x if x is None else x, y, hx, hy)

    def lane_box(self, x: float) -> Box2D:
        """Everywhere a moving box in the lane at ``x`` can be."""
        hx, hy, _ = self.moving_obstacle_half
        lo, hi = self.moving_obstacle_y
        return Box2D(x, (lo + hi) / 2, hx, (hi - lo) / 2 + hy)

    @property
    def lane_spacing(self) -> float:
        """The least distance between two lanes' x: the boxes' width plus :attr:`clearance`,
        so that two moving boxes never overlap and the robot can stand between their lanes."""
        return 2 * self.moving_obstacle_half[0] + self.clearance

    @property
    def max_moving(self) -> int:
        """The most moving boxes the layout can give lanes of their own (1 with a fixed lane)."""
        if self.moving_obstacle_x_range is None:
            return 1
        x0, x1 = self.moving_obstacle_x_range
        return 1 + int((x1 - x0) // self.lane_spacing)

    def draw_lanes(self, rng: np.random.Generator, n: int = 1) -> list[float]:
        """The lanes' x of ``n`` moving boxes for one episode, in increasing x. One box: the
        fixed lane, or one draw uniform in :attr:`moving_obstacle_x_range` (what every layout
        draws for its single box). Several (docs/many_obstacles.md): uniform over every
        arrangement in the range whose neighbouring lanes are :attr:`lane_spacing` apart or
        more, drawn exactly (n sorted uniforms in the range shortened by (n - 1) spacings, the
        i-th moved up by i spacings), so no draw is ever rejected."""
        if n > self.max_moving:
            raise ConfigError(f"layout {self.name!r} can move 1..{self.max_moving} boxes in "
                              f"lanes of their own, not {n}")
        if self.moving_obstacle_x_range is None:
            return [float(self.moving_obstacle_x)]
        x0, x1 = self.moving_obstacle_x_range
        if n == 1:
            return [float(rng.uniform(x0, x1))]
        spacing = self.lane_spacing
        free = np.sort(rng.uniform(x0, x1 - (n - 1) * spacing, size=n))
        return (free + spacing * np.arange(n)).tolist()

    def moving_lane(self) -> Box2D:
        """Everywhere the moving box can be (every lane of :attr:`moving_obstacle_x_range`)."""
        hx, hy, _ = self.moving_obstacle_half
        lo, hi = self.moving_obstacle_y
        x0, x1 = self.moving_obstacle_x_range or (self.moving_obstacle_x,) * 2
        return Box2D((x0 + x1) / 2, (lo + hi) / 2, hx + (x1 - x0) / 2, (hi - lo) / 2 + hy)

    def with_static(self, n: int) -> "Layout":
        """This layout with ``n`` static obstacles; more than it can place is refused."""
        if n < 0 or n > self.max_static:
            raise ConfigError(f"layout {self.name!r} can place 0..{self.max_static} static "
                              f"obstacles, not {n}")
        return dataclasses.replace(self, n_static=n)

    def place_static(self, rng: np.random.Generator, tries: int = 1000,
                     lanes: list[float] | None = None) -> list[Box2D]:
        """Draw ``n_static`` boxes that overlap neither the start nor the target region, the
        walls, the moving boxes' lanes (those at ``lanes``' x, drawn for the episode; None:
        every lane the layout can draw), nor each other (each with ``clearance``)."""
        if self.n_static == 0:
            return []
        hx, hy, _ = self.static_half
        moving = [self.moving_lane()] if lanes is None else [self.lane_box(x) for x in lanes]
        keep_out = [self.start.box(), self.target.box(), *moving, *self.walls]
        placed: list[Box2D] = []
        for _ in range(tries):
            x, y = self.static_region.sample(rng)
            box = Box2D(float(x), float(y), hx, hy)
            if any(box.overlaps(other, self.clearance) for other in keep_out + placed):
                continue
            placed.append(box)
            if len(placed) == self.n_static:
                return placed
        raise RuntimeError(f"could not place {self.n_static} static obstacles in layout "
                           f"{self.name!r} after {tries} tries")


def _walls(room: Region, t: float = 0.05) -> tuple[Box2D, ...]:
    """Four walls of thickness 2t enclosing the room's floor [x0, x1] x [y0, y1]."""
    x0, x1, y0, y1 = room.x0, room.x1, room.y0, room.y1
    cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    return (Box2D(cx, y1 + t, hx + 2 * t, t), Box2D(cx, y0 - t, hx + 2 * t, t),
            Box2D(x0 - t, cy, t, hy), Box2D(x1 + t, cy, t, hy))


_TRAINING_ROOM = Region(-4.0, 4.0, -2.0, 2.0)
_BENCHMARK_ROOM = Region(-5.0, 5.0, -2.5, 2.5)
LAYOUTS: dict[str, Layout] = {
    # An 8 m x 4 m room; the robot starts on the left, the target is on the right and the moving
    # obstacle slides across the room half way (paper Fig. 1).
    "training": Layout(
        name="training", room=_TRAINING_ROOM, walls=_walls(_TRAINING_ROOM),
        start=Region(-3.3, -2.7, -1.0, 1.0), start_yaw=(-np.pi / 4, np.pi / 4),
        target=Region(2.7, 3.3, -1.2, 1.2),
        moving_obstacle_x=0.0, moving_obstacle_y=(-1.5, 1.5),
        moving_obstacle_half=(0.25, 0.4, 0.3)),
    # The benchmark (paper section 5): a different, larger 10 m x 5 m room with the moving
    # obstacle half way and two static boxes placed at random each episode. The paper names the
    # static boxes as what differs from training; the protagonist sees obstacle boxes (the
    # vector to the nearest one) but no walls, so the benchmark adds no inner walls.
    "benchmark": Layout(
        name="benchmark", room=_BENCHMARK_ROOM, walls=_walls(_BENCHMARK_ROOM),
        start=Region(-4.3, -3.7, -1.5, 1.5), start_yaw=(-np.pi / 4, np.pi / 4),
        target=Region(3.7, 4.3, -1.5, 1.5),
        moving_obstacle_x=0.0, moving_obstacle_y=(-2.0, 2.0),
        moving_obstacle_half=(0.25, 0.4, 0.3),
        static_region=Region(-3.4, 3.4, -2.2, 2.2), n_static=2, max_static=4),
}
# The training room with wider draws of start, heading and target (the same room, box and lane):
# starts over 1.5 m of depth and the benchmark's 3 m of width, headings within +-90 deg, targets
# as wide. The paper describes the training room only as a room with a moving box and a target.
LAYOUTS["training_wide"] = dataclasses.replace(
    LAYOUTS["training"], name="training_wide", start=Region(-3.5, -2.0, -1.5, 1.5),
    start_yaw=(-np.pi / 2, np.pi / 2), target=Region(2.0, 3.5, -1.5, 1.5))
# The training room with the moving box's lane drawn at each episode anywhere within 1.5 m of
# the room's middle (paper Fig. 1 places it between start and target; where is not given), so
# that one obstacle position cannot be learnt by heart; the benchmark's lane, x = 0, is inside.
LAYOUTS["training_lanes"] = dataclasses.replace(
    LAYOUTS["training"], name="training_lanes", moving_obstacle_x_range=(-1.5, 1.5))
# The benchmark room with lanes drawn at each episode within 2 m of its middle, so that several
# moving boxes get lanes of their own (`n_moving`, docs/many_obstacles.md; section 6 names
# several moving obstacles as future work): two lanes at least 0.95 m apart leave the static
# boxes, drawn after the lanes and kept 0.45 m from them, 2.2 m or more of the 6 m between the
# start and target regions' clearances.
LAYOUTS["benchmark_lanes"] = dataclasses.replace(
    LAYOUTS["benchmark"], name="benchmark_lanes", moving_obstacle_x_range=(-2.0, 2.0))
# The first benchmark, kept for comparison: the same room with two inner walls forcing an S-shaped
# path. Protagonists cannot see walls, so most of its episodes end on one
# (docs/notes/reproduction.md).
LAYOUTS["benchmark_walls"] = dataclasses.replace(
    LAYOUTS["benchmark"], name="benchmark_walls",
    walls=LAYOUTS["benchmark"].walls + (Box2D(-1.8, 1.6, 0.05, 0.9), Box2D(1.8, -1.6, 0.05, 0.9)))


def get_layout(name: str, n_static: int | None = None) -> Layout:
    """A layout by name (optionally with another number of static obstacles)."""
    if name not in LAYOUTS:
        raise ConfigError(f"unknown layout {name!r}; allowed: {sorted(LAYOUTS)}")
    layout = LAYOUTS[name]
    return layout if n_static is None else layout.with_static(n_static)
