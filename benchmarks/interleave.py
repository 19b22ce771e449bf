"""Two lifetimes stepped in one loop against the same two lived one after the other.

    python benchmarks/interleave.py [--repeats 5] [--rounds 2] [--modes single,pair,phases]

A step of the lifetime kernel is a chain of dependent work; lifetimes are independent, so a
loop that steps two lifetimes gives the processor two chains to overlap. Two such loops are
compiled from the kernel's own functions (each lane with its own generator and arrays,
childhood one lane after the other), uncached:

- ``pair``: one whole adult step of lifetime A (``kernels.packed_step``), then the same step
  of lifetime B. A step is several hundred instructions, more than the processor's window of
  instructions in flight, so the two chains are far apart in the instruction stream;
- ``phases``: the same step phase by phase, each phase for A then for B (the pattern lookup,
  the choice, the move, the outcome, the retina, the selector update), so that the two
  lanes' work of one phase is a few dozen to a few hundred instructions apart.

Each is timed against ``kernels.lifetime_kernel`` run twice (``single``), on the bench
lifetime of ``evoimrl bench`` (``paper``, 660,000 steps). Each round is a fresh process
in which the modes alternate repeat by repeat (so that one repeat's modes meet the same
machine: this machine's speed drifts by up to 1.5 times within minutes); it reports every
repeat's time and the best and the median, in ns per lifetime-step. Prints one JSON
object; ``same_lives`` says whether every mode gave the two lives (their successes per task
and final selector) bit for bit.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numba
import numpy as np
from _emit import Parser, positive, refuse, summary  # benchmarks/_emit.py

from evoimrl.bench import bench_steps
from evoimrl.lifetime import kernels as K


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _learn(r, work, cur, n, nxt, nn, k, k_prev, reward, done, cut, v, ne):
    """The selector's part of :func:`kernels.packed_step` for one lane: learn cur -> nxt (or
    only score nxt), the traces ended after a reset. Returns (V(nxt), the previous choice)."""
    if ((not r.requires_repeat) or k == k_prev) and not cut:
        v = K.learn_and_score(work.G, work.ts, cur, n, nxt, nn, work.probs, k, reward, done, v,
                              r.gamma, r.lr_critic, r.lr_actor, r.lam_a, r.lam_v, r.policy,
                              r.entropy, ne)
    else:
        v = K.scores(work.G, work.ts, nxt, nn, work.probs, ne)
    if done or cut:
        K.traces_end_packed(work.G, work.ts, ne)
        return v, np.int64(-1)
    return v, np.int64(k)


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _phase_pair_step(w, r, L0, L1, ti, t, s0, s1, ne):
    """One adult step of each lane, :func:`kernels.packed_step` phase by phase: the commands
    of both, the choices of both, both moves, both outcomes, both retinas, both selector
    updates. Each lane's work and draws keep their own order, so each life is its own."""
    n0, key0, v0, kp0, since0, tot0, suc0, fill0, row0, p0 = s0
    n1, key1, v1, kp1, since1, tot1, suc1, fill1, row1, p1 = s1
    w0, w1 = L0.work, L1.work
    cur0, nxt0 = w0.bufs[p0], w0.bufs[1 - p0]
    cur1, nxt1 = w1.bufs[p1], w1.bufs[1 - p1]
    slot0, fill0 = K._commands(w, r, L0, key0, cur0, n0, fill0, ne)
    slot1, fill1 = K._commands(w, r, L1, key1, cur1, n1, fill1, ne)
    k0 = K.choose(r.policy, ne, w0.probs, L0.rng)
    k1 = K.choose(r.policy, ne, w1.probs, L1.rng)
    K._act_and_move(w, L0, slot0, k0, cur0, n0)
    K._act_and_move(w, L1, slot1, k1, cur1, n1)
    rw0, d0, c0, since0, tot0, suc0 = K._outcome(w, r, L0, ti, t, since0, tot0, suc0)
    rw1, d1, c1, since1, tot1, suc1 = K._outcome(w, r, L1, ti, t, since1, tot1, suc1)
    nn0, kn0 = K._sense_next(w, r, L0, nxt0)
    nn1, kn1 = K._sense_next(w, r, L1, nxt1)
    v0, kp0 = _learn(r, w0, cur0, n0, nxt0, nn0, k0, kp0, rw0, d0, c0, v0, ne)
    v1, kp1 = _learn(r, w1, cur1, n1, nxt1, nn1, k1, kp1, rw1, d1, c1, v1, ne)
    return ((nn0, kn0, v0, kp0, since0, tot0, suc0, fill0, row0, 1 - p0),
            (nn1, kn1, v1, kp1, since1, tot1, suc1, fill1, row1, 1 - p1))


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _step_pair_step(w, r, L0, L1, ti, t, s0, s1, ne):
    """One whole adult step of lane 0 (:func:`kernels.packed_step`), then of lane 1."""
    return K.packed_step(w, r, L0, ti, t, s0, ne), K.packed_step(w, r, L1, ti, t, s1, ne)


@numba.njit(_nrt=False, error_model="numpy")
def _adult_two(w, L0, L1, ti, f0, r0, f1, r1, experts, phases):
    ne = len(experts)
    r = K.adult_rules(w)
    s0 = K.adult_begin(w, r, L0, ti, f0, r0, experts)
    s1 = K.adult_begin(w, r, L1, ti, f1, r1, experts)
    if phases:
        for t in range(r.steps):
            s0, s1 = _phase_pair_step(w, r, L0, L1, ti, t, s0, s1, ne)
    else:
        for t in range(r.steps):
            s0, s1 = _step_pair_step(w, r, L0, L1, ti, t, s0, s1, ne)
    a = K.adult_end(r, L0, ti, s0, experts)
    b = K.adult_end(r, L1, ti, s1, experts)
    return a[0], a[1], b[0], b[1]


@numba.njit(_nrt=False, error_model="numpy")
def _two_kernel(w, L0, L1, experts, phases):
    """Two lives in one loop: childhood one lane after the other, then each task's adult
    steps of both lanes together, phase by phase (``phases``) or step by step."""
    r0 = K.childhood(w, L0, experts)
    r1 = K.childhood(w, L1, experts)
    f0 = np.int64(0)
    f1 = np.int64(0)
    for ti in range(w.tasks.shape[0]):
        f0, r0, f1, r1 = _adult_two(w, L0, L1, ti, f0, r0, f1, r1, experts, phases)
    return r0


def time_modes(modes: list[str], repeats: int) -> dict[str, dict]:
    """ns per lifetime-step of two lifetimes in each of ``modes`` (``single``: in turn,
    ``pair``, ``phases``: in one loop), the modes alternating repeat by repeat in this
    process, so that each repeat's modes meet the same machine."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=bench_steps())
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

    def run(mode: str, a: K.Lane, b: K.Lane) -> None:
        if mode in ("pair", "phases"):
            _two_kernel(setting, a, b, tag, mode == "phases")
        else:
            K.lifetime_kernel(setting, a, tag)
            K.lifetime_kernel(setting, b, tag)

    for mode in modes:
        run(mode, *lanes(-1))  # compile (the loops of two) or load from the cache
    times: dict[str, list[float]] = {m: [] for m in modes}
    lives: dict[str, list] = {}
    for i in range(repeats):
        for mode in modes:
            a, b = lanes(i)
            t = time.perf_counter()
            run(mode, a, b)
            times[mode].append((time.perf_counter() - t) / (2 * steps) * 1e9)
            lives[mode] = [[float(v) for v in lane.successes]
                           + [float(lane.SU.sum()), float(lane.su.sum())] for lane in (a, b)]
    out = {}
    for mode in modes:
        ts = times[mode]
        out[mode] = {"best": min(ts), "median": sorted(ts)[len(ts) // 2],
                     "per_repeat": [round(v, 1) for v in ts], "lives": lives[mode]}
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--repeats", type=positive, default=5)
    p.add_argument("--rounds", type=positive, default=2)
    p.add_argument("--modes", default="single,pair",
                   help="comma-separated: single, pair (step by step), phases (phase by phase)")
    p.add_argument("--in-process", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    modes = args.modes.split(",")
    if any(m not in ("single", "pair", "phases") for m in modes):
        refuse(f"--modes takes single, pair, phases; got {args.modes!r}")
    if args.in_process:  # one round, in this (fresh) process
        print(json.dumps(time_modes(modes, args.repeats)))
        return 0
    rounds = []
    for _ in range(args.rounds):
        r = subprocess.run([sys.executable, __file__, "--in-process", "--modes", args.modes,
                            "--repeats", str(args.repeats)], capture_output=True, text=True,
                           check=True)
        rounds.append(json.loads(r.stdout.strip().splitlines()[-1]))
    lives = {json.dumps(r[m].pop("lives")) for r in rounds for m in modes}
    print(json.dumps({"rounds": rounds, "same_lives": len(lives) == 1}))
    return 0

if __name__ == "__main__":
    sys.exit(main())
