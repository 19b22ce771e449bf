"""How often an adult step senses the input pattern of the step before.

    python benchmarks/pattern_repeats.py [--seed S] [--out FILE.json]

Lives a full ``paper`` lifetime (hand-coded reinforcers, and two random genomes of
``random_genome`` with generators 1 and 2) with an every-step trace, rebuilds each adult
step's input pattern from the traced pose (the retina's sampling points on the floor raster),
and reports per genome: its fitness, the share of adult steps whose pattern equals the
previous step's, the mean number of active inputs, the number of distinct patterns, and
the share of steps whose retina a conservative pose bound could not skip
(``bound_read_share``: :func:`bound_reads`). An update that skips work on a repeated pattern
can save at most on the first share of steps, a retina that skips its read on the second's
complement (docs/performance.md). Prints one JSON object. About 200 MB of trace per
lifetime and a few minutes in all.
"""

from __future__ import annotations

import math

import numpy as np
from _emit import Parser, emit, summary  # benchmarks/_emit.py

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome, random_genome
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.run import kernel_params, run_lifetime
from evoimrl.world.world import build_world


def patterns(world, P: np.ndarray, trace: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The input pattern (bit mask) and the number of active inputs at each traced pose, read
    by the kernel's own :func:`evoimrl.lifetime.kernels.sense_key` (no sensor noise)."""
    key = np.zeros(len(trace), dtype=np.int64)
    n = np.zeros(len(trace), dtype=np.int64)
    active = np.zeros(len(world.ahead) * 3 + 3, dtype=np.uint64)
    pose = np.zeros(5)
    rng = np.random.default_rng(0)  # not drawn from: no sensor noise
    for t, (x, y, h) in enumerate(trace[:, [K.T_X, K.T_Y, K.T_HEADING]]):
        pose[:] = x, y, h, math.cos(h), math.sin(h)
        n[t], key[t] = K.sense_key(pose, world.raster, P[K.P_INV_RES], P[K.P_PAD], world.ahead,
                                   world.lateral, active, 0.0, rng)
    return key, n


CHUNK = 100_000  # traced steps per chunk of bound_reads


def cell_margins(raster: np.ndarray, cap: int = 80) -> np.ndarray:
    """Per raster cell, its chessboard distance in cells to the nearest cell of another colour
    (the bits ``& 7``), at most ``cap`` (a smaller value is a safe underestimate)."""
    v = raster & 7
    d = np.ones(v.shape, dtype=np.int64)
    uniform = np.ones(v.shape, dtype=bool)  # every cell within radius k - 1 has c's colour
    for k in range(1, cap):
        nxt = uniform.copy()
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == dx == 0:
                    continue
                sv = np.roll(np.roll(v, dy, 0), dx, 1)
                su = np.roll(np.roll(uniform, dy, 0), dx, 1)
                nxt &= su & (sv == v)
        nxt[[0, -1], :] = nxt[:, [0, -1]] = False  # (no wrap-around at the border)
        uniform = nxt
        d[uniform] = k + 1
        if not uniform.any():
            break
    return d


def bound_reads(world, P: np.ndarray, trace: np.ndarray, margins: np.ndarray) -> float:
    """The share of traced steps whose retina a conservative pose bound could not skip: after
    a full read at pose p, skip while the robot's displacement since then (the sum of
    |translation| + rho |turn| per step, rho the farthest sampling point's distance from the
    robot) stays below the smallest distance from a sampling point to a cell of another colour
    (its cell's margin less one cell): no sampling point can then have left its colour."""
    x, y, h = (trace[:, c] for c in (K.T_X, K.T_Y, K.T_HEADING))
    safe = np.empty(len(x))
    ahead, lateral = world.ahead[None], world.lateral[None]
    for a in range(0, len(x), CHUNK):  # (12 points a step: in chunks, a few MB at a time)
        b = min(a + CHUNK, len(x))
        c, s = np.cos(h[a:b, None]), np.sin(h[a:b, None])
        ix = ((x[a:b, None] + ahead * c - lateral * s) * P[K.P_INV_RES] + P[K.P_PAD])
        iy = ((y[a:b, None] + ahead * s + lateral * c) * P[K.P_INV_RES] + P[K.P_PAD])
        m = margins[iy.astype(np.int64), ix.astype(np.int64)]
        safe[a:b] = (m - 1).min(axis=1) / P[K.P_INV_RES] - 1e-6  # cm
    rho = float(np.hypot(world.ahead, world.lateral).max())
    turn = np.abs((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)
    moved = np.hypot(np.diff(x), np.diff(y)) + rho * turn
    reads, acc, budget = 1, 0.0, safe[0]
    for t in range(1, len(x)):
        acc += moved[t - 1]
        if acc > 0.0 and acc >= budget:  # (a robot that has not moved senses the same)
            reads, acc, budget = reads + 1, 0.0, safe[t]
    return reads / len(x)


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--seed", type=int, default=5, help="lifetime seed (default 5)")
    p.add_argument("--out", help="also write the JSON object to this file")
    args = p.parse_args(argv)
    cfg = load_config("paper")
    world = build_world(cfg.world, cfg.robot)
    P, _ = kernel_params(cfg)
    genomes = {"handcoded": handcoded_genome(cfg)}
    for g in (1, 2):
        genomes[f"random (generator {g})"] = random_genome(cfg, np.random.default_rng(g))
    margins = cell_margins(world.raster)
    rows = []
    for name, genome in genomes.items():
        res = run_lifetime(cfg, genome, seed=args.seed, trace_every=1)
        adult = res.trace[res.trace[:, K.T_PHASE] >= 0]
        key, n = patterns(world, P, adult)
        same = (key[1:] == key[:-1]) & (adult[1:, K.T_PHASE] == adult[:-1, K.T_PHASE])
        rows.append({"genome": name, "fitness": round(res.fitness, 4),
                     "adult_steps": len(adult), "repeat_share": round(float(same.mean()), 3),
                     "active_inputs_mean": round(float(n.mean()), 2),
                     "distinct_patterns": int(len(np.unique(key))),
                     "bound_read_share": round(bound_reads(world, P, adult, margins), 3)})
    result = {"preset": "paper", "seed": args.seed, "genomes": rows}
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
