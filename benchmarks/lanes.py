"""Four lifetimes' adult steps in the 4 lanes of AVX2 vectors, against the four in turn.

    python benchmarks/lanes.py [--repeats 7] [--out FILE.json]

A prototype of lanes for the speed issue: the adulthood of the ``paper`` preset's packed
selector (``kernels.packed_step``) for 4 lifetimes at once. What is the same arithmetic in
every lane (the softmax and its exps, the choice's comparisons, the move's rotation and
translation, the wall and target tests, the selector's scalar update: its trace scales,
factors, TD error and new logits) is written on lane-major arrays of 4 doubles in the
compiled function's stack frame, which the compiler turns into vector instructions; what
depends on a lane's own pose and inputs (the retina, the pattern cache's probe, the
uniform draws, the rows of the packed selector, and the rare paths: a new pattern, a wall,
a success, a return to the start, a trace fold) runs lane by lane with the kernel's own
functions. Each lane keeps its own generator and arrays and draws in the order of a life
alone, so each life is the life alone bit for bit (``same_lives``: successes, curves,
returns to the start, the final selector and the generator's state of every lane).

Timed: the four lives' adulthood (after their childhood, which is not timed), in turn with
``kernels.adulthood_task`` (``single``) and in lanes (``lanes``), alternating repeat by
repeat in one process (pin it: ``taskset -c 1``); ns per lifetime-step. The loop compiles
in this process, uncached (about a minute). Only the ``paper`` preset's adult path is
covered: the script refuses a lifetime outside it.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numba
import numpy as np
from _emit import Parser, cpu, emit, positive, refuse, summary  # benchmarks/_emit.py

from evoimrl.bench import bench_steps
from evoimrl.lifetime import kernels as K

NL = 4  # lanes: doubles in an AVX2 vector
TWO_PI = 2.0 * math.pi
# lane-major arrays (4 doubles each, lane l at offset + l) in stack scratch: in D the pose,
# the logits z_j of the experts (z_j at Z + 4 j), the lazy-trace scalars, V(current); in E
# the probabilities pi_j (at 4 j); in T the command (turn, distance, cos, sin), the moved
# pose, the reward, whether the target was reached, the new trace scales; in US the update
# vector U and the sums (column j at UU + 4 j or SS + 4 j)
X, Y, H, C, S_, Z = 0, 4, 8, 12, 16, 20
CA, BA, CV, BV, V = 44, 48, 52, 56, 60
TURN, DIST, CT, ST, NH, NC, NS, NX, NY, REW, DONE, NCA, NCV = range(0, 52, 4)
UU, SS = 0, 32


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _sense(w, x, y, c, s, active):
    """:func:`kernels.sense_key`'s noise-free path (at most 63 inputs) at pose (x, y; c, s)."""
    P = w.P
    key = K.retina_pattern(w.raster, w.ahead, w.lateral, (x, y), (c, s),
                           (P[K.P_INV_RES], P[K.P_PAD]))
    n = 0
    m = key
    while m != 0:
        active[np.uint64(n)] = K._trailing_zeros(m)
        n += 1
        m &= m - 1
    return n, key


@numba.njit(_nrt=False, error_model="numpy")  # a call: a new pattern is rare
def _fill(w, L, key, cur, n_cur, fill, experts):
    work = L.work
    return K.adult_commands(w.P, L.A, L.EH, work.ckeys, work.cvals, fill, key, cur, n_cur,
                            work.y, work.a, L.rng, len(experts))


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _slot(w, L, key, cur, n_cur, fill, experts):
    """:func:`kernels.adult_commands`: the probe in line, a new pattern by a call."""
    ckeys = L.work.ckeys
    mask = np.uint64(ckeys.shape[0] - 1)
    i = np.uint64((key * -7046029254386353131) >> 48) & mask
    while ckeys[i] != key:
        if ckeys[i] == -1:
            return _fill(w, L, key, cur, n_cur, fill, experts)
        i = (i + np.uint64(1)) & mask
    return np.int64(i), fill


@numba.njit(_nrt=False, error_model="numpy")  # a call: the table full and a new pattern
def _computed_move(w, L, D, l, k, cur, n_cur):
    """Lane l's move with a computed command (:func:`kernels._act_and_move`, slot -1)."""
    work = L.work
    pose = work.pose
    pose[0], pose[1], pose[2], pose[3], pose[4] = D[X + l], D[Y + l], D[H + l], D[C + l], \
        D[S_ + l]
    K.expert_act(L.A, L.EH, k, cur, n_cur, 0.0, work.y, work.a, L.rng)
    turn, dist = K.motor(w.P, work.a, L.rng)
    K.move(pose, turn, dist, w.P[K.P_ARENA], w.P[K.P_MARGIN], L.rng)
    D[X + l], D[Y + l], D[H + l], D[C + l], D[S_ + l] = pose[0], pose[1], pose[2], pose[3], \
        pose[4]


@numba.njit(_nrt=False, error_model="numpy")  # a call: rare
def _fold(L, D, l, which, clear, experts):
    """A fold of lane l's lazy traces (:func:`kernels._fold`): which 0 the actor's, 1 the
    evaluator's, 2 both (:func:`kernels.traces_end_packed`), the lane-major scalars synced."""
    ne = len(experts)
    ts, G = L.work.ts, L.work.G
    ts[K.TS_C_A], ts[K.TS_BETA_A], ts[K.TS_C_V], ts[K.TS_BETA_V] = D[CA + l], D[BA + l], \
        D[CV + l], D[BV + l]
    if which == 0:
        K._fold(G, 0, G, ne, ne, ts, K.TS_C_A, K.TS_BETA_A, clear)
    elif which == 1:
        K._fold(G, 2 * ne, G, 2 * ne + 1, 1, ts, K.TS_C_V, K.TS_BETA_V, clear)
    else:
        K.traces_end_packed(G, ts, ne)
    D[CA + l], D[BA + l], D[CV + l], D[BV + l] = ts[K.TS_C_A], ts[K.TS_BETA_A], \
        ts[K.TS_C_V], ts[K.TS_BETA_V]


@numba.njit(_nrt=False, error_model="numpy")  # a call: rare
def _wall(L, D, l):
    """Lane l hit a wall (:func:`kernels.move_turned`): it stays and turns randomly."""
    pose = L.work.pose
    K.set_heading(pose, K._wrap(D[H + l] + 2.0 * math.pi * L.rng.random() - math.pi))
    D[H + l], D[C + l], D[S_ + l] = pose[2], pose[3], pose[4]


@numba.njit(_nrt=False, error_model="numpy")  # a call: rare
def _back_to_start(w, L, D, l, ti):
    task = w.tasks[ti]
    pose = L.work.pose
    K.set_heading(pose, task[2])
    D[X + l], D[Y + l], D[H + l], D[C + l], D[S_ + l] = task[0], task[1], pose[2], pose[3], \
        pose[4]
    L.decisions[ti, 1] += 1.0


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _rows(L, US, l, cur, n_cur, nxt, n_nxt, learn, ne):
    """Lane l's rows: U (column j at US[UU + 4 j + l]) added to the bias row and the current
    input's rows when it learns, then the sums over the next input's rows into US[SS + ...]."""
    G = L.work.G
    m = 2 * ne + 2
    b = G.shape[0] - 1
    if learn:
        u = K.stack_scratch()
        for j in range(m):
            u[j] = US[UU + 4 * j + l]
        K.row_add(G, b, u, m)
        for i in range(n_cur):
            K.row_add(G, cur[i], u, m)
    s = K.stack_scratch()
    K._sums(G, nxt, n_nxt, s, ne)
    for j in range(m):
        US[SS + 4 * j + l] = s[j]


@numba.njit(_nrt=False, error_model="numpy")
def adult_lanes(w, lanes, ti, fills, rows, experts, D, E, T, US):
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
        # the commands' slots (lane by lane)
        sl0, f0 = _slot(w, L0, k0, c0, n0, f0, experts)
        sl1, f1 = _slot(w, L1, k1, c1, n1, f1, experts)
        sl2, f2 = _slot(w, L2, k2, c2, n2, f2, experts)
        sl3, f3 = _slot(w, L3, k3, c3, n3, f3, experts)
        # the choice: softmax over the lanes' logits (kernels.choose, policy 1)
        for li in range(NL):
            zmax = D[Z + li]
            for j in range(1, ne):
                zmax = max(zmax, D[Z + 4 * j + li])
            for j in range(ne):
                E[4 * j + li] = D[Z + 4 * j + li] - zmax
        K.exp_inplace(E, 4 * ne)
        for li in range(NL):
            tot = 0.0
            for j in range(ne):
                tot += E[4 * j + li]
            for j in range(ne):
                E[4 * j + li] /= tot
        e0 = _pick(E, 0, L0.rng.random() * 1.0, ne)
        e1 = _pick(E, 1, L1.rng.random() * 1.0, ne)
        e2 = _pick(E, 2, L2.rng.random() * 1.0, ne)
        e3 = _pick(E, 3, L3.rng.random() * 1.0, ne)
        # the commands (lane by lane), then the move in lanes (kernels.move_turned)
        _command(L0, T, 0, sl0, e0)
        _command(L1, T, 1, sl1, e1)
        _command(L2, T, 2, sl2, e2)
        _command(L3, T, 3, sl3, e3)
        for li in range(NL):
            h = D[H + li] + T[TURN + li]
            h = h - TWO_PI if h >= TWO_PI else h
            h = h + TWO_PI if h < 0.0 else h
            T[NH + li] = h
            c = D[C + li] * T[CT + li] - D[S_ + li] * T[ST + li]
            s = D[S_ + li] * T[CT + li] + D[C + li] * T[ST + li]
            T[NC + li] = c
            T[NS + li] = s
            T[NX + li] = D[X + li] + T[DIST + li] * c
            T[NY + li] = D[Y + li] + T[DIST + li] * s
        odd = False
        for li in range(NL):
            h = T[NH + li]
            nx, ny = T[NX + li], T[NY + li]
            odd |= (h >= TWO_PI) | (h < 0.0) | (nx < margin) | (nx > size - margin) \
                | (ny < margin) | (ny > size - margin)
        if odd:  # a wall, or a heading beyond one turn (then kernels._wrap's loops)
            for li in range(NL):
                T[NH + li] = K._wrap(T[NH + li])
                nx, ny = T[NX + li], T[NY + li]
                if nx < margin or nx > size - margin or ny < margin or ny > size - margin:
                    T[NX + li] = D[X + li]
                    T[NY + li] = D[Y + li]
                    D[H + li] = T[NH + li]
                    _wall(lanes[li], D, li)
                    T[NH + li] = D[H + li]
                    T[NC + li] = D[C + li]
                    T[NS + li] = D[S_ + li]
        for li in range(NL):
            D[X + li] = T[NX + li]
            D[Y + li] = T[NY + li]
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
        any_done = False
        for li in range(NL):
            dx = D[X + li] - task[3]
            dy = D[Y + li] - task[4]
            done = dx * dx + dy * dy <= r.r2
            T[REW + li] = reward if done else 0.0
            T[DONE + li] = 1.0 if done else 0.0
            any_done |= done
        sn0 += 1
        sn1 += 1
        sn2 += 1
        sn3 += 1
        d0 = T[DONE + 0] != 0.0
        d1 = T[DONE + 1] != 0.0
        d2 = T[DONE + 2] != 0.0
        d3 = T[DONE + 3] != 0.0
        cut0 = (not d0) and r.timeout > 0 and sn0 >= r.timeout
        cut1 = (not d1) and r.timeout > 0 and sn1 >= r.timeout
        cut2 = (not d2) and r.timeout > 0 and sn2 >= r.timeout
        cut3 = (not d3) and r.timeout > 0 and sn3 >= r.timeout
        anycut = cut0 or cut1 or cut2 or cut3
        if any_done or anycut:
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
        # the next input (lane by lane)
        m0, k0 = _sense(w, D[X + 0], D[Y + 0], D[C + 0], D[S_ + 0], x0)
        m1, k1 = _sense(w, D[X + 1], D[Y + 1], D[C + 1], D[S_ + 1], x1)
        m2, k2 = _sense(w, D[X + 2], D[Y + 2], D[C + 2], D[S_ + 2], x2)
        m3, k3 = _sense(w, D[X + 3], D[Y + 3], D[C + 3], D[S_ + 3], x3)
        # the selector's update (kernels.learn_and_score), its scalars in lanes; a cut lane
        # only scores (kernels.scores). The traces' new scales (kernels._decayed_scale):
        fold = False
        for li in range(NL):
            ca = D[CA + li] * decay_a
            cv = D[CV + li] * decay_v
            T[NCA + li] = ca
            T[NCV + li] = cv
            fold |= (ca < 1e-3) | (cv < 1e-3)
        if fold:  # below 1e-3 a learning lane folds the trace in, and its scale restarts
            for li in range(NL):
                if not (cut0, cut1, cut2, cut3)[li]:
                    if T[NCA + li] < 1e-3:
                        D[CA + li] = T[NCA + li]
                        _fold(lanes[li], D, li, 0, False, experts)
                        T[NCA + li] = 1.0
                    if T[NCV + li] < 1e-3:
                        D[CV + li] = T[NCV + li]
                        _fold(lanes[li], D, li, 1, False, experts)
                        T[NCV + li] = 1.0
        for li in range(NL):
            ba = D[BA + li]
            bv = D[BV + li]
            zbar = 0.0
            for j in range(ne):
                zbar += E[4 * j + li] * D[Z + 4 * j + li]
            ia = 1.0 / T[NCA + li]
            k = (e0, e1, e2, e3)[li]
            for j in range(ne):
                g = -E[4 * j + li]
                if j == k:
                    g += 1.0
                ent = -step * E[4 * j + li] * (D[Z + 4 * j + li] - zbar) if entropic else 0.0
                g = g * ia
                US[UU + 4 * (ne + j) + li] = g
                US[UU + 4 * j + li] = ent - ba * g
            gv = 1.0 / T[NCV + li]
            US[UU + 4 * (2 * ne) + li] = -bv * gv
            US[UU + 4 * (2 * ne + 1) + li] = gv
        _rows(L0, US, 0, c0, n0, x0, m0, not cut0, ne)
        _rows(L1, US, 1, c1, n1, x1, m1, not cut1, ne)
        _rows(L2, US, 2, c2, n2, x2, m2, not cut2, ne)
        _rows(L3, US, 3, c3, n3, x3, m3, not cut3, ne)
        for li in range(NL):
            sw = US[SS + 4 * (2 * ne) + li]
            se = US[SS + 4 * (2 * ne + 1) + li]
            ba = D[BA + li]
            bv = D[BV + li]
            if not (cut0, cut1, cut2, cut3)[li]:
                ca = T[NCA + li]
                cv = T[NCV + li]
                v_next = 0.0 if T[DONE + li] != 0.0 else sw + bv * se
                delta = T[REW + li] + r.gamma * v_next - D[V + li]
                ba += r.lr_actor * delta * ca
                bv += r.lr_critic * delta * cv
                D[CA + li] = ca
                D[CV + li] = cv
                D[BA + li] = ba
                D[BV + li] = bv
            for j in range(ne):
                D[Z + 4 * j + li] = US[SS + 4 * j + li] + ba * US[SS + 4 * (ne + j) + li]
            D[V + li] = sw + bv * se
        if any_done or anycut:  # the traces end (kernels.traces_end_packed)
            if d0 or cut0:
                _fold(L0, D, 0, 2, True, experts)
            if d1 or cut1:
                _fold(L1, D, 1, 2, True, experts)
            if d2 or cut2:
                _fold(L2, D, 2, 2, True, experts)
            if d3 or cut3:
                _fold(L3, D, 3, 2, True, experts)
        for li in range(NL):
            v = D[V + li]
            if v - v != 0.0:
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


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _pick(E, l, u, ne):
    """:func:`kernels.choose`'s draw: the first expert whose cumulated probability exceeds u."""
    acc = 0.0
    for k in range(ne):
        acc += E[4 * k + l]
        if u < acc:
            return k
    return ne - 1


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _command(L, T, l, slot, k):
    """Lane l's cached command of expert k (zeros when it is computed instead)."""
    if slot >= 0:
        cv = L.work.cvals
        T[TURN + l] = cv[slot, 4 * k]
        T[DIST + l] = cv[slot, 4 * k + 1]
        T[CT + l] = cv[slot, 4 * k + 2]
        T[ST + l] = cv[slot, 4 * k + 3]
    else:
        T[TURN + l] = 0.0
        T[DIST + l] = 0.0
        T[CT + l] = 1.0
        T[ST + l] = 0.0


@numba.njit(_nrt=False, error_model="numpy")  # a call: rare
def _success(r, L, ti, t, total, successes):
    total += 1
    if t >= r.window_start:
        successes += 1
    L.curves[ti, t // r.cbin] += 1.0
    return total, successes


@numba.njit(_nrt=False, error_model="numpy")
def adult_in_lanes(w, lanes, experts, D, E, T, US):
    """The adulthood of the 4 lanes, task after task (their childhood lived before)."""
    fills = (np.int64(0), np.int64(0), np.int64(0), np.int64(0))
    rows = fills
    for ti in range(w.tasks.shape[0]):
        fills, rows = adult_lanes(w, lanes, ti, fills, rows, experts, D, E, T, US)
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


def time_modes(repeats: int) -> dict:
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=bench_steps())
    world = build_world(cfg.world, cfg.robot)
    setting = _setting(cfg, world, 0)
    why = _covered(cfg, setting)
    if why:
        refuse(why)
    genome = handcoded_genome(cfg)
    tag = K.experts_tag(cfg.experts.n_experts)
    adult = len(world.tasks) * cfg.lifetime.adulthood_steps_per_task

    def four(i: int) -> tuple:
        lanes = tuple(_prepare(cfg, world, genome, 10 * i + j + 1, 0, None) for j in range(NL))
        for L in lanes:
            K.childhood(setting, L, tag)
        return lanes

    def single(lanes) -> None:
        for L in lanes:
            fill, row = np.int64(0), np.int64(0)
            for ti in range(len(world.tasks)):
                fill, row = K.adulthood_task(setting, L, ti, fill, row, tag)

    def in_lanes(lanes) -> None:
        adult_in_lanes(setting, lanes, tag, *(np.zeros(96) for _ in range(4)))

    def life(L) -> list:
        return [L.successes.tolist(), L.curves.tolist(), L.decisions.tolist(),
                L.SU.tolist(), L.su.tolist(), str(L.rng.bit_generator.state),
                L.child.diverged.tolist()]

    modes = {"single": single, "lanes": in_lanes}
    t0 = time.perf_counter()
    for run in modes.values():
        run(four(0))  # the cached kernel loaded, the lanes' loop compiled
    compile_s = time.perf_counter() - t0
    times: dict[str, list[float]] = {m: [] for m in modes}
    same = True
    for i in range(1, repeats + 1):
        lives = {}
        for mode, run in modes.items():
            lanes = four(i)
            t = time.perf_counter()
            run(lanes)
            times[mode].append((time.perf_counter() - t) / (NL * adult) * 1e9)
            lives[mode] = [life(L) for L in lanes]
        same = same and lives["single"] == lives["lanes"]
    out: dict = {"adult_steps_per_lifetime": adult, "n_lanes": NL,
                 "first_call_s": round(compile_s, 1)}
    for mode, ts in times.items():
        out[mode] = {"best": round(min(ts), 1), "median": round(statistics.median(ts), 1),
                     "per_repeat": [round(v, 1) for v in ts]}
    ratios = [b / a for a, b in zip(times["single"], times["lanes"], strict=True)]
    out["lanes_over_single"] = {"median": round(statistics.median(ratios), 3),
                                "per_repeat": [round(v, 3) for v in ratios]}
    out["same_lives"] = same
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--repeats", type=positive, default=7)
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    result = {"command": "python benchmarks/lanes.py " + " ".join(sys.argv[1:]),
              "cpu": cpu(), **time_modes(args.repeats)}
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
