"""Expert-skill diagnostics: how well one expert, driving alone, follows one colour.

Definitions (assumption; the paper only says "each expert has specialized to follow one
color", Sec. IV, Fig. 3b):

- trials: every floor segment of colour c whose two ends lie at least ``robot.wall_margin``
  + 20 cm inside the arena, in both directions; the robot's centre starts at the segment's
  first end (a junction), heading along it or ``offset_deg`` (25) to either side, so its
  retina looks at the segment but a robot that does not steer drives off it;
- the expert drives alone, frozen, without action noise, for ``steps`` steps (walls as in the
  lifetime: no translation and a random turn);
- a trial's *traversal* lasts until the robot's centre has progressed, along the segment,
  to where its far retina row reaches the segment's end (length minus the farthest retina
  row), or until ``steps`` steps have passed;
- ``on_colour``: fraction of the traversal steps at which at least one receptor of colour c
  is active;
- ``speed``: mean translation per traversal step, cm (a robot that stalls or wanders off
  uses up the ``steps`` budget, which lowers both);
- ``patrol_on_colour``, ``patrol_speed``: the same over all ``steps`` steps, whatever
  happens after the segment's end.

On the hexagon floor every segment of a colour is an isolated 40 cm trail joined at its ends to
the two other colours, so there is no colour-c trail to continue on at a segment's end. What to
do there is the selector's business (Sec. IV: "when a color trail ends and the robot arrives
at junctions, the selector needs only to learn to select the expert that is best suited to
follow the trail which leads to the target"): a good follower tracks its segment at speed
(``on_colour``, ``speed``). ``patrol_*`` shows what it does afterwards: hand-built linear
followers that turn back onto the segment score ~0.5 at full speed (~0.7 if they stop to
turn, at ~0.75 cm/step), because a U-turn takes the 17-21 cm-ahead retina off the trail.

An expert *follows* colour c when it meets both follower targets on c's trails:
``on_colour >= FOLLOWER_ON_COLOUR`` (0.8) and ``speed >= FOLLOWER_SPEED`` (1.5 cm/step)
(:func:`is_follower`; assumption, set where hand-built followers score 1.0 and 1.9 cm/step and
a straight-ahead driver 0.69).

Calibration (measured): a traversal is short (~10 steps at full speed), so ``on_colour`` is
lenient: a frozen straight-ahead driver scores 0.69, a hand-built follower 1.0 on its colour
and 0.66 on another. Compare an expert's own colour with the other colours.
"""

from __future__ import annotations

import math

import numpy as np

from evoimrl.config import Config
from evoimrl.lifetime import kernels as K  # noqa: N812
from evoimrl.lifetime.run import LifetimeResult, kernel_expert_layers, kernel_params, lived_config
from evoimrl.world.world import build_world

FOLLOWER_ON_COLOUR = 0.8  # assumption: the follower targets (module docstring)
FOLLOWER_SPEED = 1.5  # cm per step


def is_follower(on_colour: float, speed: float) -> bool:
    """Whether an expert with this skill on a colour follows it (the follower targets)."""
    return on_colour >= FOLLOWER_ON_COLOUR and speed >= FOLLOWER_SPEED


SPECIFICITY = 0.15  # assumption: on-colour margin over the expert's mean on the other colours


def follows_specifically(table: np.ndarray, expert: int, colour: int) -> bool:
    """The expert meets the follower targets on ``colour`` and its on-colour fraction there
    exceeds its mean on the other colours by ``SPECIFICITY`` (a frozen straight-ahead driver
    scores about the same on every colour, and at full speed passes the targets on one by
    chance; a hand-built follower scores 1.0 on its colour and 0.66 on the others)."""
    on, speed = table[expert, colour]
    others = [table[expert, c, 0] for c in range(table.shape[1]) if c != colour]
    return is_follower(on, speed) and on - float(np.mean(others)) >= SPECIFICITY


def followed_colours(table: np.ndarray, expert: int) -> list[int]:
    """The colours expert ``expert`` follows, from a :func:`skill_table`."""
    return [c for c in range(table.shape[1]) if is_follower(*table[expert, c])]


def trial_starts(cfg: Config, colour: int, inset: float = 20.0,
                 offset_deg: float = 25.0) -> np.ndarray:
    """Starts (x, y, heading rad, segment direction rad, exit progress cm) of
    :func:`expert_skill`: each segment of ``colour`` well inside the arena, from either end,
    heading along it and +-``offset_deg`` off it; the traversal ends at progress (along the
    segment) = segment length - farthest retina row."""
    floor = build_world(cfg.world, cfg.robot).floor
    lo, hi = cfg.robot.wall_margin + inset, floor.size - cfg.robot.wall_margin - inset
    reach = max(cfg.robot.retina_rows)
    rows = []
    for (x0, y0, x1, y1), c in zip(floor.segments, floor.colours, strict=True):
        if c != colour or min(x0, y0, x1, y1) < lo or max(x0, y0, x1, y1) > hi:
            continue
        h = math.atan2(y1 - y0, x1 - x0)
        exit_at = math.hypot(x1 - x0, y1 - y0) - reach
        for off in (-offset_deg, 0.0, offset_deg):
            o = math.radians(off)
            rows.append((x0, y0, (h + o) % (2 * math.pi), h, exit_at))
            rows.append((x1, y1, (h + math.pi + o) % (2 * math.pi), h + math.pi, exit_at))
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def _actor_array(cfg: Config, actors: LifetimeResult | np.ndarray) -> np.ndarray:
    A = actors.actors if isinstance(actors, LifetimeResult) else np.asarray(actors, float)
    n, d = cfg.experts.n_experts, cfg.robot.n_inputs + 1
    if A.shape != (n, 2, d):
        raise ValueError(f"actors: shape must be {(n, 2, d)}, got {A.shape}")
    return np.ascontiguousarray(A.transpose(2, 0, 1).reshape(d, 2 * n))


def _layers(cfg: Config, actors: LifetimeResult | np.ndarray) -> K.ExpertLayers:
    """The experts' hidden layers of a life (experts.hidden > 0), else empty ones."""
    if cfg.experts.hidden == 0:
        return kernel_expert_layers(cfg, None)
    if not isinstance(actors, LifetimeResult) or actors.expert_layers is None:
        raise ValueError("actors: with experts.hidden > 0 the skills need a LifetimeResult "
                         "(its expert_layers), not an actor array")
    return kernel_expert_layers(cfg, actors.expert_layers)


def expert_skill(cfg: Config, actors: LifetimeResult | np.ndarray, expert: int, colour: int,
                 steps: int = 200, seed: int = 0) -> dict[str, float]:
    """Expert ``expert`` driving alone on the trails of ``colour`` (0 red, 1 green, 2 blue).

    ``actors`` is a :class:`LifetimeResult` (its post-childhood actors) or an (N, 2, D)
    array. Returns ``on_colour``, ``speed``, ``patrol_on_colour``, ``patrol_speed`` and
    ``trials`` (the number of start poses); definitions in the module docstring."""
    if isinstance(actors, LifetimeResult):
        cfg = lived_config(cfg, actors)
    world = build_world(cfg.world, cfg.robot)
    P, _ = kernel_params(cfg)
    starts = trial_starts(cfg, colour)
    work = K.workspace(cfg.experts.n_experts, cfg.robot.n_inputs + 1)
    out = np.zeros((starts.shape[0], 5))
    K.drive_alone(P, world.raster, world.ahead, world.lateral, starts,
                  _actor_array(cfg, actors), _layers(cfg, actors), expert, colour, steps,
                  np.random.default_rng(seed), work.bufs[0], work, out)
    trav = max(1.0, float(out[:, 0].sum()))
    total = steps * max(1, starts.shape[0])
    return {"on_colour": float(out[:, 1].sum() / trav), "speed": float(out[:, 2].sum() / trav),
            "patrol_on_colour": float(out[:, 3].sum() / total),
            "patrol_speed": float(out[:, 4].sum() / total), "trials": int(starts.shape[0])}


def skill_table(cfg: Config, actors: LifetimeResult | np.ndarray,
                steps: int = 200) -> np.ndarray:
    """(N, 3, 2) array: [expert, colour] -> (on_colour, speed) of :func:`expert_skill`."""
    if isinstance(actors, LifetimeResult):
        cfg = lived_config(cfg, actors)
    n = cfg.experts.n_experts
    tab = np.zeros((n, 3, 2))
    for k in range(n):
        for c in range(3):
            r = expert_skill(cfg, actors, k, c, steps)
            tab[k, c] = (r["on_colour"], r["speed"])
    return tab


def best_followers(table: np.ndarray) -> list[int | None]:
    """Per colour, the expert that follows it (:func:`is_follower`) with the highest on-colour
    fraction, or None when no expert follows it."""
    out: list[int | None] = []
    for c in range(table.shape[1]):
        followers = [k for k in range(table.shape[0]) if is_follower(*table[k, c])]
        out.append(max(followers, key=lambda k: table[k, c, 0]) if followers else None)
    return out


def selector_match(cfg: Config, result: LifetimeResult) -> dict[str, float | int | None]:
    """How the adult selector uses the experts (Sec. IV, Fig. 3): over the traced adult steps
    of each task's fitness window at which the retina's centre is on one colour c that some
    expert follows, the fraction at which the chosen expert is c's best follower
    (:func:`best_followers` of the life's actors). ``match`` is None without such steps;
    ``chance`` is 1 / experts; ``steps`` the steps counted; a sub-selector's choice counts
    as the expert it chose (:func:`acting_experts`); ``colours_followed`` how many
    colours have a follower; ``specific_experts`` how many experts follow exactly one colour
    specifically (:func:`follows_specifically`). Needs a trace
    (``run_lifetime(trace_every=...)``)."""
    cfg = lived_config(cfg, result)
    from evoimrl.world.robot import colour_contexts

    if result.trace is None:
        raise ValueError("selector_match needs a lifetime run with trace_every > 0")
    floor = build_world(cfg.world, cfg.robot).floor
    table = skill_table(cfg, result)
    best = best_followers(table)
    specific = sum(sum(follows_specifically(table, k, c) for c in range(3)) == 1
                   for k in range(table.shape[0]))
    lt = cfg.lifetime
    start = lt.adulthood_steps_per_task - lt.fitness_window
    tr = result.trace
    rows = tr[(tr[:, K.T_PHASE] >= 0) & (tr[:, K.T_STEP] >= start)]
    ctx = colour_contexts(floor, cfg.robot, rows[:, K.T_X], rows[:, K.T_Y], rows[:, K.T_HEADING])
    hits = total = 0
    for c, k in zip(ctx, acting_experts(cfg, result, rows), strict=True):
        if c < 3 and best[c] is not None:
            total += 1
            hits += int(k) == best[c]
    return {"match": hits / total if total else None, "steps": total,
            "chance": 1.0 / cfg.experts.n_experts,
            "colours_followed": sum(b is not None for b in best),
            "specific_experts": int(specific)}


def acting_experts(cfg: Config, result: LifetimeResult, rows: np.ndarray) -> np.ndarray:
    """The expert that acted at each adult trace row: the chosen child (the trace's
    ``expert`` column), or for a sub-selector (``selector.sub_selectors``) the expert it
    chose, greedily as in adulthood, on the retina's reading at the row's pose (without
    sensor noise). Childhood rows keep the child: a sub-selector's childhood choice is a
    draw the trace does not hold."""
    out = rows[:, K.T_EXPERT].astype(np.int64)
    if result.sub_selectors is None:
        return out
    from evoimrl.learners.selector import greedy_choice
    from evoimrl.world.robot import read_retina

    floor = build_world(cfg.world, cfg.robot).floor
    n, W = result.actors.shape[0], result.sub_selectors["W"]
    for i in np.flatnonzero((out >= n) & (rows[:, K.T_PHASE] >= 0)):
        r = rows[i]
        x = read_retina(floor, cfg.robot, r[K.T_X], r[K.T_Y], r[K.T_HEADING])
        out[i] = greedy_choice(W[out[i] - n], x)
    return out


def routes_alone(cfg: Config, result: LifetimeResult, steps: int | None = None,
                 seed: int = 0) -> np.ndarray:
    """Which selector child drives which task alone (docs/model.md#recursive-hierarchy):
    (children, tasks) steps from the task's start to its target when child k (an expert,
    or with ``selector.sub_selectors`` a sub-selector choosing greedily among the experts,
    as in adulthood) alone drives the frozen robot without noise, or 0 when it does not
    arrive within ``steps`` (default: ``lifetime.adult_timeout``, else 300). The readable
    reference's rules (draws, if any: sensor noise, walls, from a generator of its own per
    task, ``(seed, task)``, the same for every child)."""
    from evoimrl.learners.expert import actor_output
    from evoimrl.lifetime.reference import ReferenceState, _act_and_move, _acting_expert, _sense

    cfg = lived_config(cfg, result)
    if cfg.experts.hidden > 0:
        raise ValueError("routes_alone: drives 2-layer experts (experts.hidden = 0)")
    world = build_world(cfg.world, cfg.robot)
    steps = steps or cfg.lifetime.adult_timeout or 300
    A = result.actors
    st = ReferenceState(pose=np.zeros(3), A=A, V=result.evaluators, SU=result.selector,
                        su=np.zeros(A.shape[2]))
    if result.sub_selectors is not None:
        st.QW = result.sub_selectors["W"]
    out = np.zeros((result.selector.shape[0], len(world.tasks)), dtype=np.int64)
    for k in range(out.shape[0]):
        for ti, task in enumerate(world.tasks):
            rng = np.random.default_rng((seed, ti))
            st.pose[:] = (task.start[0], task.start[1], math.radians(task.heading) % (2 * math.pi))
            for t in range(steps):
                x = _sense(cfg, world.floor, st.pose, rng)
                e = _acting_expert(st, k, x, None)
                _act_and_move(cfg, world.floor, st, actor_output(A[e], x), 0.0, rng)
                if math.dist(st.pose[:2], task.target) <= cfg.world.target_radius:
                    out[k, ti] = t + 1
                    break
    return out
