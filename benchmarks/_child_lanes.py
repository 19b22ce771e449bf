"""``kernels.lifetime_lanes``'s childhoods in lanes: a variant ``benchmarks/lanes.py
--childhood`` times against the kernel's childhoods one after the other, not used by the
kernel (measured slower: docs/performance.md, "Childhood in lanes: measured, dropped").

``child_lanes`` steps the 4 lanes' childhoods (``kernels.childhood``) in lockstep, for a
setting ``kernels.lanes_cover`` accepts: the retina in one pass (``kernels.v_retina``), the
softmax and the choice (``kernels.v_softmax``, ``kernels.v_pick``) and the actors' sigmoids
(``v_sigmoid``) in lanes; each lane's inputs, rows, draws (in the order of its life alone),
learning, counts and move lane by lane with the kernel's functions, so each life is its
childhood alone bit for bit (``same_lives``). The kernel's functions that take a pose as
scalars (``kernels.moved``, ``kernels.context_at``) or do part of another
(``kernels.selector_logits``, ``kernels.expert_nets``, ``kernels.act_noise``) serve it.
Compiled uncached in the process that imports it.
"""

from __future__ import annotations

import numba
from numba.core import types
from numba.extending import intrinsic

from evoimrl.lifetime.kernels import (
    _F64,
    CR_NONE,
    I_ACTOR_RULE,
    I_CHILD_REWARD,
    I_CHILD_STEPS,
    I_CHILD_TRACES,
    I_CURVE_BIN,
    I_HAS_REGION,
    I_SELECTOR_POLICY,
    I_SNAP_EVERY,
    I_USELESS,
    I_USELESS_RANDOM,
    I_WINDOW_START,
    LN_C,
    LN_H,
    LN_S,
    LN_X,
    LN_Y,
    LN_Z,
    P_ARENA,
    P_CHILD_REWARD_SCALE,
    P_E_GAMMA,
    P_E_LR_ACTOR,
    P_E_LR_CRITIC,
    P_INV_RES,
    P_MARGIN,
    P_NOISE_END,
    P_NOISE_START,
    P_PAD,
    P_S_ACTOR_TRACE,
    P_S_CRITIC_TRACE,
    P_S_ENTROPY,
    P_S_GAMMA,
    P_S_LR_ACTOR,
    P_S_LR_CRITIC,
    _c,
    _clear_hidden_traces,
    _clear_traces,
    _diverged,
    _exp_vector,
    _lane_data,
    _lane_pose_in,
    _lane_pose_out,
    _vl,
    _vs,
    act_noise,
    centre_in_region_at,
    child_signal,
    context_at,
    expert_learn,
    expert_nets,
    motor,
    moved,
    pattern_inputs,
    reinforcement,
    selector_logits,
    selector_traces_end,
    selector_update,
    set_heading,
    v_pick,
    v_retina,
    v_softmax,
)

LN_AY = 64  # (in T) the actors' two outputs y_0, y_1 of the lanes' childhood steps


@intrinsic
def v_sigmoid(typingctx, T):
    """``kernels._sigmoid`` of the lanes' actor outputs y_0, y_1 (T[LN_AY], T[LN_AY + 4]), in
    place: 1 / (1 + exp(-z)), the same IEEE operations (and libm's exp: ``kernels._exp_vector``)."""
    if T != _F64:
        return None

    def impl(context, builder, sig, args):
        t = _lane_data(context, builder, T, args[0])
        for off in (LN_AY, LN_AY + 4):
            z = _vl(builder, t, off)
            e = _exp_vector(builder, builder.fsub(_c(-0.0), z))
            _vs(builder, builder.fdiv(_c(1.0), builder.fadd(_c(1.0), e)), t, off)
        return context.get_dummy_value()
    return types.none(T), impl


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _child_lane_begin(L, D, l):
    """Lane l's childhood starts (``kernels.childhood``'s first lines): its start pose into D,
    its selector's traces cleared."""
    work = L.work
    pose = work.pose
    pose[0] = L.start_pose[0]
    pose[1] = L.start_pose[1]
    set_heading(pose, L.start_pose[2])
    _lane_pose_in(D, l, pose)
    _clear_traces(work.EU, work.eu, work.ts)
    _clear_hidden_traces(L.SH)


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _child_lane_snap(L, t, snap_every):
    snap = L.child.snaps[t // snap_every]
    A = L.A
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            snap[i, j] = A[i, j]


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _child_lane_logits(L, cur, n_cur, D, l, ne):
    """Lane l's selector logits on its input (``selector_logits``) into D."""
    work = L.work
    selector_logits(L.SU, work.EU, work.ts, cur, n_cur, work.probs, ne)
    for j in range(ne):
        D[LN_Z + 4 * j + l] = work.probs[j]


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _child_lane_learn(w, L, D, E, T, l, t, k, k_prev, cur, n_cur, prev, n_prev, c_prev, lam_a,
                      lam_v, ne):
    """Lane l's childhood step after its choice k (``kernels.childhood``'s steps 1-2 with no
    sub-selectors and a choice every step): its choice's (pi, z) as ``kernels.choose`` leaves them,
    the expert's and the selector's learning, the counts, then its actor's two pre-sigmoid
    outputs into T. Returns the colour under the retina."""
    P, I = w.P, w.I
    work = L.work
    probs = work.probs
    for j in range(ne):
        probs[ne + j] = D[LN_Z + 4 * j + l]
        probs[j] = E[4 * j + l]
    x, y, cs, sn = D[LN_X + l], D[LN_Y + l], D[LN_C + l], D[LN_S + l]
    c = context_at(P, w.raster, x, y, cs, sn)
    if probs[k] != probs[k]:  # nan: the selector's weights are no longer finite
        _diverged(L, -1.0, t, -1.0)
    if k == k_prev:
        r = reinforcement(L.R, k, cur, n_cur, ne, I[I_USELESS], I[I_USELESS_RANDOM] != 0,
                          L.rng)
        s = expert_learn(L.A, L.V, L.EH, k, prev, n_prev, cur, n_cur, work.a_prev,
                         work.y_prev, r, P[P_E_GAMMA], P[P_E_LR_CRITIC], P[P_E_LR_ACTOR],
                         I[I_ACTOR_RULE])
        if s - s != 0.0:  # nan or inf: expert k's evaluator is no longer finite
            _diverged(L, -1.0, t, k)
        mode = I[I_CHILD_REWARD]
        if mode != CR_NONE:
            reward = P[P_CHILD_REWARD_SCALE] * child_signal(P, mode, L.child, k, c_prev, c,
                                                            prev, n_prev, r, s)
            selector_update(L, prev, n_prev, cur, n_cur, work.probs_prev, k, reward, False,
                            P[P_S_GAMMA], P[P_S_LR_CRITIC], P[P_S_LR_ACTOR], lam_a, lam_v,
                            I[I_SELECTOR_POLICY], P[P_S_ENTROPY], ne)
        L.stats[k, 1] += 1.0
        L.stats[k, 2] += s
    ch = L.child
    L.stats[k, 0] += 1.0
    if t >= I[I_WINDOW_START]:
        ch.counts[k, c] += 1.0
    ch.bins[k, t // I[I_CURVE_BIN]] += 1.0
    if I[I_HAS_REGION] != 0 and centre_in_region_at(P, x, y, cs, sn):
        ch.noise[0] += 1.0
    expert_nets(L.A, L.EH, k, cur, n_cur, work.y)
    T[LN_AY + l] = work.y[0]
    T[LN_AY + 4 + l] = work.y[1]
    return c


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _child_lane_act(w, L, D, T, l, sigma, ne):
    """Lane l's step 3 of ``kernels.childhood``: its actor's outputs (sigmoid, from T) with noise,
    the move of its pose in D; this step's values become the previous step's."""
    P = w.P
    work = L.work
    y, a = work.y, work.a
    y[0] = T[LN_AY + l]
    y[1] = T[LN_AY + 4 + l]
    act_noise(y, a, sigma, L.rng)
    turn, dist = motor(P, a, L.rng)
    D[LN_X + l], D[LN_Y + l], D[LN_H + l], D[LN_C + l], D[LN_S + l], _ = moved(
        D[LN_X + l], D[LN_Y + l], D[LN_H + l], turn, dist, P[P_ARENA], P[P_MARGIN], L.rng)
    for o in range(2):
        work.y_prev[o] = y[o]
        work.a_prev[o] = a[o]
    for j in range(2 * ne):
        work.probs_prev[j] = work.probs[j]


@numba.njit(inline="always", _nrt=False, error_model="numpy")
def _child_lane_end(L, D, l):
    _lane_pose_out(D, l, L.work.pose)
    selector_traces_end(L)
    L.work.ckeys[:] = -1  # the experts are frozen from here on: an empty pattern cache


@numba.njit(_nrt=False, error_model="numpy")
def child_lanes(w, lanes, experts, D, E, T, active):
    """``kernels.childhood`` of the 4 lanes (those whose bit is set in ``active``) step by step
    in lockstep, for a setting ``kernels.lanes_cover`` accepts (no trace, no sub-selectors, a
    choice every step, no sensor noise): the retina in one pass (``kernels.v_retina``), the
    softmax and the choice (``kernels.v_softmax``, ``kernels.v_pick``) and the actors' sigmoids
    (``v_sigmoid``) in lanes; each lane's inputs, rows, draws (in the order of its life
    alone), learning, counts and move lane by lane with the kernel's functions."""
    ne = len(experts)
    P, I = w.P, w.I
    L0, L1, L2, L3 = lanes
    a0, a1, a2, a3 = (active & 1) != 0, (active & 2) != 0, (active & 4) != 0, (active & 8) != 0
    if a0:
        _child_lane_begin(L0, D, 0)
    if a1:
        _child_lane_begin(L1, D, 1)
    if a2:
        _child_lane_begin(L2, D, 2)
    if a3:
        _child_lane_begin(L3, D, 3)
    lam_a = P[P_S_ACTOR_TRACE] if I[I_CHILD_TRACES] != 0 else 0.0
    lam_v = P[P_S_CRITIC_TRACE] if I[I_CHILD_TRACES] != 0 else 0.0
    snap_every = I[I_SNAP_EVERY]
    steps = I[I_CHILD_STEPS]
    sigma0, sigma1 = P[P_NOISE_START], P[P_NOISE_END]
    scale = (P[P_INV_RES], P[P_PAD])
    n0 = n1 = n2 = n3 = 0  # each lane's number of inputs at the previous step
    kp0 = kp1 = kp2 = kp3 = -1  # its previous choice
    cp0 = cp1 = cp2 = cp3 = 3  # its previous colour under the retina
    p = 0  # the current input in bufs[p], the previous in bufs[1 - p] (childhood's swap)
    for t in range(steps):
        if snap_every > 0 and t % snap_every == 0:
            if a0:
                _child_lane_snap(L0, t, snap_every)
            if a1:
                _child_lane_snap(L1, t, snap_every)
            if a2:
                _child_lane_snap(L2, t, snap_every)
            if a3:
                _child_lane_snap(L3, t, snap_every)
        c0, x0 = L0.work.bufs[p], L0.work.bufs[1 - p]
        c1, x1 = L1.work.bufs[p], L1.work.bufs[1 - p]
        c2, x2 = L2.work.bufs[p], L2.work.bufs[1 - p]
        c3, x3 = L3.work.bufs[p], L3.work.bufs[1 - p]
        k0, k1, k2, k3 = v_retina(D, w.raster, w.ahead, w.lateral, scale, active)
        m0 = pattern_inputs(k0, c0) if a0 else 0
        m1 = pattern_inputs(k1, c1) if a1 else 0
        m2 = pattern_inputs(k2, c2) if a2 else 0
        m3 = pattern_inputs(k3, c3) if a3 else 0
        if a0:
            _child_lane_logits(L0, c0, m0, D, 0, ne)
        if a1:
            _child_lane_logits(L1, c1, m1, D, 1, ne)
        if a2:
            _child_lane_logits(L2, c2, m2, D, 2, ne)
        if a3:
            _child_lane_logits(L3, c3, m3, D, 3, ne)
        v_softmax(D, E, experts)
        u0 = L0.rng.random() * 1.0 if a0 else 0.0
        u1 = L1.rng.random() * 1.0 if a1 else 0.0
        u2 = L2.rng.random() * 1.0 if a2 else 0.0
        u3 = L3.rng.random() * 1.0 if a3 else 0.0
        e0, e1, e2, e3 = v_pick(E, u0, u1, u2, u3, experts)
        if a0:
            cp0 = _child_lane_learn(w, L0, D, E, T, 0, t, e0, kp0, c0, m0, x0, n0, cp0, lam_a,
                                    lam_v, ne)
        if a1:
            cp1 = _child_lane_learn(w, L1, D, E, T, 1, t, e1, kp1, c1, m1, x1, n1, cp1, lam_a,
                                    lam_v, ne)
        if a2:
            cp2 = _child_lane_learn(w, L2, D, E, T, 2, t, e2, kp2, c2, m2, x2, n2, cp2, lam_a,
                                    lam_v, ne)
        if a3:
            cp3 = _child_lane_learn(w, L3, D, E, T, 3, t, e3, kp3, c3, m3, x3, n3, cp3, lam_a,
                                    lam_v, ne)
        v_sigmoid(T)
        sigma = sigma0 + (sigma1 - sigma0) * t / steps  # linear schedule: assumption
        if a0:
            _child_lane_act(w, L0, D, T, 0, sigma, ne)
        if a1:
            _child_lane_act(w, L1, D, T, 1, sigma, ne)
        if a2:
            _child_lane_act(w, L2, D, T, 2, sigma, ne)
        if a3:
            _child_lane_act(w, L3, D, T, 3, sigma, ne)
        n0, n1, n2, n3 = m0, m1, m2, m3
        kp0, kp1, kp2, kp3 = e0, e1, e2, e3
        p = 1 - p
    if a0:
        _child_lane_end(L0, D, 0)
    if a1:
        _child_lane_end(L1, D, 1)
    if a2:
        _child_lane_end(L2, D, 2)
    if a3:
        _child_lane_end(L3, D, 3)
