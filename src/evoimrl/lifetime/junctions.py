"""Does the adult selector switch experts where one colour's trail meets another's?

The paper (Sec. IV, Fig. 3c-h): "when a color trail ends and the robot arrives at junctions,
the selector needs only to learn to select the expert that is best suited to follow the
trail which leads to the target". :func:`evoimrl.lifetime.diagnostics.selector_match`
counts every on-trail step; this module isolates the junctions.

Definitions (assumption; the paper shows traces, not a number), over every step of each
task's fitness window (a lifetime traced at every step, ``run_lifetime(trace_every=1)``):

- the colour under the retina's centre at each step
  (:func:`evoimrl.world.robot.colour_contexts`; 0-2 one colour, 3 bare floor, 4 several);
- a *colour run*: consecutive steps on one colour c that some expert follows, at least
  ``settle`` (3) steps long;
- a *crossing*: two colour runs of different colours c1 -> c2 with at most ``gap`` (10)
  steps between them (bare floor or a junction's mixed colours), no return to the task's
  start between them (a success or a timeout puts the robot back), and different best
  followers (:func:`evoimrl.lifetime.diagnostics.best_followers`): a crossing where one
  expert follows both colours asks for no switch;
- ``switched``: at a crossing, the expert chosen at most of the first ``settle`` steps on
  c2 is c2's best follower; ``before``: the expert chosen at most of the last ``settle``
  steps on c1 is c1's best follower. A selector that chooses uniformly at random scores
  about 1 / experts on both (``chance``).
"""

from __future__ import annotations

import numpy as np

from evoimrl.config import Config
from evoimrl.lifetime import kernels as K  # noqa: N812
from evoimrl.lifetime.run import LifetimeResult, lived_config
from evoimrl.world.robot import colour_contexts
from evoimrl.world.world import build_world

SETTLE = 3  # assumption: steps of a run that count as its start or end (module docstring)
GAP = 10  # assumption: most steps between two runs of one crossing

def _runs(values: np.ndarray) -> list[tuple[int, int, int]]:
    """(start, end exclusive, value) of each run of equal values."""
    if len(values) == 0:
        return []
    cut = np.flatnonzero(np.diff(values)) + 1
    starts = np.concatenate(([0], cut))
    ends = np.concatenate((cut, [len(values)]))
    return [(int(a), int(b), int(values[a])) for a, b in zip(starts, ends, strict=True)]


def _majority(experts: np.ndarray) -> int:
    return int(np.bincount(experts.astype(np.int64)).argmax())


def crossings(cfg: Config, trace: np.ndarray, best: list[int | None],
              settle: int = SETTLE, gap: int = GAP) -> list[dict[str, int]]:
    """Every crossing (module docstring) in the fitness windows of an every-step ``trace``:
    task, step, from and to colour, and whether the selector's choice matched before and
    switched after. ``best``: per colour, its best follower or None."""
    lt = cfg.lifetime
    start = lt.adulthood_steps_per_task - lt.fitness_window
    floor = build_world(cfg.world, cfg.robot).floor
    out: list[dict[str, int]] = []
    for task in range(int(trace[:, K.T_PHASE].max()) + 1):
        rows = trace[(trace[:, K.T_PHASE] == task) & (trace[:, K.T_STEP] >= start)]
        if len(rows) < 2:
            continue
        if np.any(np.diff(rows[:, K.T_STEP]) != 1):
            raise ValueError("crossings needs a trace of every step (trace_every=1)")
        ctx = colour_contexts(floor, cfg.robot, rows[:, K.T_X], rows[:, K.T_Y],
                              rows[:, K.T_HEADING])
        # a return to the start between two rows: a success or a timeout (a jump)
        jump = np.hypot(np.diff(rows[:, K.T_X]), np.diff(rows[:, K.T_Y])) > 2 * cfg.robot.max_speed
        episode = np.concatenate(([0], np.cumsum(jump)))
        experts = rows[:, K.T_EXPERT]
        last: tuple[int, int, int] | None = None  # the previous colour run
        for a, b, c in _runs(ctx):
            if c >= 3 or best[c] is None or b - a < settle:
                continue
            if (last is not None and last[2] != c and a - last[1] <= gap
                    and episode[last[0]] == episode[b - 1] and best[last[2]] != best[c]):
                c1 = last[2]
                out.append({"task": task, "step": int(rows[a, K.T_STEP]), "from": c1, "to": c,
                            "before": int(_majority(experts[last[1] - settle:last[1]])
                                          == best[c1]),
                            "switched": int(_majority(experts[a:a + settle]) == best[c])})
            last = (a, b, c)
    return out


def junction_switching(cfg: Config, result: LifetimeResult,
                       table: np.ndarray | None = None) -> dict[str, float | int | None]:
    """The junction measures of a life traced at every step: ``crossings`` (their number),
    ``switched`` and ``before`` (fractions of the crossings; None without crossings) and
    ``chance`` (1 / experts). ``table``: the life's :func:`diagnostics.skill_table` if
    already computed."""
    from evoimrl.lifetime.diagnostics import best_followers, skill_table

    if result.trace is None:
        raise ValueError("junction_switching needs a lifetime run with trace_every = 1")
    cfg = lived_config(cfg, result)
    best = best_followers(skill_table(cfg, result) if table is None else table)
    trace = result.trace
    if result.sub_selectors is not None:  # a sub-selector's choice: the expert it chose
        from evoimrl.lifetime.diagnostics import acting_experts

        trace = trace.copy()
        trace[:, K.T_EXPERT] = acting_experts(cfg, result, trace)
    xs = crossings(cfg, trace, best)
    n = len(xs)
    return {"crossings": n,
            "switched": sum(x["switched"] for x in xs) / n if n else None,
            "before": sum(x["before"] for x in xs) / n if n else None,
            "chance": 1.0 / cfg.experts.n_experts}
