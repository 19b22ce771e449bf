"""The world's configuration: arena, floor, tasks (:class:`WorldConfig`) and the robot's body,
retina and motor (:class:`RobotConfig`), beside the registries they name.

Fields carry the paper's values as defaults (``# Sec. ...``) or a documented assumption
(``# assumption``, see docs/model.md). :mod:`evoimrl.config` gathers these with the learners'
sections into one :class:`evoimrl.config.Config`.
"""

from __future__ import annotations

from dataclasses import dataclass

from evoimrl.errors import require as _require
from evoimrl.world.floor import FLOORS
from evoimrl.world.tasks import TASK_FLOORS, TASK_SETS, task_sets_for

NOISE_REGION_MODES = {"fixed": 0, "dynamic": 1, "off": 2}
MAX_RASTER_SIDE = 10_000  # cells: a 100 MB floor raster (the paper preset's is 960)
MAX_RETINA_REACH = 1_000.0  # cm from the robot's centre (the paper's retina: 21 cm)
MAX_CELLS_A_SIDE = 100  # the floor's cells along the arena's side (the paper preset's: 6)


@dataclass(frozen=True)
class WorldConfig:
    """Arena, floor texture and tasks (Sec. III-B, Fig. 1)."""

    floor: str = "hexagon"  # Sec. III-B: hexagon texture; other floors: see world/floor.py
    tasks: str = "star6"  # Fig. 1: six tasks; assumption: zigzags through the centre
    # (model.md#world)
    arena_size: float = 240.0  # assumption: square arena side, cm
    cell_side: float = 40.0  # assumption: hexagon (or square/triangle) side, cm
    trail_width: float = 6.0  # assumption: cm; at 6 cm no retina point sits on a trail edge
    raster_resolution: float = 0.25  # assumption: cm per floor raster cell
    target_radius: float = 10.0  # assumption: success when the centre is this close, cm
    noise_region: tuple[float, ...] = ()
    # assumption (model.md#the-noise-region): optional (x0, y0, x1, y1) rectangle of random
    # colours; empty = none
    noise_region_mode: str = "fixed"  # "fixed": a random texture drawn once (learnable);
    # "dynamic": readings inside the region drawn afresh at every step (Discussion's
    # unpredictable region; docs/model.md#the-noise-region); "off": the floor is left as it
    # is and the region only measured (noise_share), the control of the other two
    noise_region_seed: int = 0  # assumption: seed of the random colours (part of the world)
    noise_region_density: float = 0.3  # assumption: fraction of random cells lit in that region
    noise_region_cell: float = 4.0  # assumption: side of one random-colour cell, cm

    def validate(self) -> None:
        _require(self.floor in FLOORS, "world.floor", f"must be one of {sorted(FLOORS)}",
                 self.floor)
        _require(self.tasks in TASK_SETS, "world.tasks", f"must be one of {sorted(TASK_SETS)}",
                 self.tasks)
        _require(self.arena_size >= 60, "world.arena_size", "must be >= 60 (cm)", self.arena_size)
        _require(self.cell_side > 0, "world.cell_side", "must be > 0 (cm)", self.cell_side)
        _require(self.arena_size / self.cell_side <= MAX_CELLS_A_SIDE, "world.cell_side",
                 f"must be >= world.arena_size / {MAX_CELLS_A_SIDE} (at most "
                 f"{MAX_CELLS_A_SIDE} cells a side of the floor)", self.cell_side)
        _require(0 < self.trail_width < self.cell_side, "world.trail_width",
                 "must be in (0, world.cell_side)", self.trail_width)
        _require(0 < self.raster_resolution <= 1, "world.raster_resolution",
                 "must be in (0, 1] (cm)", self.raster_resolution)
        _require(self.target_radius > 0, "world.target_radius", "must be > 0 (cm)",
                 self.target_radius)
        _require(self.floor in TASK_FLOORS[self.tasks], "world.tasks",
                 f"must be one of {task_sets_for(self.floor)} with world.floor = {self.floor}",
                 self.tasks)
        # the tasks' geometry needs no floor: check it before any raster is built
        near = min(TASK_SETS[self.tasks](self), key=lambda t: t.distance)
        _require(self.target_radius < near.distance, "world.target_radius",
                 f"must be < {near.name}'s distance from start to target, "
                 f"{near.distance:.4g} cm (world.cell_side = {self.cell_side:g})",
                 self.target_radius)
        # the floor raster has (arena_size / raster_resolution)^2 cells, one byte each
        _require(self.arena_size / self.raster_resolution <= MAX_RASTER_SIDE,
                 "world.arena_size / world.raster_resolution",
                 f"must be <= {MAX_RASTER_SIDE:,} (cells a side of the floor raster)",
                 (self.arena_size, self.raster_resolution))
        _require(len(self.noise_region) in (0, 4), "world.noise_region",
                 "must be [] or [x0, y0, x1, y1]", self.noise_region)
        if self.noise_region:
            x0, y0, x1, y1 = self.noise_region
            _require(0 <= x0 < x1 <= self.arena_size and 0 <= y0 < y1 <= self.arena_size,
                     "world.noise_region", "must be [x0, y0, x1, y1] with 0 <= x0 < x1 <= "
                     "world.arena_size and 0 <= y0 < y1 <= world.arena_size (cm)",
                     self.noise_region)
        _require(self.noise_region_mode in NOISE_REGION_MODES, "world.noise_region_mode",
                 f"must be one of {list(NOISE_REGION_MODES)}", self.noise_region_mode)
        _require(0 <= self.noise_region_density <= 1, "world.noise_region_density",
                 "must be in [0, 1]", self.noise_region_density)
        _require(self.noise_region_cell > 0, "world.noise_region_cell", "must be > 0",
                 self.noise_region_cell)


@dataclass(frozen=True)
class RobotConfig:
    """Body, retina and motor of the wheelchair robot (Sec. III-A)."""

    diameter: float = 30.0  # Sec. III-A: 30 cm
    max_turn_deg: float = 30.0  # Sec. III-A: orientation change in [-30, +30] degrees
    max_speed: float = 2.0  # Sec. III-A: translation in [0, 2] cm per step
    retina_rows: tuple[float, ...] = (17.0, 21.0)  # assumption: cm ahead of the centre, near first
    retina_columns: tuple[float, ...] = (10.0, 6.0, 2.0, -2.0, -6.0, -10.0)
    # assumption: lateral offsets, cm, positive = left; Sec. III-A: 6 x 2 points, 24 x 8 cm patch
    sensor_noise: float = 0.0  # assumption: probability that a receptor reads flipped (off)
    motor_noise_turn_deg: float = 0.0  # assumption: std of Gaussian noise on the turn (off)
    motor_noise_speed: float = 0.0  # assumption: std of Gaussian noise on translation, cm (off)

    @property
    def wall_margin(self) -> float:
        """A step that would bring the centre closer than this to a wall does not translate."""
        return self.diameter / 2.0

    @property
    def n_points(self) -> int:
        return len(self.retina_rows) * len(self.retina_columns)

    @property
    def n_inputs(self) -> int:
        """Binary inputs: R, G, B receptors per sampling point (36 for the paper)."""
        return 3 * self.n_points

    def validate(self) -> None:
        _require(self.diameter > 0, "robot.diameter", "must be > 0 (cm)", self.diameter)
        _require(0 < self.max_turn_deg <= 180, "robot.max_turn_deg", "must be in (0, 180]",
                 self.max_turn_deg)
        _require(self.max_speed > 0, "robot.max_speed", "must be > 0 (cm/step)", self.max_speed)
        _require(len(self.retina_rows) >= 1, "robot.retina_rows", "must list >= 1 distance",
                 self.retina_rows)
        _require(len(self.retina_columns) >= 1, "robot.retina_columns",
                 "must list >= 1 offset", self.retina_columns)
        # the floor raster is padded by the retina's reach: keep it within an arena's size
        _require(all(abs(v) <= MAX_RETINA_REACH for v in self.retina_rows), "robot.retina_rows",
                 f"must be distances within +-{MAX_RETINA_REACH:g} cm", self.retina_rows)
        _require(all(abs(v) <= MAX_RETINA_REACH for v in self.retina_columns),
                 "robot.retina_columns", f"must be offsets within +-{MAX_RETINA_REACH:g} cm",
                 self.retina_columns)
        _require(0 <= self.sensor_noise <= 0.5, "robot.sensor_noise", "must be in [0, 0.5]",
                 self.sensor_noise)
        _require(self.motor_noise_turn_deg >= 0, "robot.motor_noise_turn_deg", "must be >= 0",
                 self.motor_noise_turn_deg)
        _require(self.motor_noise_speed >= 0, "robot.motor_noise_speed", "must be >= 0",
                 self.motor_noise_speed)
