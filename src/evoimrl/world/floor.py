"""Floors: coloured trails on a square arena, stored as segments and rasterised for the retina.

Sec. III-B: the floor is textured with hexagons whose sides are red, green or blue trails; the
model "was tested in several different environments with different floor textures". A floor is
therefore data: a list of segments (endpoints, colour) and a trail width. The retina reads a
raster of it (one bit per colour per cell), which makes a reading a single array look-up.

Colours are bit flags: ``RED = 1``, ``GREEN = 2``, ``BLUE = 4`` (a cell may hold several, at
junctions). Builders for the bundled floors are registered in :data:`FLOORS`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: world/config.py imports this module's registry
    from evoimrl.world.config import WorldConfig

RED, GREEN, BLUE = 1, 2, 4
COLOUR_NAMES = ("red", "green", "blue")  # index c has bit 1 << c
SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True, eq=False)
class Floor:
    """A square arena of side ``size`` with trails. ``raster[iy, ix]`` holds the colour bits of
    the cell whose lower-left corner is ``(ix, iy) * resolution``."""

    name: str
    size: float
    segments: np.ndarray  # (n, 4) x0, y0, x1, y1 in cm
    colours: np.ndarray  # (n,) colour index 0 red, 1 green, 2 blue
    width: float
    resolution: float
    raster: np.ndarray  # (ny, nx) uint8 colour bits
    junctions: np.ndarray  # (m, 2) points where two or more segments meet, inside the arena

    def colour_at(self, x: float, y: float) -> int:
        """Colour bits under the point (x, y); 0 outside the arena or on bare floor."""
        inv = 1.0 / self.resolution  # the kernel multiplies by the inverse too
        ix = math.floor(x * inv)
        iy = math.floor(y * inv)
        ny, nx = self.raster.shape
        if 0 <= ix < nx and 0 <= iy < ny:
            return int(self.raster[iy, ix])
        return 0

    def nearest_junction(self, x: float, y: float) -> tuple[np.ndarray, float]:
        d = np.hypot(self.junctions[:, 0] - x, self.junctions[:, 1] - y)
        i = int(np.argmin(d))
        return self.junctions[i], float(d[i])


def _dedupe(segs: list[tuple[float, float, float, float]]) -> np.ndarray:
    seen: dict[tuple[float, ...], tuple[float, float, float, float]] = {}
    for x0, y0, x1, y1 in segs:
        a, b = (round(x0, 6), round(y0, 6)), (round(x1, 6), round(y1, 6))
        key = a + b if a <= b else b + a
        seen.setdefault(key, key)  # type: ignore[arg-type]
    return np.array(list(seen.values()), dtype=np.float64).reshape(-1, 4)


def _orientation_colour(segs: np.ndarray) -> np.ndarray:
    """model.md#world assumption: colour by orientation, 0 deg red, 60 deg green, 120 deg blue."""
    ang = np.degrees(np.arctan2(segs[:, 3] - segs[:, 1], segs[:, 2] - segs[:, 0])) % 180.0
    return (np.round(ang / 60.0).astype(np.int64) % 3).astype(np.int64)


def _clip_to_arena(segs: np.ndarray, size: float, margin: float) -> np.ndarray:
    lo = np.minimum(segs[:, [0, 1]], segs[:, [2, 3]])
    hi = np.maximum(segs[:, [0, 1]], segs[:, [2, 3]])
    keep = (hi[:, 0] >= -margin) & (hi[:, 1] >= -margin) & (lo[:, 0] <= size + margin) & (
        lo[:, 1] <= size + margin)
    return segs[keep]


def hexagon_segments(size: float, side: float) -> np.ndarray:
    """Flat-topped honeycomb with one junction on the arena centre (hexagon centre at
    centre + (side, 0)), model.md#world."""
    c = size / 2.0
    cx0, cy0 = c + side, c
    n = int(math.ceil(size / side)) + 3
    segs = []
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            hx = cx0 + 1.5 * side * i
            hy = cy0 + SQRT3 * side * (j + 0.5 * (i % 2))
            if not (-2 * side <= hx <= size + 2 * side and -2 * side <= hy <= size + 2 * side):
                continue
            v = [(hx + side * math.cos(math.radians(60 * m)),
                  hy + side * math.sin(math.radians(60 * m))) for m in range(6)]
            for m in range(6):
                segs.append((*v[m], *v[(m + 1) % 6]))
    return _dedupe(segs)


def triangle_segments(size: float, side: float) -> np.ndarray:
    """Triangular lattice (trails at 0, 60 and 120 deg) with a junction on the arena centre."""
    c = size / 2.0
    n = int(math.ceil(size / side)) + 3
    h = side * SQRT3 / 2.0
    segs = []
    for j in range(-n, n + 1):
        for i in range(-n, n + 1):
            x = c + side * (i + 0.5 * (j % 2))
            y = c + h * j
            for ang in (0.0, 60.0, 120.0):
                segs.append((x, y, x + side * math.cos(math.radians(ang)),
                             y + side * math.sin(math.radians(ang))))
    return _dedupe(segs)


def square_segments(size: float, side: float) -> np.ndarray:
    """Square grid with a junction on the arena centre."""
    c = size / 2.0
    n = int(math.ceil(size / side)) + 2
    segs = []
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            x, y = c + side * i, c + side * j
            segs.append((x, y, x + side, y))
            segs.append((x, y, x, y + side))
    return _dedupe(segs)


def _square_colours(segs: np.ndarray, size: float, side: float) -> np.ndarray:
    """Horizontal trails red; vertical trails green and blue in alternate columns."""
    horizontal = np.isclose(segs[:, 1], segs[:, 3])
    col = np.round((segs[:, 0] - size / 2.0) / side).astype(np.int64)
    return np.where(horizontal, 0, np.where(col % 2 == 0, 1, 2)).astype(np.int64)


def rasterise(segs: np.ndarray, colours: np.ndarray, size: float, width: float,
              resolution: float) -> np.ndarray:
    """Cell (ix, iy) gets colour c when its centre lies within width/2 of a segment of colour c."""
    n = int(round(size / resolution))
    raster = np.zeros((n, n), dtype=np.uint8)
    half = width / 2.0
    for (x0, y0, x1, y1), c in zip(segs, colours, strict=True):
        lo_x = max(0, math.floor((min(x0, x1) - half) / resolution))
        hi_x = min(n, math.ceil((max(x0, x1) + half) / resolution) + 1)
        lo_y = max(0, math.floor((min(y0, y1) - half) / resolution))
        hi_y = min(n, math.ceil((max(y0, y1) + half) / resolution) + 1)
        if lo_x >= hi_x or lo_y >= hi_y:
            continue
        px = (np.arange(lo_x, hi_x) + 0.5) * resolution
        py = (np.arange(lo_y, hi_y) + 0.5) * resolution
        gx, gy = np.meshgrid(px, py)
        dx, dy = x1 - x0, y1 - y0
        t = np.clip(((gx - x0) * dx + (gy - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        d2 = (gx - x0 - t * dx) ** 2 + (gy - y0 - t * dy) ** 2
        raster[lo_y:hi_y, lo_x:hi_x] |= np.where(d2 <= half * half, np.uint8(1 << int(c)),
                                                 np.uint8(0))
    return raster


def _junctions(segs: np.ndarray, size: float) -> np.ndarray:
    pts: dict[tuple[float, float], int] = {}
    for x0, y0, x1, y1 in segs:
        for p in ((round(x0, 4), round(y0, 4)), (round(x1, 4), round(y1, 4))):
            pts[p] = pts.get(p, 0) + 1
    out = [p for p, k in pts.items() if k >= 2 and 0 <= p[0] <= size and 0 <= p[1] <= size]
    return np.array(sorted(out), dtype=np.float64).reshape(-1, 2)


def _add_noise_region(raster: np.ndarray, world: WorldConfig) -> None:
    """model.md#the-noise-region: a rectangle of random colours. ``fixed``: a texture of random
    cells drawn once from ``noise_region_seed``; ``dynamic``: the rectangle is left bare here and
    the retina draws its readings there afresh at every step (the lifetime kernel)."""
    if not world.noise_region or world.noise_region_mode == "off":
        return
    x0, y0, x1, y1 = world.noise_region
    res = world.raster_resolution
    if world.noise_region_mode == "dynamic":
        ny, nx = raster.shape
        raster[max(0, int(y0 / res)): min(ny, int(math.ceil(y1 / res))),
               max(0, int(x0 / res)): min(nx, int(math.ceil(x1 / res)))] = 0
        return
    rng = np.random.default_rng(world.noise_region_seed)
    k = max(1, int(round(world.noise_region_cell / res)))
    ny, nx = raster.shape
    iy0, iy1 = max(0, int(y0 / res)), min(ny, int(math.ceil(y1 / res)))
    ix0, ix1 = max(0, int(x0 / res)), min(nx, int(math.ceil(x1 / res)))
    cells_y, cells_x = math.ceil((iy1 - iy0) / k), math.ceil((ix1 - ix0) / k)
    lit = rng.random((cells_y, cells_x)) < world.noise_region_density
    col = (1 << rng.integers(0, 3, size=(cells_y, cells_x))).astype(np.uint8)
    block = np.where(lit, col, 0).astype(np.uint8)
    block = np.kron(block, np.ones((k, k), dtype=np.uint8))[: iy1 - iy0, : ix1 - ix0]
    raster[iy0:iy1, ix0:ix1] = block


def _build(name: str, world: WorldConfig, segs: np.ndarray, colours: np.ndarray) -> Floor:
    raster = rasterise(segs, colours, world.arena_size, world.trail_width,
                       world.raster_resolution)
    _add_noise_region(raster, world)
    return Floor(name=name, size=world.arena_size, segments=segs, colours=colours,
                 width=world.trail_width, resolution=world.raster_resolution, raster=raster,
                 junctions=_junctions(segs, world.arena_size))


def _hexagon(world: WorldConfig) -> Floor:
    segs = _clip_to_arena(hexagon_segments(world.arena_size, world.cell_side),
                          world.arena_size, world.trail_width)
    return _build("hexagon", world, segs, _orientation_colour(segs))


def _triangles(world: WorldConfig) -> Floor:
    segs = _clip_to_arena(triangle_segments(world.arena_size, world.cell_side),
                          world.arena_size, world.trail_width)
    return _build("triangles", world, segs, _orientation_colour(segs))


def _squares(world: WorldConfig) -> Floor:
    segs = _clip_to_arena(square_segments(world.arena_size, world.cell_side),
                          world.arena_size, world.trail_width)
    return _build("squares", world, segs,
                  _square_colours(segs, world.arena_size, world.cell_side))


FLOORS: dict[str, Callable[[WorldConfig], Floor]] = {
    "hexagon": _hexagon,
    "triangles": _triangles,
    "squares": _squares,
}


@functools.lru_cache(maxsize=16)
def build_floor(world: WorldConfig) -> Floor:
    """The floor of a world configuration (cached: floors are immutable)."""
    return FLOORS[world.floor](world)
