"""Tasks: a start pose and a target on trail junctions (Sec. III-B, Fig. 1).

A task is written as its route: a start junction and the headings of the trail edges leading to
the target. The target, the start heading and the straight-line distance are derived from it, so
a task set is data and can be checked against its floor (:func:`validate_tasks`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from evoimrl.errors import ConfigError
from evoimrl.world.floor import COLOUR_NAMES, Floor

if TYPE_CHECKING:  # annotations only: world/config.py imports this module's registry
    from evoimrl.world.config import RobotConfig, WorldConfig


@dataclass(frozen=True)
class Task:
    name: str
    start: tuple[float, float]  # cm
    route: tuple[float, ...]  # headings (deg) of the edges from start to target
    edge: float  # edge length, cm

    @property
    def heading(self) -> float:
        """Start heading: along the first edge (model.md#world assumption)."""
        return self.route[0]

    @property
    def waypoints(self) -> np.ndarray:
        pts = [np.array(self.start, dtype=np.float64)]
        for h in self.route:
            r = math.radians(h)
            pts.append(pts[-1] + self.edge * np.array([math.cos(r), math.sin(r)]))
        return np.array(pts)

    @property
    def target(self) -> tuple[float, float]:
        t = self.waypoints[-1]
        return (float(t[0]), float(t[1]))

    @property
    def distance(self) -> float:
        """Straight-line distance from start to target, cm."""
        return float(math.dist(self.start, self.target))

    @property
    def path_length(self) -> float:
        return self.edge * len(self.route)


def max_successes(task: Task, window: int, target_radius: float, max_speed: float) -> int:
    """Sec. III-D: the most successes in ``window`` steps going straight at full speed:
    floor(window / ceil((d - radius) / speed))."""
    steps = math.ceil((task.distance - target_radius) / max_speed)
    return window // max(1, steps)


def _through_centre(world: WorldConfig, routes: list[tuple[float, ...]],
                    prefix: str = "T", before: int | None = None) -> tuple[Task, ...]:
    """Tasks whose route passes through the arena centre after its first half (or after its
    first ``before`` edges)."""
    c = world.arena_size / 2.0
    s = world.cell_side
    tasks = []
    for i, route in enumerate(routes):
        half = route[: len(route) // 2 if before is None else before]
        dx = sum(s * math.cos(math.radians(h)) for h in half)
        dy = sum(s * math.sin(math.radians(h)) for h in half)
        tasks.append(Task(f"{prefix}{i}", (c - dx, c - dy), tuple(route), s))
    return tuple(tasks)


def _star6(world: WorldConfig) -> tuple[Task, ...]:
    """model.md#world: six 4-edge zigzags through the centre, one per colour pair and direction."""
    return _through_centre(world, [
        (60, 0, 60, 0),  # T0 green, red, green, red
        (60, 120, 60, 120),  # T1 green, blue, green, blue
        (180, 120, 180, 120),  # T2 red, blue, red, blue
        (180, 240, 180, 240),  # T3 red, green, red, green
        (300, 240, 300, 240),  # T4 blue, green, blue, green
        (300, 0, 300, 0),  # T5 blue, red, blue, red
    ])


def _zigzag5(world: WorldConfig) -> tuple[Task, ...]:
    """docs/model.md#recursive-hierarchy: star6's six zigzags made longer, each its two-edge
    sub-route (one pair of colours) repeated: 5 edges, through the centre after the first
    two (the longest such zigzags that fit the paper's arena)."""
    return _through_centre(world, [(pair * 3)[:5] for pair in (
        (60, 0), (60, 120), (180, 120), (180, 240), (300, 240), (300, 0))], prefix="Z",
                           before=2)


def _squares4(world: WorldConfig) -> tuple[Task, ...]:
    """Four 4-edge staircases through the centre of the square floor."""
    return _through_centre(world, [(0, 90, 0, 90), (90, 180, 90, 180), (180, 270, 180, 270),
                                   (270, 0, 270, 0)])


TASK_SETS: dict[str, Callable[[WorldConfig], tuple[Task, ...]]] = {
    "star6": _star6,
    "zigzag5": _zigzag5,
    "squares4": _squares4,
}


# the floors each task set's routes lie on (their headings follow those floors' trails)
TASK_FLOORS: dict[str, tuple[str, ...]] = {
    "star6": ("hexagon", "triangles"),
    "zigzag5": ("hexagon", "triangles"),
    "squares4": ("squares",),
}


def task_sets_for(floor: str) -> list[str]:
    """The task sets whose routes lie on ``floor``'s trails."""
    return [name for name, floors in TASK_FLOORS.items() if floor in floors]


def build_tasks(world: WorldConfig) -> tuple[Task, ...]:
    return TASK_SETS[world.tasks](world)


def route_colours(floor: Floor, task: Task) -> list[str]:
    """Colour names of the edges of a task's route, read off the floor at each edge midpoint."""
    wp = task.waypoints
    names = []
    for a, b in zip(wp[:-1], wp[1:], strict=True):
        m = (a + b) / 2.0
        bits = floor.colour_at(float(m[0]), float(m[1]))
        names.append("+".join(COLOUR_NAMES[c] for c in range(3) if bits >> c & 1) or "none")
    return names


def validate_tasks(floor: Floor, tasks: tuple[Task, ...], robot: RobotConfig) -> None:
    """Every waypoint on a junction, every edge on a single-coloured trail, starts inside the
    arena clear of the walls. Raises ConfigError naming the task. (The target radius against
    the tasks' distances needs no floor: :class:`~evoimrl.world.config.WorldConfig` checks
    it.)"""
    if not tasks:
        raise ConfigError("world.tasks: the task set is empty")
    for t in tasks:
        x, y = t.start
        m = robot.wall_margin
        if not (m <= x <= floor.size - m and m <= y <= floor.size - m):
            raise ConfigError(f"world.tasks: {t.name} starts at {t.start}, within "
                              f"{m} cm of a wall or outside the arena")
        for p in t.waypoints:
            _, d = floor.nearest_junction(float(p[0]), float(p[1]))
            if d > 0.5:
                at = tuple(round(float(v), 2) for v in p)
                raise ConfigError(f"world.tasks: {t.name} waypoint {at} is not on a junction "
                                  f"of floor {floor.name!r} (its task sets: "
                                  f"{task_sets_for(floor.name)})")
        for name in route_colours(floor, t):
            if name not in COLOUR_NAMES:
                raise ConfigError(f"world.tasks: {t.name} has an edge on {name!r}, not on one "
                                  f"trail of floor {floor.name!r}")
