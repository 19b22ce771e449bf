"""A configuration's world in kernel-ready arrays: floor raster, tasks and retina geometry.

:func:`build_world` is the one place a world is made from its configuration; the lifetime
kernel, the reference, the Gymnasium environment and the figures all read it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from evoimrl.world.config import RobotConfig, WorldConfig
from evoimrl.world.floor import Floor, build_floor
from evoimrl.world.robot import retina_points
from evoimrl.world.tasks import Task, build_tasks, validate_tasks


@dataclass(frozen=True, eq=False)
class World:
    """Floor, tasks and retina geometry of a configuration, in kernel-ready arrays."""

    floor: Floor
    tasks: tuple[Task, ...]
    ahead: np.ndarray
    lateral: np.ndarray
    task_array: np.ndarray  # (T, 5): start x, y, heading (rad), target x, y
    raster: np.ndarray  # the floor raster with an empty border of ``pad`` cells
    pad: int


@functools.lru_cache(maxsize=16)
def build_world(world: WorldConfig, robot: RobotConfig) -> World:
    """The (cached) world of a configuration; raises ConfigError if its tasks do not fit."""
    floor = build_floor(world)
    tasks = build_tasks(world)
    # the routes lie on the trails; a noise region may hide them, so check the plain floor
    plain = build_floor(dataclasses.replace(world, noise_region=())) if world.noise_region \
        else floor
    validate_tasks(plain, tasks, robot)
    ahead, lateral = retina_points(robot)
    arr = np.array([[t.start[0], t.start[1], math.radians(t.heading) % (2 * math.pi),
                     t.target[0], t.target[1]] for t in tasks], dtype=np.float64)
    # border: a robot centred >= wall_margin inside the arena never samples beyond it
    reach = float(np.max(np.hypot(ahead, lateral)))
    pad = max(1, math.ceil((reach - robot.wall_margin + 1.0) / floor.resolution))
    raster = np.pad(floor.raster, pad)
    return World(floor, tasks, ahead, lateral, arr, raster, pad)
