"""How often an adult step senses the input pattern of the step before.

    python benchmarks/pattern_repeats.py [--seed S] [--out FILE.json]

Lives a full ``paper`` lifetime (hand-coded reinforcers, and two random genomes of
``random_genome`` with generators 1 and 2) with an every-step trace, rebuilds each adult
step's input pattern from the traced pose (the retina's sampling points on the floor raster),
and reports per genome: its fitness, the share of adult steps whose pattern equals the
previous step's, the mean number of active inputs, and the number of distinct patterns.
An update that skips work on a repeated pattern can save at most on that share of steps
(docs/performance.md). Prints one JSON object. About 200 MB of trace per lifetime and a few
minutes in all.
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
    rows = []
    for name, genome in genomes.items():
        res = run_lifetime(cfg, genome, seed=args.seed, trace_every=1)
        adult = res.trace[res.trace[:, K.T_PHASE] >= 0]
        key, n = patterns(world, P, adult)
        same = (key[1:] == key[:-1]) & (adult[1:, K.T_PHASE] == adult[:-1, K.T_PHASE])
        rows.append({"genome": name, "fitness": round(res.fitness, 4),
                     "adult_steps": len(adult), "repeat_share": round(float(same.mean()), 3),
                     "active_inputs_mean": round(float(n.mean()), 2),
                     "distinct_patterns": int(len(np.unique(key)))})
    result = {"preset": "paper", "seed": args.seed, "genomes": rows}
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
