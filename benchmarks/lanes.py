"""Four lifetimes' adult steps in the 4 lanes of AVX2 vectors, against the four in turn.

    python benchmarks/lanes.py [--repeats 7] [--ablate] [--count] [--out FILE.json]

A prototype of lanes for the speed issue: the adulthood of the ``paper`` preset's packed
selector (``kernels.packed_step``) for 4 lifetimes at once (``adult_lanes``). What is the
same arithmetic in every lane (the softmax and its exps, the choice's comparisons, the
move's rotation and translation, the wall and target tests, the selector's trace scales,
update vector, TD error and next logits) runs on lane-major arrays of 4 doubles in
intrinsics (``v_*``) that emit 256-bit vector instructions, each doing the IEEE operations
of the kernel's functions in their order. What depends on a lane's own pose and inputs (the
retina, the pattern cache's probe, the uniform draw, the rows of the packed selector) runs
lane by lane with the kernel's own functions, and so do the rare paths (a new pattern, a
full pattern cache, a wall, a heading beyond one turn, a success, a return to the start, a
trace fold, a value no longer finite), as calls. Each lane keeps its own generator and
arrays and draws in the order of its life alone, so each life is its life alone bit for bit
(``same_lives``: successes, curves, returns to the start, the final selector, the
generator's state and the divergence record of every lane, in every repeat).

Timed: the four lives' adulthood (after their childhoods, not timed), in turn with
``kernels.adulthood_task`` (``single``) and in lanes (``lanes``), alternating repeat by
repeat in one process (pin it: ``taskset -c 1``); ns per lifetime-step. ``--ablate`` also
times the lanes without some of their work (timing only: those lives are not the model's).
``--count``: instructions per lifetime-step counted by valgrind instead (about 6 minutes).
The loop compiles in this process, uncached (about a minute). Only the ``paper`` preset's
adult path is covered: the script refuses a lifetime outside it.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numba
import numpy as np
from _emit import Parser, cpu, emit, positive, refuse, summary  # benchmarks/_emit.py
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from evoimrl.bench import bench_steps
from evoimrl.lifetime import kernels as K

NL = 4  # lanes: doubles in an AVX2 vector
# cached only for --count (in a cache directory of its own): a cached function here would
# not notice a change of the kernel's functions it inlines
CACHED = os.environ.get("EVOIMRL_LANES_CACHE") == "1"
TWO_PI = 2.0 * math.pi
# lane-major arrays (4 doubles each, lane l at offset + l), passed in: in D the pose,
# the logits z_j of the experts (z_j at Z + 4 j), the lazy-trace scalars, V(current); in E
# the probabilities pi_j (at 4 j); in T the command (turn, distance, cos, sin), the moved
# pose, the reward, whether the target was reached, the new trace scales; in US the update
# vector U and the sums (column j at UU + 4 j or SS + 4 j)
X, Y, H, C, S_, Z = 0, 4, 8, 12, 16, 20
CA, BA, CV, BV, V = 44, 48, 52, 56, 60
TURN, DIST, CT, ST, NH, NC, NS, NX, NY, REW, DONE, NCA, NCV = range(0, 52, 4)  # (in T)
UU, SS = 0, 32  # (lane l's 8 columns of U at UU + 8 l, of the sums at SS + 8 l)


# --- the lane-wise arithmetic in vector instructions (4 lanes of doubles) ---
# Each intrinsic below does for the 4 lanes at once exactly the IEEE operations, in the same
# order, that the kernel's functions named in its docstring do for one lifetime, so each lane
# gets the bits of the life alone.
_V4 = ir.VectorType(ir.DoubleType(), NL)
NE_MOVE = 3  # experts whose commands v_move loads (the lanes cover 3 experts)
_I64 = ir.IntType(64)
_F64 = types.Array(types.float64, 1, "C")


def _data(context, builder, aty, a):
    return context.make_array(aty)(context, builder, a).data


def _vl(builder, p, off):
    """The 4 doubles at p + off."""
    return builder.load(builder.bitcast(builder.gep(p, [ir.Constant(_I64, off)]),
                                        _V4.as_pointer()), align=8)


def _vs(builder, v, p, off):
    builder.store(v, builder.bitcast(builder.gep(p, [ir.Constant(_I64, off)]),
                                     _V4.as_pointer()), align=8)


def _vl_at(builder, p, off):
    """The 4 doubles at p + off (a runtime offset)."""
    return builder.load(builder.bitcast(builder.gep(p, [off]), _V4.as_pointer()), align=8)


def _c4(xs):
    return ir.Constant(_V4, [ir.Constant(ir.DoubleType(), x) for x in xs])


def _c(x):
    """A constant vector of x in every lane."""
    return ir.Constant(_V4, [ir.Constant(ir.DoubleType(), x)] * NL)


def _splat(builder, x):
    """A vector of the runtime double x in every lane."""
    v = builder.insert_element(ir.Constant(_V4, ir.Undefined), x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(_V4, ir.Undefined),
                                  ir.Constant(ir.VectorType(ir.IntType(32), NL), [0] * NL))


def _bits(builder, m):
    """The lanes of the <4 x i1> m as the bits of an int64 (lane l: bit l)."""
    return builder.zext(builder.bitcast(m, ir.IntType(NL)), _I64)


def _transpose(builder, rows):
    """The 4 x 4 block ``rows`` (4 vectors) transposed."""
    i32v = ir.VectorType(ir.IntType(32), NL)

    def sh(a, b, idx):
        return builder.shuffle_vector(a, b, ir.Constant(i32v, idx))
    r0, r1, r2, r3 = rows
    t0, t1 = sh(r0, r1, [0, 4, 2, 6]), sh(r0, r1, [1, 5, 3, 7])
    t2, t3 = sh(r2, r3, [0, 4, 2, 6]), sh(r2, r3, [1, 5, 3, 7])
    return (sh(t0, t2, [0, 1, 4, 5]), sh(t1, t3, [0, 1, 4, 5]), sh(t0, t2, [2, 3, 6, 7]),
            sh(t1, t3, [2, 3, 6, 7]))


def _ne(experts):
    return len(experts) if isinstance(experts, types.BaseTuple) else None


@intrinsic
def v_softmax(typingctx, D, E, experts):
    """:func:`kernels.choose` (policy 1) before its draw: E[pi_j] from D[Z_j]."""
    ne = _ne(experts)
    if ne is None or D != _F64 or E != _F64:
        return None

    def impl(context, builder, sig, args):
        d, e = _data(context, builder, D, args[0]), _data(context, builder, E, args[1])
        z = [_vl(builder, d, Z + 4 * j) for j in range(ne)]
        zmax = z[0]
        for j in range(1, ne):  # max(zmax, z_j): z_j if z_j > zmax (numba's max)
            zmax = builder.select(builder.fcmp_ordered(">", z[j], zmax), z[j], zmax)
        ex = [K._exp_vector(builder, builder.fsub(z[j], zmax)) for j in range(ne)]
        tot = _c(0.0)
        for j in range(ne):
            tot = builder.fadd(tot, ex[j])
        for j in range(ne):
            _vs(builder, builder.fdiv(ex[j], tot), e, 4 * j)
        return context.get_dummy_value()
    return types.none(D, E, experts), impl


@intrinsic
def v_pick(typingctx, E, u0, u1, u2, u3, experts):
    """:func:`kernels.choose`'s choice in every lane: the first expert whose cumulated
    probability exceeds the lane's uniform (the last one if none does)."""
    ne = _ne(experts)
    if ne is None or E != _F64:
        return None
    ret = types.UniTuple(types.int64, NL)

    def impl(context, builder, sig, args):
        e = _data(context, builder, E, args[0])
        u = ir.Constant(_V4, ir.Undefined)
        for li in range(NL):
            u = builder.insert_element(u, args[1 + li], ir.Constant(ir.IntType(32), li))
        acc = _c(0.0)
        lts = []
        for j in range(ne):
            acc = builder.fadd(acc, _vl(builder, e, 4 * j))
            lts.append(builder.fcmp_ordered("<", u, acc))
        iv = ir.VectorType(_I64, NL)
        k = ir.Constant(iv, [ir.Constant(_I64, ne - 1)] * NL)
        for j in reversed(range(ne)):
            k = builder.select(lts[j], ir.Constant(iv, [ir.Constant(_I64, j)] * NL), k)
        return context.make_tuple(builder, ret, [builder.extract_element(
            k, ir.Constant(ir.IntType(32), li)) for li in range(NL)])
    return ret(E, u0, u1, u2, u3, experts), impl


@intrinsic
def v_move(typingctx, D, T, size, margin, cmd0, cmd1, cmd2, cmd3):
    """:func:`kernels.move_turned` of every lane: lane l's command is the 4 doubles (turn,
    distance, cos, sin) of expert k in row ``slot`` of its pattern cache, ``cmd_l = (cvals,
    slot, k)``, or (0, 0, 1, 0) when the slot is negative (a command computed apart). The
    moved pose goes into T (NH, NC, NS, NX, NY) and into D for the lanes that neither hit a
    wall nor turned beyond one turn; returns those other lanes' bits (the caller finishes
    them)."""
    cmds = (cmd0, cmd1, cmd2, cmd3)
    if D != _F64 or T != _F64 or not all(
            isinstance(c, types.BaseTuple) and len(c) == 3 and isinstance(c[0], types.Array)
            and c[0].dtype == types.float64 and c[0].layout == "C" and c[0].ndim == 2
            and isinstance(c[1], types.Integer) and isinstance(c[2], types.Integer)
            for c in cmds):
        return None

    def impl(context, builder, sig, args):
        d, t = _data(context, builder, D, args[0]), _data(context, builder, T, args[1])
        lane_cmds = []
        for li in range(NL):
            arr_ty = sig.args[4 + li][0]
            arr = builder.extract_value(args[4 + li], 0)
            off = builder.extract_value(args[4 + li], 1)
            k = builder.extract_value(args[4 + li], 2)
            zero = ir.Constant(off.type, 0)
            ok = builder.icmp_signed(">=", off, zero)
            safe = builder.select(ok, off, zero)
            # every expert's command of the pattern is loaded, then the chosen one selected:
            # the loads need only the slot, not the choice
            base = K._row_pointer(context, builder, arr_ty, arr, safe)
            per = [_vl(builder, base, 4 * j) for j in range(NE_MOVE)]
            v = per[NE_MOVE - 1]
            for j in reversed(range(NE_MOVE - 1)):
                v = builder.select(builder.icmp_signed("==", k, ir.Constant(k.type, j)),
                                   per[j], v)
            lane_cmds.append(builder.select(ok, v, _c4((0.0, 0.0, 1.0, 0.0))))
        turn, dist, ct, st = _transpose(builder, lane_cmds)
        two_pi = _c(TWO_PI)
        h = builder.fadd(_vl(builder, d, H), turn)
        h = builder.select(builder.fcmp_ordered(">=", h, two_pi), builder.fsub(h, two_pi), h)
        h = builder.select(builder.fcmp_ordered("<", h, _c(0.0)), builder.fadd(h, two_pi), h)
        c0, s0 = _vl(builder, d, C), _vl(builder, d, S_)
        c = builder.fsub(builder.fmul(c0, ct), builder.fmul(s0, st))
        s = builder.fadd(builder.fmul(s0, ct), builder.fmul(c0, st))
        x0, y0 = _vl(builder, d, X), _vl(builder, d, Y)
        nx = builder.fadd(x0, builder.fmul(dist, c))
        ny = builder.fadd(y0, builder.fmul(dist, s))
        lo = _splat(builder, args[3])
        hi = _splat(builder, builder.fsub(args[2], args[3]))
        odd = builder.or_(builder.fcmp_ordered(">=", h, two_pi),
                          builder.fcmp_ordered("<", h, _c(0.0)))
        for v in (nx, ny):
            odd = builder.or_(odd, builder.or_(builder.fcmp_ordered("<", v, lo),
                                               builder.fcmp_ordered(">", v, hi)))
        for v, off in ((h, NH), (c, NC), (s, NS), (nx, NX), (ny, NY)):
            _vs(builder, v, t, off)
        for v, old, off in ((nx, x0, X), (ny, y0, Y), (h, None, H), (c, c0, C), (s, s0, S_)):
            if old is None:
                old = _vl(builder, d, H)
            _vs(builder, builder.select(odd, old, v), d, off)
        return _bits(builder, odd)
    return types.int64(D, T, size, margin, cmd0, cmd1, cmd2, cmd3), impl


@intrinsic
def v_outcome(typingctx, D, T, tx, ty, r2, reward):
    """:func:`kernels._outcome`'s test: T[REW] and T[DONE] of every lane; returns the bits
    of the lanes that reached the target."""
    if D != _F64 or T != _F64:
        return None

    def impl(context, builder, sig, args):
        d, t = _data(context, builder, D, args[0]), _data(context, builder, T, args[1])
        dx = builder.fsub(_vl(builder, d, X), _splat(builder, args[2]))
        dy = builder.fsub(_vl(builder, d, Y), _splat(builder, args[3]))
        d2 = builder.fadd(builder.fmul(dx, dx), builder.fmul(dy, dy))
        done = builder.fcmp_ordered("<=", d2, _splat(builder, args[4]))
        _vs(builder, builder.select(done, _splat(builder, args[5]), _c(0.0)), t, REW)
        _vs(builder, builder.select(done, _c(1.0), _c(0.0)), t, DONE)
        return _bits(builder, done)
    return types.int64(D, T, tx, ty, r2, reward), impl


@intrinsic
def v_scales(typingctx, D, T, decay_a, decay_v):
    """:func:`kernels._decayed_scale`'s new scales into T (NCA, NCV); returns the bits of
    the lanes where one falls below 1e-3 (a fold, then the caller finishes them)."""
    if D != _F64 or T != _F64:
        return None

    def impl(context, builder, sig, args):
        d, t = _data(context, builder, D, args[0]), _data(context, builder, T, args[1])
        ca = builder.fmul(_vl(builder, d, CA), _splat(builder, args[2]))
        cv = builder.fmul(_vl(builder, d, CV), _splat(builder, args[3]))
        _vs(builder, ca, t, NCA)
        _vs(builder, cv, t, NCV)
        low = builder.or_(builder.fcmp_ordered("<", ca, _c(1e-3)),
                          builder.fcmp_ordered("<", cv, _c(1e-3)))
        return _bits(builder, low)
    return types.int64(D, T, decay_a, decay_v), impl


@intrinsic
def v_update(typingctx, D, E, T, US, k0, k1, k2, k3, step, entropic, experts):
    """:func:`kernels.learn_and_score` up to its rows: the update vector U of every lane
    (expert k_l chosen), lane l's 8 columns at US[UU + 8 l]."""
    ne = _ne(experts)
    if ne is None or 2 * ne + 2 != 8 or any(a != _F64 for a in (D, E, T, US)):
        return None

    def impl(context, builder, sig, args):
        d, e, t, us = (_data(context, builder, _F64, a) for a in args[:4])
        kv = ir.Constant(ir.VectorType(_I64, NL), ir.Undefined)
        for li in range(NL):
            kv = builder.insert_element(kv, args[4 + li], ir.Constant(ir.IntType(32), li))
        pi = [_vl(builder, e, 4 * j) for j in range(ne)]
        z = [_vl(builder, d, Z + 4 * j) for j in range(ne)]
        zbar = _c(0.0)
        for j in range(ne):
            zbar = builder.fadd(zbar, builder.fmul(pi[j], z[j]))
        ba, bv = _vl(builder, d, BA), _vl(builder, d, BV)
        ia = builder.fdiv(_c(1.0), _vl(builder, t, NCA))
        neg_step = _splat(builder, builder.fneg(args[8]))
        cols = [None] * 8
        for j in range(ne):
            neg = builder.fneg(pi[j])
            chosen = builder.icmp_signed("==", kv, ir.Constant(ir.VectorType(_I64, NL),
                                                              [ir.Constant(_I64, j)] * NL))
            g = builder.select(chosen, builder.fadd(neg, _c(1.0)), neg)
            ent = builder.fmul(builder.fmul(neg_step, pi[j]), builder.fsub(z[j], zbar))
            ent = builder.select(builder.trunc(_splat_i1(builder, args[9]), ir.VectorType(
                ir.IntType(1), NL)), ent, _c(0.0))
            g = builder.fmul(g, ia)
            cols[ne + j] = g
            cols[j] = builder.fsub(ent, builder.fmul(ba, g))
        gv = builder.fdiv(_c(1.0), _vl(builder, t, NCV))
        cols[2 * ne] = builder.fmul(builder.fneg(bv), gv)
        cols[2 * ne + 1] = gv
        for blk in range(2):
            for li, v in enumerate(_transpose(builder, cols[4 * blk:4 * blk + 4])):
                _vs(builder, v, us, UU + 8 * li + 4 * blk)
        return context.get_dummy_value()
    return types.none(D, E, T, US, k0, k1, k2, k3, step, entropic, experts), impl


def _splat_i1(builder, flag):
    """A vector of the boolean (i8 or i1) ``flag`` in every lane, as i8."""
    i8v = ir.VectorType(ir.IntType(8), NL)
    if flag.type != ir.IntType(8):
        flag = builder.zext(flag, ir.IntType(8))
    v = builder.insert_element(ir.Constant(i8v, ir.Undefined), flag,
                               ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(i8v, ir.Undefined),
                                  ir.Constant(ir.VectorType(ir.IntType(32), NL), [0] * NL))


@intrinsic
def v_learn(typingctx, D, T, US, learn, gamma, lr_actor, lr_critic, experts):
    """:func:`kernels.learn_and_score` after its rows (the lanes whose bit is set in
    ``learn``) or :func:`kernels.scores` (the others): the trace scalars, the next logits
    and V(next) in D from the sums (lane l's 8 at US[SS + 8 l]). Returns the bits of the
    lanes whose V(next) is not finite."""
    ne = _ne(experts)
    if ne is None or 2 * ne + 2 != 8 or any(a != _F64 for a in (D, T, US)):
        return None

    def impl(context, builder, sig, args):
        d, t, us = (_data(context, builder, _F64, a) for a in args[:3])
        cols = []
        for blk in range(2):
            cols += _transpose(builder, [_vl(builder, us, SS + 8 * li + 4 * blk)
                                         for li in range(NL)])
        bits = ir.Constant(ir.VectorType(_I64, NL), [ir.Constant(_I64, 1 << li)
                                                     for li in range(NL)])
        zeros = ir.Constant(ir.VectorType(_I64, NL), [ir.Constant(_I64, 0)] * NL)
        lv = builder.icmp_unsigned("!=", builder.and_(_splat_int(builder, args[3]), bits), zeros)
        sw, se = cols[2 * ne], cols[2 * ne + 1]
        ba, bv = _vl(builder, d, BA), _vl(builder, d, BV)
        ca, cv = _vl(builder, t, NCA), _vl(builder, t, NCV)
        done = builder.fcmp_unordered("!=", _vl(builder, t, DONE), _c(0.0))
        v_next = builder.select(done, _c(0.0), builder.fadd(sw, builder.fmul(bv, se)))
        delta = builder.fsub(builder.fadd(_vl(builder, t, REW),
                                          builder.fmul(_splat(builder, args[4]), v_next)),
                             _vl(builder, d, V))
        ba2 = builder.fadd(ba, builder.fmul(builder.fmul(_splat(builder, args[5]), delta), ca))
        bv2 = builder.fadd(bv, builder.fmul(builder.fmul(_splat(builder, args[6]), delta), cv))
        ba = builder.select(lv, ba2, ba)
        bv = builder.select(lv, bv2, bv)
        _vs(builder, ba, d, BA)
        _vs(builder, bv, d, BV)
        _vs(builder, builder.select(lv, ca, _vl(builder, d, CA)), d, CA)
        _vs(builder, builder.select(lv, cv, _vl(builder, d, CV)), d, CV)
        for j in range(ne):
            _vs(builder, builder.fadd(cols[j], builder.fmul(ba, cols[ne + j])), d, Z + 4 * j)
        v = builder.fadd(sw, builder.fmul(bv, se))
        _vs(builder, v, d, V)
        bad = builder.fcmp_unordered("!=", builder.fsub(v, v), _c(0.0))
        return _bits(builder, bad)
    return types.int64(D, T, US, learn, gamma, lr_actor, lr_critic, experts), impl


def _splat_int(builder, x):
    iv = ir.VectorType(_I64, NL)
    v = builder.insert_element(ir.Constant(iv, ir.Undefined), x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(iv, ir.Undefined),
                                  ir.Constant(ir.VectorType(ir.IntType(32), NL), [0] * NL))


@intrinsic
def row_add_at(typingctx, G, r, US, off, m):
    """G[r, :m] += US[off:off + m] (:func:`kernels.row_add` from an offset)."""
    if not (K._contiguous(G, US, ndims=(2, 1)) and K._integers(r, off, m)):
        return None

    def impl(context, builder, sig, args):
        src = builder.gep(_data(context, builder, sig.args[2], args[2]), [args[3]])
        K._vector_add(builder, K._row_pointer(context, builder, sig.args[0], args[0], args[1]),
                      src, args[4])
        return context.get_dummy_value()
    return types.none(G, r, US, off, m), impl


@intrinsic
def sums_into(typingctx, US, off, G, active, n, experts):
    """:func:`kernels._sums` (the bias row, then the rows of ``active[:n]``, 4 columns per
    addition) kept in vector registers, stored once at US[off:off + 8]."""
    ne = _ne(experts)
    if ne is None or 2 * ne + 2 != 8 or not (K._contiguous(US, G, ndims=(1, 2))
                                             and K._integers(off, n)):
        return None
    if not (isinstance(active, types.Array) and active.ndim == 1
            and isinstance(active.dtype, types.Integer)):
        return None

    def impl(context, builder, sig, args):
        g_ty, a_ty = sig.args[2], sig.args[3]
        g = context.make_array(g_ty)(context, builder, args[2])
        rows = builder.extract_value(g.shape, 0)
        bias = K._row_pointer(context, builder, g_ty, args[2], builder.sub(rows, ir.Constant(
            rows.type, 1)))
        acc = [cgutils.alloca_once_value(builder, _vl(builder, bias, 4 * q)) for q in range(2)]
        act = context.make_array(a_ty)(context, builder, args[3])
        with cgutils.for_range(builder, args[4]) as loop:
            r = builder.load(builder.gep(act.data, [loop.index]))
            if r.type.width < 64:
                r = builder.zext(r, _I64)
            row = K._row_pointer(context, builder, g_ty, args[2], r)
            for q in range(2):
                builder.store(builder.fadd(builder.load(acc[q]), _vl(builder, row, 4 * q)),
                              acc[q])
        dst = builder.gep(_data(context, builder, sig.args[0], args[0]), [args[1]])
        for q in range(2):
            _vs(builder, builder.load(acc[q]), dst, 4 * q)
        return context.get_dummy_value()
    return types.none(US, off, G, active, n, experts), impl


@numba.njit(inline="always", _nrt=False, error_model="numpy", cache=CACHED)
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


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)  # a call: a new pattern is rare
def _fill(w, L, key, cur, n_cur, fill, experts):
    work = L.work
    return K.adult_commands(w.P, L.A, L.EH, work.ckeys, work.cvals, fill, key, cur, n_cur,
                            work.y, work.a, L.rng, len(experts))


@numba.njit(inline="always", _nrt=False, error_model="numpy", cache=CACHED)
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


# a call: the table full and a new pattern
@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)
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


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)  # a call: rare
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


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)  # a call: rare
def _wall(L, D, l):
    """Lane l hit a wall (:func:`kernels.move_turned`): it stays and turns randomly."""
    pose = L.work.pose
    K.set_heading(pose, K._wrap(D[H + l] + 2.0 * math.pi * L.rng.random() - math.pi))
    D[H + l], D[C + l], D[S_ + l] = pose[2], pose[3], pose[4]


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)  # a call: rare
def _back_to_start(w, L, D, l, ti):
    task = w.tasks[ti]
    pose = L.work.pose
    K.set_heading(pose, task[2])
    D[X + l], D[Y + l], D[H + l], D[C + l], D[S_ + l] = task[0], task[1], pose[2], pose[3], \
        pose[4]
    L.decisions[ti, 1] += 1.0


@numba.njit(inline="always", _nrt=False, error_model="numpy", cache=CACHED)
def _rows(L, US, l, cur, n_cur, nxt, n_nxt, learn, experts):
    """Lane l's rows: its U (US[UU + 8 l:]) added to the bias row and the current input's
    rows when it learns, then the sums over the next input's rows into US[SS + 8 l:]."""
    G = L.work.G
    m = 2 * len(experts) + 2
    if learn:
        row_add_at(G, G.shape[0] - 1, US, UU + 8 * l, m)
        for i in range(n_cur):
            row_add_at(G, cur[i], US, UU + 8 * l, m)
    sums_into(US, SS + 8 * l, G, nxt, n_nxt, experts)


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
                    nx, ny = T[NX + li], T[NY + li]
                    if nx < margin or nx > size - margin or ny < margin or ny > size - margin:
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
            m0, k0 = _sense(w, D[X + 0], D[Y + 0], D[C + 0], D[S_ + 0], x0)
            m1, k1 = _sense(w, D[X + 1], D[Y + 1], D[C + 1], D[S_ + 1], x1)
            m2, k2 = _sense(w, D[X + 2], D[Y + 2], D[C + 2], D[S_ + 2], x2)
            m3, k3 = _sense(w, D[X + 3], D[Y + 3], D[C + 3], D[S_ + 3], x3)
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


@numba.njit(inline="always", _nrt=False, error_model="numpy", cache=CACHED)
def _cmd(L, slot, k):
    """Where lane L's command of expert k is in its pattern cache (:func:`v_move`)."""
    return L.work.cvals, slot, k


@numba.njit(_nrt=False, error_model="numpy", cache=CACHED)  # a call: rare
def _success(r, L, ti, t, total, successes):
    total += 1
    if t >= r.window_start:
        successes += 1
    L.curves[ti, t // r.cbin] += 1.0
    return total, successes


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


def time_modes(repeats: int, ablate: bool = False) -> dict:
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

    def in_lanes(lanes, ablate=0) -> None:
        adult_in_lanes(setting, lanes, tag, *(np.zeros(96) for _ in range(4)), ablate)

    def life(L) -> list:
        return [L.successes.tolist(), L.curves.tolist(), L.decisions.tolist(),
                L.SU.tolist(), L.su.tolist(), str(L.rng.bit_generator.state),
                L.child.diverged.tolist()]

    modes = {"single": single, "lanes": in_lanes}
    for name, a in (("no_sense", 1), ("no_rows", 2), ("no_probe", 4), ("no_softmax", 8),
                    ("no_update", 16), ("no_update_rows", 18), ("no_sense_rows", 3)):
        if ablate:
            modes[name] = lambda lanes, a=a: in_lanes(lanes, a)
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
                   help="also time the lanes without the retina, the rows or the probe "
                        "(timing only: those lives are not the model's)")
    p.add_argument("--count", action="store_true",
                   help="count instructions per lifetime-step with valgrind instead")
    p.add_argument("--counted", nargs=2, help=argparse.SUPPRESS)
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if args.counted:
        _counted(int(args.counted[0]), args.counted[1])
        return 0
    result = {"command": "python benchmarks/lanes.py " + " ".join(sys.argv[1:]),
              "cpu": cpu()}
    if args.count:
        result["instructions_per_lifetime_step"] = count()
    else:
        result.update(time_modes(args.repeats, args.ablate))
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
