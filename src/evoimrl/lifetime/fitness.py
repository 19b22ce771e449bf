"""Fitness: successes in the last steps of each task, over the most a robot could make
(Sec. III-D)."""

from __future__ import annotations

import numpy as np

from evoimrl.config import Config
from evoimrl.world.tasks import Task, max_successes


def max_successes_per_task(cfg: Config, tasks: tuple[Task, ...]) -> np.ndarray:
    """Sec. III-D: going straight at full speed, floor(window / ceil((d - radius) / speed))
    successes per task (769 for the paper's tasks)."""
    return np.array([max_successes(t, cfg.lifetime.fitness_window, cfg.world.target_radius,
                                   cfg.robot.max_speed) for t in tasks], dtype=np.int64)


def fitness_from_successes(successes: np.ndarray, maximum: np.ndarray) -> float:
    """Sum of successes over sum of maxima, in [0, 1] (higher is better)."""
    total = int(np.sum(maximum))
    return float(np.sum(successes)) / total if total > 0 else 0.0
