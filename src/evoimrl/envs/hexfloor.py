"""A Gymnasium environment of the robot's world, without the paper's learners."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from evoimrl.config import Config, load_config
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.run import kernel_params
from evoimrl.world.world import build_world

# compiled beside the lifetime kernel (a cached numba function must live in the file of
# everything it inlines)
world_step = K.world_step
world_reset = K.world_reset


TRAIL_RGB = np.array([[224, 32, 32], [32, 160, 32], [32, 64, 224]], dtype=np.uint8)


class HexFloorEnv(gym.Env):
    """The robot of Schembri, Mirolli & Baldassarre (ICDL 2007) on a floor of coloured trails.

    ## Description
    A wheelchair robot (30 cm) must reach a task's target junction from its start pose, seeing
    only a 6 x 2 patch of binary colour receptors just in front of it. On reaching the target
    (centre within 10 cm) it gets reward 1 and is put back at the start, as in the paper's
    adulthood: an episode is a stream of trials, ended by truncation.

    ## Action Space
    ``Box(0, 1, (2,), float32)``: a1 sets the turn (2 a1 - 1) x 30 deg, a2 the translation
    2 a2 cm; the robot rotates, then translates. A translation that would bring the centre within
    15 cm of a wall is not made and the robot turns by a random angle instead.

    ## Observation Space
    ``MultiBinary(36)``: receptor 3 j + c is colour c (0 red, 1 green, 2 blue) at sampling point
    j; points 0-5 are the near row (17 cm ahead), 6-11 the far row (21 cm), each row left to
    right at lateral offsets +10, +6, +2, -2, -6, -10 cm.

    | index | point | ahead | lateral |
    |---|---|---|---|
    | 0-2 | 0 | 17 cm | +10 cm |
    | 15-17 | 5 | 17 cm | -10 cm |
    | 18-20 | 6 | 21 cm | +10 cm |
    | 33-35 | 11 | 21 cm | -10 cm |

    ## Rewards
    1 on the step that reaches the target, 0 otherwise.

    ## Starting State
    The task's start pose (a junction, heading along the first trail of its route).

    ## Episode End
    Truncated after ``max_steps`` steps (default 5,000); ``terminate_on_success=True`` ends the
    episode at the first success instead of returning to the start. Through ``gym.make`` the
    TimeLimit wrapper truncates too (``env.spec.max_episode_steps``, default 5,000): for longer
    episodes pass both, e.g. ``gym.make(id, max_steps=20_000, max_episode_steps=20_000)``.

    ## Info
    ``pose``: (x cm, y cm, heading in degrees), the unit of the ``heading_deg`` column of
    ``evoimrl lifetime --trace-out``; ``successes`` so far; ``task`` name; ``target`` (x, y) cm.

    ## Arguments
    ``floor`` ("hexagon", "triangles", "squares"), ``tasks`` (task set; default: the floor's),
    ``task`` (index or name, default 0), ``max_steps``, ``terminate_on_success``,
    ``config`` (a :class:`evoimrl.config.Config` or a preset name; robot noise and geometry come
    from it), ``render_mode`` ("rgb_array").

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, floor: str = "hexagon", task: int | str = 0, tasks: str | None = None,
                 max_steps: int = 5000, terminate_on_success: bool = False,
                 config: Config | str = "paper", render_mode: str | None = None) -> None:
        _check_arguments(floor, task, tasks, max_steps, terminate_on_success, config)
        base = load_config(config) if isinstance(config, str) else config
        task_set = tasks or ("squares4" if floor == "squares" else "star6")
        # the caller's configuration with this floor and task set; every other field is kept
        self.cfg = dataclasses.replace(
            base, world=dataclasses.replace(base.world, floor=floor, tasks=task_set))
        self.world = build_world(self.cfg.world, self.cfg.robot)
        names = [t.name for t in self.world.tasks]
        if isinstance(task, str):
            if task not in names:
                raise ValueError(f"task: must be one of {names}, got {task!r}")
            task = names.index(task)
        if not 0 <= int(task) < len(names):
            raise ValueError(f"task: must be in [0, {len(names) - 1}], got {task!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {max_steps!r}")
        self.task_index = int(task)
        self.task = self.world.tasks[self.task_index]
        self.max_steps = int(max_steps)
        self.terminate_on_success = terminate_on_success
        self.render_mode = render_mode
        self.P, _ = kernel_params(self.cfg)
        self._task_row = self.world.task_array[self.task_index].copy()
        n_in = self.cfg.robot.n_inputs
        self.observation_space = spaces.MultiBinary(n_in)
        self.action_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self._pose = np.zeros(5)
        self._active = np.zeros(n_in + 4, dtype=np.uint64)
        self._n = 0
        self._action = np.zeros(2)
        self._steps = 0
        self._successes = 0
        self._background: np.ndarray | None = None

    def _obs(self) -> np.ndarray:
        obs = np.zeros(self.observation_space.n, dtype=np.int8)
        obs[self._active[: self._n]] = 1
        return obs

    def _info(self) -> dict[str, Any]:
        return {"pose": (float(self._pose[0]), float(self._pose[1]),
                         math.degrees(float(self._pose[2]))),
                "successes": self._successes, "task": self.task.name,
                "target": self.task.target}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._steps = 0
        self._successes = 0
        w = self.world
        self._n = int(world_reset(self.P, w.raster, w.ahead, w.lateral, self._pose,
                                  self._task_row, self._active, self.np_random))
        return self._obs(), self._info()

    def step(self, action):
        try:
            a = np.asarray(action, dtype=np.float64).reshape(2)
        except (TypeError, ValueError):
            raise ValueError(f"action: must be 2 numbers (turn, speed) in [0, 1], got "
                             f"{action!r}") from None
        if np.isnan(a).any():  # the world's kernel would step on nan; +-inf are clipped
            raise ValueError(f"action: must be 2 numbers (turn, speed) in [0, 1], not nan, "
                             f"got {action!r}")
        a = np.clip(a, 0.0, 1.0)
        self._action[:] = a
        w = self.world
        n, success = world_step(self.P, w.raster, w.ahead, w.lateral, self._pose, self._action,
                                self._task_row, self._active, self.np_random)
        self._n = int(n)
        self._steps += 1
        self._successes += int(success)
        terminated = bool(success) and self.terminate_on_success
        truncated = self._steps >= self.max_steps and not terminated
        return self._obs(), float(success), terminated, truncated, self._info()

    # --- rendering: 1 pixel per cm, no plotting library needed ---
    def _floor_image(self) -> np.ndarray:
        if self._background is None:
            fl = self.world.floor
            k = max(1, int(round(1.0 / fl.resolution)))
            r = fl.raster[::k, ::k]
            img = np.full(r.shape + (3,), 235, dtype=np.uint8)
            for c in range(3):
                img[(r >> c) & 1 == 1] = TRAIL_RGB[c]
            for p, col in ((self.task.start, (0, 0, 0)), (self.task.target, (250, 160, 0))):
                _disc(img, p[0], p[1], 4.0, col)
            self._background = img
        return self._background.copy()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        img = self._floor_image()
        x, y, c, s = self._pose[0], self._pose[1], self._pose[3], self._pose[4]
        _disc(img, x, y, self.cfg.robot.diameter / 2.0, (90, 90, 90))
        for j in range(len(self.world.ahead)):
            a, lat = self.world.ahead[j], self.world.lateral[j]
            _disc(img, x + a * c - lat * s, y + a * s + lat * c, 1.2, (0, 0, 0))
        return np.ascontiguousarray(img[::-1])  # y up


def _check_arguments(floor, task, tasks, max_steps, terminate_on_success, config) -> None:
    """The constructor's arguments' types, each refused naming the argument (the values are
    checked by the configuration and the task set)."""
    def integer(v):
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))

    if not isinstance(floor, str):
        raise TypeError(f"floor: must be a floor's name (a str), got {floor!r}")
    if not (integer(task) or isinstance(task, str)):
        raise TypeError(f"task: must be an index (int) or a task's name (str), got {task!r}")
    if tasks is not None and not (isinstance(tasks, str) and tasks):
        raise ValueError(f"tasks: must be None (the floor's task set) or a task set's name, "
                         f"got {tasks!r}")
    if not integer(max_steps):
        raise TypeError(f"max_steps: must be an int >= 1, got {max_steps!r}")
    if not isinstance(terminate_on_success, (bool, np.bool_)):
        raise TypeError(f"terminate_on_success: must be True or False, got "
                        f"{terminate_on_success!r}")
    if not isinstance(config, (str, Config)):
        raise TypeError(f"config: must be a preset's name (str) or an evoimrl.config.Config, "
                        f"got {config!r}")


def _disc(img: np.ndarray, x: float, y: float, r: float, colour) -> None:
    h, w = img.shape[:2]
    y0, y1 = max(0, int(y - r)), min(h, int(y + r) + 1)
    x0, x1 = max(0, int(x - r)), min(w, int(x + r) + 1)
    if y0 >= y1 or x0 >= x1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    mask = (xx + 0.5 - x) ** 2 + (yy + 0.5 - y) ** 2 <= r * r
    img[y0:y1, x0:x1][mask] = colour
