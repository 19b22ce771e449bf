"""The wheelchair robot: retina geometry, motor mapping and the wall rule (Sec. III-A, III-B).

These are the plain, readable definitions. The compiled lifetime kernel
(:mod:`evoimrl.lifetime.kernels`) implements the same formulas and is tested against them.
"""

from __future__ import annotations

import math

import numpy as np

from evoimrl.world.config import RobotConfig
from evoimrl.world.floor import Floor


def retina_points(robot: RobotConfig) -> tuple[np.ndarray, np.ndarray]:
    """Sampling points in the robot frame: (ahead, lateral) in cm, near row first, left to right
    (model.md#robot assumption). Input ``3 * j + c`` is colour c (R, G, B) at point j."""
    ahead = np.repeat(np.asarray(robot.retina_rows, dtype=np.float64), len(robot.retina_columns))
    lateral = np.tile(np.asarray(robot.retina_columns, dtype=np.float64), len(robot.retina_rows))
    return ahead, lateral


def read_retina(floor: Floor, robot: RobotConfig, x: float, y: float,
                heading: float) -> np.ndarray:
    """The binary retina (length ``robot.n_inputs``) at pose (x, y, heading in radians)."""
    ahead, lateral = retina_points(robot)
    c, s = math.cos(heading), math.sin(heading)
    out = np.zeros(robot.n_inputs, dtype=np.float64)
    for j in range(len(ahead)):
        px = x + ahead[j] * c - lateral[j] * s
        py = y + ahead[j] * s + lateral[j] * c
        bits = floor.colour_at(px, py)
        for col in range(3):
            if bits >> col & 1:
                out[3 * j + col] = 1.0
    return out


def motor_command(a: np.ndarray, robot: RobotConfig) -> tuple[float, float]:
    """Actor outputs a in [0, 1]^2 -> (turn in radians, translation in cm), model.md#robot:
    turn = (2 a1 - 1) * max_turn, distance = a2 * max_speed."""
    turn = (2.0 * a[0] - 1.0) * math.radians(robot.max_turn_deg)
    return turn, float(a[1]) * robot.max_speed


def hits_wall(x: float, y: float, heading: float, turn: float, dist: float, size: float,
               margin: float) -> bool:
    """Would rotating by ``turn`` and translating by ``dist`` bring the centre within
    ``margin`` of a wall? (The random turn is drawn only then.)"""
    h = (heading + turn) % (2.0 * math.pi)
    nx, ny = x + dist * math.cos(h), y + dist * math.sin(h)
    return nx < margin or nx > size - margin or ny < margin or ny > size - margin


def move(x: float, y: float, heading: float, turn: float, dist: float, size: float,
         margin: float, u_wall: float) -> tuple[float, float, float, bool]:
    """Rotate, then translate. A translation that would bring the centre within ``margin`` of
    a wall is not made; the robot turns by ``2*pi*u_wall - pi`` instead (Sec. III-B: "if the
    robot hits the wall it turns of a random angle"). Returns (x, y, heading, hit_wall)."""
    hit = hits_wall(x, y, heading, turn, dist, size, margin)
    heading = (heading + turn) % (2.0 * math.pi)
    if hit:
        heading = (heading + 2.0 * math.pi * u_wall - math.pi) % (2.0 * math.pi)
        return x, y, heading, True
    return x + dist * math.cos(heading), y + dist * math.sin(heading), heading, False


CONTEXTS = ("red", "green", "blue", "none", "mixed")


def retina_centre(robot: RobotConfig) -> tuple[float, float]:
    """(ahead, lateral) of the centre of the sampling patch: the mean of the sampling points."""
    ahead, lateral = retina_points(robot)
    return float(ahead.mean()), float(lateral.mean())


def colour_context(floor: Floor, robot: RobotConfig, x: float, y: float,
                   heading: float) -> int:
    """The colour under the retina (model.md#childhood-rewards): the floor's colour bits at
    the centre of the sampling patch, as an index into :data:`CONTEXTS`: 0-2 one colour, 3 bare
    floor, 4 several colours (a junction)."""
    a, lat = retina_centre(robot)
    c, s = math.cos(heading), math.sin(heading)
    return context_of_bits(floor.colour_at(x + a * c - lat * s, y + a * s + lat * c))


def context_of_bits(bits: int) -> int:
    """Colour bits (1 red, 2 green, 4 blue) -> context index of :data:`CONTEXTS`."""
    if bits == 0:
        return 3
    if bits & (bits - 1):
        return 4
    return bits.bit_length() - 1


_CONTEXT_OF_BITS = np.array([context_of_bits(b) for b in range(8)])


def colour_contexts(floor: Floor, robot: RobotConfig, x: np.ndarray, y: np.ndarray,
                    heading: np.ndarray) -> np.ndarray:
    """:func:`colour_context` of many poses at once (arrays of x, y, heading)."""
    a, lat = retina_centre(robot)
    c, s = np.cos(heading), np.sin(heading)
    inv = 1.0 / floor.resolution
    ix = np.floor((x + a * c - lat * s) * inv).astype(np.int64)
    iy = np.floor((y + a * s + lat * c) * inv).astype(np.int64)
    ny, nx = floor.raster.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    bits = np.zeros(len(ix), dtype=np.int64)
    bits[inside] = floor.raster[iy[inside], ix[inside]] & 7
    return _CONTEXT_OF_BITS[bits]


def in_region(region: tuple[float, ...], x: float, y: float) -> bool:
    """Is (x, y) inside the rectangle (x0, y0, x1, y1) (lower edges included)?"""
    return bool(region) and region[0] <= x < region[2] and region[1] <= y < region[3]

