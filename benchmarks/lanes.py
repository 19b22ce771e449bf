"""Four lifetimes' adult steps in the 4 lanes of AVX2 vectors, against the four in turn.

    python benchmarks/lanes.py [--repeats 7] [--ablate] [--genomes random] [--childhood]
        [--count] [--out FILE.json]

The adulthood of the ``paper`` preset's packed selector (``kernels.packed_step``) for 4
lifetimes at once: the prototype of ``kernels.adult_lanes``, now its loop with the kernel's
own intrinsics and functions, and parts ``--ablate`` can leave out. What is the same
arithmetic in every lane (the softmax and its exps, the choice's comparisons, the
move's rotation and translation, the wall and target tests, the selector's trace scales,
update vector, TD error and next logits) runs on lane-major arrays of 4 doubles in
intrinsics (``v_*``) that emit 256-bit vector instructions, each doing the IEEE operations
of the kernel's functions in their order; so do the retina's sampling points
(``v_retina_grid``: the points' coordinates, as rows x columns, and cells in vectors, each
lane's cell loaded apart). What depends
on a lane's own inputs (the list of active inputs, the pattern cache's probe, the uniform
draw, the rows of the packed selector) runs lane by lane with the kernel's own functions,
and so do the rare paths (a new pattern, a
full pattern cache, a wall, a heading beyond one turn, a success, a return to the start, a
trace fold, a value no longer finite), as calls. Each lane keeps its own generator and
arrays and draws in the order of its life alone, so each life is its life alone bit for bit
(``same_lives``: successes, curves, returns to the start, the final selector, the
generator's state and the divergence record of every lane, in every repeat).

Timed: the four lives' adulthood (after their childhoods, lived one after the other and
timed apart: ``childhood_ns_per_step``), in turn with
``kernels.adulthood_task`` (``single``), in lanes (``lanes``, the kernel's: the retina's
points as rows x columns, ``kernels.v_retina_grid``, the uniforms in line) and in lanes with
the retina of the kernel before ``v_retina``, lane by lane (``retina_by_lane``), with the
cells loaded by a vector gather (``retina_gather``, ``benchmarks/_retina_gather.py``), with
the points one by one (``retina_points``, ``kernels.v_retina``), or with the uniforms drawn
through numpy's bit generator (``draws_numpy``), alternating
repeat by repeat in one process (pin it: ``taskset -c 1``); ns per lifetime-step. ``--ablate`` also
times the lanes without some of their work (timing only: those lives are not the model's).
``--childhood``: the four childhoods instead, one after the other (``kernels.childhood``, as
``kernels.lifetime_lanes`` lives them) against in lanes (``benchmarks/_child_lanes.py``: a
variant, measured slower), the same lives (``same_lives``: weights, counts, divergence
record, final pose and generator state).
``--count``: instructions per lifetime-step counted by valgrind instead (about 6 minutes).
The loop compiles in this process, uncached (about a minute; with ``--childhood``, 3-4
minutes). Only the ``paper`` preset's adult path is covered: the script refuses a lifetime
outside it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numba
import numpy as np
from _child_lanes import child_lanes  # benchmarks/_child_lanes.py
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
from _retina_gather import v_retina_gather  # benchmarks/_retina_gather.py

from evoimrl.bench import bench_steps
from evoimrl.lifetime import kernels as K

NL = 4  # lanes: doubles in an AVX2 vector
# cached only for --count (in a cache directory of its own): a cached function here would
# not notice a change of the kernel's functions it inlines
CACHED = os.environ.get("EVOIMRL_LANES_CACHE") == "1"
# the kernel's lanes (kernels.adult_lanes): its lane-major offsets, its intrinsics for the
# lane-wise arithmetic and its functions for each lane's own work; adult_lanes below is the
# kernel's loop with parts that --ablate can leave out
X, Y, H, C, S_, Z = K.LN_X, K.LN_Y, K.LN_H, K.LN_C, K.LN_S, K.LN_Z
CA, BA, CV, BV, V = K.LN_CA, K.LN_BA, K.LN_CV, K.LN_BV, K.LN_V
NH, NC, NS, NX, NY, NCA, NCV = K.LN_NH, K.LN_NC, K.LN_NS, K.LN_NX, K.LN_NY, K.LN_NCA, K.LN_NCV
v_softmax, v_pick, v_move, v_outcome = K.v_softmax, K.v_pick, K.v_move, K.v_outcome
v_scales, v_update, v_learn = K.v_scales, K.v_update, K.v_learn
_inputs, _slot, _computed_move, _fold = K.pattern_inputs, K._lane_slot, \
    K._lane_computed_move, K._lane_fold
_wall, _back_to_start, _rows = K._lane_wall, K._lane_back_to_start, K._lane_rows
_cmd, _success = K._lane_cmd, K._lane_success


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)
def adult_lanes(w, lanes, ti, fills, rows, experts, D, E, T, US, ablate=0):
    """Task ``ti`` of the 4 lanes, step by step in lockstep (:func:`kernels.packed_step` in
    each). Returns the patterns cached and the next trace row of each lane."""
    ne = len(experts)
    r = K.adult_rules(w)
    P = w.P
    L0, L1, L2, L3 = lanes
    s0 = K.adult_begin(w, r, L0, ti, fills[0], rows[0], experts)
    s1 = K.adult_begin(w, r, L1, ti, fills[1], rows[1], experts)
    s2 = K.adult_begin(w, r, L2, ti, fills[2], rows[2], experts)
    s3 = K.adult_begin(w, r, L3, ti, fills[3], rows[3], experts)
    for li in range(NL):
        L = lanes[li]
        st = (s0, s1, s2, s3)[li]
        pose, ts, probs = L.work.pose, L.work.ts, L.work.probs
        D[X + li], D[Y + li], D[H + li], D[C + li], D[S_ + li] = pose[0], pose[1], pose[2], \
            pose[3], pose[4]
        for j in range(ne):
            D[Z + 4 * j + li] = probs[j]
        D[CA + li], D[BA + li], D[CV + li], D[BV + li] = ts[K.TS_C_A], ts[K.TS_BETA_A], \
            ts[K.TS_C_V], ts[K.TS_BETA_V]
        D[V + li] = st[2]
    n0, n1, n2, n3 = s0[0], s1[0], s2[0], s3[0]
    k0, k1, k2, k3 = s0[1], s1[1], s2[1], s3[1]  # (the patterns)
    sn0 = sn1 = sn2 = sn3 = np.int64(0)
    tot0, tot1, tot2, tot3 = s0[5], s1[5], s2[5], s3[5]
    suc0, suc1, suc2, suc3 = s0[6], s1[6], s2[6], s3[6]
    f0, f1, f2, f3 = s0[7], s1[7], s2[7], s3[7]
    p = 0
    task = w.tasks[ti]
    size, margin = P[K.P_ARENA], P[K.P_MARGIN]
    scale = (P[K.P_INV_RES], P[K.P_PAD])
    ncols = w.I[K.I_RETINA_COLUMNS]
    pcg = w.I[K.I_PCG64]
    fast0, fast1 = K.is_pcg64(L0.rng, pcg), K.is_pcg64(L1.rng, pcg)
    fast2, fast3 = K.is_pcg64(L2.rng, pcg), K.is_pcg64(L3.rng, pcg)
    step = r.lr_actor * r.entropy
    entropic = r.policy == 1 and r.entropy > 0.0
    reward = P[K.P_ADULT_REWARD]
    decay_a = r.gamma * r.lam_a
    decay_v = r.gamma * r.lam_v
    for t in range(r.steps):
        c0, x0 = L0.work.bufs[p], L0.work.bufs[1 - p]
        c1, x1 = L1.work.bufs[p], L1.work.bufs[1 - p]
        c2, x2 = L2.work.bufs[p], L2.work.bufs[1 - p]
        c3, x3 = L3.work.bufs[p], L3.work.bufs[1 - p]
        # each lane's one uniform of the step, for its choice (nothing else in the step draws
        # before it, so drawn first: fewer values live across the calls)
        if ablate & 128:
            u0 = u1 = u2 = u3 = 0.4
        elif not ablate & 512:  # (the kernel's: in line)
            u0 = K.uniform(L0.rng, fast0) * 1.0
            u1 = K.uniform(L1.rng, fast1) * 1.0
            u2 = K.uniform(L2.rng, fast2) * 1.0
            u3 = K.uniform(L3.rng, fast3) * 1.0
        else:  # through numpy's bit generator
            u0 = L0.rng.random() * 1.0
            u1 = L1.rng.random() * 1.0
            u2 = L2.rng.random() * 1.0
            u3 = L3.rng.random() * 1.0
        # the commands' slots (lane by lane)
        if ablate & 4:
            sl0 = sl1 = sl2 = sl3 = np.int64(5)
        else:
            sl0, f0 = _slot(w, L0, k0, c0, n0, f0, experts)
            sl1, f1 = _slot(w, L1, k1, c1, n1, f1, experts)
            sl2, f2 = _slot(w, L2, k2, c2, n2, f2, experts)
            sl3, f3 = _slot(w, L3, k3, c3, n3, f3, experts)
        # the choice: softmax over the lanes' logits (kernels.choose, policy 1), the draws
        if not ablate & 8:
            v_softmax(D, E, experts)
        e0, e1, e2, e3 = v_pick(E, u0, u1, u2, u3, experts)
        # the move in lanes (kernels.move_turned), each lane's command from its cache
        odd = v_move(D, T, size, margin, _cmd(L0, sl0, e0), _cmd(L1, sl1, e1),
                     _cmd(L2, sl2, e2), _cmd(L3, sl3, e3))
        if odd != 0:  # a wall, or a heading beyond one turn (then kernels._wrap's loops)
            for li in range(NL):
                if (odd >> li) & 1:
                    T[NH + li] = K._wrap(T[NH + li])
                if (odd >> li) & 17:
                    nx, ny = T[NX + li], T[NY + li]
                    if (odd >> (li + NL)) & 1:
                        D[H + li] = T[NH + li]
                        _wall(lanes[li], D, li)
                    else:
                        D[X + li] = nx
                        D[Y + li] = ny
                        D[H + li] = T[NH + li]
                        D[C + li] = T[NC + li]
                        D[S_ + li] = T[NS + li]
        if sl0 < 0:
            _computed_move(w, L0, D, 0, e0, c0, n0)
        if sl1 < 0:
            _computed_move(w, L1, D, 1, e1, c1, n1)
        if sl2 < 0:
            _computed_move(w, L2, D, 2, e2, c2, n2)
        if sl3 < 0:
            _computed_move(w, L3, D, 3, e3, c3, n3)
        # the outcome (kernels._outcome)
        hits = v_outcome(D, T, task[3], task[4], r.r2, reward)
        sn0 += 1
        sn1 += 1
        sn2 += 1
        sn3 += 1
        d0 = (hits & 1) != 0
        d1 = (hits & 2) != 0
        d2 = (hits & 4) != 0
        d3 = (hits & 8) != 0
        cut0 = (not d0) and r.timeout > 0 and sn0 >= r.timeout
        cut1 = (not d1) and r.timeout > 0 and sn1 >= r.timeout
        cut2 = (not d2) and r.timeout > 0 and sn2 >= r.timeout
        cut3 = (not d3) and r.timeout > 0 and sn3 >= r.timeout
        anycut = cut0 or cut1 or cut2 or cut3
        if hits != 0 or anycut:
            if d0:
                tot0, suc0 = _success(r, L0, ti, t, tot0, suc0)
            if d1:
                tot1, suc1 = _success(r, L1, ti, t, tot1, suc1)
            if d2:
                tot2, suc2 = _success(r, L2, ti, t, tot2, suc2)
            if d3:
                tot3, suc3 = _success(r, L3, ti, t, tot3, suc3)
            if d0 or cut0:
                sn0 = 0
                _back_to_start(w, L0, D, 0, ti)
            if d1 or cut1:
                sn1 = 0
                _back_to_start(w, L1, D, 1, ti)
            if d2 or cut2:
                sn2 = 0
                _back_to_start(w, L2, D, 2, ti)
            if d3 or cut3:
                sn3 = 0
                _back_to_start(w, L3, D, 3, ti)
        learn = (0 if cut0 else 1) | (0 if cut1 else 2) | (0 if cut2 else 4) | (0 if cut3 else 8)
        # the next input (lane by lane)
        if ablate & 1:
            m0, m1, m2, m3 = n0, n1, n2, n3
            x0, x1, x2, x3 = c0, c1, c2, c3
        else:
            if ablate & 32:  # the retina lane by lane (the kernel before v_retina)
                k0 = K.retina_pattern(w.raster, w.ahead, w.lateral, (D[X], D[Y]),
                                      (D[C], D[S_]), scale)
                k1 = K.retina_pattern(w.raster, w.ahead, w.lateral, (D[X + 1], D[Y + 1]),
                                      (D[C + 1], D[S_ + 1]), scale)
                k2 = K.retina_pattern(w.raster, w.ahead, w.lateral, (D[X + 2], D[Y + 2]),
                                      (D[C + 2], D[S_ + 2]), scale)
                k3 = K.retina_pattern(w.raster, w.ahead, w.lateral, (D[X + 3], D[Y + 3]),
                                      (D[C + 3], D[S_ + 3]), scale)
            elif ablate & 64:  # the cells by a vector gather
                k0, k1, k2, k3 = v_retina_gather(D, w.raster, w.ahead, w.lateral, scale, 15)
            elif ablate & 256:  # the points one by one (kernels.v_retina)
                k0, k1, k2, k3 = K.v_retina(D, w.raster, w.ahead, w.lateral, scale, 15)
            else:  # the kernel's: the points as rows x columns
                k0, k1, k2, k3 = K.v_retina_grid(D, w.raster, w.ahead, w.lateral, scale, 15,
                                                 ncols)
            m0 = _inputs(k0, x0)
            m1 = _inputs(k1, x1)
            m2 = _inputs(k2, x2)
            m3 = _inputs(k3, x3)
        # the selector's update (kernels.learn_and_score), its scalars in lanes; a cut lane
        # only scores (kernels.scores). The traces' new scales (kernels._decayed_scale):
        low = v_scales(D, T, decay_a, decay_v) & learn
        if low != 0:  # below 1e-3 a learning lane folds the trace in, and its scale restarts
            for li in range(NL):
                if (low >> li) & 1:
                    if T[NCA + li] < 1e-3:
                        D[CA + li] = T[NCA + li]
                        _fold(lanes[li], D, li, 0, False, experts)
                        T[NCA + li] = 1.0
                    if T[NCV + li] < 1e-3:
                        D[CV + li] = T[NCV + li]
                        _fold(lanes[li], D, li, 1, False, experts)
                        T[NCV + li] = 1.0
        if not ablate & 16:
            v_update(D, E, T, US, e0, e1, e2, e3, step, entropic, experts)
        if not ablate & 2:
            _rows(L0, US, 0, c0, n0, x0, m0, not cut0, experts)
            _rows(L1, US, 1, c1, n1, x1, m1, not cut1, experts)
            _rows(L2, US, 2, c2, n2, x2, m2, not cut2, experts)
            _rows(L3, US, 3, c3, n3, x3, m3, not cut3, experts)
        bad = 0 if ablate & 16 else v_learn(D, T, US, learn, r.gamma, r.lr_actor,
                                            r.lr_critic, experts)
        if hits != 0 or anycut:  # the traces end (kernels.traces_end_packed)
            if d0 or cut0:
                _fold(L0, D, 0, 2, True, experts)
            if d1 or cut1:
                _fold(L1, D, 1, 2, True, experts)
            if d2 or cut2:
                _fold(L2, D, 2, 2, True, experts)
            if d3 or cut3:
                _fold(L3, D, 3, 2, True, experts)
        if bad != 0:
            for li in range(NL):
                if (bad >> li) & 1:
                    K._diverged(lanes[li], ti, t, -1.0)
        n0, n1, n2, n3 = m0, m1, m2, m3
        p = 1 - p
    for li in range(NL):
        L = lanes[li]
        ts = L.work.ts
        ts[K.TS_C_A], ts[K.TS_BETA_A], ts[K.TS_C_V], ts[K.TS_BETA_V] = D[CA + li], \
            D[BA + li], D[CV + li], D[BV + li]
    zero = np.int64(0)
    a0 = K.adult_end(r, L0, ti, (n0, k0, 0.0, zero, zero, tot0, suc0, f0, rows[0], zero), experts)
    a1 = K.adult_end(r, L1, ti, (n1, k1, 0.0, zero, zero, tot1, suc1, f1, rows[1], zero), experts)
    a2 = K.adult_end(r, L2, ti, (n2, k2, 0.0, zero, zero, tot2, suc2, f2, rows[2], zero), experts)
    a3 = K.adult_end(r, L3, ti, (n3, k3, 0.0, zero, zero, tot3, suc3, f3, rows[3], zero), experts)
    return (a0[0], a1[0], a2[0], a3[0]), (a0[1], a1[1], a2[1], a3[1])


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)
def adult_in_lanes(w, lanes, experts, D, E, T, US, ablate=0):
    """The adulthood of the 4 lanes, task after task (their childhood lived before)."""
    fills = (np.int64(0), np.int64(0), np.int64(0), np.int64(0))
    rows = fills
    for ti in range(w.tasks.shape[0]):
        fills, rows = adult_lanes(w, lanes, ti, fills, rows, experts, D, E, T, US, ablate)
    return fills


def _covered(cfg, setting) -> str | None:
    """Why the lanes do not cover this lifetime's adult path, or None."""
    I, P = setting.I, setting.P
    checks = {
        "the packed selector (both selector traces on, no hidden layer)":
            cfg.selector.actor_trace > 0 and cfg.selector.critic_trace > 0
            and cfg.selector.hidden == 0,
        "the softmax policy": cfg.selector.policy == "softmax",
        "one choice per step (selector.control = step)": I[K.I_CONTROL] == 0,
        "no sub-selectors": cfg.selector.sub_selectors == 0,
        "the pattern cache (no motor noise)": I[K.I_ACTOR_CACHE] != 0,
        "no sensor noise": P[K.P_SENSOR_NOISE] == 0.0 and I[K.I_REGION_DYNAMIC] == 0,
        "at most 63 inputs": setting.ahead.shape[0] * 3 <= 63,
        "lifetime.adult_requires_repeat = false": not cfg.lifetime.adult_requires_repeat,
        "3 experts": cfg.experts.n_experts == 3,
    }
    missing = [what for what, ok in checks.items() if not ok]
    return ("the lanes cover only " + "; ".join(missing)) if missing else None


def _bench_lives(genomes: str) -> tuple:
    """The bench lifetime's config, world and setting, and the genomes to live: the hand-coded
    reinforcers in every life, or (``random``) the GA's initial genomes, one per life."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome, random_genome
    from evoimrl.lifetime.run import _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=bench_steps())
    world = build_world(cfg.world, cfg.robot)
    setting = _setting(cfg, world, 0)
    why = _covered(cfg, setting)
    if why:
        refuse(why)
    if genomes == "random":
        pick = [random_genome(cfg, np.random.default_rng(1000 + i)) for i in range(NL * 64)]
    else:
        pick = [handcoded_genome(cfg)] * (NL * 64)
    return cfg, world, setting, pick


def _rounds(modes: dict, four, life, repeats: int, steps: int, check) -> tuple:
    """Each mode once on lives ``four(0)`` (the cached kernel loaded, the loops here
    compiled: the first call's seconds), then ``repeats`` rounds of every mode, each on fresh
    lives ``four(i)``, the same lives in every mode of a round: ns per lifetime-step of each
    mode (``steps`` per lifetime) and ``check`` given each round's ``life`` of every lane per
    mode."""
    t0 = time.perf_counter()
    for run in modes.values():
        run(four(0))
    compile_s = time.perf_counter() - t0
    times: dict[str, list[float]] = {m: [] for m in modes}
    for i in range(1, repeats + 1):
        lives = {}
        for mode, run in modes.items():
            lanes = four(i)
            t = time.perf_counter()
            run(lanes)
            times[mode].append((time.perf_counter() - t) / (NL * steps) * 1e9)
            lives[mode] = [life(L) for L in lanes]
        check(lives)
    return compile_s, times


def time_modes(repeats: int, ablate: bool = False, genomes: str = "handcoded") -> dict:
    from evoimrl.lifetime.run import _prepare

    cfg, world, setting, pick = _bench_lives(genomes)
    tag = K.experts_tag(cfg.experts.n_experts)
    adult = len(world.tasks) * cfg.lifetime.adulthood_steps_per_task

    def four(i: int) -> tuple:
        lanes = tuple(_prepare(cfg, world, pick[(NL * i + j) % len(pick)], 10 * i + j + 1, 0,
                               None) for j in range(NL))
        t = time.perf_counter()
        for L in lanes:
            K.childhood(setting, L, tag)
        child_ns.append((time.perf_counter() - t) / (NL * cfg.childhood_steps) * 1e9)
        return lanes

    child_ns: list[float] = []  # each childhood step, lived alone (the lanes' childhoods)

    def single(lanes) -> None:
        for L in lanes:
            fill, row = np.int64(0), np.int64(0)
            for ti in range(len(world.tasks)):
                fill, row = K.adulthood_task(setting, L, ti, fill, row, tag)

    def in_lanes(lanes, ablate=0) -> None:
        adult_in_lanes(setting, lanes, tag, *(np.zeros(96) for _ in range(4)), ablate)

    def life(L) -> list:
        return [L.successes.tolist(), L.curves.tolist(), L.decisions.tolist(),
                L.SU.tolist(), L.su.tolist(), str(L.rng.bit_generator.state),
                L.child.diverged.tolist()]

    # the same lives: the retina lane by lane (the kernel before kernels.v_retina), with
    # the cells loaded by a vector gather, with the points one by one (kernels.v_retina),
    # with the uniforms drawn through numpy
    variants = {"retina_by_lane": 32, "retina_gather": 64, "retina_points": 256,
                "draws_numpy": 512}
    modes = {"single": single, "lanes": in_lanes}
    for name, a in variants.items():
        modes[name] = lambda lanes, a=a: in_lanes(lanes, a)
    for name, a in (("no_sense", 1), ("no_rows", 2), ("no_probe", 4), ("no_softmax", 8),
                    ("no_update", 16), ("no_draws", 128), ("no_update_rows", 18),
                    ("no_sense_rows", 3)):
        if ablate:
            modes[name] = lambda lanes, a=a: in_lanes(lanes, a)
    same = True
    same_variants: dict[str, bool] = {}

    def check(lives: dict) -> None:
        nonlocal same
        same = same and lives["single"] == lives["lanes"]
        for name in variants:
            same_variants[name] = same_variants.get(name, True) and lives["single"] == lives[name]
    compile_s, times = _rounds(modes, four, life, repeats, adult, check)
    out: dict = {"adult_steps_per_lifetime": adult, "n_lanes": NL,
                 "first_call_s": round(compile_s, 1),
                 "childhood_steps_per_lifetime": cfg.childhood_steps,
                 "childhood_ns_per_step": {"median": round(statistics.median(child_ns[-len(
                     modes) * repeats:]), 1), "best": round(min(child_ns), 1)}}
    for mode, ts in times.items():
        out[mode] = spread(ts)
    for name, base in (("lanes_over_single", "single"),
                       *((f"lanes_over_{v}", v) for v in variants)):
        out[name] = ratios(times["lanes"], times[base])
    out["same_lives"] = same
    out["same_lives_variants"] = same_variants
    return out


def time_childhood(repeats: int, genomes: str = "handcoded") -> dict:
    """``--childhood``: the four lives' childhoods one after the other (``K.childhood``, as
    ``kernels.lifetime_lanes`` lives them) and in lanes (``benchmarks/_child_lanes.py``), the
    same four lives in both, alternating repeat by repeat; ns per childhood lifetime-step."""
    from evoimrl.lifetime.run import _prepare

    cfg, world, setting, pick = _bench_lives(genomes)
    tag = K.experts_tag(cfg.experts.n_experts)
    scratch = K.lanes_scratch()

    def four(i: int) -> tuple:
        return tuple(_prepare(cfg, world, pick[(NL * i + j) % len(pick)], 10 * i + j + 1, 0,
                              None) for j in range(NL))

    def in_turn(lanes) -> None:
        for L in lanes:
            K.childhood(setting, L, tag)

    def in_lanes(lanes) -> None:
        child_lanes(setting, lanes, tag, *scratch[:3], (1 << NL) - 1)

    def life(L) -> list:
        return [L.A.tolist(), L.V.tolist(), L.SU.tolist(), L.su.tolist(), L.stats.tolist(),
                L.child.counts.tolist(), L.child.bins.tolist(), L.child.diverged.tolist(),
                L.work.pose.tolist(), str(L.rng.bit_generator.state)]

    modes = {"childhood_in_turn": in_turn, "childhood_in_lanes": in_lanes}
    same = True

    def check(lives: dict) -> None:
        nonlocal same
        same = same and lives["childhood_in_turn"] == lives["childhood_in_lanes"]
    compile_s, times = _rounds(modes, four, life, repeats, cfg.childhood_steps, check)
    out: dict = {"childhood_steps_per_lifetime": cfg.childhood_steps, "n_lanes": NL,
                 "genomes": genomes, "first_call_s": round(compile_s, 1)}
    for mode, ts in times.items():
        out[mode] = spread(ts)
    out["lanes_over_in_turn"] = ratios(times["childhood_in_lanes"], times["childhood_in_turn"])
    out["same_lives"] = same
    return out


COUNTED = (10_000, 30_000)  # adult steps per task of the two counted runs (--count)


def _counted(adult_per_task: int, mode: str) -> None:
    """Under valgrind (``--count``): 4 short lives' adulthood in ``mode``."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=bench_steps(20_000, adult_per_task))
    world = build_world(cfg.world, cfg.robot)
    setting = _setting(cfg, world, 0)
    tag = K.experts_tag(cfg.experts.n_experts)
    lanes = tuple(_prepare(cfg, world, handcoded_genome(cfg), j + 1, 0, None)
                  for j in range(NL))
    for L in lanes:
        K.childhood(setting, L, tag)
    if mode == "lanes":
        adult_in_lanes(setting, lanes, tag, *(np.zeros(96) for _ in range(4)))
    else:
        for L in lanes:
            fill, row = np.int64(0), np.int64(0)
            for ti in range(len(world.tasks)):
                fill, row = K.adulthood_task(setting, L, ti, fill, row, tag)


def count() -> dict:
    """Instructions and branches per lifetime-step of each mode, counted by valgrind (the
    difference of two runs, of COUNTED adult steps per task), as
    ``benchmarks/instruction_count.py`` counts the kernel's."""
    import subprocess
    import tempfile
    from pathlib import Path

    from instruction_count import _counts, valgrind_env  # benchmarks/instruction_count.py

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(valgrind_env(str(Path(tmp) / "cache")), EVOIMRL_LANES_CACHE="1")
        me = [sys.executable, str(Path(__file__).resolve()), "--counted"]
        tasks = 6
        for mode in ("single", "lanes"):
            subprocess.run(me + [str(COUNTED[0]), mode], env=env, check=True)  # compile
            counts = []
            for steps in COUNTED:
                cg = Path(tmp) / f"cg.{mode}.{steps}"
                subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no",
                                "--branch-sim=yes", f"--cachegrind-out-file={cg}", *me,
                                str(steps), mode], env=env, check=True, capture_output=True)
                counts.append(_counts(cg))
            extra = NL * tasks * (COUNTED[1] - COUNTED[0])
            out[mode] = {key: round((counts[1][key] - counts[0][key]) / extra, 1)
                         for key in ("kernel", "kernel_branches", "exp")}
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--repeats", type=positive, default=7)
    p.add_argument("--ablate", action="store_true",
                   help="also time the lanes without the retina, the rows, the probe, the "
                        "softmax, the update or the draws "
                        "(timing only: those lives are not the model's)")
    p.add_argument("--genomes", choices=("handcoded", "random"), default="handcoded",
                   help="the hand-coded reinforcers in every life (default), or a random "
                        "genome per life, as in the GA's first generation")
    p.add_argument("--childhood", action="store_true",
                   help="time the four childhoods in lanes (benchmarks/_child_lanes.py) "
                        "against one after the other instead")
    p.add_argument("--count", action="store_true",
                   help="count instructions per lifetime-step with valgrind instead")
    p.add_argument("--counted", nargs=2, help=argparse.SUPPRESS)
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if args.counted:
        _counted(int(args.counted[0]), args.counted[1])
        return 0
    if args.childhood and (args.ablate or args.count):
        refuse("--childhood times the childhoods: not with --ablate or --count")
    result = {"command": "python benchmarks/lanes.py " + " ".join(sys.argv[1:]),
              "cpu": cpu()}
    if args.count:
        result["instructions_per_lifetime_step"] = count()
    elif args.childhood:
        result.update(time_childhood(args.repeats, args.genomes))
    else:
        result.update(time_modes(args.repeats, args.ablate, args.genomes))
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
