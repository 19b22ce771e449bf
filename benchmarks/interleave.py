"""Two lifetimes stepped in one loop against the same two lived one after the other.

    python benchmarks/interleave.py [--repeats 5] [--rounds 2]

A step of the lifetime kernel is a chain of dependent work; lifetimes are independent, so a
loop that takes one adult step of lifetime A and then the same step of lifetime B gives the
processor two chains to overlap. This script compiles such a loop from the kernel's own
functions (``kernels.packed_step`` for both lanes, each with its own generator and arrays;
childhood one lane after the other), uncached, and times it against
``kernels.lifetime_kernel`` run twice, on the bench lifetime of ``evoimrl bench`` (``paper``,
660,000 steps). Rounds alternate the two modes in fresh processes; each reports the best and
the median of ``--repeats`` timed pairs, in ns per lifetime-step. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numba

from evoimrl.lifetime import kernels as K

BENCH_SETS = ("lifetime.childhood_steps_per_expert=20000",
              "lifetime.adulthood_steps_per_task=100000", "lifetime.fitness_window=50000")


@numba.njit(_nrt=False, error_model="numpy")
def _adult_pair(w, L0, L1, ti, f0, r0, f1, r1, experts):
    ne = len(experts)
    r = K.adult_rules(w)
    s0 = K.adult_begin(w, r, L0, ti, f0, r0, experts)
    s1 = K.adult_begin(w, r, L1, ti, f1, r1, experts)
    for t in range(r.steps):
        s0 = K.packed_step(w, r, L0, ti, t, s0, ne)
        s1 = K.packed_step(w, r, L1, ti, t, s1, ne)
    a = K.adult_end(r, L0, ti, s0, experts)
    b = K.adult_end(r, L1, ti, s1, experts)
    return a[0], a[1], b[0], b[1]


@numba.njit(_nrt=False, error_model="numpy")
def _pair_kernel(w, L0, L1, experts):
    r0 = K.childhood(w, L0, experts)
    r1 = K.childhood(w, L1, experts)
    f0 = 0
    f1 = 0
    for ti in range(w.tasks.shape[0]):
        f0, r0, f1, r1 = _adult_pair(w, L0, L1, ti, f0, r0, f1, r1, experts)
    return r0


def time_mode(mode: str, repeats: int) -> dict[str, float]:
    """ns per lifetime-step of two lifetimes, ``pair`` (one loop) or ``single`` (in turn)."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=BENCH_SETS)
    if cfg.selector.actor_trace <= 0 or cfg.selector.critic_trace <= 0:
        raise SystemExit("interleave: the pair loop covers the packed selector path only")
    world = build_world(cfg.world, cfg.robot)
    setting = _setting(cfg, world, 0)
    genome = handcoded_genome(cfg)
    tag = K.experts_tag(cfg.experts.n_experts)
    steps = cfg.childhood_steps + len(world.tasks) * cfg.lifetime.adulthood_steps_per_task

    def lanes(i: int) -> tuple[K.Lane, K.Lane]:
        return (_prepare(cfg, world, genome, 10 + i, 0, None),
                _prepare(cfg, world, genome, 100 + i, 0, None))

    def run(a: K.Lane, b: K.Lane) -> None:
        if mode == "pair":
            _pair_kernel(setting, a, b, tag)
        else:
            K.lifetime_kernel(setting, a, tag)
            K.lifetime_kernel(setting, b, tag)

    run(*lanes(-1))  # compile (the pair) or load from the cache
    times = []
    for i in range(repeats):
        a, b = lanes(i)
        t = time.perf_counter()
        run(a, b)
        times.append((time.perf_counter() - t) / (2 * steps) * 1e9)
    times.sort()
    return {"best": times[0], "median": times[len(times) // 2]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--mode", choices=("pair", "single"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.mode:  # one measurement, in this (fresh) process
        print(json.dumps(time_mode(args.mode, args.repeats)))
        return 0
    out: dict[str, list[dict[str, float]]] = {"single": [], "pair": []}
    for _ in range(args.rounds):
        for mode in ("single", "pair"):
            r = subprocess.run([sys.executable, __file__, "--mode", mode, "--repeats",
                                str(args.repeats)], capture_output=True, text=True, check=True)
            out[mode].append(json.loads(r.stdout.strip().splitlines()[-1]))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
