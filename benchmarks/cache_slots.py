"""The adult pattern cache's size: adult steps in lanes with tables of several sizes.

    python benchmarks/cache_slots.py [--repeats 5] [--slots 16384,8192] [--genomes random]
        [--set SECTION.KEY=VALUE ...] [--out FILE.json]

Four ``paper`` lives (full length unless ``--set`` shortens them) live their childhood one
after the other, then their adulthood in lanes (``kernels.adult_lanes``, as
``kernels.lifetime_lanes`` does) with a pattern cache of each size in ``--slots`` (powers of
2; 3/4 of a table is filled, the patterns met after that have their commands computed), the
sizes alternating round by round, the same four lives for every size. The cache changes no
life: ``same_lives`` checks each lane's successes, curves, final selector and generator state
across the sizes. Reports ns per adult lifetime-step per size, the patterns each lane cached
(``filled``: at most 3/4 of the slots) and the memory of each lane's table. Sizes from 4 to
65,536 (the kernel's probe hashes a pattern to 16 bits). Pin it
(``taskset -c 1``) on an otherwise idle machine. The kernel must be in numba's cache
(``python -m evoimrl.lifetime.warm``).
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np
from _emit import (  # benchmarks/_emit.py
    Parser,
    cpu,
    emit,
    positive,
    ratios,
    refuse,
    spread,
    summary,
)

from evoimrl.errors import ConfigError
from evoimrl.lifetime import kernels as K

NL = 4


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(v) for v in text.split(",")]
    except ValueError:
        sizes = []
    # (the kernel's probe hashes a pattern to 16 bits: a larger table is not all reached)
    if (len(sizes) < 2 or len(set(sizes)) < len(sizes)
            or any(s < 4 or s > 65_536 or s & (s - 1) for s in sizes)):
        refuse(f"--slots: {text!r}: two or more different powers of 2 from 4 to 65536, "
               "comma-separated")
    return sizes


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--repeats", type=positive, default=5)
    p.add_argument("--slots", default="16384,8192", help="table sizes, comma-separated")
    p.add_argument("--genomes", choices=("handcoded", "random"), default="handcoded")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    sizes = _sizes(args.slots)
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome, random_genome
    from evoimrl.lifetime.run import _prepare, _setting, lanes_cover
    from evoimrl.world.world import build_world

    try:
        cfg = load_config("paper", overrides=args.set)
        world = build_world(cfg.world, cfg.robot)
    except ConfigError as e:
        refuse(str(e))
    setting = _setting(cfg, world, 0)
    if not lanes_cover(cfg, setting):
        refuse("the adult lanes do not cover this setting (kernels.lanes_cover)")
    tag = K.experts_tag(cfg.experts.n_experts)
    width = 4 * cfg.experts.n_experts

    def genome(i: int) -> np.ndarray:
        if args.genomes == "random":
            return random_genome(cfg, np.random.default_rng(1000 + i))
        return handcoded_genome(cfg)

    def four(i: int, slots: int) -> tuple:
        lanes = []
        for j in range(NL):
            L = _prepare(cfg, world, genome(NL * i + j), 10 * i + j + 1, 0, None)
            L = L._replace(work=L.work._replace(ckeys=np.full(slots, -1, dtype=np.int64),
                                                cvals=np.zeros((slots, width))))
            K.childhood(setting, L, tag)
            lanes.append(L)
        return tuple(lanes)

    def adult(lanes: tuple) -> tuple[float, tuple]:
        D, E, T, US = K.lanes_scratch()
        fills, rows = (np.int64(0),) * NL, (np.int64(0),) * NL
        t = time.perf_counter()
        for ti in range(len(world.tasks)):
            fills, rows = K.adult_lanes(setting, lanes, ti, fills, rows, tag, D, E, T, US,
                                        (1 << NL) - 1)
        return time.perf_counter() - t, fills

    def life(L) -> list:
        return [L.successes.tolist(), L.curves.tolist(), L.decisions.tolist(), L.SU.tolist(),
                L.su.tolist(), str(L.rng.bit_generator.state)]

    steps = NL * len(world.tasks) * cfg.lifetime.adulthood_steps_per_task
    adult(four(0, sizes[0]))  # the kernel loaded
    times: dict[int, list[float]] = {s: [] for s in sizes}
    filled: dict[int, list[int]] = {s: [] for s in sizes}
    same = True
    for i in range(1, args.repeats + 1):
        lives = {}
        for s in sizes:
            lanes = four(i, s)
            dt, fills = adult(lanes)
            times[s].append(dt / steps * 1e9)
            filled[s] += [int(f) for f in fills]
            lives[s] = [life(L) for L in lanes]
        same = same and all(lives[s] == lives[sizes[0]] for s in sizes)
    out: dict = {"command": "python benchmarks/cache_slots.py " + " ".join(sys.argv[1:]),
                 "cpu": cpu(), "genomes": args.genomes, "overrides": args.set,
                 "adult_steps_per_lifetime": steps // NL}
    for s in sizes:
        out[str(s)] = {**spread(times[s]),
                       "filled": {"min": min(filled[s]), "median": statistics.median(filled[s]),
                                  "max": max(filled[s])},
                       "table_mib_per_lane": round(s * (8 + 8 * width) / 2**20, 2)}
    for s in sizes[1:]:
        out[f"{s}_over_{sizes[0]}"] = ratios(times[s], times[sizes[0]])
    out["same_lives"] = same
    return emit(out, args.out)


if __name__ == "__main__":
    sys.exit(main())
