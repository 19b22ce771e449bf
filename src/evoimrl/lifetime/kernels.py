"""Compiled lifetime kernel: childhood, adulthood and fitness in one numba loop.

This module is the fast twin of :mod:`evoimrl.lifetime.reference` (plain Python, dense vectors);
tests drive both with the same random generator and assert the same trajectory and weights.

Design rules:
- every parameter arrives as an argument (``P`` floats, ``I`` integers, indexed by the names
  below). A numba global is compiled in and cached, so changing a module constant at run time
  would silently keep the old value; the index names here are layout, never values;
- inputs are sparse and binary: a network output is the bias plus the weights of the active
  inputs, and every weight update touches only those entries (and the bias);
- weights are input-major 2-D arrays (D inputs + bias, units), so that one pass over the
  active inputs computes every unit of a network: reinforcers ``R``, evaluators ``V`` and the
  selector actor ``SU`` as (D, N), actors ``A`` as (D, 2 N) with column ``2 k + o``, the
  selector evaluator ``su`` as (D, 1);
- all randomness comes from one ``numpy.random.Generator`` passed in, drawn in a fixed order
  (see :func:`lifetime_kernel`), so one seed determines the run;
- the presets' number of experts N is part of the argument types (:func:`experts_tag`), so
  it is compiled with N a constant and the loops over experts unrolled; every other N shares
  one kernel that reads N at run time;
- indices read from memory or computed (input indices, raster cells, pattern-cache slots) are
  unsigned, so numba emits no negative-index wraparound for them, and scratch that a loop over
  weight rows writes is in the stack frame (:func:`stack_scratch`), so the compiler keeps it
  in registers (docs/performance.md#instructions-per-step-and-what-the-compiler-was-made-to-drop);
- in adulthood the frozen experts' motor commands (without motor noise) are looked up by
  input pattern (:func:`adult_commands`) and the selector's update is fused with its next
  choice (:func:`learn_and_score`) on a packed copy of the selector, one row of 2 N + 2
  numbers per input (:func:`pack_selector`). Both give the plain functions' results to rounding;
  the tests check them against those functions and the whole kernel against the reference;
- ``exp`` is glibc's algorithm (the variant this machine's libm runs, with fused multiply-adds)
  in line (:func:`exp_inline`) and, for the selector's N outputs, in vector instructions
  (:func:`exp_inplace`): the same values as libm's ``exp`` bit for bit, tested, without the
  calls.
"""

from __future__ import annotations

import ctypes
import math
import struct
import sys
from collections import namedtuple
from decimal import Decimal, localcontext
from fractions import Fraction

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

# --- float parameters P[...] ---
P_ARENA = 0  # arena side, cm
P_INV_RES = 1  # raster cells per cm (1 / resolution)
P_MARGIN = 2  # wall margin (robot radius), cm
P_MAX_TURN = 3  # radians
P_MAX_SPEED = 4  # cm per step
P_SENSOR_NOISE = 5  # bit-flip probability
P_MOTOR_NOISE_TURN = 6  # radians
P_MOTOR_NOISE_SPEED = 7  # cm
P_TARGET_R = 8  # cm
P_E_GAMMA = 9
P_E_LR_CRITIC = 10
P_E_LR_ACTOR = 11
P_NOISE_START = 12
P_NOISE_END = 13
P_S_GAMMA = 14
P_S_LR_CRITIC = 15
P_S_LR_ACTOR = 16
P_S_INIT = 17
P_S_ACTOR_TRACE = 18
P_S_CRITIC_TRACE = 19
P_ADULT_REWARD = 20
P_CHILD_REWARD_SCALE = 21
P_PAD = 22  # empty border of the raster, cells
P_S_ENTROPY = 23  # entropy bonus of the softmax selector actor
P_PROGRESS_FAST = 24  # rate of the fast competence (competence_progress)
P_PROGRESS_SLOW = 25  # rate of the slow competence and of the surprise baseline
P_PREDICTOR_LR = 26  # learning rate of the reinforcer predictors (prediction_error)
P_REGION_X0 = 27  # the noise region (x0, y0, x1, y1), cm; used when I_HAS_REGION
P_REGION_Y0 = 28
P_REGION_X1 = 29
P_REGION_Y1 = 30
P_REGION_DENSITY = 31  # a dynamic region's probability that a sampling point is lit
P_CENTRE_AHEAD = 32  # the centre of the retina's sampling patch, cm ahead of the robot
P_CENTRE_LATERAL = 33  # ... and to its left
P_E_INIT = 34  # the flat actor-critic's weights start U[-a, a] at every task (I_FLAT)
P_E_SPEED_BIAS = 35  # ... its speed unit's bias shifted by this
N_P = 36

# --- integer parameters I[...] ---
I_N_EXPERTS = 0
I_CHILD_STEPS = 1
I_ADULT_STEPS = 2  # per task
I_FITNESS_WINDOW = 3
I_CURVE_BIN = 4
I_ACTOR_RULE = 5  # 0 literal (sigmoid derivative), 1 gaussian
I_SELECTOR_POLICY = 6  # 0 literal pseudo-probabilities, 1 softmax
I_ADULT_REQUIRES_REPEAT = 7
I_TRACE_EVERY = 8  # 0: no trace
I_ADULT_TIMEOUT = 9  # adult steps without success before the robot is put back; 0: never
I_ACTOR_CACHE = 10  # 1: adult actor commands looked up by input pattern (see adult_commands)
I_CHILD_REWARD = 11  # the selector's childhood reward: CR_* below (config.CHILD_REWARDS)
I_USELESS = 12  # the last this many experts have a useless reinforcer
I_USELESS_RANDOM = 13  # 0: theirs is constant (r = 0), 1: a uniform on (-1, 1) per use
I_HAS_REGION = 14  # 1: a noise region is set (noise_share is counted)
I_REGION_DYNAMIC = 15  # 1: its readings are drawn at every step (see region_noise)
I_WINDOW_START = 16  # first childhood step of the measures' window (expert x colour counts)
I_SNAP_EVERY = 17  # childhood steps between two copies of the actors; 0: none
I_CHILD_TRACES = 18  # 1: the selector's traces in childhood too; 0: only in adulthood
I_FLAT = 19  # 1: the flat actor-critic baseline (flat_task) instead of experts and selector
I_GIVEN_SELECTORS = 20  # 1: each task's selector actor starts from Lane.S0 (evolved)
I_CONTROL = 21  # 0: a choice every step; 1: prolonged control (config.CONTROLS, Lane.B)
I_S_HIDDEN = 22  # the selector's hidden units (selector.hidden; Lane.SH); 0: none
I_CHILD_PLAIN = 23  # 1: childhood without its fused steps (child_learn_fused; for tests)
I_PCG64 = 24  # pcg64_address() of this process: PCG64 uniforms drawn in line; 0: never
I_RETINA_COLUMNS = 25  # the retina's columns: its points are rows x columns (v_retina_grid)
N_I = 26

# --- the selector's childhood rewards (I_CHILD_REWARD; learners/intrinsic.py) ---
CR_SURPRISE = 0
CR_NONE = 1
CR_PREDICTION_ERROR = 2
CR_COMPETENCE_PROGRESS = 3
CR_SURPRISE_POSITIVE = 4
CR_SURPRISE_CORRECTED = 5
N_CONTEXTS = 5  # colour under the retina: red, green, blue, none, mixed

# --- lazy eligibility-trace scalars ts[...] (see trace_step) ---
TS_C_A = 0  # scale of the selector actor's trace
TS_BETA_A = 1  # coefficient of the actor's trace in its weights
TS_C_V = 2  # the same for the selector evaluator
TS_BETA_V = 3
N_TS = 4

# --- trace columns ---
T_PHASE = 0  # -1 childhood, task index in adulthood
T_STEP = 1
T_X = 2
T_Y = 3
T_HEADING = 4
T_EXPERT = 5
T_SURPRISE = 6  # childhood: surprise of the chosen expert (nan when it did not learn)
T_SUCCESS = 7  # adulthood: successes so far in this task
N_T = 8
T_COLUMNS = ("phase", "step", "x", "y", "heading", "expert", "surprise", "successes")


# --- grouped kernel arguments (numba compiles a named tuple's fields as separate arguments) ---
# shared by every lifetime of one configuration: parameters (P, I: see above), the floor
# raster with its border, the retina's sampling points, the tasks (T, 5)
Setting = namedtuple("Setting", "P I raster ahead lateral tasks")
# one lifetime's weights (input-major, see the module docstring), its random generator, its
# childhood start pose, its outputs (successes (T,), curves (T, bins), trace (rows, N_T),
# stats (N, 3)), its scratch space (:class:`Work`), its childhood state (:class:`Child`) and
# the adult selectors' initial actors S0 (T, D, N), used with I_GIVEN_SELECTORS; each
# expert's termination probability B (N,) (with I_CONTROL = persist) and the count of the
# selector's choices (column 0) and of returns to the start (column 1) in each task, then
# (row T) in childhood: decisions (T + 1, 2), the choices counted with I_CONTROL = persist only
Lane = namedtuple("Lane", "R A V SU su rng start_pose successes curves trace stats work "
                          "child S0 B decisions SH EH Q")
# (SH: the selector's hidden layer, :class:`Hidden`; EH: the experts', :class:`ExpertLayers`;
# Q: the sub-selectors, :class:`SubSelectors`)
# the selector with one hidden layer of H tanh units (selector.hidden = H > 0; H = 0: arrays
# with no hidden column, unused): the actor's first layer Wa1 (D, H), input-major, and its
# output layer Wa2 (H + 1, N), the evaluator's Wv1 (D, H) and wv2 (H + 1, 1), the bias of a
# layer's input last; their eligibility traces Ea1, Ea2, Ev1, ev2 (same shapes, explicit);
# scratch: the hidden activations (H + 1: the last is the bias' 1) of the actor h and of the
# evaluator g, and back-propagated factors (H,) dh and dh2
Hidden = namedtuple("Hidden", "Wa1 Wa2 Wv1 wv2 Ea1 Ea2 Ev1 ev2 h g dh dh2")


def hidden_selector(n_experts, n_weights, hidden):
    """An all-zero :class:`Hidden` for N experts, D weights per unit and H hidden units."""
    d, h, n = n_weights, hidden, n_experts
    return Hidden(*(np.zeros(shape) for shape in ((d, h), (h + 1, n), (d, h), (h + 1, 1)) * 2),
                  h=np.zeros(h + 1), g=np.zeros(h + 1), dh=np.zeros(h), dh2=np.zeros(h))
# the experts with one hidden layer of H tanh units each (experts.hidden = H > 0; H = 0:
# arrays with no hidden column, unused): the actors' first layers Wa1 (D, N H), input-major,
# expert k's units in columns k H .. k H + H - 1, and their output layers Wa2 (H + 1, 2 N),
# column 2 k + o, the bias' input last; the evaluators' Wv1 (D, N H) and wv2 (H + 1, N);
# scratch: the hidden activations h (H + 1: the last is the bias' 1), the output factors f
# (2,) and the back-propagated factors dh (H,)
ExpertLayers = namedtuple("ExpertLayers", "Wa1 Wa2 Wv1 wv2 h f dh")


def expert_layers(n_experts, n_weights, hidden):
    """An all-zero :class:`ExpertLayers` for N experts, D weights per unit and H hidden units
    per expert."""
    d, h, n = n_weights, hidden, n_experts
    return ExpertLayers(Wa1=np.zeros((d, n * h)), Wa2=np.zeros((h + 1, 2 * n)),
                        Wv1=np.zeros((d, n * h)), wv2=np.zeros((h + 1, n)),
                        h=np.zeros(h + 1), f=np.zeros(2), dh=np.zeros(h))


# the sub-selectors of a two-level hierarchy (selector.sub_selectors = G > 0,
# docs/model.md#recursive-hierarchy; G = 0: arrays with no column, unused): the selector's
# children are the N experts, then the G sub-selectors (child N + g), so with G > 0 the arrays
# per child (R, V, SU, B, stats, ...) have N + G columns and A has 2 (N + G) (the last 2 G
# zero, unused). Sub-selector g is a softmax actor over the N experts, W (D, G N) with its
# expert j in column g N + j, and an evaluator v (D, G); scratch: the probabilities of the
# sub-selector in control now, then its logits, p (2 N,: :func:`choose`'s layout), and its
# probabilities at the previous step p_prev (N,, whose length is the kernel's N)
SubSelectors = namedtuple("SubSelectors", "W v p p_prev")


def sub_selectors(n_experts, n_weights, g):
    """An all-zero :class:`SubSelectors` for N experts, D weights per unit and G
    sub-selectors."""
    return SubSelectors(W=np.zeros((n_weights, g * n_experts)), v=np.zeros((n_weights, g)),
                        p=np.zeros(2 * n_experts), p_prev=np.zeros(n_experts))


# one lifetime's childhood outputs and childhood-reward state (:func:`childhood_space`):
# counts (N, N_CONTEXTS) of (chosen expert, colour under the retina) in the measures' window,
# choices per curve bin (N, bins), the actors every I_SNAP_EVERY steps (S, D, 2 N), steps
# with the retina's centre in the noise region (1,), the reinforcer predictors Wp (D, N), the
# fast and slow competence and the surprise baselines C (3, N, N_CONTEXTS), and the first
# divergence (phase: -2 none, -1 childhood, else the task; step; network: expert k, or -1
# the selector)
Child = namedtuple("Child", "counts bins snaps noise Wp C diverged")
# scratch space of one lifetime (:func:`workspace`): the active-input buffers (0, 1: current
# and previous or next, swapped every step; 2: scratch of region_noise; 3: the input at the
# selector's last choice, with I_CONTROL = persist), the choice's (pi, z) now and at the
# previous step, the selector's per-expert factors, the actor outputs y and actions a now and
# at the previous step, the pose (x, y, heading, cos, sin), the lazy-trace scalars (TS_*),
# the selector's traces EU, eu, the packed selector G and the adult pattern cache
# (:func:`actor_cache`)
Work = namedtuple("Work", "bufs probs probs_prev grad y a y_prev a_prev pose ts EU eu G "
                          "ckeys cvals")


def childhood_space(n_experts, n_weights, child_steps, curve_bin, snap_every):
    """Outputs and state of one lifetime's childhood (:class:`Child`)."""
    bins = max(1, -(-child_steps // curve_bin))
    snaps = -(-child_steps // snap_every) if snap_every > 0 else 0
    return Child(counts=np.zeros((n_experts, N_CONTEXTS)), bins=np.zeros((n_experts, bins)),
                 snaps=np.zeros((snaps, n_weights, 2 * n_experts)), noise=np.zeros(1),
                 Wp=np.zeros((n_weights, n_experts)), C=np.zeros((3, n_experts, N_CONTEXTS)),
                 diverged=np.array([-2.0, 0.0, 0.0]))


def workspace(n_experts, n_weights):
    """Scratch space of one lifetime (:class:`Work`); the kernel allocates nothing."""
    m = 2 * n_experts + 5  # (pi, z) and 2 N + 2 packed columns, with room to spare
    ckeys, cvals = actor_cache(n_experts)
    # active-index buffers get 3 spare slots for the branch-free writes of sense() (more than
    # 63 inputs)
    # (unsigned: input indices; numba indexes with them without a negative-index wraparound)
    return Work(bufs=np.zeros((4, n_weights + 3), dtype=np.uint64), probs=np.zeros(m),
                probs_prev=np.zeros(m), grad=np.zeros(m), y=np.zeros(2),
                a=np.zeros(2), y_prev=np.zeros(2), a_prev=np.zeros(2), pose=np.zeros(5),
                ts=np.zeros(N_TS), EU=np.zeros((n_weights, n_experts)),
                eu=np.zeros((n_weights, 1)), G=packed_selector(n_experts, n_weights),
                ckeys=ckeys, cvals=cvals)


STACK_SCRATCH = 96  # doubles in a stack scratch array: 2 N + 5 for up to 45 children
_SCRATCH_TYPE = types.Array(types.float64, 1, "C")


@intrinsic
def stack_scratch(typingctx):
    """A scratch array of STACK_SCRATCH doubles in the stack frame of the compiled function
    it ends up in (allocated once, at the function's entry; contents undefined).

    Scratch there, not in an array passed in, is known to the compiler not to overlap any
    weight array, so a loop that reads weights and writes the scratch keeps its values in
    registers: with scratch passed in, every store to a weight row could have changed the
    scratch, and ``G[r, j] += U[j]`` reloaded all of U at every row, and a sum over the
    rows stored all its partial sums at every row (docs/performance.md)."""
    def impl(context, builder, signature, args):
        ptr = cgutils.alloca_once(builder, context.get_value_type(types.float64),
                                  size=STACK_SCRATCH)
        ary = make_array(_SCRATCH_TYPE)(context, builder)
        intp = context.get_value_type(types.intp)
        populate_array(ary, data=ptr, shape=[intp(STACK_SCRATCH)], strides=[intp(8)],
                       itemsize=intp(8), meminfo=None)
        return ary._getvalue()
    return _SCRATCH_TYPE(), impl


LANES = 4  # doubles per vector operation of row_add and row_sum (256 bits)


def _vector_add(builder, dst, src, m):
    """LLVM IR: dst[:m] += src[:m] (double pointers), LANES doubles per operation, then the
    rest one by one. Each element gets the same IEEE addition as a scalar loop's."""
    vec = ir.VectorType(ir.DoubleType(), LANES)
    lanes = ir.Constant(m.type, LANES)
    whole = builder.udiv(m, lanes)
    with cgutils.for_range(builder, whole) as loop:
        off = builder.mul(loop.index, lanes)
        d = builder.bitcast(builder.gep(dst, [off]), vec.as_pointer())
        v = builder.fadd(builder.load(d, align=8),
                         builder.load(builder.bitcast(builder.gep(src, [off]),
                                                      vec.as_pointer()), align=8))
        builder.store(v, d, align=8)
    with cgutils.for_range_slice(builder, builder.mul(whole, lanes), m,
                                 ir.Constant(m.type, 1)) as (j, _):
        d = builder.gep(dst, [j])
        builder.store(builder.fadd(builder.load(d), builder.load(builder.gep(src, [j]))), d)


def _row_pointer(context, builder, aty, a, r):
    """LLVM IR: the address of a[r, 0] of the C-contiguous 2-d array a."""
    ary = context.make_array(aty)(context, builder, a)
    return cgutils.get_item_pointer(context, builder, aty, ary,
                                    [r, context.get_constant(types.intp, 0)])


def _contiguous(*arrays, ndims, dtype=types.float64):
    """Typing guard of the vector intrinsics, which read memory by plain offsets: every array
    C-contiguous with the given dimensions and element type (else numba's typing fails, not
    the arithmetic)."""
    return all(isinstance(a, types.Array) and a.layout == "C" and a.ndim == d and a.dtype == dtype
               for a, d in zip(arrays, ndims, strict=True))


def _integers(*values):
    return all(isinstance(v, types.Integer) for v in values)


def _number_pairs(*values):
    return all(isinstance(v, types.BaseTuple) and len(v) == 2
               and all(isinstance(t, (types.Integer, types.Float)) for t in v) for v in values)


@intrinsic
def row_add(typingctx, G, r, U, m):
    """G[r, :m] += U[:m] in vector operations (the compiler's own vectoriser leaves this
    loop scalar: U lives in scalar registers). Lives are the same bit for bit."""
    if not (_contiguous(G, U, ndims=(2, 1)) and _integers(r, m)):
        return None
    def impl(context, builder, signature, args):
        u = context.make_array(signature.args[2])(context, builder, args[2])
        _vector_add(builder, _row_pointer(context, builder, signature.args[0], args[0],
                                          args[1]), u.data, args[3])
        return context.get_dummy_value()
    return types.none(G, r, U, m), impl


@intrinsic
def row_sum(typingctx, S, G, r, m):
    """S[:m] += G[r, :m] in vector operations (a sum over rows into stack scratch S keeps
    its partial sums in vector registers)."""
    if not (_contiguous(S, G, ndims=(1, 2)) and _integers(r, m)):
        return None
    def impl(context, builder, signature, args):
        acc = context.make_array(signature.args[0])(context, builder, args[0])
        _vector_add(builder, acc.data, _row_pointer(context, builder, signature.args[1],
                                                    args[1], args[2]), args[3])
        return context.get_dummy_value()
    return types.none(S, G, r, m), impl


@intrinsic
def prefetch_row(typingctx, a, r):
    """A hint to the processor to bring row r of the C-contiguous 2-d array a into its
    cache (``llvm.prefetch`` of the row's first and last byte: every line of a row that spans
    at most two, as a row of the pattern cache with 3 experts' commands does, 96 bytes at a
    multiple of 32 from a 64-byte boundary: :func:`actor_cache`). Reads nothing and changes
    no value. The commands are prefetched when their slot is found, so that their load after
    the choice of the expert, on the step's chain of dependent work, finds them in L1
    (docs/performance.md, "The commands prefetched")."""
    if not (isinstance(a, types.Array) and a.layout == "C" and a.ndim == 2 and _integers(r)):
        return None

    def impl(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        start = builder.bitcast(_row_pointer(context, builder, signature.args[0], args[0],
                                             args[1]), i8p)
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        last = builder.sub(cgutils.unpack_tuple(builder, ary.strides, 2)[0],
                           ir.Constant(ir.IntType(64), 1))
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
            "llvm.prefetch.p0")
        for p in (start, builder.gep(start, [last])):  # read, keep in all levels, data
            builder.call(fn, [p, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()
    return types.none(a, r), impl


def _double_bits(x):
    return int.from_bytes(struct.pack("<d", x), "little")


def _exp_table(n=128):
    """glibc's table for exp (sysdeps/ieee754/dbl-64/e_exp_data.c), computed: for k < n,
    2^(k/n) = H (1 + T) with H the double nearest 2^(k/n) and T the double nearest the rest;
    entry 2 k holds the bits of T, entry 2 k + 1 those of H less k << 45, which
    :func:`_exp_vector` adds back with the exponent (the rounded x N / ln 2 shifted by 45)."""
    table = []
    with localcontext() as ctx:
        ctx.prec = 60
        ln2 = Decimal(2).ln()
        for k in range(n):
            e = Fraction((ln2 * k / n).exp())
            h = float(e)
            table += [_double_bits(float(e / Fraction(h) - 1)),
                      (_double_bits(h) - (k << 45)) % 2**64]
    return table


EXP_TABLE = _exp_table()
# glibc's constants for exp: N / ln 2, the rounding shift 1.5 2^52, -ln 2 / N in two parts,
# the polynomial's coefficients of r^2 .. r^5
EXP_INV_LN2_N, EXP_SHIFT, EXP_NEG_LN2_HI_N, EXP_NEG_LN2_LO_N = (float.fromhex(h) for h in (
    "0x1.71547652b82fep7", "0x1.8p52", "-0x1.62e42fefa0000p-8", "-0x1.cf79abc9e3b3ap-47"))
EXP_POLY = tuple(float.fromhex(h) for h in (
    "0x1.ffffffffffdbdp-2", "0x1.555555555543cp-3", "0x1.55555cf172b91p-5",
    "0x1.1111167a4d017p-7"))


def _exp_vector(builder, x):
    """LLVM IR: exp of each lane of the double vector ``x`` by the algorithm of glibc's exp
    as this machine's libm runs it (the FMA variant: each ``fma`` below is one of its fused
    operations), so each lane is what libm's exp returns, bit for bit. When some lane has
    |x| >= 512 or is not finite (glibc scales those apart), libm is called for the lanes
    instead. Lanes with |x| < 2^-54 get 1 + x, as in glibc."""
    dv = x.type
    n = dv.count
    i64 = ir.IntType(64)
    i32 = ir.IntType(32)
    iv = ir.VectorType(i64, n)
    module = builder.module
    fma = cgutils.get_or_insert_function(module, ir.FunctionType(dv, [dv, dv, dv]),
                                         f"llvm.fma.v{n}f64")
    table = module.globals.get("evoimrl_exp_table")
    if table is None:
        tty = ir.ArrayType(i64, len(EXP_TABLE))
        table = ir.GlobalVariable(module, tty, "evoimrl_exp_table")
        table.initializer = ir.Constant(tty, EXP_TABLE)
        table.global_constant = True
        table.linkage = "internal"

    def splat(t, v):
        return ir.Constant(t, [ir.Constant(t.element, v)] * n)

    abstop = builder.and_(builder.lshr(builder.bitcast(x, iv), splat(iv, 52)), splat(iv, 0x7FF))
    tiny = builder.icmp_unsigned("<", abstop, splat(iv, 0x3C9))  # |x| < 2^-54
    large = builder.icmp_unsigned(">=", abstop, splat(iv, 0x408))  # |x| >= 512, inf, nan
    kd = builder.call(fma, [x, splat(dv, EXP_INV_LN2_N), splat(dv, EXP_SHIFT)])
    ki = builder.bitcast(kd, iv)
    kd = builder.fsub(kd, splat(dv, EXP_SHIFT))
    r = builder.call(fma, [kd, splat(dv, EXP_NEG_LN2_HI_N), x])
    r = builder.call(fma, [kd, splat(dv, EXP_NEG_LN2_LO_N), r])
    idx = builder.shl(builder.and_(ki, splat(iv, 127)), splat(iv, 1))
    tail = hi = ir.Constant(iv, ir.Undefined)
    zero = ir.Constant(i32, 0)
    for k in range(n):
        lane = ir.Constant(i32, k)
        j = builder.extract_element(idx, lane)
        tail = builder.insert_element(tail, builder.load(builder.gep(table, [zero, j])), lane)
        j = builder.add(j, ir.Constant(i64, 1))
        hi = builder.insert_element(hi, builder.load(builder.gep(table, [zero, j])), lane)
    scale = builder.bitcast(builder.add(hi, builder.shl(ki, splat(iv, 45))), dv)
    c2, c3, c4, c5 = (splat(dv, c) for c in EXP_POLY)
    r2 = builder.fmul(r, r)
    p23 = builder.call(fma, [r, c3, c2])
    head = builder.fadd(builder.bitcast(tail, dv), r)
    p45 = builder.call(fma, [r, c5, c4])
    tmp = builder.call(fma, [p23, r2, head])
    tmp = builder.call(fma, [builder.fmul(r2, r2), p45, tmp])
    y = builder.call(fma, [scale, tmp, scale])
    y = builder.select(tiny, builder.fadd(x, splat(dv, 1.0)), y)
    some = builder.icmp_unsigned("!=", builder.bitcast(large, ir.IntType(n)),
                                 ir.Constant(ir.IntType(n), 0))
    out = cgutils.alloca_once_value(builder, y)
    with builder.if_then(some, likely=False):  # libm for every lane
        libm_exp = module.declare_intrinsic("llvm.exp", [ir.DoubleType()])
        z = ir.Constant(dv, ir.Undefined)
        for k in range(n):
            lane = ir.Constant(i32, k)
            z = builder.insert_element(
                z, builder.call(libm_exp, [builder.extract_element(x, lane)]), lane)
        builder.store(z, out)
    return builder.load(out)


@intrinsic
def exp_inplace(typingctx, a, m):
    """a[:m] = exp(a[:m]), LANES at a time in vector instructions (:func:`_exp_vector`),
    each value what libm's exp gives, bit for bit (``tests/test_fast_paths.py``): the
    softmax's N calls of libm's exp were 42 instructions each in libm, plus the call."""
    if not (_contiguous(a, ndims=(1,)) and _integers(m)):
        return None
    def impl(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        m = args[1]
        dv = ir.VectorType(ir.DoubleType(), LANES)
        i32 = ir.IntType(32)
        lanes = ir.Constant(m.type, LANES)
        groups = builder.udiv(builder.add(m, ir.Constant(m.type, LANES - 1)), lanes)
        with cgutils.for_range(builder, groups) as loop:
            j0 = builder.mul(loop.index, lanes)
            slots = []
            for k in range(LANES):
                j = builder.add(j0, ir.Constant(m.type, k))
                slots.append((builder.gep(ary.data, [j]), builder.icmp_signed("<", j, m)))
            xs = cgutils.alloca_once_value(builder, ir.Constant(dv, [ir.Constant(
                ir.DoubleType(), 0.0)] * LANES))
            for k, (ptr, inside) in enumerate(slots):  # the last group: lanes past m are 0
                with builder.if_then(inside, likely=True):
                    builder.store(builder.insert_element(builder.load(xs), builder.load(ptr),
                                                         ir.Constant(i32, k)), xs)
            y = _exp_vector(builder, builder.load(xs))
            for k, (ptr, inside) in enumerate(slots):
                with builder.if_then(inside, likely=True):
                    builder.store(builder.extract_element(y, ir.Constant(i32, k)), ptr)
        return context.get_dummy_value()
    return types.none(a, m), impl


@intrinsic
def exp_inline(typingctx, x):
    """exp(x) of a double in line (:func:`_exp_vector` on one lane), libm's value bit for bit
    without the call."""
    if x != types.float64:
        return None
    def impl(context, builder, signature, args):
        v1 = ir.VectorType(ir.DoubleType(), 1)
        lane = ir.Constant(ir.IntType(32), 0)
        y = _exp_vector(builder, builder.insert_element(ir.Constant(v1, ir.Undefined), args[0],
                                                        lane))
        return builder.extract_element(y, lane)
    return types.float64(x), impl


# numpy's PCG64 (numpy/random/src/pcg64/pcg64.h): the 128-bit multiplier of its step
PCG64_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341


def pcg64_address() -> int:
    """The address of numpy's PCG64 ``next_double`` in this process: the kernel's settings
    carry it (``I[I_PCG64]``), so that a generator whose bit generator draws with it
    (:func:`is_pcg64`) has its draws made in line (:func:`pcg64_random`,
    :func:`pcg64_next64`). An address is meant for the process that read it (the settings
    are made in the process that lives the lives); in another, a generator's pointer would
    match it only by a coincidence of the two processes' layouts. 0 (never in line) unless
    this numpy keeps a PCG64's state as the intrinsics read it (two native little-endian
    128-bit integers, the state then the increment, behind the bit generator's state
    pointer: numpy built with emulated 128-bit arithmetic, MSVC's, keeps the high half
    first) and steps it as they do, both checked here."""
    bg = np.random.PCG64(20071207)
    held = bg.state["state"]
    pcg = ctypes.cast(bg.ctypes.state, ctypes.POINTER(ctypes.c_void_p)).contents.value
    raw = (ctypes.c_uint64 * 4).from_address(pcg)
    if sys.byteorder != "little" or (raw[0] | raw[1] << 64, raw[2] | raw[3] << 64) != (
            held["state"], held["inc"]):
        return 0
    state = (held["state"] * PCG64_MULTIPLIER + held["inc"]) % (1 << 128)
    hi, lo = state >> 64, state % (1 << 64)
    x, rot = hi ^ lo, hi >> 58
    if (x >> rot | x << (64 - rot)) % (1 << 64) != int(bg.random_raw()):
        return 0
    return ctypes.cast(bg.ctypes.next_double, ctypes.c_void_p).value


@intrinsic
def is_pcg64(typingctx, rng, address):
    """Whether ``rng``'s bit generator draws its doubles with the function at ``address``
    (non-zero): :func:`pcg64_address`'s, numpy's PCG64."""
    if not (isinstance(rng, types.NumPyRandomGeneratorType) and _integers(address)):
        return None

    def impl(context, builder, sig, args):
        gen = cgutils.create_struct_proxy(sig.args[0])(context, builder, value=args[0])
        bitgen = cgutils.create_struct_proxy(types.NumPyRandomBitGeneratorType(
            "bit_generator"))(context, builder, value=gen.bit_generator)
        fn = bitgen.fnptr_next_double
        at = context.cast(builder, args[1], sig.args[1], types.uintp)
        return builder.and_(builder.icmp_unsigned("==", fn, at),
                            builder.icmp_unsigned("!=", at, ir.Constant(at.type, 0)))
    return types.boolean(rng, address), impl


def _pcg64_next(context, builder, sig, args):
    """LLVM IR: numpy's PCG64 step of the generator ``args[0]``'s own state (state x
    multiplier + increment, stored back), then the XSL-RR output of the new state: numpy's
    ``pcg64_next64``, an i64."""
    gen = cgutils.create_struct_proxy(sig.args[0])(context, builder, value=args[0])
    bitgen = cgutils.create_struct_proxy(types.NumPyRandomBitGeneratorType(
        "bit_generator"))(context, builder, value=gen.bit_generator)
    i128 = ir.IntType(128)
    # bitgen_t.state -> pcg64_state {pcg64_random_t *pcg_state; ...};
    # pcg64_random_t {__uint128_t state; __uint128_t inc;} (checked by pcg64_address)
    holder = builder.inttoptr(bitgen.state, _I64.as_pointer().as_pointer())
    pcg = builder.bitcast(builder.load(holder), i128.as_pointer())
    state = builder.load(pcg, align=8)
    inc = builder.load(builder.gep(pcg, [ir.Constant(_I64, 1)]), align=8)
    state = builder.add(builder.mul(state, ir.Constant(i128, PCG64_MULTIPLIER)), inc)
    builder.store(state, pcg, align=8)
    hi = builder.trunc(builder.lshr(state, ir.Constant(i128, 64)), _I64)
    lo = builder.trunc(state, _I64)
    x = builder.xor(hi, lo)
    fshr = builder.module.declare_intrinsic("llvm.fshr", [_I64], ir.FunctionType(
        _I64, [_I64, _I64, _I64]))
    return builder.call(fshr, [x, x, builder.lshr(hi, ir.Constant(_I64, 58))])  # rotate


@intrinsic
def pcg64_next64(typingctx, rng):
    """numpy's ``pcg64_next64`` in line (:func:`pcg64_random`'s step, the 64 bits), for a
    generator whose bit generator is numpy's PCG64 (:func:`is_pcg64`; only then)."""
    if not isinstance(rng, types.NumPyRandomGeneratorType):
        return None
    return types.uint64(rng), _pcg64_next


@intrinsic
def pcg64_random(typingctx, rng):
    """``rng.random()`` in line, for a generator whose bit generator is numpy's PCG64
    (:func:`is_pcg64`; only then): the 128-bit step of its state (state x multiplier +
    increment), the XSL-RR output of the new state, its top 53 bits as a double in [0, 1),
    as numpy's ``pcg64_next_double`` computes them, on the generator's own state, so that
    draws in line and through numpy are one stream. (Through numba, each draw is a call
    through the bit generator's function pointer.)"""
    if not isinstance(rng, types.NumPyRandomGeneratorType):
        return None

    def impl(context, builder, sig, args):
        out = _pcg64_next(context, builder, sig, args)
        top = builder.uitofp(builder.lshr(out, ir.Constant(_I64, 11)), ir.DoubleType())
        return builder.fmul(top, ir.Constant(ir.DoubleType(), 1.0 / 9007199254740992.0))
    return types.float64(rng), impl


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def uniform(rng, fast):
    """``rng.random()``: in line when ``fast`` (:func:`is_pcg64` of ``rng``)."""
    if fast:
        return pcg64_random(rng)
    return rng.random()


try:  # numba's tables of numpy's ziggurat for normal draws (numba's own, internal module)
    from numba.np.random._constants import fi_double as _ZIG_F
    from numba.np.random._constants import ki_double as _ZIG_K
    from numba.np.random._constants import wi_double as _ZIG_W
    from numba.np.random._constants import ziggurat_nor_inv_r as _ZIG_INV_R
    from numba.np.random._constants import ziggurat_nor_r as _ZIG_R
    ZIGGURAT = True
except ImportError:  # (then every normal is drawn through numba's own)
    _ZIG_F = _ZIG_W = np.zeros(256)
    _ZIG_K = np.zeros(256, dtype=np.uint64)
    _ZIG_INV_R = _ZIG_R = 0.0
    ZIGGURAT = False


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _ziggurat_draw(rng):
    """One draw of numba's ``random_standard_normal`` loop, in line: the step's index, the
    52-bit magnitude and the candidate value x (its statements and types)."""
    r = pcg64_next64(rng)
    idx = r & 0xff
    r >>= 8
    sign = r & 0x1
    rabs = (r >> 1) & 0x000fffffffffffff
    x = rabs * _ZIG_W[idx]
    if (sign & 0x1):
        x = -x
    return idx, rabs, x


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: about 1 draw in 100
def _normal_rest(rng, idx, rabs, x):
    """:func:`normal` after a first draw beyond the ziggurat's step: the rest of numba's
    ``random_standard_normal`` loop (the tail, the wedge, the next draws), in line."""
    while 1:
        if idx == 0:
            while 1:
                xx = -_ZIG_INV_R * np.log1p(-pcg64_random(rng))
                yy = -np.log1p(-pcg64_random(rng))
                if (yy + yy > xx * xx):
                    if ((rabs >> 8) & 0x1):
                        return 0.0 + 1.0 * -(_ZIG_R + xx)
                    else:
                        return 0.0 + 1.0 * (_ZIG_R + xx)
        else:
            if (((_ZIG_F[idx - 1] - _ZIG_F[idx]) * pcg64_random(rng) + _ZIG_F[idx])
                    < np.exp(-0.5 * x * x)):
                return 0.0 + 1.0 * x
        idx, rabs, x = _ziggurat_draw(rng)
        if rabs < _ZIG_K[idx]:
            return 0.0 + 1.0 * x


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def normal(rng, fast):
    """``rng.normal()`` (numba's ``random_normal(bitgen, 0.0, 1.0)``: numpy's ziggurat, its
    ``random_standard_normal``), its draws in line when ``fast`` (:func:`is_pcg64` of
    ``rng``) and numba's tables are there (``ZIGGURAT``): the same statements on the same
    types, so the same values. A draw under the ziggurat's step (about 99 in 100) in line,
    the others' rest by a call (:func:`_normal_rest`)."""
    if fast and ZIGGURAT:
        idx, rabs, x = _ziggurat_draw(rng)
        if rabs < _ZIG_K[idx]:
            return 0.0 + 1.0 * x
        return _normal_rest(rng, idx, rabs, x)
    return rng.normal()


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _sigmoid(z):
    return 1.0 / (1.0 + exp_inline(-z))


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nets(W, c0, m, active, n, out):
    """out[j] = output of linear unit c0 + j (j < m) on a sparse binary input: the bias (last
    row) plus the active rows of the input-major weights ``W`` (D, units). One pass over the
    active inputs serves all m units."""
    b = W.shape[0] - 1
    acc = stack_scratch()  # (sums kept in registers: see stack_scratch)
    for j in range(m):
        acc[j] = W[b, c0 + j]
    for i in range(n):
        r = active[i]
        for j in range(m):
            acc[j] += W[r, c0 + j]
    for j in range(m):
        out[j] = acc[j]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _net1(W, col, active, n):
    """Output of unit ``col`` of input-major weights W (D, units) on a sparse binary input."""
    z = W[W.shape[0] - 1, col]
    for i in range(n):
        z += W[active[i], col]
    return z


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _add1(W, col, active, n, step):
    """W[:, col] += step * x~ for the sparse binary input x (bias included)."""
    W[W.shape[0] - 1, col] += step
    for i in range(n):
        W[active[i], col] += step


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _raster_at(raster, x, y, c, s, ahead, lateral, inv_res, pad):
    """The floor's colour bits at the sampling point (ahead, lateral) of a robot at (x, y)
    heading (c, s) = (cos, sin). Unsigned cell indices: the border keeps them non-negative,
    and numba then emits no negative-index wraparound (two instructions and a live array
    size per access)."""
    ix = np.uint64(int((x + ahead * c - lateral * s) * inv_res + pad))
    iy = np.uint64(int((y + ahead * s + lateral * c) * inv_res + pad))
    return raster[iy, ix]


@intrinsic
def retina_pattern(typingctx, raster, ahead, lateral, xy, cs, scale):
    """The input pattern of the noise-free retina (bit 3 j + c: colour c at sampling point
    j): the sum over the points of ``(raster[iy, ix] & 7) << 3 j`` with ix = int((x + ahead
    cos - lateral sin) inv_res + pad) and iy = int((y + ahead sin + lateral cos) inv_res +
    pad), as :func:`_raster_at` computes them. ``xy`` = (x, y), ``cs`` = (cos, sin) of the
    heading, ``scale`` = (inv_res, pad).

    The points' coordinates are computed LANES at a time in vector instructions (the same
    IEEE operations in the same order per point, so the same cells), the cell indices as
    32-bit integers (a raster side is at most 10,000 cells plus its border, by the
    configuration's check: under 2^31 cells), the rest of the points one by one. The
    compiler does not vectorise the plain loop well: the conversion to a 64-bit index has no
    vector instruction on AVX2, and a row of 6 points leaves most of a vector loop to its
    scalar remainder."""
    if not (_contiguous(raster, ndims=(2,), dtype=types.uint8)
            and _contiguous(ahead, lateral, ndims=(1, 1)) and _number_pairs(xy, cs, scale)):
        return None
    def impl(context, builder, signature, args):
        rty, aty, lty = signature.args[:3]
        ras = context.make_array(rty)(context, builder, args[0])
        ahd = context.make_array(aty)(context, builder, args[1])
        lat = context.make_array(lty)(context, builder, args[2])
        def doubles(k):  # the pair as doubles, whatever number types were passed
            pair = cgutils.unpack_tuple(builder, args[k], 2)
            return [context.cast(builder, v, t, types.float64)
                    for v, t in zip(pair, signature.args[k], strict=True)]

        x, y = doubles(3)
        c, s = doubles(4)
        inv, pad = doubles(5)
        i64, i32 = ir.IntType(64), ir.IntType(32)
        dvec, ivec = ir.VectorType(ir.DoubleType(), LANES), ir.VectorType(i32, LANES)

        def splat(v, vt):
            out = ir.Constant(vt, ir.Undefined)
            for k in range(LANES):
                out = builder.insert_element(out, v, ir.Constant(i32, k))
            return out

        def cells(a, lt, xs, ys, cs_, ss, invs, pads, ity):
            px = builder.fsub(builder.fadd(xs, builder.fmul(a, cs_)), builder.fmul(lt, ss))
            py = builder.fadd(builder.fadd(ys, builder.fmul(a, ss)), builder.fmul(lt, cs_))
            ix = builder.fptosi(builder.fadd(builder.fmul(px, invs), pads), ity)
            iy = builder.fptosi(builder.fadd(builder.fmul(py, invs), pads), ity)
            return ix, iy

        def colour(flat, j):
            cell = builder.load(builder.gep(ras.data, [builder.zext(flat, i64)]))
            bits = builder.and_(builder.zext(cell, i64), ir.Constant(i64, 7))
            return builder.shl(bits, builder.mul(j, ir.Constant(i64, 3)))

        points = cgutils.unpack_tuple(builder, ahd.shape, 1)[0]
        row = builder.trunc(cgutils.unpack_tuple(builder, ras.strides, 2)[0], i32)  # bytes
        vx, vy, vc, vs, vinv, vpad = (splat(v, dvec) for v in (x, y, c, s, inv, pad))
        vrow = splat(row, ivec)
        key = cgutils.alloca_once_value(builder, ir.Constant(i64, 0))
        lanes = ir.Constant(i64, LANES)
        groups = builder.udiv(points, lanes)
        with cgutils.for_range(builder, groups) as loop:
            j0 = builder.mul(loop.index, lanes)
            a = builder.load(builder.bitcast(builder.gep(ahd.data, [j0]), dvec.as_pointer()),
                             align=8)
            lt = builder.load(builder.bitcast(builder.gep(lat.data, [j0]), dvec.as_pointer()),
                              align=8)
            ix, iy = cells(a, lt, vx, vy, vc, vs, vinv, vpad, ivec)
            flat = builder.add(builder.mul(iy, vrow), ix)
            acc = builder.load(key)
            for k in range(LANES):
                acc = builder.or_(acc, colour(builder.extract_element(flat, ir.Constant(i32, k)),
                                              builder.add(j0, ir.Constant(i64, k))))
            builder.store(acc, key)
        with cgutils.for_range_slice(builder, builder.mul(groups, lanes), points,
                                     ir.Constant(i64, 1)) as (j, _):
            ix, iy = cells(builder.load(builder.gep(ahd.data, [j])),
                           builder.load(builder.gep(lat.data, [j])), x, y, c, s, inv, pad, i32)
            builder.store(builder.or_(builder.load(key),
                                      colour(builder.add(builder.mul(iy, row), ix), j)), key)
        return builder.load(key)
    return types.int64(raster, ahead, lateral, xy, cs, scale), impl


@intrinsic
def _trailing_zeros(typingctx, m):
    """The index of the lowest set bit of the (non-zero) int64 ``m``: one instruction."""
    def impl(context, builder, signature, args):
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 1))
    return types.int64(types.int64), impl


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def pattern_inputs(key, active):
    """The indices of the set bits of the pattern ``key`` (at most 63 inputs) into
    ``active``, lowest first (a few instructions per active input, about 4 of 36); returns
    their number."""
    n = 0
    m = key
    while m != 0:
        active[np.uint64(n)] = _trailing_zeros(m)
        n += 1
        m &= m - 1
    return n


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def sense_key(pose, raster, inv_res, pad, ahead, lateral, active, sensor_noise, rng):
    """Write the indices of the active receptors into ``active``, in increasing order; return
    (their number, the input pattern as a bit mask: bit i set when input i is active,
    meaningful for up to 63 inputs).

    ``pose`` is (x, y, heading, cos heading, sin heading). Input ``3 * j + c`` is colour c at
    sampling point j (near row first, left to right). ``raster`` is the floor with a border of
    ``pad`` empty cells, wide enough that no sampling point of a robot inside the arena falls
    outside it (checked by :func:`evoimrl.world.world.build_world`): no bounds checks here.
    With sensor noise each input is flipped with that probability, drawing one uniform per
    input in input order."""
    x = pose[0]
    y = pose[1]
    c = pose[3]
    s = pose[4]
    n = 0
    key = 0
    # two loops, not a branch inside one: the noisy loop's calls to the generator would
    # otherwise make every iteration of the noise-free one reload its values from the stack
    if sensor_noise > 0.0:
        for j in range(ahead.shape[0]):
            b = _raster_at(raster, x, y, c, s, ahead[j], lateral[j], inv_res, pad)
            for col in range(3):
                on = (b >> col) & 1
                if rng.random() < sensor_noise:
                    on = 1 - on
                if on:
                    active[np.uint64(n)] = 3 * j + col
                    n += 1
                    key |= 1 << (3 * j + col)
    elif 3 * ahead.shape[0] <= 63:
        # the pattern first (vector arithmetic: retina_pattern), then the active inputs from
        # its set bits
        key = retina_pattern(raster, ahead, lateral, (x, y), (c, s), (inv_res, pad))
        n = pattern_inputs(key, active)
    else:
        for j in range(ahead.shape[0]):
            b = _raster_at(raster, x, y, c, s, ahead[j], lateral[j], inv_res, pad)
            # branch-free: write each candidate, advance only over the lit ones
            active[np.uint64(n)] = 3 * j
            n += b & 1
            active[np.uint64(n)] = 3 * j + 1
            n += (b >> 1) & 1
            active[np.uint64(n)] = 3 * j + 2
            n += (b >> 2) & 1
            key |= (b & 7) << (3 * j)
    return n, key


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: only with a dynamic region
def region_noise(P, pose, ahead, lateral, active, n, scratch, rng):
    """A dynamic noise region (model.md#the-noise-region): after :func:`sense_key`, each
    sampling point inside the region, in point order, reads a fresh draw instead of the floor:
    lit with probability P_REGION_DENSITY (one uniform), in one colour drawn uniformly (a
    second uniform). The points outside keep their inputs. Rewrites ``active`` (``scratch``:
    room for the new list); returns (number of inputs, pattern bit mask)."""
    x = pose[0]
    y = pose[1]
    c = pose[3]
    s = pose[4]
    x0, y0, x1, y1 = P[P_REGION_X0], P[P_REGION_Y0], P[P_REGION_X1], P[P_REGION_Y1]
    density = P[P_REGION_DENSITY]
    m = 0
    i = 0
    key = 0
    for j in range(ahead.shape[0]):
        px = x + ahead[j] * c - lateral[j] * s
        py = y + ahead[j] * s + lateral[j] * c
        inside = x0 <= px < x1 and y0 <= py < y1
        while i < n and np.int64(active[i]) < 3 * j + 3:  # this point's inputs from the floor
            if not inside:
                scratch[m] = active[i]
                key |= 1 << np.int64(active[i])
                m += 1
            i += 1
        if inside and rng.random() < density:
            col = 3 * j + int(3.0 * rng.random())
            scratch[m] = col
            key |= 1 << col
            m += 1
    for q in range(m):
        active[q] = scratch[q]
    return m, key


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def context_at(P, raster, x, y, c, s):
    """The colour under the retina (model.md#childhood-rewards) of a robot at (x, y) heading
    (c, s) = (cos, sin): the floor's colour bits at the centre of the sampling patch, as 0-2
    one colour, 3 bare floor, 4 several (junction)."""
    cx = x + P[P_CENTRE_AHEAD] * c - P[P_CENTRE_LATERAL] * s
    cy = y + P[P_CENTRE_AHEAD] * s + P[P_CENTRE_LATERAL] * c
    b = raster[int(cy * P[P_INV_RES] + P[P_PAD]), int(cx * P[P_INV_RES] + P[P_PAD])] & 7
    if b == 0:
        return 3
    if b & (b - 1):
        return 4
    return 0 if b == 1 else (1 if b == 2 else 2)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def context_of(P, raster, pose):
    """:func:`context_at` of ``pose`` (x, y, heading, cos, sin)."""
    return context_at(P, raster, pose[0], pose[1], pose[3], pose[4])


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def centre_in_region_at(P, x, y, c, s):
    """Is the centre of the retina's sampling patch of a robot at (x, y) heading (c, s)
    inside the noise region?"""
    cx = x + P[P_CENTRE_AHEAD] * c - P[P_CENTRE_LATERAL] * s
    cy = y + P[P_CENTRE_AHEAD] * s + P[P_CENTRE_LATERAL] * c
    return P[P_REGION_X0] <= cx < P[P_REGION_X1] and P[P_REGION_Y0] <= cy < P[P_REGION_Y1]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def centre_in_region(P, pose):
    """:func:`centre_in_region_at` of ``pose``."""
    return centre_in_region_at(P, pose[0], pose[1], pose[3], pose[4])


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def sense(pose, raster, inv_res, pad, ahead, lateral, active, sensor_noise, rng):
    """:func:`sense_key` without the bit mask: the number of active inputs."""
    n, _ = sense_key(pose, raster, inv_res, pad, ahead, lateral, active, sensor_noise, rng)
    return n


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _wrap(h):
    """Heading into [0, 2 pi); exact (Sterbenz) for the small steps taken here."""
    two_pi = 2.0 * math.pi
    while h >= two_pi:
        h -= two_pi
    while h < 0.0:
        h += two_pi
    return h


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def set_heading(pose, h):
    pose[2] = h
    pose[3] = math.cos(h)
    pose[4] = math.sin(h)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def moved(x, y, h, turn, dist, size, margin, rng):
    """The pose (x, y, heading, cos, sin) after rotating by ``turn``, then translating by
    ``dist``, and whether a wall stopped it: at a wall the robot stays and turns randomly
    (one uniform drawn only then)."""
    h = _wrap(h + turn)
    c = math.cos(h)
    s = math.sin(h)
    nx = x + dist * c
    ny = y + dist * s
    if nx < margin or nx > size - margin or ny < margin or ny > size - margin:
        h = _wrap(h + 2.0 * math.pi * rng.random() - math.pi)
        return x, y, h, math.cos(h), math.sin(h), True
    return nx, ny, h, c, s, False


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def move(pose, turn, dist, size, margin, rng):
    """:func:`moved` of ``pose`` (x, y, heading, cos, sin), in place; returns True on a wall
    hit."""
    pose[0], pose[1], pose[2], pose[3], pose[4], hit = moved(pose[0], pose[1], pose[2], turn,
                                                             dist, size, margin, rng)
    return hit


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def move_turned(pose, turn, cos_turn, sin_turn, dist, size, margin, rng):
    """:func:`move` with the cosine and sine of ``turn`` given: the new heading's cosine and
    sine come from rotating the old ones (four products) instead of from ``cos`` and ``sin``.
    Mathematically the same; in floating point they differ from ``cos(heading)`` by rounding
    (about 1e-16 per step); every reset to a start pose and every wall hit recomputes them."""
    h = _wrap(pose[2] + turn)
    c = pose[3] * cos_turn - pose[4] * sin_turn
    s = pose[4] * cos_turn + pose[3] * sin_turn
    nx = pose[0] + dist * c
    ny = pose[1] + dist * s
    if nx < margin or nx > size - margin or ny < margin or ny > size - margin:
        set_heading(pose, _wrap(h + 2.0 * math.pi * rng.random() - math.pi))
        return True
    pose[0] = nx
    pose[1] = ny
    pose[2] = h
    pose[3] = c
    pose[4] = s
    return False


# size of the adult actor cache (a power of 2); 3/4 of it is filled. 8,192 slots: as fast as
# 16,384 in lanes (a full life meets some 6,000 to more than 12,000 patterns, most of its
# steps among its first few thousand) at half the memory per life (docs/performance.md)
CACHE_SLOTS = 1 << 13


# numbers of children (experts plus sub-selectors) with a kernel of their own, N a constant
# in it, by default: the presets' 3 (evoimrl.lifetime.warm.specialised reads the user's
# choice). Any other number runs the one any-N kernel (N read at run time: the same
# arithmetic in the same order, so the same lives bit for bit, but its loops over the
# experts are not unrolled), so that a new number of experts, or the several of an evolved
# number (experts.max_experts), compiles once, not once per number.
SPECIALISED = (3,)


def experts_tag(n_experts, specialised=SPECIALISED):
    """The ``experts`` argument of :func:`lifetime_kernel` for N experts: a tuple of N zeros
    for N in ``specialised`` (N is then part of the type: a kernel of its own with the loops
    over experts unrolled), else an array of N zeros (one kernel for every other N)."""
    if n_experts in specialised:
        return (0,) * n_experts
    return np.zeros(n_experts, dtype=np.int8)


def compiled_for(n_experts, specialised=SPECIALISED):
    """Which compiled kernel serves N experts: N for N in ``specialised``, else 0 (the any-N
    kernel)."""
    return n_experts if n_experts in specialised else 0


def kernel_name(n_experts, specialised=SPECIALISED):
    """How the compiled kernel serving N experts is named to a user."""
    if n_experts in specialised:
        return f"{n_experts} experts"
    others = " or ".join(str(n) for n in specialised)
    return f"any number of experts but {others}"


def actor_cache(n_experts):
    """Scratch arrays of the adult actor cache: keys (slots,) and commands (slots, 4 N), the
    commands from a 64-byte boundary (numpy aligns to 16 bytes only), so that a row of 3
    experts' commands, 96 bytes at a multiple of 32, spans two cache lines, the two that
    :func:`prefetch_row` asks for."""
    n = CACHE_SLOTS * 4 * n_experts
    buf = np.zeros(n + 8)
    off = (-buf.ctypes.data % 64) // 8
    return np.full(CACHE_SLOTS, -1, dtype=np.int64), buf[off:off + n].reshape(CACHE_SLOTS,
                                                                             4 * n_experts)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def adult_commands(P, A, EH, ckeys, cvals, fill, key, active, n, y, a, rng, ne):
    """The slot of ``cvals`` holding every expert's motor command for input pattern ``key``:
    (turn, distance, cos turn, sin turn) of expert k in columns 4 k .. 4 k + 3.

    In adulthood the experts are frozen and act without noise, so without motor noise a
    command depends only on the (sensed) input pattern, and a lifetime meets a few thousand
    distinct patterns (8,377 in the 3 x 10^6 adult steps of a ``paper`` lifetime with
    hand-coded reinforcers, 96 % of the steps among the 1,000 most frequent): the commands of
    a pattern are computed once, with the same arithmetic as :func:`expert_act` and
    :func:`motor`, and looked up afterwards (open addressing, linear probing). Returns
    (slot, patterns stored); slot -1 when the table is full and the pattern is not in it
    (the caller then computes the command itself). Draws no random numbers."""
    mask = np.uint64(ckeys.shape[0] - 1)
    # multiplicative (Fibonacci) hashing; unsigned slots (no negative-index wraparound)
    i = np.uint64((key * -7046029254386353131) >> 48) & mask
    while ckeys[i] != key:
        if ckeys[i] == -1:  # a new pattern
            if 4 * fill >= 3 * ckeys.shape[0]:
                return -1, fill
            ckeys[i] = key
            for k in range(ne):
                expert_act(A, EH, k, active, n, 0.0, y, a, rng)
                turn, dist = motor(P, a, rng)
                cvals[i, 4 * k] = turn
                cvals[i, 4 * k + 1] = dist
                cvals[i, 4 * k + 2] = math.cos(turn)
                cvals[i, 4 * k + 3] = math.sin(turn)
            return np.int64(i), fill + 1
        i = (i + np.uint64(1)) & mask
    prefetch_row(cvals, i)  # (the commands are read after the choice)
    return np.int64(i), fill


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def choose_with(policy, ne, probs, rng, fast):
    """Choose an expert from the selector's outputs ``probs[:ne]`` (one uniform, drawn in
    line when ``fast``: :func:`uniform`).

    policy 0 (literal): p_k = sigmoid(U_k x~), chosen with probability p_k / sum p; ``probs``
    receives p (the sigmoid outputs). policy 1: softmax over U x~; ``probs`` receives pi, then
    the logits z (``probs[N:2N]``) for the entropy bonus."""
    total = 0.0
    if policy == 0:  # sigmoid(z) = 1 / (1 + exp(-z)), the exps in vector instructions
        for k in range(ne):
            probs[k] = -probs[k]
        exp_inplace(probs, ne)
        for k in range(ne):
            probs[k] = 1.0 / (1.0 + probs[k])
            total += probs[k]
    else:
        zmax = probs[0]
        for k in range(1, ne):
            zmax = max(zmax, probs[k])
        for k in range(ne):
            probs[ne + k] = probs[k]
            probs[k] = probs[k] - zmax
        exp_inplace(probs, ne)
        for k in range(ne):
            total += probs[k]
        for k in range(ne):
            probs[k] /= total
        total = 1.0
    u = uniform(rng, fast) * total
    acc = 0.0
    for k in range(ne):
        acc += probs[k]
        if u < acc:
            return k
    return ne - 1


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def choose(policy, ne, probs, rng):
    """:func:`choose_with`, its uniform drawn through the bit generator."""
    return choose_with(policy, ne, probs, rng, False)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_logits(SU, EU, ts, active, n, probs, ne):
    """probs[:ne] = the selector's logits U x~ on the current input. The weights are U = SU +
    beta EU while an eligibility trace is active (see :func:`selector_learn`; beta =
    ``ts[TS_BETA_A]``). ``ne`` = N, the number of experts, as a compile-time constant where
    the caller has one (see :func:`lifetime_kernel`)."""
    beta = ts[TS_BETA_A]
    if beta == 0.0:
        _nets(SU, 0, ne, active, n, probs)
    else:  # one pass over the active inputs for both parts of the lazy weights
        b = SU.shape[0] - 1
        acc = stack_scratch()  # (sums kept in registers: see stack_scratch)
        for j in range(ne):
            acc[j] = SU[b, j] + beta * EU[b, j]
        for i in range(n):
            r = active[i]
            for j in range(ne):
                acc[j] += SU[r, j] + beta * EU[r, j]
        for j in range(ne):
            probs[j] = acc[j]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def select(SU, EU, ts, active, n, policy, probs, rng, ne):
    """Choose an expert from the selector's outputs on the current input
    (:func:`selector_logits`, then :func:`choose`: one uniform)."""
    selector_logits(SU, EU, ts, active, n, probs, ne)
    return choose(policy, ne, probs, rng)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_actor_grad(probs, k, ne, policy, grad):
    """Per-expert factor g_j of the selector actor's update U_j += lr * delta * g_j * x~.

    policy 0 (literal, Sec. III-C): only the chosen unit, delta rule toward 1 through the
    sigmoid: g_k = (1 - p_k) * p_k * (1 - p_k). policy 1: softmax log-likelihood gradient
    g_j = [j == k] - pi_j."""
    if policy == 0:
        for j in range(ne):
            grad[j] = 0.0
        pk = probs[k]
        grad[k] = (1.0 - pk) * pk * (1.0 - pk)
    else:
        for j in range(ne):
            grad[j] = -probs[j]
        grad[k] += 1.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _fold(W, w0, E, e0, m, ts, ic, ib, clear):
    """Make lazily traced weights explicit: columns w0 .. w0 + m - 1 of W (their traces in
    columns e0 .. of E; W and E may be one packed array) get W <- W + beta E, then
    E <- c E (the true trace) or 0 (``clear``), c <- 1, beta <- 0 (``ts[ic]`` = c,
    ``ts[ib]`` = beta)."""
    beta, c = ts[ib], ts[ic]
    for i in range(W.shape[0]):
        for j in range(m):
            W[i, w0 + j] += beta * E[i, e0 + j]
            E[i, e0 + j] = 0.0 if clear else c * E[i, e0 + j]
    ts[ic] = 1.0
    ts[ib] = 0.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def trace_fold(W, E, ts, ic, ib, clear):
    """:func:`_fold` of every column of W with its trace E (same shape)."""
    _fold(W, 0, E, 0, W.shape[1], ts, ic, ib, clear)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _decayed_scale(W, w0, E, e0, m, ts, ic, ib, decay):
    """The lazy trace's next scale c decay (``ts[ic]`` = c). Below 1e-3 the trace is folded
    into the weights (:func:`_fold`, keeping E within range) and the scale restarts at 1.
    Returns the new scale; the caller stores it in ``ts[ic]``."""
    c = ts[ic] * decay
    if c < 1e-3:
        ts[ic] = c
        _fold(W, w0, E, e0, m, ts, ic, ib, False)
        c = 1.0
    return c


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def trace_step(W, E, ts, ic, ib, prev, n_prev, grad, col0, m, decay, step):
    """Accumulating eligibility trace, O(active inputs) per step.

    The plain rule (``learners.selector.selector_update``) is e <- decay e + g x~, then
    W <- W + step e, for every weight. Here the true trace is c E and the true weights are
    W + beta E: decaying is c <- c decay; adding g x~ to the true trace adds g x~ / c to E and
    subtracts beta g x~ / c from W (so that W + beta E does not move); the update is
    beta <- beta + step c. Columns col0 .. col0 + m - 1 get factors grad[0 .. m - 1]."""
    c = _decayed_scale(W, 0, E, 0, W.shape[1], ts, ic, ib, decay)
    ts[ic] = c
    beta = ts[ib]
    inv = 1.0 / c
    b = W.shape[0] - 1
    for j in range(m):
        g = grad[j] * inv
        E[b, col0 + j] += g
        W[b, col0 + j] -= beta * g
    for i in range(n_prev):
        r = prev[i]
        for j in range(m):
            g = grad[j] * inv
            E[r, col0 + j] += g
            W[r, col0 + j] -= beta * g
    ts[ib] = beta + step * c


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_entropy_step(SU, prev, n_prev, probs, ne, step, grad):
    """Assumption (exploration): U_j += step * dH/dz_j * x~ with H = -sum pi log pi the
    entropy of the softmax choice, dH/dz_j = -pi_j (log pi_j + H). Keeps the choice from
    collapsing onto one expert before any extrinsic reward has been found. ``probs`` as left
    by :func:`select` (see :func:`_entropy_factors`)."""
    _entropy_factors(probs, ne, step, grad)
    b = SU.shape[0] - 1
    for j in range(ne):
        SU[b, j] += grad[j]
    for i in range(n_prev):
        r = prev[i]
        for j in range(ne):
            SU[r, j] += grad[j]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _value(su, eu, ts, active, n):
    """The selector's evaluation V(x) with the lazy weights su + beta eu (one pass)."""
    beta = ts[TS_BETA_V]
    if beta == 0.0:
        return _net1(su, 0, active, n)
    b = su.shape[0] - 1
    v = su[b, 0] + beta * eu[b, 0]
    for i in range(n):
        r = active[i]
        v += su[r, 0] + beta * eu[r, 0]
    return v


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _entropy_factors(probs, ne, step, out):
    """out[j] = step * dH/dz_j for the softmax choice, H = -sum pi log pi.

    With log pi_j = z_j - logsumexp(z), H = logsumexp(z) - zbar where zbar = sum pi_k z_k, so
    dH/dz_j = -pi_j (log pi_j + H) = -pi_j (z_j - zbar): no logarithm needed. ``probs`` as
    left by :func:`select` (pi, then the logits z)."""
    zbar = 0.0
    for j in range(ne):
        zbar += probs[j] * probs[ne + j]
    for j in range(ne):
        out[j] = -step * probs[j] * (probs[ne + j] - zbar)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _learn_both_traced(SU, su, EU, eu, ts, prev, n_prev, probs, grad, ne, decay_a, decay_v,
                       step_a, step_v, entropy_step):
    """:func:`trace_step` for the actor and the evaluator, and the entropy bonus, fused into
    one pass over the active inputs (the same arithmetic, in one loop)."""
    ca = _decayed_scale(SU, 0, EU, 0, ne, ts, TS_C_A, TS_BETA_A, decay_a)
    cv = _decayed_scale(su, 0, eu, 0, 1, ts, TS_C_V, TS_BETA_V, decay_v)
    ba = ts[TS_BETA_A]
    bv = ts[TS_BETA_V]
    ent = grad[ne:2 * ne]  # scratch
    if entropy_step > 0.0:
        _entropy_factors(probs, ne, entropy_step, ent)
    else:
        for j in range(ne):
            ent[j] = 0.0
    ia = 1.0 / ca
    for j in range(ne):
        grad[j] *= ia  # added to E
        ent[j] -= ba * grad[j]  # added to SU: compensation plus the entropy step
    gv = 1.0 / cv
    wv = -bv * gv
    b = SU.shape[0] - 1
    eu[b, 0] += gv
    su[b, 0] += wv
    for j in range(ne):
        EU[b, j] += grad[j]
        SU[b, j] += ent[j]
    for i in range(n_prev):
        r = prev[i]
        eu[r, 0] += gv
        su[r, 0] += wv
        for j in range(ne):
            EU[r, j] += grad[j]
            SU[r, j] += ent[j]
    ts[TS_C_A] = ca
    ts[TS_C_V] = cv
    ts[TS_BETA_A] = ba + step_a * ca
    ts[TS_BETA_V] = bv + step_v * cv


def packed_selector(n_experts, n_weights):
    """The adult selector's weights packed one input per row, (D, 2 N + 2): columns 0 .. N-1
    the actor SU, N .. 2N-1 its lazy trace EU, 2 N the evaluator su, 2 N + 1 its trace eu
    (see :func:`pack_selector`)."""
    return np.zeros((n_weights, 2 * n_experts + 2))


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def pack_selector(SU, su, G, ne):
    """G <- (SU, 0, su, 0): explicit weights, empty traces. In the packed form everything the
    selector does with one input (its N + 1 outputs, their traces, their updates) reads or
    writes one row of 2 N + 2 numbers (64 bytes, one cache line, for N = 3) instead of a row
    of each of four arrays."""
    for i in range(G.shape[0]):
        for j in range(ne):
            G[i, j] = SU[i, j]
            G[i, ne + j] = 0.0
        G[i, 2 * ne] = su[i, 0]
        G[i, 2 * ne + 1] = 0.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def unpack_selector(G, SU, su, ne):
    """SU, su <- the weight columns of G (fold its traces first: :func:`traces_end_packed`)."""
    for i in range(G.shape[0]):
        for j in range(ne):
            SU[i, j] = G[i, j]
        su[i, 0] = G[i, 2 * ne]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def traces_end_packed(G, ts, ne):
    """:func:`traces_end` on the packed selector."""
    if ts[TS_BETA_A] != 0.0 or ts[TS_C_A] != 1.0:
        _fold(G, 0, G, ne, ne, ts, TS_C_A, TS_BETA_A, True)
    if ts[TS_BETA_V] != 0.0 or ts[TS_C_V] != 1.0:
        _fold(G, 2 * ne, G, 2 * ne + 1, 1, ts, TS_C_V, TS_BETA_V, True)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _sums(G, active, n, S, ne):
    """S[c] = G_c x~ for every column c of the packed selector: one pass over the active
    inputs (and the bias), one row each."""
    b = G.shape[0] - 1
    for j in range(2 * ne + 2):
        S[j] = G[b, j]
    for i in range(n):
        row_sum(S, G, active[i], 2 * ne + 2)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def scores(G, ts, active, n, probs, ne):
    """The selector's logits (into ``probs[:N]``, for :func:`choose`) and its evaluation
    V(x) (returned) on the input, with the lazy weights of the packed selector ``G``
    (:func:`pack_selector`), in one pass."""
    S = stack_scratch()
    _sums(G, active, n, S, ne)
    ba = ts[TS_BETA_A]
    for j in range(ne):
        probs[j] = S[j] + ba * S[ne + j]
    return S[2 * ne] + ts[TS_BETA_V] * S[2 * ne + 1]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def learn_and_score(G, ts, cur, n_cur, nxt, n_nxt, probs, k, reward, terminal, v_cur, gamma,
                    lr_critic, lr_actor, lam_actor, lam_critic, policy, entropy, ne):
    """:func:`selector_learn` for cur -> nxt when both traces are on (lambda > 0), on the
    packed selector ``G`` (:func:`pack_selector`), fused with :func:`scores` on nxt: the
    logits for the next choice go to ``probs[:N]`` and the evaluation V(nxt) after the update
    is returned; ``v_cur`` is V(cur) before it. Its scratch (the update vector U, the
    sums) is on the stack (:func:`stack_scratch`).

    In the lazy form the per-input changes do not depend on the TD error delta (adding the
    trace increment to E is compensated in W; delta only moves the scalars beta), so the
    inputs of cur are updated first, all columns of a row by one vector ``U``, and one pass
    over nxt then gives both V(nxt) before the update (for delta, with the old beta) and every
    output after it (with the new beta). The same arithmetic as :func:`selector_learn`, in
    another order: results agree to rounding. ``probs`` holds the choice's (pi, z) on cur,
    as :func:`choose` left them."""
    grad = stack_scratch()
    U = stack_scratch()
    decay_a = gamma * lam_actor
    decay_v = gamma * lam_critic
    ca = _decayed_scale(G, 0, G, ne, ne, ts, TS_C_A, TS_BETA_A, decay_a)
    cv = _decayed_scale(G, 2 * ne, G, 2 * ne + 1, 1, ts, TS_C_V, TS_BETA_V, decay_v)
    ba = ts[TS_BETA_A]
    bv = ts[TS_BETA_V]
    selector_actor_grad(probs, k, ne, policy, grad)
    ent = grad[ne:2 * ne]  # scratch
    if policy == 1 and entropy > 0.0:
        _entropy_factors(probs, ne, lr_actor * entropy, ent)
    else:
        for j in range(ne):
            ent[j] = 0.0
    ia = 1.0 / ca
    for j in range(ne):
        g = grad[j] * ia
        U[ne + j] = g  # added to E
        U[j] = ent[j] - ba * g  # added to SU: compensation plus the entropy step
    gv = 1.0 / cv
    U[2 * ne] = -bv * gv
    U[2 * ne + 1] = gv
    row_add(G, G.shape[0] - 1, U, 2 * ne + 2)
    for i in range(n_cur):
        row_add(G, cur[i], U, 2 * ne + 2)
    S = grad
    _sums(G, nxt, n_nxt, S, ne)
    sw = S[2 * ne]
    se = S[2 * ne + 1]
    v_next = 0.0 if terminal else sw + bv * se
    delta = reward + gamma * v_next - v_cur
    ba += lr_actor * delta * ca
    bv += lr_critic * delta * cv
    ts[TS_C_A] = ca
    ts[TS_C_V] = cv
    ts[TS_BETA_A] = ba
    ts[TS_BETA_V] = bv
    for j in range(ne):
        probs[j] = S[j] + ba * S[ne + j]
    return sw + bv * se


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_learn(SU, su, EU, eu, ts, prev, n_prev, cur, n_cur, probs_prev, k, reward,
                   terminal, gamma, lr_critic, lr_actor, lam_actor, lam_critic, policy, entropy,
                   grad, ne):
    """One actor-critic update of the selector for the transition prev -> cur after choosing k
    with probabilities ``probs_prev``. ``SU``, ``EU`` (D, N) and ``su``, ``eu`` (D, 1) are
    input-major. With eligibility traces (lambda > 0) the weights are kept lazily as
    SU + beta EU (see :func:`trace_step`; fold them with :func:`trace_fold`). With the softmax
    policy and ``entropy`` > 0, an entropy-bonus step follows the actor update. ``ne`` = N.
    Returns the TD error delta."""
    v_next = 0.0 if terminal else _value(su, eu, ts, cur, n_cur)
    delta = reward + gamma * v_next - _value(su, eu, ts, prev, n_prev)
    selector_actor_grad(probs_prev, k, ne, policy, grad)
    if lam_actor > 0.0 and lam_critic > 0.0:  # the paper preset's case, in one pass
        _learn_both_traced(SU, su, EU, eu, ts, prev, n_prev, probs_prev, grad, ne,
                           gamma * lam_actor, gamma * lam_critic, lr_actor * delta,
                           lr_critic * delta, lr_actor * entropy if policy == 1 else 0.0)
        return delta
    one = grad[ne:ne + 1]  # scratch slot for the evaluator's factor
    one[0] = 1.0
    if lam_critic > 0.0:  # evaluator
        trace_step(su, eu, ts, TS_C_V, TS_BETA_V, prev, n_prev, one, 0, 1, gamma * lam_critic,
                   lr_critic * delta)
    elif not (lam_actor == 0.0 and policy == 0):  # (else fused with the actor below)
        _add1(su, 0, prev, n_prev, lr_critic * delta)
    if lam_actor > 0.0:  # actor
        trace_step(SU, EU, ts, TS_C_A, TS_BETA_A, prev, n_prev, grad, 0, ne, gamma * lam_actor,
                   lr_actor * delta)
    elif policy == 0 and lam_critic == 0.0:  # one pass updates evaluator and chosen unit
        step_v = lr_critic * delta
        step_u = lr_actor * delta * grad[k]
        d = SU.shape[0]
        su[d - 1, 0] += step_v
        SU[d - 1, k] += step_u
        for i in range(n_prev):
            r = prev[i]
            su[r, 0] += step_v
            SU[r, k] += step_u
    elif policy == 0:
        _add1(SU, k, prev, n_prev, lr_actor * delta * grad[k])
    else:
        b = SU.shape[0] - 1
        for j in range(ne):
            grad[j] *= lr_actor * delta
            SU[b, j] += grad[j]
        for i in range(n_prev):
            r = prev[i]
            for j in range(ne):
                SU[r, j] += grad[j]
    if policy == 1 and entropy > 0.0:
        selector_entropy_step(SU, prev, n_prev, probs_prev, ne, lr_actor * entropy, grad)
    return delta


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _hidden_layer(W1, c0, active, n, out):
    """out[:H] = tanh of the H units of W1 in columns c0 .. c0 + H - 1 (H = len(out) - 1)
    over the active inputs and the bias, out[H] = 1."""
    H = out.shape[0] - 1
    b = W1.shape[0] - 1
    for i in range(H):
        out[i] = W1[b, c0 + i]
    for a in range(n):
        r = active[a]
        for i in range(H):
            out[i] += W1[r, c0 + i]
    for i in range(H):
        out[i] = math.tanh(out[i])
    out[H] = 1.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _add_rows(W1, c0, active, n, f, step):
    """W1[r, c0 + i] += step f_i for the bias row and the active inputs' rows r: a first
    layer's step along the gradient of its units (factors f) at a sparse binary input."""
    b = W1.shape[0] - 1
    for i in range(f.shape[0]):
        W1[b, c0 + i] += step * f[i]
    for a in range(n):
        r = active[a]
        for i in range(f.shape[0]):
            W1[r, c0 + i] += step * f[i]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _layer_out(W2, hid, j):
    """Output j of a layer W2 (H + 1, m) on the activations ``hid`` (H + 1)."""
    z = 0.0
    for i in range(W2.shape[0]):
        z += W2[i, j] * hid[i]
    return z


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def select_hidden(SH, active, n, policy, probs, rng, ne):
    """:func:`select` with the hidden-layer selector: logits z = Wa2 [tanh(Wa1 x~), 1]."""
    _hidden_layer(SH.Wa1, 0, active, n, SH.h)
    for j in range(ne):
        probs[j] = _layer_out(SH.Wa2, SH.h, j)
    return choose(policy, ne, probs, rng)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _hidden_value(SH, active, n):
    """V(x) of the hidden-layer evaluator (its activations left in ``SH.g``)."""
    _hidden_layer(SH.Wv1, 0, active, n, SH.g)
    return _layer_out(SH.wv2, SH.g, 0)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _backprop(W2, hid, fac, c0, m, dh):
    """dh_i = (1 - h_i^2) sum_j fac_j W2[i, c0 + j]: the factor of the first layer's column i
    in the gradient of sum_j fac_j y_j, y_j = W2[:, c0 + j] . [h, 1] (W2 before this step's
    update)."""
    for i in range(dh.shape[0]):
        acc = 0.0
        for j in range(m):
            acc += fac[j] * W2[i, c0 + j]
        dh[i] = (1.0 - hid[i] * hid[i]) * acc


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _mlp_update(W1, W2, E1, E2, hid, fac, dh, extra, dh2, active, n, m, decay, step):
    """One update of a network with a hidden layer along the gradient of sum_j fac_j y_j at
    the input ``active``: with traces (``decay`` > 0) E <- decay E + gradient, W <- W + step E
    (every weight), else W <- W + step gradient (the first layer's active rows); then, if
    ``extra`` is given (m factors, already scaled; the entropy bonus), W += the gradient of
    sum_j extra_j y_j, without traces. ``dh``, ``dh2``: the back-propagated factors of fac and
    extra, computed by the caller with the weights before any update."""
    H = dh.shape[0]
    if decay > 0.0:
        for r in range(W1.shape[0]):
            for i in range(H):
                E1[r, i] *= decay
        for i in range(H + 1):
            for j in range(m):
                E2[i, j] = decay * E2[i, j] + hid[i] * fac[j]
        _add_rows(E1, 0, active, n, dh, 1.0)
        for r in range(W1.shape[0]):
            for i in range(H):
                W1[r, i] += step * E1[r, i]
        for i in range(H + 1):
            for j in range(m):
                W2[i, j] += step * E2[i, j]
    else:
        for i in range(H + 1):
            for j in range(m):
                W2[i, j] += step * hid[i] * fac[j]
        _add_rows(W1, 0, active, n, dh, step)
    if extra.shape[0] > 0:
        for i in range(H + 1):
            for j in range(m):
                W2[i, j] += hid[i] * extra[j]
        _add_rows(W1, 0, active, n, dh2, 1.0)


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def selector_learn_hidden(SH, prev, n_prev, cur, n_cur, probs_prev, k, reward, terminal,
                          gamma, lr_critic, lr_actor, lam_actor, lam_critic, policy, entropy,
                          grad, ne):
    """:func:`selector_learn` for the hidden-layer selector (selector.hidden > 0): the same
    TD error and the same actor factors g_j, back-propagated through the hidden layer (the
    gradient at prev with the current weights), with explicit eligibility traces; the
    entropy bonus along its own gradient. Returns delta."""
    v_next = 0.0 if terminal else _hidden_value(SH, cur, n_cur)
    v_prev = _hidden_value(SH, prev, n_prev)  # SH.g: the evaluator's activations at prev
    delta = reward + gamma * v_next - v_prev
    one = grad[2 * ne:2 * ne + 1]  # the evaluator's factor
    one[0] = 1.0
    _backprop(SH.wv2, SH.g, one, 0, 1, SH.dh)
    _mlp_update(SH.Wv1, SH.wv2, SH.Ev1, SH.ev2, SH.g, one, SH.dh, grad[:0], SH.dh2, prev,
                n_prev, 1, gamma * lam_critic, lr_critic * delta)
    selector_actor_grad(probs_prev, k, ne, policy, grad)
    _hidden_layer(SH.Wa1, 0, prev, n_prev, SH.h)
    _backprop(SH.Wa2, SH.h, grad, 0, ne, SH.dh)
    extra = grad[ne:ne]
    if policy == 1 and entropy > 0.0:
        extra = grad[ne:2 * ne]
        _entropy_factors(probs_prev, ne, lr_actor * entropy, extra)
        _backprop(SH.Wa2, SH.h, extra, 0, ne, SH.dh2)
    _mlp_update(SH.Wa1, SH.Wa2, SH.Ea1, SH.Ea2, SH.h, grad, SH.dh, extra, SH.dh2, prev,
                n_prev, ne, gamma * lam_actor, lr_actor * delta)
    return delta


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _clear_hidden_traces(SH):
    SH.Ea1[:, :] = 0.0
    SH.Ea2[:, :] = 0.0
    SH.Ev1[:, :] = 0.0
    SH.ev2[:, :] = 0.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_choose(L, active, n, policy, probs, ne):
    """The choice of the lane's selector, plain (:func:`select`) or with a hidden layer.

    The hidden-layer functions are calls, not inlined: numba inlines a function by copying
    its IR, at a cost that grows with the square of its size, so every selector call site
    carrying both paths multiplied the kernel's compile time (docs/performance.md)."""
    if L.SH.h.shape[0] > 1:
        return select_hidden(L.SH, active, n, policy, probs, L.rng, ne)
    return select(L.SU, L.work.EU, L.work.ts, active, n, policy, probs, L.rng, ne)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_update(L, prev, n_prev, cur, n_cur, probs_prev, k, reward, terminal, gamma,
                    lr_critic, lr_actor, lam_actor, lam_critic, policy, entropy, ne):
    """The update of the lane's selector, plain (:func:`selector_learn`) or with a hidden
    layer (:func:`selector_learn_hidden`)."""
    work = L.work
    if L.SH.h.shape[0] > 1:
        return selector_learn_hidden(L.SH, prev, n_prev, cur, n_cur, probs_prev, k, reward,
                                     terminal, gamma, lr_critic, lr_actor, lam_actor,
                                     lam_critic, policy, entropy, work.grad, ne)
    return selector_learn(L.SU, L.su, work.EU, work.eu, work.ts, prev, n_prev, cur, n_cur,
                          probs_prev, k, reward, terminal, gamma, lr_critic, lr_actor,
                          lam_actor, lam_critic, policy, entropy, work.grad, ne)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def selector_traces_end(L):
    """End of an episode or phase for the lane's selector (:func:`traces_end`)."""
    if L.SH.h.shape[0] > 1:
        _clear_hidden_traces(L.SH)
    else:
        traces_end(L.SU, L.su, L.work.EU, L.work.eu, L.work.ts)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _clear_traces(EU, eu, ts):
    EU[:, :] = 0.0
    eu[:, :] = 0.0
    ts[TS_C_A] = 1.0
    ts[TS_BETA_A] = 0.0
    ts[TS_C_V] = 1.0
    ts[TS_BETA_V] = 0.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def traces_end(SU, su, EU, eu, ts):
    """End of an episode (or of a phase): fold the lazy weights and clear the traces."""
    if ts[TS_BETA_A] != 0.0 or ts[TS_C_A] != 1.0:
        trace_fold(SU, EU, ts, TS_C_A, TS_BETA_A, True)
    if ts[TS_BETA_V] != 0.0 or ts[TS_C_V] != 1.0:
        trace_fold(su, eu, ts, TS_C_V, TS_BETA_V, True)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def reinforcement(R, k, cur, n_cur, ne, useless, useless_random, rng):
    """r_k(cur) = 2 sigmoid(R_k x~) - 1; for the last ``useless`` experts 0, or with
    ``useless_random`` a uniform on (-1, 1) drawn now."""
    if k >= ne - useless:
        return 2.0 * rng.random() - 1.0 if useless_random else 0.0
    return _reinforcer_value(_net1(R, k, cur, n_cur))


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _reinforcer_value(z):
    """A reinforcer's output 2 sigmoid(z) - 1 for its net input z = R_k x~."""
    return 2.0 * _sigmoid(z) - 1.0


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def expert_out_hidden(EH, k, active, n, y):
    """y = the two pre-sigmoid outputs of expert k's actor with a hidden layer (experts.hidden
    > 0): Wa2[:, 2 k + o] . [tanh(Wa1 x~), 1] over expert k's units."""
    _hidden_layer(EH.Wa1, k * EH.dh.shape[0], active, n, EH.h)
    for o in range(2):
        y[o] = _layer_out(EH.Wa2, EH.h, 2 * k + o)


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def expert_learn_hidden(EH, k, prev, n_prev, cur, n_cur, a_prev, y_prev, r, gamma, lr_critic,
                        lr_actor, actor_rule):
    """:func:`expert_learn` for experts with a hidden layer: the same surprise s, and the same
    factors (lr s for the evaluator, lr s g_o for the actor's outputs) back-propagated through
    expert k's hidden units at prev, with the weights before this step's update; no traces,
    so only the first layers' bias and active rows move. Returns s."""
    H = EH.dh.shape[0]
    c0, h, f, dh = k * H, EH.h, EH.f, EH.dh
    _hidden_layer(EH.Wv1, c0, cur, n_cur, h)
    v_cur = _layer_out(EH.wv2, h, k)
    _hidden_layer(EH.Wv1, c0, prev, n_prev, h)
    s = r + gamma * v_cur - _layer_out(EH.wv2, h, k)
    step = lr_critic * s
    f[0] = 1.0  # the evaluator's output
    _backprop(EH.wv2, h, f, k, 1, dh)
    for i in range(H + 1):
        EH.wv2[i, k] += step * h[i]
    _add_rows(EH.Wv1, c0, prev, n_prev, dh, step)
    _hidden_layer(EH.Wa1, c0, prev, n_prev, h)
    for o in range(2):  # the actor's outputs: lr s g_o, g as in expert_learn
        g = a_prev[o] - y_prev[o]
        if actor_rule == 0:
            g *= y_prev[o] * (1.0 - y_prev[o])
        f[o] = g * (lr_actor * s)
    _backprop(EH.Wa2, h, f, 2 * k, 2, dh)
    for i in range(H + 1):
        for o in range(2):
            EH.Wa2[i, 2 * k + o] += f[o] * h[i]
    _add_rows(EH.Wa1, c0, prev, n_prev, dh, 1.0)
    return s


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def expert_learn(A, V, EH, k, prev, n_prev, cur, n_cur, a_prev, y_prev, r, gamma, lr_critic,
                 lr_actor, actor_rule):
    """Expert k learns from prev -> cur with reinforcement ``r`` = r_k(cur) (Sec. III-C).
    Returns its surprise s = r + gamma V_k(cur) - V_k(prev).
    ``V`` is (D, N), ``A`` is (D, 2 N) with columns 2k (turn) and 2k + 1 (speed); with a
    hidden layer (``EH``, :class:`ExpertLayers`, experts.hidden > 0)
    :func:`expert_learn_hidden`."""
    if EH.h.shape[0] > 1:
        return expert_learn_hidden(EH, k, prev, n_prev, cur, n_cur, a_prev, y_prev, r, gamma,
                                   lr_critic, lr_actor, actor_rule)
    s = r + gamma * _net1(V, k, cur, n_cur) - _net1(V, k, prev, n_prev)
    _add1(V, k, prev, n_prev, lr_critic * s)
    for o in range(2):
        _add1(A, 2 * k + o, prev, n_prev, lr_actor * s * _actor_factor(a_prev, y_prev, o,
                                                                        actor_rule))
    return s


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _actor_factor(a_prev, y_prev, o, actor_rule):
    """The factor of output o in the actor's update: a - y, times the sigmoid's derivative
    y (1 - y) with the literal rule (actor_rule 0)."""
    g = a_prev[o] - y_prev[o]
    if actor_rule == 0:
        g *= y_prev[o] * (1.0 - y_prev[o])
    return g


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def expert_nets(A, EH, k, active, n, y):
    """y = the two pre-sigmoid outputs A_k x~ of expert k's actor (with a hidden layer:
    :func:`expert_out_hidden`)."""
    if EH.h.shape[0] > 1:
        expert_out_hidden(EH, k, active, n, y)
    else:
        _nets(A, 2 * k, 2, active, n, y)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def act_noise_with(y, a, sigma, rng, fast):
    """a = clip(y + N(0, sigma^2), 0, 1) for the actor's outputs y (two normals drawn if
    sigma > 0, in output order; in line when ``fast``: :func:`normal`)."""
    for o in range(2):
        v = y[o]
        if sigma > 0.0:
            v += sigma * normal(rng, fast)
        a[o] = min(1.0, max(0.0, v))


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def act_noise(y, a, sigma, rng):
    """:func:`act_noise_with`, its normals drawn through numba's own."""
    act_noise_with(y, a, sigma, rng, False)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def expert_act(A, EH, k, active, n, sigma, y, a, rng):
    """y = sigmoid(A_k x~) (:func:`expert_nets`); a = clip(y + N(0, sigma^2), 0, 1)
    (:func:`act_noise`)."""
    expert_nets(A, EH, k, active, n, y)
    for o in range(2):
        y[o] = _sigmoid(y[o])
    act_noise(y, a, sigma, rng)


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def sub_choose(Q, g, active, n, rng):
    """Sub-selector g (:class:`SubSelectors`) chooses an expert on the input: softmax over
    its logits W_g x~, one uniform (:func:`choose`); ``Q.p`` receives the probabilities."""
    m = Q.p_prev.shape[0]
    _nets(Q.W, g * m, m, active, n, Q.p)
    return choose(1, m, Q.p, rng)


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def sub_best(Q, g, active, n):
    """Sub-selector g's choice in adulthood, frozen and without exploration (as the experts
    act without noise): the expert of its largest logit (the first of equals); no draw."""
    m = Q.p_prev.shape[0]
    p = Q.p
    _nets(Q.W, g * m, m, active, n, p)
    best = 0
    for j in range(1, m):
        if p[j] > p[best]:
            best = j
    return best


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: see selector_choose
def sub_learn(Q, g, prev, n_prev, cur, n_cur, j, r, gamma, lr_critic, lr_actor):
    """Sub-selector g learns from prev -> cur with its reinforcement ``r`` = r_{N+g}(cur),
    its choice at prev having been expert j with probabilities ``Q.p_prev``: delta = r +
    gamma v_g(cur) - v_g(prev); v_g += lr_critic delta x~_prev; W_gi += lr_actor delta
    ([i == j] - pi_i) x~_prev (no traces). Returns delta, its surprise."""
    m = Q.p_prev.shape[0]
    d = r + gamma * _net1(Q.v, g, cur, n_cur) - _net1(Q.v, g, prev, n_prev)
    _add1(Q.v, g, prev, n_prev, lr_critic * d)
    step = lr_actor * d
    for i in range(m):
        f = -Q.p_prev[i]
        if i == j:
            f += 1.0
        _add1(Q.W, g * m + i, prev, n_prev, step * f)
    return d


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def motor(P, a, rng):
    """Actor outputs -> (turn, distance), plus optional Gaussian motor noise."""
    turn = (2.0 * a[0] - 1.0) * P[P_MAX_TURN]
    dist = a[1] * P[P_MAX_SPEED]
    if P[P_MOTOR_NOISE_TURN] > 0.0:
        turn += P[P_MOTOR_NOISE_TURN] * rng.normal()
    if P[P_MOTOR_NOISE_SPEED] > 0.0:
        dist = min(P[P_MAX_SPEED], max(0.0, dist + P[P_MOTOR_NOISE_SPEED] * rng.normal()))
    return turn, dist


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _record(trace, row, phase, t, pose, k, surprise, successes):
    """Write one trace row (columns T_*); returns the next free row."""
    trace[row, T_PHASE] = phase
    trace[row, T_STEP] = t
    trace[row, T_X] = pose[0]
    trace[row, T_Y] = pose[1]
    trace[row, T_HEADING] = pose[2]
    trace[row, T_EXPERT] = k
    trace[row, T_SURPRISE] = surprise
    trace[row, T_SUCCESS] = successes
    return row + 1


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def child_signal(P, mode, ch, k, c_prev, c, prev, n_prev, r, s):
    """The selector's childhood reward (before ``P_CHILD_REWARD_SCALE``) at a learning step
    of expert k from context c_prev to c (learners/intrinsic.py has the readable twin)."""
    if mode == CR_SURPRISE:
        return s
    if mode == CR_SURPRISE_POSITIVE:
        return max(s, 0.0)
    C = ch.C
    if mode == CR_SURPRISE_CORRECTED:
        out = s - C[2, k, c_prev]
        C[2, k, c_prev] += P[P_PROGRESS_SLOW] * (s - C[2, k, c_prev])
        return out
    if mode == CR_PREDICTION_ERROR:
        e = r - _net1(ch.Wp, k, prev, n_prev)
        _add1(ch.Wp, k, prev, n_prev, P[P_PREDICTOR_LR] * e)
        return abs(e)
    # CR_COMPETENCE_PROGRESS
    g = P[P_E_GAMMA]
    C[0, k, c_prev] += P[P_PROGRESS_FAST] * (r + g * C[0, k, c] - C[0, k, c_prev])
    C[1, k, c_prev] += P[P_PROGRESS_SLOW] * (r + g * C[1, k, c] - C[1, k, c_prev])
    return C[0, k, c_prev] - C[1, k, c_prev]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def hands_back(L, k):
    """Prolonged control: does expert k, in control, hand control back to the selector after
    this step? With probability ``L.B[k]`` (one uniform, none when it is 1)."""
    b = L.B[k]
    return b >= 1.0 or L.rng.random() < b


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _diverged(L, phase, t, network):
    """Record the first non-finite value of the life (phase, step, network)."""
    d = L.child.diverged
    if d[0] == -2.0:
        d[0] = phase
        d[1] = t
        d[2] = network


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def child_select(L, active, n, policy, probs, sums, ne, fast):
    """:func:`select` for :func:`childhood`'s fused steps (the selector without traces or
    hidden layer, no sub-selectors), whose one pass over the active inputs also sums the
    units the learning step needs on x_t: ``sums[:N]`` every reinforcer's R_j x~,
    ``sums[N:2N]`` every evaluator's V_j x~, ``sums[2N]`` the selector's evaluation. Each
    sum adds the bias, then the rows in input order, as :func:`_nets` does."""
    SU, su, R, V = L.SU, L.su, L.R, L.V
    b = SU.shape[0] - 1
    acc = stack_scratch()  # (sums kept in registers: see stack_scratch)
    for j in range(ne):
        acc[j] = SU[b, j]
        acc[ne + j] = R[b, j]
        acc[2 * ne + j] = V[b, j]
    u = su[b, 0]
    for i in range(n):
        r = active[i]
        for j in range(ne):
            acc[j] += SU[r, j]
            acc[ne + j] += R[r, j]
            acc[2 * ne + j] += V[r, j]
        u += su[r, 0]
    for j in range(ne):
        probs[j] = acc[j]
        sums[j] = acc[ne + j]
        sums[ne + j] = acc[2 * ne + j]
    sums[2 * ne] = u
    return choose_with(policy, ne, probs, L.rng, fast)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def child_act(L, k, active, n, sigma, y, a, fast):
    """:func:`expert_act` for :func:`childhood`'s fused steps, whose pass over x_t also sums
    V_k x~ and the selector's evaluation on it, after this step's updates: the values of
    x_t the next step's learning needs (it becomes x_{t-1}, and nothing changes V or the
    selector's weights before that step's updates). Returns them."""
    A, V, su = L.A, L.V, L.su
    b = A.shape[0] - 1
    z0, z1, v, u = A[b, 2 * k], A[b, 2 * k + 1], V[b, k], su[b, 0]
    for i in range(n):
        r = active[i]
        z0 += A[r, 2 * k]
        z1 += A[r, 2 * k + 1]
        v += V[r, k]
        u += su[r, 0]
    y[0] = _sigmoid(z0)
    y[1] = _sigmoid(z1)
    act_noise_with(y, a, sigma, L.rng, fast)
    return v, u


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _child_row(L, q, k, steps, ga, ge, policy, entropic, ne):
    """:func:`child_learn_fused`'s updates of input row q: V_k, the actor's two units of k,
    the selector's evaluation and its actor (the chosen unit's step with policy 0; with
    policy 1 every unit's step, then its entropy step)."""
    step_v, step_a0, step_a1, step_s, step_u = steps
    L.V[q, k] += step_v
    L.A[q, 2 * k] += step_a0
    L.A[q, 2 * k + 1] += step_a1
    L.su[q, 0] += step_s
    if policy == 0:
        L.SU[q, k] += step_u
    else:
        for j in range(ne):
            L.SU[q, j] += ga[j]
        if entropic:
            for j in range(ne):
                L.SU[q, j] += ge[j]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def child_learn_fused(w, L, k, prev, n_prev, sums, v_prev, u_prev, c_prev, c, t, ne):
    """Step 2 of :func:`childhood` in its fused form: expert k (k == k_{t-1}) learns, and the
    selector learns from its childhood reward, in one pass over the active inputs of x_{t-1}
    instead of eleven passes of :func:`reinforcement`, :func:`expert_learn` and
    :func:`selector_learn`. The sums on x_t come from :func:`child_select` (``sums``), those
    on x_{t-1} from the previous step's :func:`child_act` (``v_prev`` = V_k x~_{t-1},
    ``u_prev`` the selector's evaluation); one loop then updates V_k, the actor's two units
    of k and the selector (its actor step, then its entropy step: two additions in that
    order, as in the separate passes).

    Each sum adds the same terms in the same order and each weight gets the same additions:
    the same arithmetic as the separate functions, bit for bit, and the same draws (a useless
    reinforcer's uniform). Leaves ``work.grad`` as :func:`selector_learn` does. Returns the
    expert's surprise s."""
    P, I = w.P, w.I
    if k >= ne - I[I_USELESS]:  # (reinforcement's rule, its sum from child_select)
        rr = 2.0 * L.rng.random() - 1.0 if I[I_USELESS_RANDOM] != 0 else 0.0
    else:
        rr = _reinforcer_value(sums[k])
    s = rr + P[P_E_GAMMA] * sums[ne + k] - v_prev
    if s - s != 0.0:  # nan or inf: expert k's evaluator is no longer finite
        _diverged(L, -1.0, t, k)
    step_v = P[P_E_LR_CRITIC] * s
    work = L.work
    step_a0 = P[P_E_LR_ACTOR] * s * _actor_factor(work.a_prev, work.y_prev, 0, I[I_ACTOR_RULE])
    step_a1 = P[P_E_LR_ACTOR] * s * _actor_factor(work.a_prev, work.y_prev, 1, I[I_ACTOR_RULE])
    reward = P[P_CHILD_REWARD_SCALE] * child_signal(P, I[I_CHILD_REWARD], L.child, k, c_prev,
                                                    c, prev, n_prev, rr, s)
    delta = reward + P[P_S_GAMMA] * sums[2 * ne] - u_prev
    grad = work.grad
    policy = I[I_SELECTOR_POLICY]
    lr_a = P[P_S_LR_ACTOR]
    selector_actor_grad(work.probs_prev, k, ne, policy, grad)
    grad[ne] = 1.0  # (selector_learn's scratch slot of the evaluator's factor)
    ga = stack_scratch()  # the actor step, then the entropy step (in registers)
    ge = stack_scratch()
    entropic = policy == 1 and P[P_S_ENTROPY] > 0.0
    step_u = 0.0
    if policy == 0:
        step_u = lr_a * delta * grad[k]
    else:
        f = lr_a * delta
        for j in range(ne):
            grad[j] *= f
            ga[j] = grad[j]
        if entropic:
            _entropy_factors(work.probs_prev, ne, lr_a * P[P_S_ENTROPY], grad)
            for j in range(ne):
                ge[j] = grad[j]
    steps = (step_v, step_a0, step_a1, P[P_S_LR_CRITIC] * delta, step_u)
    _child_row(L, L.V.shape[0] - 1, k, steps, ga, ge, policy, entropic, ne)
    for i in range(n_prev):
        _child_row(L, prev[i], k, steps, ga, ge, policy, entropic, ne)
    return s


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _child_start(L):
    """The childhood's start: the robot at its start pose, the selector's traces cleared."""
    work = L.work
    pose = work.pose
    pose[0] = L.start_pose[0]
    pose[1] = L.start_pose[1]
    set_heading(pose, L.start_pose[2])
    _clear_traces(work.EU, work.eu, work.ts)
    _clear_hidden_traces(L.SH)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _child_sense(w, L, t, cur, snap_every, dynamic):
    """Childhood step t's sensing: the actors' snapshot when one is due (every
    ``snap_every`` steps), x_t into ``cur`` (with the draws of a ``dynamic`` noise region),
    the context under the robot. Returns (inputs in x_t, context)."""
    P, ch, work = w.P, L.child, L.work
    if snap_every > 0 and t % snap_every == 0:
        snap = ch.snaps[t // snap_every]
        for i in range(L.A.shape[0]):
            for j in range(L.A.shape[1]):
                snap[i, j] = L.A[i, j]
    n_cur = sense(work.pose, w.raster, P[P_INV_RES], P[P_PAD], w.ahead, w.lateral, cur,
                  P[P_SENSOR_NOISE], L.rng)
    if dynamic:
        n_cur, _ = region_noise(P, work.pose, w.ahead, w.lateral, cur, n_cur, work.bufs[2],
                                L.rng)
    return n_cur, context_of(P, w.raster, work.pose)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _child_counts(w, L, k, c, t, window_start, cbin, has_region):
    """Childhood step t's counts: child k chosen (``L.stats``), in context c (from step
    ``window_start`` on), in its time bin of ``cbin`` steps, and the robot's centre in the
    noise region (when ``has_region``). The arguments read from ``w.I`` once per childhood
    (loads the compiler cannot move out of the loop itself)."""
    ch = L.child
    L.stats[k, 0] += 1.0
    if t >= window_start:
        ch.counts[k, c] += 1.0
    ch.bins[k, t // cbin] += 1.0
    if has_region and centre_in_region(w.P, L.work.pose):
        ch.noise[0] += 1.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _child_keep(work, ne):
    """The step's actor outputs and selector probabilities become the previous step's."""
    for o in range(2):
        work.y_prev[o] = work.y[o]
        work.a_prev[o] = work.a[o]
    for j in range(2 * ne):
        work.probs_prev[j] = work.probs[j]


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def childhood_fused(w, L, experts):
    """:func:`childhood` in its common case (a choice every step, a childhood reward, no
    selector traces, hidden layers or sub-selectors, at most STACK_SCRATCH / 3 experts): each
    step's three passes over the active inputs (:func:`child_select`,
    :func:`child_learn_fused` when k_t == k_{t-1}, :func:`child_act`), the same calls in the
    same order as :func:`childhood` made them in its loop. In a function of its own, its
    loop carries only what this case needs, and the compiler keeps more of it in registers
    (docs/performance.md, "The childhood's common case in a function of its own").
    Returns the next free trace row."""
    ne = len(experts)
    P, I, rng, work = w.P, w.I, L.rng, L.work
    has_region, dynamic = I[I_HAS_REGION] != 0, I[I_REGION_DYNAMIC] != 0
    window_start, snap_every, cbin = I[I_WINDOW_START], I[I_SNAP_EVERY], I[I_CURVE_BIN]
    policy = I[I_SELECTOR_POLICY]
    fast = is_pcg64(rng, I[I_PCG64])  # (the choice's uniform and the noise's normals in line)
    c_prev = 3
    pose, probs, y, a = work.pose, work.probs, work.y, work.a
    _child_start(L)
    steps = I[I_CHILD_STEPS]
    every = I[I_TRACE_EVERY]
    cur, prev = work.bufs[0], work.bufs[1]
    n_prev = 0
    k_prev = -1
    row = 0
    sigma0 = P[P_NOISE_START]
    sigma1 = P[P_NOISE_END]
    sums = stack_scratch()  # child_select's sums on x_t
    v_prev = u_prev = 0.0  # child_act's on x_{t-1}
    for t in range(steps):
        n_cur, c = _child_sense(w, L, t, cur, snap_every, dynamic)
        k = child_select(L, cur, n_cur, policy, probs, sums, ne, fast)
        if probs[k] != probs[k]:  # nan: the selector's weights are no longer finite
            _diverged(L, -1.0, t, -1.0)
        s = np.nan
        if k == k_prev:  # expert k learns, its surprise the selector's reward
            s = child_learn_fused(w, L, k, prev, n_prev, sums, v_prev, u_prev, c_prev, c, t,
                                  ne)
            L.stats[k, 1] += 1.0
            L.stats[k, 2] += s
        _child_counts(w, L, k, c, t, window_start, cbin, has_region)
        sigma = sigma0 + (sigma1 - sigma0) * t / steps  # linear schedule: assumption
        v_prev, u_prev = child_act(L, k, cur, n_cur, sigma, y, a, fast)
        if every > 0 and t % every == 0:
            row = _record(L.trace, row, -1.0, t, pose, k, s, 0.0)
        turn, dist = motor(P, a, rng)
        move(pose, turn, dist, P[P_ARENA], P[P_MARGIN], rng)
        cur, prev = prev, cur  # (swapped: free without reference counting)
        n_prev = n_cur
        _child_keep(work, ne)
        k_prev = k
        c_prev = c
    selector_traces_end(L)
    work.ckeys[:] = -1  # the experts are frozen from here on: an empty pattern cache
    return row


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def childhood(w, L, experts):
    """Sec. III-C childhood of lane ``L`` (:class:`Lane`) from its start pose, steps
    0..I_CHILD_STEPS-1, in the order of model.md#childhood:

    1. x_t = retina; choose k_t from the selector on x_t (one uniform);
    2. if k_t == k_{t-1}: expert k learns from x_{t-1} -> x_t, its surprise is the selector's
       reward, the selector learns;
    3. the actor of k_t acts with noise sigma_t (two normals), the robot moves (a uniform at a
       wall).

    The selector's reward is ``I_CHILD_REWARD`` (:func:`child_signal`; with ``CR_NONE`` the
    selector does not learn); the last ``I_USELESS`` experts get a useless reinforcement
    (:func:`reinforcement`, drawn before the expert learns). ``L.stats[k]`` accumulates
    (choices, learning steps, sum of surprise) per expert; ``L.child`` (:class:`Child`) the
    measures of :mod:`evoimrl.lifetime.childhood` and the first divergence.

    With prolonged control (``I_CONTROL`` = persist, docs/model.md#prolonged-control) step 1
    chooses only when the expert in control hands control back (:func:`hands_back`, drawn
    before the choice) and the selector learns once per choice, when control comes back:
    from the input of the choice x_d to the input after the option's last learning step x_e,
    with delta = G + gamma^n V(x_e) - V(x_d), G the discounted sum of the n childhood rewards
    of the option (its traces decay by gamma^n lambda). With every B = 1 this is the step rule.

    With sub-selectors (``L.Q``, docs/model.md#recursive-hierarchy) a child k_t >= N is
    sub-selector g = k_t - N: after step 1 it chooses the expert e_t that acts
    (:func:`sub_choose`, one uniform; e_t = k_t for an expert); in step 2 expert e learns
    when e_t == e_{t-1} (whoever chose it), and when k_t == k_{t-1} >= N the sub-selector
    learns from its own reinforcement r_{k_t}(x_t) (:func:`sub_learn`, drawn after the
    expert's): its TD error is the selector's surprise. ``experts``: see
    :func:`lifetime_kernel`. Returns the next free trace row.

    The common case (a choice every step, a childhood reward, no selector traces, hidden
    layers or sub-selectors, at most STACK_SCRATCH / 3 experts) is :func:`childhood_fused`:
    steps 1-3 in three passes over the active inputs, not thirteen, the same arithmetic
    (docs/performance.md, "The childhood step in three passes"; ``I_CHILD_PLAIN`` turns
    them off)."""
    ne = len(experts)
    P, I, rng, work = w.P, w.I, L.rng, L.work
    ch = L.child
    mode = I[I_CHILD_REWARD]
    nr = L.Q.p_prev.shape[0]  # the experts: children nr.. of the selector are sub-selectors
    lam_a = P[P_S_ACTOR_TRACE] if I[I_CHILD_TRACES] != 0 else 0.0
    lam_v = P[P_S_CRITIC_TRACE] if I[I_CHILD_TRACES] != 0 else 0.0
    persist = I[I_CONTROL] != 0
    # the common case in three passes over the inputs (no sub-selectors, hidden layers or
    # selector traces; a choice every step)
    if (I[I_CHILD_PLAIN] == 0 and mode != CR_NONE and not persist and lam_a == 0.0
            and lam_v == 0.0 and nr == ne and 3 * ne <= STACK_SCRATCH
            and L.EH.h.shape[0] <= 1 and L.SH.h.shape[0] <= 1):
        return childhood_fused(w, L, experts)
    useless, useless_random = I[I_USELESS], I[I_USELESS_RANDOM] != 0
    has_region, dynamic = I[I_HAS_REGION] != 0, I[I_REGION_DYNAMIC] != 0
    window_start, snap_every, cbin = I[I_WINDOW_START], I[I_SNAP_EVERY], I[I_CURVE_BIN]
    c_prev = 3
    pose, probs, probs_prev = work.pose, work.probs, work.probs_prev
    y, a, y_prev, a_prev = work.y, work.a, work.y_prev, work.a_prev
    R, A, V = L.R, L.A, L.V
    _child_start(L)
    steps = I[I_CHILD_STEPS]
    every = I[I_TRACE_EVERY]
    cur, prev = work.bufs[0], work.bufs[1]
    n_prev = 0
    k_prev = e_prev = -1
    row = 0
    sigma0 = P[P_NOISE_START]
    sigma1 = P[P_NOISE_END]
    dec = work.bufs[3]  # the input of the last choice (persist)
    n_dec = n_learned = 0
    g_ret, g_acc = 0.0, 1.0  # the option's discounted reward so far, gamma^(its rewards)
    child_row = L.decisions.shape[0] - 1
    for t in range(steps):
        n_cur, c = _child_sense(w, L, t, cur, snap_every, dynamic)
        decide = (not persist) or k_prev < 0 or hands_back(L, k_prev)
        k = (selector_choose(L, cur, n_cur, I[I_SELECTOR_POLICY], probs, ne) if decide
             else k_prev)
        if probs[k] != probs[k]:  # nan: the selector's weights are no longer finite
            _diverged(L, -1.0, t, -1.0)
        e = k  # the expert that acts: k, or sub-selector k - nr's choice
        if k >= nr:
            e = sub_choose(L.Q, k - nr, cur, n_cur, rng)
        s = s_e = np.nan
        r = 0.0
        if e == e_prev:  # (with no sub-selectors: when k == k_prev)
            r = reinforcement(R, e, cur, n_cur, nr, useless, useless_random, rng)
            s_e = expert_learn(A, V, L.EH, e, prev, n_prev, cur, n_cur, a_prev, y_prev, r,
                               P[P_E_GAMMA], P[P_E_LR_CRITIC], P[P_E_LR_ACTOR],
                               I[I_ACTOR_RULE])
            if s_e - s_e != 0.0:  # nan or inf: expert e's evaluator is no longer finite
                _diverged(L, -1.0, t, e)
        if k == k_prev:  # the selector's child learned: expert k (e == k) or a
            s = s_e  # sub-selector
            if k >= nr:  # sub-selector k - nr learns from its reinforcer; its surprise
                r = reinforcement(R, k, cur, n_cur, ne, 0, useless_random, rng)  # never useless
                s = sub_learn(L.Q, k - nr, prev, n_prev, cur, n_cur, e_prev, r, P[P_E_GAMMA],
                              P[P_E_LR_CRITIC], P[P_E_LR_ACTOR])
                if s - s != 0.0:
                    _diverged(L, -1.0, t, k)
            if mode != CR_NONE:
                reward = P[P_CHILD_REWARD_SCALE] * child_signal(P, mode, ch, k, c_prev, c,
                                                                prev, n_prev, r, s)
                if persist:
                    g_ret += g_acc * reward
                    g_acc *= P[P_S_GAMMA]
                    n_learned += 1
                else:
                    selector_update(L, prev, n_prev, cur, n_cur, probs_prev, k, reward, False,
                                    P[P_S_GAMMA], P[P_S_LR_CRITIC], P[P_S_LR_ACTOR], lam_a,
                                    lam_v, I[I_SELECTOR_POLICY], P[P_S_ENTROPY], ne)
            L.stats[k, 1] += 1.0
            L.stats[k, 2] += s
        if persist and decide:  # the option of k_prev ends: the selector learns, once
            if n_learned > 0:
                # its last learning step ended on this input, or (a switch) on the previous
                end = cur if k == k_prev else prev
                n_end = n_cur if k == k_prev else n_prev
                selector_update(L, dec, n_dec, end, n_end, probs_prev, k_prev, g_ret, False,
                                g_acc, P[P_S_LR_CRITIC], P[P_S_LR_ACTOR], lam_a, lam_v,
                                I[I_SELECTOR_POLICY], P[P_S_ENTROPY], ne)
            for i in range(n_cur):
                dec[i] = cur[i]
            n_dec, n_learned = n_cur, 0
            g_ret, g_acc = 0.0, 1.0
            L.decisions[child_row, 0] += 1.0
        _child_counts(w, L, k, c, t, window_start, cbin, has_region)
        sigma = sigma0 + (sigma1 - sigma0) * t / steps  # linear schedule: assumption
        expert_act(A, L.EH, e, cur, n_cur, sigma, y, a, rng)
        if every > 0 and t % every == 0:
            row = _record(L.trace, row, -1.0, t, pose, k, s, 0.0)
        turn, dist = motor(P, a, rng)
        move(pose, turn, dist, P[P_ARENA], P[P_MARGIN], rng)
        # the current input becomes the previous one: swap the two buffers (free: the kernel
        # runs without reference counting)
        cur, prev = prev, cur
        n_prev = n_cur
        _child_keep(work, ne)
        k_prev = k
        e_prev = e
        if k >= nr:
            for j in range(nr):
                L.Q.p_prev[j] = L.Q.p[j]
        c_prev = c
    selector_traces_end(L)
    work.ckeys[:] = -1  # the experts are frozen from here on: an empty pattern cache
    return row


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def reset_selector(SU, su, init, rng):
    """Sec. III-C: at the start of each task the selector gets new random weights U[-a, a],
    drawn expert by expert (actor), then the evaluator."""
    for j in range(SU.shape[1]):
        for i in range(SU.shape[0]):
            SU[i, j] = rng.uniform(-init, init)
    for i in range(su.shape[0]):
        su[i, 0] = rng.uniform(-init, init)


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def reset_hidden_selector(SH, init, rng):
    """:func:`reset_selector` of the hidden-layer selector: U[-a, a] drawn for Wa1 unit by
    unit (input by input), Wa2 expert by expert (hidden unit by hidden unit, bias last),
    then Wv1 and wv2 the same way."""
    for W in (SH.Wa1, SH.Wa2, SH.Wv1, SH.wv2):
        for j in range(W.shape[1]):
            for i in range(W.shape[0]):
                W[i, j] = rng.uniform(-init, init)


# the constants of an adult task, read once per task
AdultRules = namedtuple("AdultRules", "steps window_start cbin every requires_repeat timeout "
                                      "policy cached packed r2 gamma lr_critic lr_actor lam_a "
                                      "lam_v entropy dynamic")


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def adult_rules(w):
    """:class:`AdultRules` of the setting ``w``. ``packed``: both selector traces on (the
    ``paper`` preset's case), so the selector learns packed (:func:`packed_step`)."""
    P, I = w.P, w.I
    steps = I[I_ADULT_STEPS]
    return AdultRules(steps, steps - I[I_FITNESS_WINDOW], I[I_CURVE_BIN], I[I_TRACE_EVERY],
                      I[I_ADULT_REQUIRES_REPEAT] != 0, I[I_ADULT_TIMEOUT],
                      I[I_SELECTOR_POLICY],
                      I[I_ACTOR_CACHE] != 0,  # set only without motor noise (run.kernel_params)
                      P[P_S_ACTOR_TRACE] > 0.0 and P[P_S_CRITIC_TRACE] > 0.0
                      and I[I_S_HIDDEN] == 0,
                      P[P_TARGET_R] * P[P_TARGET_R], P[P_S_GAMMA], P[P_S_LR_CRITIC],
                      P[P_S_LR_ACTOR], P[P_S_ACTOR_TRACE], P[P_S_CRITIC_TRACE], P[P_S_ENTROPY],
                      I[I_REGION_DYNAMIC] != 0)


# the state an adult step carries to the next: (active inputs and pattern of the current
# input, V(current) on the packed path, previous choice (-1 after a reset), steps since the
# last reset, successes so far, successes in the fitness window, patterns cached, next trace
# row, which input buffer is the current one)


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def adult_begin(w, r, L, ti, fill, row, experts):
    """Start task ``ti`` (Sec. III-C): traces cleared, a new random selector, the robot at the
    task's start, its first input sensed. Returns the adult step state (see above)."""
    ne = len(experts)
    work = L.work
    _clear_traces(work.EU, work.eu, work.ts)
    if L.SH.h.shape[0] > 1:
        _clear_hidden_traces(L.SH)
        reset_hidden_selector(L.SH, w.P[P_S_INIT], L.rng)
    else:
        reset_selector(L.SU, L.su, w.P[P_S_INIT], L.rng)
    if w.I[I_GIVEN_SELECTORS] != 0:  # the evolved actor of this task's selector
        S0 = L.S0[ti]
        for i in range(S0.shape[0]):
            for j in range(S0.shape[1]):
                L.SU[i, j] = S0[i, j]
    task = w.tasks[ti]
    pose = work.pose
    pose[0] = task[0]
    pose[1] = task[1]
    set_heading(pose, task[2])
    cur = work.bufs[0]
    n_cur, key_cur = sense_key(pose, w.raster, w.P[P_INV_RES], w.P[P_PAD], w.ahead, w.lateral,
                               cur, w.P[P_SENSOR_NOISE], L.rng)
    if r.dynamic:
        n_cur, key_cur = region_noise(w.P, pose, w.ahead, w.lateral, cur, n_cur, work.bufs[2],
                                      L.rng)
    v_cur = 0.0
    if r.packed:
        pack_selector(L.SU, L.su, work.G, ne)
        v_cur = scores(work.G, work.ts, cur, n_cur, work.probs, ne)
    zero = np.int64(0)  # typed, not literal: see lifetime_kernel
    return n_cur, key_cur, v_cur, np.int64(-1), zero, zero, zero, fill, row, zero


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def adult_end(r, L, ti, state, experts):
    """End task ``ti``: fold the traces, SU and su hold the selector's weights; store the
    successes in the fitness window. Returns (patterns cached, next trace row)."""
    ne = len(experts)
    work = L.work
    if r.packed:
        traces_end_packed(work.G, work.ts, ne)
        unpack_selector(work.G, L.SU, L.su, ne)
    else:
        selector_traces_end(L)
    L.successes[ti] = state[6]
    return state[7], state[8]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _act_and_move(w, L, slot, k, cur, n_cur):
    """Expert k's command, from the pattern cache (``slot`` >= 0, the heading turned by
    rotation: :func:`move_turned`) or computed; then the move. A child k >= N of the
    selector is a sub-selector: the expert it chooses acts (:func:`sub_best`, no draw)."""
    P, work = w.P, L.work
    if k >= L.Q.p_prev.shape[0]:
        k = sub_best(L.Q, k - L.Q.p_prev.shape[0], cur, n_cur)
    if slot >= 0:
        cv = work.cvals
        move_turned(work.pose, cv[slot, 4 * k], cv[slot, 4 * k + 2], cv[slot, 4 * k + 3],
                    cv[slot, 4 * k + 1], P[P_ARENA], P[P_MARGIN], L.rng)
    else:
        expert_act(L.A, L.EH, k, cur, n_cur, 0.0, work.y, work.a, L.rng)
        turn, dist = motor(P, work.a, L.rng)
        move(work.pose, turn, dist, P[P_ARENA], P[P_MARGIN], L.rng)


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _outcome(w, r, L, ti, t, since, total, successes):
    """Reward on reaching the target (then back to the start; the value after a success is
    0). Assumption (``I_ADULT_TIMEOUT`` > 0): after that many steps without success the robot
    is also put back at the start (``cut``). Returns (reward, done, cut, since, total,
    successes)."""
    pose = L.work.pose
    task = w.tasks[ti]
    reward = 0.0
    done = False
    dx = pose[0] - task[3]
    dy = pose[1] - task[4]
    if dx * dx + dy * dy <= r.r2:
        reward = w.P[P_ADULT_REWARD]
        done = True
        total += 1
        if t >= r.window_start:
            successes += 1
        L.curves[ti, t // r.cbin] += 1.0
    since += 1
    cut = (not done) and r.timeout > 0 and since >= r.timeout
    if done or cut:
        since = 0
        pose[0] = task[0]
        pose[1] = task[1]
        set_heading(pose, task[2])
        L.decisions[ti, 1] += 1.0
    return reward, done, cut, since, total, successes


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _sense_next(w, r, L, nxt):
    n, key = sense_key(L.work.pose, w.raster, w.P[P_INV_RES], w.P[P_PAD], w.ahead, w.lateral,
                       nxt, w.P[P_SENSOR_NOISE], L.rng)
    if r.dynamic:
        n, key = region_noise(w.P, L.work.pose, w.ahead, w.lateral, nxt, n, L.work.bufs[2],
                              L.rng)
    return n, key


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _commands(w, r, L, key, cur, n_cur, fill, ne):
    """The pattern-cache slot of the current input (-1: compute the commands), and the
    patterns cached; independent of the choice, so the processor overlaps the two."""
    if r.cached:
        work = L.work
        return adult_commands(w.P, L.A, L.EH, work.ckeys, work.cvals, fill, key, cur, n_cur, work.y,
                              work.a, L.rng, ne)
    return -1, fill


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def packed_step(w, r, L, ti, t, state, ne):
    """Adult step t of task ti with the packed selector (both traces on): choose an expert on
    x from the logits left by the previous step (one uniform), act, move, reward, sense x',
    then the selector learns from x -> x' fused with its logits on x' (:func:`learn_and_score`)
    or, when it does not learn, only scores x'. Returns the next state."""
    n_cur, key_cur, v_cur, k_prev, since, total, successes, fill, row, p = state
    work = L.work
    cur, nxt = work.bufs[p], work.bufs[1 - p]
    slot, fill = _commands(w, r, L, key_cur, cur, n_cur, fill, ne)
    k = choose_with(r.policy, ne, work.probs, L.rng, is_pcg64(L.rng, w.I[I_PCG64]))
    if r.every > 0 and t % r.every == 0:
        row = _record(L.trace, row, ti, t, work.pose, k, np.nan, total)
    _act_and_move(w, L, slot, k, cur, n_cur)
    reward, done, cut, since, total, successes = _outcome(w, r, L, ti, t, since, total,
                                                          successes)
    n_nxt, key_nxt = _sense_next(w, r, L, nxt)
    if ((not r.requires_repeat) or k == k_prev) and not cut:
        v_cur = learn_and_score(work.G, work.ts, cur, n_cur, nxt, n_nxt, work.probs, k, reward,
                                done, v_cur, r.gamma, r.lr_critic, r.lr_actor, r.lam_a,
                                r.lam_v, r.policy, r.entropy, ne)
    else:
        v_cur = scores(work.G, work.ts, nxt, n_nxt, work.probs, ne)
    if done or cut:  # (folding the lazy weights leaves the outputs, v_cur, unchanged)
        traces_end_packed(work.G, work.ts, ne)
        k_prev = -1
    else:
        k_prev = k
    return n_nxt, key_nxt, v_cur, k_prev, since, total, successes, fill, row, 1 - p


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def plain_step(w, r, L, ti, t, state, ne):
    """Adult step t of task ti with the selector in SU, su (and lazy traces EU, eu): choose
    an expert on x (one uniform), act, move, reward, sense x', learn from x -> x'
    (:func:`selector_learn`). Returns the next state."""
    n_cur, key_cur, v_cur, k_prev, since, total, successes, fill, row, p = state
    work = L.work
    cur, nxt = work.bufs[p], work.bufs[1 - p]
    slot, fill = _commands(w, r, L, key_cur, cur, n_cur, fill, ne)
    k = selector_choose(L, cur, n_cur, r.policy, work.probs, ne)
    if r.every > 0 and t % r.every == 0:
        row = _record(L.trace, row, ti, t, work.pose, k, np.nan, total)
    _act_and_move(w, L, slot, k, cur, n_cur)
    reward, done, cut, since, total, successes = _outcome(w, r, L, ti, t, since, total,
                                                          successes)
    n_nxt, key_nxt = _sense_next(w, r, L, nxt)
    if ((not r.requires_repeat) or k == k_prev) and not cut:
        selector_update(L, cur, n_cur, nxt, n_nxt, work.probs, k, reward, done, r.gamma,
                        r.lr_critic, r.lr_actor, r.lam_a, r.lam_v, r.policy, r.entropy, ne)
    if done or cut:
        selector_traces_end(L)
        k_prev = -1
    else:
        k_prev = k
    return n_nxt, key_nxt, v_cur, k_prev, since, total, successes, fill, row, 1 - p


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _choose_or_keep(w, r, L, ti, state, cur, n_cur, ne, packed):
    """Prolonged control, the start of an adult step: a choice (from the logits left by the
    previous step when ``packed``, else :func:`select` on x), its input kept as x_d and a new
    option's return, or, when the expert in control keeps it, that expert. Returns (expert,
    inputs in x_d, discounted reward so far, gamma^steps)."""
    k_prev, n_d, g_ret, g_acc, decide = state[3], state[10], state[11], state[12], state[13]
    if not decide:
        return k_prev, n_d, g_ret, g_acc
    work = L.work
    if packed:
        k = choose_with(r.policy, ne, work.probs, L.rng, is_pcg64(L.rng, w.I[I_PCG64]))
    else:
        k = selector_choose(L, cur, n_cur, r.policy, work.probs, ne)
    dec = work.bufs[3]
    for i in range(n_cur):
        dec[i] = cur[i]
    L.decisions[ti, 0] += 1.0
    return k, n_cur, 0.0, 1.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def persist_step(w, r, L, ti, t, state, ne, packed):
    """Adult step t of task ti with prolonged control (``I_CONTROL`` = persist,
    docs/model.md#prolonged-control), on the packed selector (``packed``: both traces on) or
    the plain one. The selector chooses only when control has come back to it (after the
    previous step, with the expert's probability B_k: :func:`hands_back`, drawn after x' is
    sensed; always at a task's start and after a return to the start), and learns once per
    choice, when control comes back or the episode ends: from the input of the choice x_d to
    x', delta = G + gamma^tau V(x') - V(x_d) (V(x') = 0 after a success), G the discounted
    reward of the tau steps since the choice; its traces decay by gamma^tau lambda (the
    semi-Markov actor-critic). Nothing is learned across a timeout's jump. With every B = 1
    this is :func:`packed_step` or :func:`plain_step`, draw for draw. Returns the next state:
    the step state and (inputs in x_d, G, gamma^tau, whether the next step chooses)."""
    n_cur, key_cur, v_cur, k_prev, since, total, successes, fill, row, p, _, _, _, _ = state
    work = L.work
    cur, nxt, dec = work.bufs[p], work.bufs[1 - p], work.bufs[3]
    slot, fill = _commands(w, r, L, key_cur, cur, n_cur, fill, ne)
    k, n_d, g_ret, g_acc = _choose_or_keep(w, r, L, ti, state, cur, n_cur, ne, packed)
    if r.every > 0 and t % r.every == 0:
        row = _record(L.trace, row, ti, t, work.pose, k, np.nan, total)
    _act_and_move(w, L, slot, k, cur, n_cur)
    reward, done, cut, since, total, successes = _outcome(w, r, L, ti, t, since, total,
                                                          successes)
    n_nxt, key_nxt = _sense_next(w, r, L, nxt)
    g_ret += g_acc * reward
    g_acc *= r.gamma
    decide = cut or done or hands_back(L, k)
    if decide and not cut:
        if packed:
            v_cur = learn_and_score(work.G, work.ts, dec, n_d, nxt, n_nxt, work.probs, k,
                                    g_ret, done, v_cur, g_acc, r.lr_critic, r.lr_actor,
                                    r.lam_a, r.lam_v, r.policy, r.entropy, ne)
        else:
            selector_update(L, dec, n_d, nxt, n_nxt, work.probs, k, g_ret, done, g_acc,
                            r.lr_critic, r.lr_actor, r.lam_a, r.lam_v, r.policy, r.entropy, ne)
    elif cut and packed:
        v_cur = scores(work.G, work.ts, nxt, n_nxt, work.probs, ne)
    if done or cut:
        if packed:
            traces_end_packed(work.G, work.ts, ne)
        else:
            selector_traces_end(L)
        k_prev = -1
    else:
        k_prev = k
    return (n_nxt, key_nxt, v_cur, k_prev, since, total, successes, fill, row, 1 - p, n_d,
            g_ret, g_acc, decide)


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def adulthood_persist(w, r, L, ti, fill, row, experts):
    """:func:`adulthood_task` with prolonged control (:func:`persist_step`)."""
    ne = len(experts)
    b = adult_begin(w, r, L, ti, fill, row, experts)
    s = (b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9], np.int64(0), 0.0, 1.0,
         np.bool_(True))
    # one inlined copy of the step with the packed and the plain selector, chosen by a
    # branch at each step (predicted): two copies would double this function's compile time
    packed = r.packed
    for t in range(r.steps):
        s = persist_step(w, r, L, ti, t, s, ne, packed)
        if (s[2] - s[2] != 0.0) if packed else (L.work.probs[0] != L.work.probs[0]):
            _diverged(L, ti, t, -1.0)
    return adult_end(r, L, ti, s, experts)


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def adulthood_task(w, L, ti, fill, row, experts):
    """Sec. III-C adulthood of lane ``L`` on task ``ti``. Experts are frozen and act without
    noise; each step see :func:`packed_step` (both selector traces on, the ``paper``
    preset) or :func:`plain_step`. With ``I_ACTOR_CACHE`` the motor commands come from
    :func:`adult_commands` (``fill`` patterns cached so far). Returns (patterns cached, next
    free trace row)."""
    ne = len(experts)
    r = adult_rules(w)
    if w.I[I_CONTROL] != 0:
        return adulthood_persist(w, r, L, ti, fill, row, experts)
    s = adult_begin(w, r, L, ti, fill, row, experts)
    if r.packed:
        for t in range(r.steps):
            s = packed_step(w, r, L, ti, t, s, ne)
            if s[2] - s[2] != 0.0:  # V(x') nan or inf: the selector is no longer finite
                _diverged(L, ti, t, -1.0)
    else:
        for t in range(r.steps):
            s = plain_step(w, r, L, ti, t, s, ne)
            if L.work.probs[0] != L.work.probs[0]:
                _diverged(L, ti, t, -1.0)
    return adult_end(r, L, ti, s, experts)


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def lifetime_kernel(w, L, experts):
    """A whole life of lane ``L`` (:class:`Lane`) in setting ``w`` (:class:`Setting`):
    childhood from ``L.start_pose``, then each task in order. Weights are updated in place
    (SU, su hold the last task's selector). Returns the number of trace rows written. The
    kernel allocates nothing (``L.work``: :func:`workspace`), so it runs without reference
    counting.

    ``experts`` is a tuple of N zeros or an array of N zeros (see :func:`experts_tag`): its
    length is the number of experts. For a tuple the length is part of its type, so that N
    gets its own compiled (and cached) kernel in which N is a constant, and the loops over
    experts inside every loop over the active inputs are unrolled; every array shares one
    kernel."""
    if w.I[I_FLAT] != 0:
        row = np.int64(0)
        for ti in range(w.tasks.shape[0]):
            row = flat_task(w, L, ti, row)
        return row
    row = childhood(w, L, experts)
    # np.int64, not a literal 0: typing the loop with a literal first would compile
    # adulthood_task twice, once for each type of ``fill``
    fill = np.int64(0)
    for ti in range(w.tasks.shape[0]):
        fill, row = adulthood_task(w, L, ti, fill, row, experts)
    return row


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def flat_task(w, L, ti, row):
    """The ECAL 2007 learning-only baseline on task ``ti``: one actor-critic (expert 0's actor
    and evaluator, new random weights U[-a, a] drawn input by input, turn then speed, then
    the evaluator) learns the task from its extrinsic reward alone. Each step: act with noise
    sigma_t (the childhood's linear schedule over the task's steps), move, reward, sense x',
    learn from x -> x' (:func:`expert_learn`, discount 0 after a success; no learning across
    a timeout's jump). Returns the next free trace row."""
    P, rng, work = w.P, L.rng, L.work
    r = adult_rules(w)
    A, V = L.A, L.V
    init = P[P_E_INIT]
    for i in range(A.shape[0]):
        A[i, 0] = rng.uniform(-init, init)
        A[i, 1] = rng.uniform(-init, init)
    for i in range(V.shape[0]):
        V[i, 0] = rng.uniform(-init, init)
    A[A.shape[0] - 1, 1] += P[P_E_SPEED_BIAS]
    task = w.tasks[ti]
    pose = work.pose
    pose[0] = task[0]
    pose[1] = task[1]
    set_heading(pose, task[2])
    cur, nxt = work.bufs[0], work.bufs[1]
    n_cur, _ = _sense_next(w, r, L, cur)
    y, a = work.y, work.a
    sigma0, sigma1 = P[P_NOISE_START], P[P_NOISE_END]
    gamma, lr_c, lr_a, rule = P[P_E_GAMMA], P[P_E_LR_CRITIC], P[P_E_LR_ACTOR], w.I[I_ACTOR_RULE]
    since = total = successes = 0
    for t in range(r.steps):
        sigma = sigma0 + (sigma1 - sigma0) * t / r.steps
        expert_act(A, L.EH, 0, cur, n_cur, sigma, y, a, rng)
        if r.every > 0 and t % r.every == 0:
            row = _record(L.trace, row, ti, t, pose, 0, np.nan, total)
        turn, dist = motor(P, a, rng)
        move(pose, turn, dist, P[P_ARENA], P[P_MARGIN], rng)
        reward, done, cut, since, total, successes = _outcome(w, r, L, ti, t, since, total,
                                                              successes)
        n_nxt, _ = _sense_next(w, r, L, nxt)
        if not cut:
            s = expert_learn(A, V, L.EH, 0, cur, n_cur, nxt, n_nxt, a, y, reward,
                             0.0 if done else gamma, lr_c, lr_a, rule)
            if s - s != 0.0:
                _diverged(L, ti, t, 0.0)
        L.stats[0, 0] += 1.0
        cur, nxt = nxt, cur
        n_cur = n_nxt
    L.successes[ti] = successes
    return row


# --- other users of the kernel's functions (kept in this file: numba's cache keys a cached
# function on its own file only, so a cached caller elsewhere would keep running the old code
# of what it inlines from here after this file changes) ---


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def drive_alone(P, raster, ahead, lateral, starts, A, EH, k, colour, steps, rng, active, work,
                out):
    """For each start (x, y, heading, segment direction, exit progress) let expert k drive
    ``steps`` steps; out[i] = (traversal steps, of which with ``colour`` in view, traversal
    distance, steps with ``colour`` in view, distance), the traversal ending when the progress
    along the segment direction reaches the exit progress. For
    :func:`evoimrl.lifetime.diagnostics.expert_skill`."""
    y, a, pose = work.y, work.a, work.pose
    for i in range(starts.shape[0]):
        pose[0] = starts[i, 0]
        pose[1] = starts[i, 1]
        set_heading(pose, starts[i, 2])
        ux = math.cos(starts[i, 3])
        uy = math.sin(starts[i, 3])
        seen = 0.0
        dist_sum = 0.0
        traversing = True
        for t in range(steps):
            if traversing and ((pose[0] - starts[i, 0]) * ux + (pose[1] - starts[i, 1]) * uy
                               >= starts[i, 4]):
                traversing = False
                out[i, 0] = t
                out[i, 1] = seen
                out[i, 2] = dist_sum
            n = sense(pose, raster, P[P_INV_RES], P[P_PAD], ahead, lateral, active,
                      0.0, rng)
            for j in range(n):
                if np.int64(active[j]) % 3 == colour:
                    seen += 1.0
                    break
            expert_act(A, EH, k, active, n, 0.0, y, a, rng)
            turn = (2.0 * a[0] - 1.0) * P[P_MAX_TURN]
            d = a[1] * P[P_MAX_SPEED]
            x0 = pose[0]
            y0 = pose[1]
            move(pose, turn, d, P[P_ARENA], P[P_MARGIN], rng)
            dist_sum += math.hypot(pose[0] - x0, pose[1] - y0)
        if traversing:
            out[i, 0] = steps
            out[i, 1] = seen
            out[i, 2] = dist_sum
        out[i, 3] = seen
        out[i, 4] = dist_sum


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def world_step(P, raster, ahead, lateral, pose, action, task, active, rng):
    """One adult step of the lifetime kernel with an external action: motor mapping and noise,
    rotation then translation (wall rule), target check (then back to the start pose), new
    retina reading. The same compiled functions as :func:`adulthood_task`
    uses when it computes a command directly (its pattern cache turns the heading by
    rotation instead, equal to rounding). Returns (number of active inputs, reached the
    target)."""
    turn, dist = motor(P, action, rng)
    move(pose, turn, dist, P[P_ARENA], P[P_MARGIN], rng)
    dx = pose[0] - task[3]
    dy = pose[1] - task[4]
    success = dx * dx + dy * dy <= P[P_TARGET_R] * P[P_TARGET_R]
    if success:
        pose[0] = task[0]
        pose[1] = task[1]
        set_heading(pose, task[2])
    n = sense(pose, raster, P[P_INV_RES], P[P_PAD], ahead, lateral, active,
                P[P_SENSOR_NOISE], rng)
    return n, success


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def world_reset(P, raster, ahead, lateral, pose, task, active, rng):
    """Put the robot at the task's start and sense; returns the number of active inputs
    (:class:`evoimrl.envs.hexfloor.HexFloorEnv`)."""
    pose[0] = task[0]
    pose[1] = task[1]
    set_heading(pose, task[2])
    return sense(pose, raster, P[P_INV_RES], P[P_PAD], ahead, lateral, active,
                   P[P_SENSOR_NOISE], rng)


# --- four lifetimes in the lanes of vector instructions (run_lifetimes, jobs of 4) ---
# Four lives of one setting step their adulthood together (adult_lanes): what is the same
# arithmetic in every lane runs on lane-major arrays of 4 doubles in the intrinsics v_*
# below, each doing for the 4 lanes exactly the IEEE operations of the kernel's functions
# named in its docstring, in their order (the retina's sampling points too:
# v_retina_grid); what depends on a lane's own inputs (its list of active inputs, its
# pattern cache, its draws, its selector's rows) runs lane by lane with the kernel's
# functions. Each lane keeps its generator and arrays and draws in the order of its life
# alone, so each life is its life alone bit for bit (tests/test_lanes.py). Covered: the
# packed adult path with a retina of rows x columns (run.lanes_cover); docs/performance.md,
# "Four lifetimes in the lanes".
# Lane-major arrays (4 doubles each, lane l at offset + l), passed in (lanes_scratch): in D
# the pose, the logits z_j of the experts (at LN_Z + 4 j), the lazy-trace scalars,
# V(current); in E the probabilities pi_j (at 4 j); in T the moved pose, the reward, whether
# the target was reached, the new trace scales; in US each lane's update vector U and sums
# (lane l's 8 columns at LN_UU + 8 l and LN_SS + 8 l).
LN_X, LN_Y, LN_H, LN_C, LN_S, LN_Z = 0, 4, 8, 12, 16, 20
LN_CA, LN_BA, LN_CV, LN_BV, LN_V = 44, 48, 52, 56, 60
(LN_TURN, LN_DIST, LN_CT, LN_ST, LN_NH, LN_NC, LN_NS, LN_NX, LN_NY, LN_REW, LN_DONE, LN_NCA,
 LN_NCV) = range(0, 52, 4)  # (in T)
LN_UU, LN_SS = 0, 32  # (in US)
LN_TWO_PI = 2.0 * math.pi


def lanes_scratch():
    """The four lane-major scratch arrays of :func:`lifetime_lanes` (D, E, T, US)."""
    return tuple(np.zeros(STACK_SCRATCH) for _ in range(4))


_V4 = ir.VectorType(ir.DoubleType(), LANES)
LANES_EXPERTS = 3  # the number of experts the lanes cover (v_move loads 3 commands)
_I64 = ir.IntType(64)
_F64 = types.Array(types.float64, 1, "C")


def _lane_data(context, builder, aty, a):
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
    return ir.Constant(_V4, [ir.Constant(ir.DoubleType(), x)] * LANES)


def _broadcast(builder, x, vt):
    """A vector of type ``vt`` with the runtime scalar x in every lane."""
    v = builder.insert_element(ir.Constant(vt, ir.Undefined), x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(vt, ir.Undefined),
                                  ir.Constant(ir.VectorType(ir.IntType(32), LANES), [0] * LANES))


def _splat(builder, x):
    """A vector of the runtime double x in every lane."""
    return _broadcast(builder, x, _V4)


def _bits(builder, m):
    """The lanes of the <4 x i1> m as the bits of an int64 (lane l: bit l)."""
    return builder.zext(builder.bitcast(m, ir.IntType(LANES)), _I64)


def _transpose(builder, rows):
    """The 4 x 4 block ``rows`` (4 vectors) transposed."""
    i32v = ir.VectorType(ir.IntType(32), LANES)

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
        d, e = _lane_data(context, builder, D, args[0]), _lane_data(context, builder, E, args[1])
        z = [_vl(builder, d, LN_Z + 4 * j) for j in range(ne)]
        zmax = z[0]
        for j in range(1, ne):  # max(zmax, z_j): z_j if z_j > zmax (numba's max)
            zmax = builder.select(builder.fcmp_ordered(">", z[j], zmax), z[j], zmax)
        ex = [_exp_vector(builder, builder.fsub(z[j], zmax)) for j in range(ne)]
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
    ret = types.UniTuple(types.int64, LANES)

    def impl(context, builder, sig, args):
        e = _lane_data(context, builder, E, args[0])
        u = ir.Constant(_V4, ir.Undefined)
        for li in range(LANES):
            u = builder.insert_element(u, args[1 + li], ir.Constant(ir.IntType(32), li))
        acc = _c(0.0)
        lts = []
        for j in range(ne):
            acc = builder.fadd(acc, _vl(builder, e, 4 * j))
            lts.append(builder.fcmp_ordered("<", u, acc))
        iv = ir.VectorType(_I64, LANES)
        k = ir.Constant(iv, [ir.Constant(_I64, ne - 1)] * LANES)
        for j in reversed(range(ne)):
            k = builder.select(lts[j], ir.Constant(iv, [ir.Constant(_I64, j)] * LANES), k)
        return context.make_tuple(builder, ret, [builder.extract_element(
            k, ir.Constant(ir.IntType(32), li)) for li in range(LANES)])
    return ret(E, u0, u1, u2, u3, experts), impl


@intrinsic
def v_move(typingctx, D, T, size, margin, cmd0, cmd1, cmd2, cmd3):
    """:func:`kernels.move_turned` of every lane: lane l's command is the 4 doubles (turn,
    distance, cos, sin) of expert k in row ``slot`` of its pattern cache, ``cmd_l = (cvals,
    slot, k)``, or (0, 0, 1, 0) when the slot is negative (a command computed apart). The
    moved pose goes into T (LN_NH, LN_NC, LN_NS, LN_NX, LN_NY) and into D for the lanes that
    neither hit a wall nor need more than one turn of :func:`_wrap`; the caller finishes the
    others. Returns the bits of those that need more of _wrap (bit l) and of those that hit
    a wall (bit 4 + l)."""
    cmds = (cmd0, cmd1, cmd2, cmd3)
    if D != _F64 or T != _F64 or not all(
            isinstance(c, types.BaseTuple) and len(c) == 3 and isinstance(c[0], types.Array)
            and c[0].dtype == types.float64 and c[0].layout == "C" and c[0].ndim == 2
            and isinstance(c[1], types.Integer) and isinstance(c[2], types.Integer)
            for c in cmds):
        return None

    def impl(context, builder, sig, args):
        d, t = _lane_data(context, builder, D, args[0]), _lane_data(context, builder, T, args[1])
        lane_cmds = []
        for li in range(LANES):
            arr_ty = sig.args[4 + li][0]
            arr = builder.extract_value(args[4 + li], 0)
            off = builder.extract_value(args[4 + li], 1)
            k = builder.extract_value(args[4 + li], 2)
            zero = ir.Constant(off.type, 0)
            ok = builder.icmp_signed(">=", off, zero)
            safe = builder.select(ok, off, zero)
            # every expert's command of the pattern is loaded, then the chosen one selected:
            # the loads need only the slot, not the choice
            base = _row_pointer(context, builder, arr_ty, arr, safe)
            per = [_vl(builder, base, 4 * j) for j in range(LANES_EXPERTS)]
            v = per[LANES_EXPERTS - 1]
            for j in reversed(range(LANES_EXPERTS - 1)):
                v = builder.select(builder.icmp_signed("==", k, ir.Constant(k.type, j)),
                                   per[j], v)
            lane_cmds.append(builder.select(ok, v, _c4((0.0, 0.0, 1.0, 0.0))))
        turn, dist, ct, st = _transpose(builder, lane_cmds)
        two_pi = _c(LN_TWO_PI)
        h = builder.fadd(_vl(builder, d, LN_H), turn)
        # _wrap's two loops, one turn each: a lane that needs more (still >= 2 pi after the
        # subtraction, or still < 0 after the addition) is finished by _wrap itself
        h = builder.select(builder.fcmp_ordered(">=", h, two_pi), builder.fsub(h, two_pi), h)
        more = builder.fcmp_ordered(">=", h, two_pi)
        h = builder.select(builder.fcmp_ordered("<", h, _c(0.0)), builder.fadd(h, two_pi), h)
        more = builder.or_(more, builder.fcmp_ordered("<", h, _c(0.0)))
        c0, s0 = _vl(builder, d, LN_C), _vl(builder, d, LN_S)
        c = builder.fsub(builder.fmul(c0, ct), builder.fmul(s0, st))
        s = builder.fadd(builder.fmul(s0, ct), builder.fmul(c0, st))
        x0, y0 = _vl(builder, d, LN_X), _vl(builder, d, LN_Y)
        nx = builder.fadd(x0, builder.fmul(dist, c))
        ny = builder.fadd(y0, builder.fmul(dist, s))
        lo = _splat(builder, args[3])
        hi = _splat(builder, builder.fsub(args[2], args[3]))
        wall = builder.or_(builder.fcmp_ordered("<", nx, lo), builder.fcmp_ordered(">", nx, hi))
        wall = builder.or_(wall, builder.or_(builder.fcmp_ordered("<", ny, lo),
                                             builder.fcmp_ordered(">", ny, hi)))
        odd = builder.or_(more, wall)
        for v, off in ((h, LN_NH), (c, LN_NC), (s, LN_NS), (nx, LN_NX), (ny, LN_NY)):
            _vs(builder, v, t, off)
        for v, old, off in ((nx, x0, LN_X), (ny, y0, LN_Y), (h, None, LN_H), (c, c0, LN_C),
                            (s, s0, LN_S)):
            if old is None:
                old = _vl(builder, d, LN_H)
            _vs(builder, builder.select(odd, old, v), d, off)
        return builder.or_(_bits(builder, more),
                           builder.shl(_bits(builder, wall), ir.Constant(_I64, LANES)))
    return types.int64(D, T, size, margin, cmd0, cmd1, cmd2, cmd3), impl


@intrinsic
def v_outcome(typingctx, D, T, tx, ty, r2, reward):
    """:func:`kernels._outcome`'s test: T[LN_REW] and T[LN_DONE] of every lane; returns the bits
    of the lanes that reached the target."""
    if D != _F64 or T != _F64:
        return None

    def impl(context, builder, sig, args):
        d, t = _lane_data(context, builder, D, args[0]), _lane_data(context, builder, T, args[1])
        dx = builder.fsub(_vl(builder, d, LN_X), _splat(builder, args[2]))
        dy = builder.fsub(_vl(builder, d, LN_Y), _splat(builder, args[3]))
        d2 = builder.fadd(builder.fmul(dx, dx), builder.fmul(dy, dy))
        done = builder.fcmp_ordered("<=", d2, _splat(builder, args[4]))
        _vs(builder, builder.select(done, _splat(builder, args[5]), _c(0.0)), t, LN_REW)
        _vs(builder, builder.select(done, _c(1.0), _c(0.0)), t, LN_DONE)
        return _bits(builder, done)
    return types.int64(D, T, tx, ty, r2, reward), impl


@intrinsic
def v_scales(typingctx, D, T, decay_a, decay_v):
    """:func:`kernels._decayed_scale`'s new scales into T (LN_NCA, LN_NCV); returns the bits of
    the lanes where one falls below 1e-3 (a fold, then the caller finishes them)."""
    if D != _F64 or T != _F64:
        return None

    def impl(context, builder, sig, args):
        d, t = _lane_data(context, builder, D, args[0]), _lane_data(context, builder, T, args[1])
        ca = builder.fmul(_vl(builder, d, LN_CA), _splat(builder, args[2]))
        cv = builder.fmul(_vl(builder, d, LN_CV), _splat(builder, args[3]))
        _vs(builder, ca, t, LN_NCA)
        _vs(builder, cv, t, LN_NCV)
        low = builder.or_(builder.fcmp_ordered("<", ca, _c(1e-3)),
                          builder.fcmp_ordered("<", cv, _c(1e-3)))
        return _bits(builder, low)
    return types.int64(D, T, decay_a, decay_v), impl


@intrinsic
def v_update(typingctx, D, E, T, US, k0, k1, k2, k3, step, entropic, experts):
    """:func:`kernels.learn_and_score` up to its rows: the update vector U of every lane
    (expert k_l chosen), lane l's 8 columns at US[LN_UU + 8 l]."""
    ne = _ne(experts)
    if ne is None or 2 * ne + 2 != 8 or any(a != _F64 for a in (D, E, T, US)):
        return None

    def impl(context, builder, sig, args):
        d, e, t, us = (_lane_data(context, builder, _F64, a) for a in args[:4])
        kv = ir.Constant(ir.VectorType(_I64, LANES), ir.Undefined)
        for li in range(LANES):
            kv = builder.insert_element(kv, args[4 + li], ir.Constant(ir.IntType(32), li))
        pi = [_vl(builder, e, 4 * j) for j in range(ne)]
        z = [_vl(builder, d, LN_Z + 4 * j) for j in range(ne)]
        zbar = _c(0.0)
        for j in range(ne):
            zbar = builder.fadd(zbar, builder.fmul(pi[j], z[j]))
        ba, bv = _vl(builder, d, LN_BA), _vl(builder, d, LN_BV)
        ia = builder.fdiv(_c(1.0), _vl(builder, t, LN_NCA))
        neg_step = _splat(builder, builder.fneg(args[8]))
        cols = [None] * 8
        for j in range(ne):
            neg = builder.fneg(pi[j])
            chosen = builder.icmp_signed("==", kv, ir.Constant(ir.VectorType(_I64, LANES),
                                                              [ir.Constant(_I64, j)] * LANES))
            g = builder.select(chosen, builder.fadd(neg, _c(1.0)), neg)
            ent = builder.fmul(builder.fmul(neg_step, pi[j]), builder.fsub(z[j], zbar))
            ent = builder.select(builder.trunc(_splat_i1(builder, args[9]), ir.VectorType(
                ir.IntType(1), LANES)), ent, _c(0.0))
            g = builder.fmul(g, ia)
            cols[ne + j] = g
            cols[j] = builder.fsub(ent, builder.fmul(ba, g))
        gv = builder.fdiv(_c(1.0), _vl(builder, t, LN_NCV))
        cols[2 * ne] = builder.fmul(builder.fneg(bv), gv)
        cols[2 * ne + 1] = gv
        for blk in range(2):
            for li, v in enumerate(_transpose(builder, cols[4 * blk:4 * blk + 4])):
                _vs(builder, v, us, LN_UU + 8 * li + 4 * blk)
        return context.get_dummy_value()
    return types.none(D, E, T, US, k0, k1, k2, k3, step, entropic, experts), impl


def _splat_i1(builder, flag):
    """A vector of the boolean (i8 or i1) ``flag`` in every lane, as i8."""
    if flag.type != ir.IntType(8):
        flag = builder.zext(flag, ir.IntType(8))
    return _broadcast(builder, flag, ir.VectorType(ir.IntType(8), LANES))


@intrinsic
def v_learn(typingctx, D, T, US, learn, gamma, lr_actor, lr_critic, experts):
    """:func:`kernels.learn_and_score` after its rows (the lanes whose bit is set in
    ``learn``) or :func:`kernels.scores` (the others): the trace scalars, the next logits
    and LN_V(next) in D from the sums (lane l's 8 at US[LN_SS + 8 l]). Returns the bits of the
    lanes whose LN_V(next) is not finite."""
    ne = _ne(experts)
    if ne is None or 2 * ne + 2 != 8 or any(a != _F64 for a in (D, T, US)) or \
            not _integers(learn):
        return None

    def impl(context, builder, sig, args):
        d, t, us = (_lane_data(context, builder, _F64, a) for a in args[:3])
        learn_bits = context.cast(builder, args[3], sig.args[3], types.int64)
        cols = []
        for blk in range(2):
            cols += _transpose(builder, [_vl(builder, us, LN_SS + 8 * li + 4 * blk)
                                         for li in range(LANES)])
        bits = ir.Constant(ir.VectorType(_I64, LANES), [ir.Constant(_I64, 1 << li)
                                                     for li in range(LANES)])
        zeros = ir.Constant(ir.VectorType(_I64, LANES), [ir.Constant(_I64, 0)] * LANES)
        lv = builder.icmp_unsigned("!=", builder.and_(_splat_int(builder, learn_bits), bits),
                                   zeros)
        sw, se = cols[2 * ne], cols[2 * ne + 1]
        ba, bv = _vl(builder, d, LN_BA), _vl(builder, d, LN_BV)
        ca, cv = _vl(builder, t, LN_NCA), _vl(builder, t, LN_NCV)
        done = builder.fcmp_unordered("!=", _vl(builder, t, LN_DONE), _c(0.0))
        v_next = builder.select(done, _c(0.0), builder.fadd(sw, builder.fmul(bv, se)))
        delta = builder.fsub(builder.fadd(_vl(builder, t, LN_REW),
                                          builder.fmul(_splat(builder, args[4]), v_next)),
                             _vl(builder, d, LN_V))
        ba2 = builder.fadd(ba, builder.fmul(builder.fmul(_splat(builder, args[5]), delta), ca))
        bv2 = builder.fadd(bv, builder.fmul(builder.fmul(_splat(builder, args[6]), delta), cv))
        ba = builder.select(lv, ba2, ba)
        bv = builder.select(lv, bv2, bv)
        _vs(builder, ba, d, LN_BA)
        _vs(builder, bv, d, LN_BV)
        _vs(builder, builder.select(lv, ca, _vl(builder, d, LN_CA)), d, LN_CA)
        _vs(builder, builder.select(lv, cv, _vl(builder, d, LN_CV)), d, LN_CV)
        for j in range(ne):
            _vs(builder, builder.fadd(cols[j], builder.fmul(ba, cols[ne + j])), d, LN_Z + 4 * j)
        v = builder.fadd(sw, builder.fmul(bv, se))
        _vs(builder, v, d, LN_V)
        bad = builder.fcmp_unordered("!=", builder.fsub(v, v), _c(0.0))
        return _bits(builder, bad)
    return types.int64(D, T, US, learn, gamma, lr_actor, lr_critic, experts), impl


def _splat_int(builder, x):
    return _broadcast(builder, x, ir.VectorType(x.type, LANES))


@intrinsic
def row_add_at(typingctx, G, r, US, off, m):
    """G[r, :m] += US[off:off + m] (:func:`kernels.row_add` from an offset)."""
    if not (_contiguous(G, US, ndims=(2, 1)) and _integers(r, off, m)):
        return None

    def impl(context, builder, sig, args):
        src = builder.gep(_lane_data(context, builder, sig.args[2], args[2]), [args[3]])
        _vector_add(builder, _row_pointer(context, builder, sig.args[0], args[0], args[1]),
                      src, args[4])
        return context.get_dummy_value()
    return types.none(G, r, US, off, m), impl


@intrinsic
def sums_into(typingctx, US, off, G, active, n, experts):
    """:func:`kernels._sums` (the bias row, then the rows of ``active[:n]``, 4 columns per
    addition) kept in vector registers, stored once at US[off:off + 8]."""
    ne = _ne(experts)
    if ne is None or 2 * ne + 2 != 8 or not (_contiguous(US, G, ndims=(1, 2))
                                             and _integers(off, n)):
        return None
    if not (isinstance(active, types.Array) and active.ndim == 1
            and isinstance(active.dtype, types.Integer)):
        return None

    def impl(context, builder, sig, args):
        g_ty, a_ty = sig.args[2], sig.args[3]
        g = context.make_array(g_ty)(context, builder, args[2])
        rows = builder.extract_value(g.shape, 0)
        bias = _row_pointer(context, builder, g_ty, args[2], builder.sub(rows, ir.Constant(
            rows.type, 1)))
        acc = [cgutils.alloca_once_value(builder, _vl(builder, bias, 4 * q)) for q in range(2)]
        act = context.make_array(a_ty)(context, builder, args[3])
        with cgutils.for_range(builder, args[4]) as loop:
            r = builder.load(builder.gep(act.data, [loop.index]))
            if r.type.width < 64:
                r = builder.zext(r, _I64)
            row = _row_pointer(context, builder, g_ty, args[2], r)
            for q in range(2):
                builder.store(builder.fadd(builder.load(acc[q]), _vl(builder, row, 4 * q)),
                              acc[q])
        dst = builder.gep(_lane_data(context, builder, sig.args[0], args[0]), [args[1]])
        for q in range(2):
            _vs(builder, builder.load(acc[q]), dst, 4 * q)
        return context.get_dummy_value()
    return types.none(US, off, G, active, n, experts), impl


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _lane_pose_in(D, l, pose):
    """Lane l's pose (x, y, heading, cos, sin) from ``pose`` into the lane-major D."""
    D[LN_X + l] = pose[0]
    D[LN_Y + l] = pose[1]
    D[LN_H + l] = pose[2]
    D[LN_C + l] = pose[3]
    D[LN_S + l] = pose[4]


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _lane_pose_out(D, l, pose):
    pose[0] = D[LN_X + l]
    pose[1] = D[LN_Y + l]
    pose[2] = D[LN_H + l]
    pose[3] = D[LN_C + l]
    pose[4] = D[LN_S + l]


def _retina_guard(D, raster, ahead, lateral, scale, active):
    """Typing guard of :func:`v_retina` and :func:`v_retina_grid`."""
    return (_contiguous(D, ahead, lateral, ndims=(1, 1, 1))
            and _contiguous(raster, ndims=(2,), dtype=types.uint8)
            and _number_pairs(scale) and _integers(active))


def _retina_start(context, builder, sig, args):
    """What both retinas' loops read: the 4 lanes' poses in vectors (x, y, cos, sin), the
    scale (inv_res, pad) in vectors, the raster's row in bytes in a vector of 4 int32, each
    lane's liveness, each lane's pattern (0 so far, in a stack slot) and the raster, the
    points and their distances ahead and to the left as numba arrays."""
    iv = ir.VectorType(ir.IntType(32), LANES)
    d = _lane_data(context, builder, sig.args[0], args[0])
    ras = context.make_array(sig.args[1])(context, builder, args[1])
    ahd = context.make_array(sig.args[2])(context, builder, args[2])
    lat = context.make_array(sig.args[3])(context, builder, args[3])
    inv, pad = (context.cast(builder, v, t, types.float64) for v, t in zip(
        cgutils.unpack_tuple(builder, args[4], 2), sig.args[4], strict=True))
    pose = [_vl(builder, d, off) for off in (LN_X, LN_Y, LN_C, LN_S)]
    row = builder.trunc(cgutils.unpack_tuple(builder, ras.strides, 2)[0], ir.IntType(32))
    live = [builder.icmp_unsigned("!=", builder.and_(args[5], ir.Constant(
        args[5].type, 1 << li)), ir.Constant(args[5].type, 0)) for li in range(LANES)]
    keys = [cgutils.alloca_once_value(builder, ir.Constant(_I64, 0)) for _ in range(LANES)]
    return (pose, (_splat(builder, inv), _splat(builder, pad)), _broadcast(builder, row, iv),
            live, keys, ras, ahd, lat)


def _retina_point(builder, px, py, scale, vrow, j, live, keys, ras):
    """Point j of the 4 lanes at (px, py) (vectors): its cells' indices in vector
    instructions, then each live lane's cell loaded and its 3 bits put into its pattern."""
    i32 = ir.IntType(32)
    iv = ir.VectorType(i32, LANES)
    vinv, vpad = scale
    ix = builder.fptosi(builder.fadd(builder.fmul(px, vinv), vpad), iv)
    iy = builder.fptosi(builder.fadd(builder.fmul(py, vinv), vpad), iv)
    flat = builder.add(builder.mul(iy, vrow), ix)
    shift = builder.mul(j, ir.Constant(_I64, 3))
    for li in range(LANES):
        with builder.if_then(live[li], likely=True):
            at = builder.zext(builder.extract_element(flat, ir.Constant(i32, li)), _I64)
            cell = builder.zext(builder.load(builder.gep(ras.data, [at])), _I64)
            bits = builder.and_(cell, ir.Constant(_I64, 7))
            builder.store(builder.or_(builder.load(keys[li]), builder.shl(bits, shift)),
                          keys[li])


@intrinsic
def v_retina(typingctx, D, raster, ahead, lateral, scale, active):
    """:func:`retina_pattern` of the 4 lanes at their poses in D, in one lane-major pass:
    each sampling point's coordinates and cell indices for the 4 lanes in one vector (the
    same IEEE operations in the same order, so the same cells), then each live lane's cell
    (its bit set in ``active``; the others read no memory and get the pattern 0). ``scale`` =
    (inv_res, pad). Returns the 4 patterns. (The lanes' cells loaded by a vector gather
    instead took 1.12 times as long on this machine: docs/performance.md.)"""
    if not _retina_guard(D, raster, ahead, lateral, scale, active):
        return None

    def impl(context, builder, sig, args):
        (vx, vy, vc, vs), scale, vrow, live, keys, ras, ahd, lat = _retina_start(
            context, builder, sig, args)
        points = cgutils.unpack_tuple(builder, ahd.shape, 1)[0]
        with cgutils.for_range(builder, points) as loop:
            j = loop.index
            a = _splat(builder, builder.load(builder.gep(ahd.data, [j])))
            lt = _splat(builder, builder.load(builder.gep(lat.data, [j])))
            px = builder.fsub(builder.fadd(vx, builder.fmul(a, vc)), builder.fmul(lt, vs))
            py = builder.fadd(builder.fadd(vy, builder.fmul(a, vs)), builder.fmul(lt, vc))
            _retina_point(builder, px, py, scale, vrow, j, live, keys, ras)
        return context.make_tuple(builder, sig.return_type, [builder.load(k) for k in keys])
    return types.UniTuple(types.int64, LANES)(D, raster, ahead, lateral, scale, active), impl


# the most columns v_retina_grid keeps (a retina of at most 63 inputs has at most 21 points)
GRID_COLUMNS = 32


@intrinsic
def v_retina_grid(typingctx, D, raster, ahead, lateral, scale, active, ncols):
    """:func:`v_retina` of a retina whose points are a grid of rows x ``ncols`` columns (as
    :func:`evoimrl.world.robot.retina_points` makes them: ``ahead`` the rows' repeated,
    ``lateral`` the columns' tiled; 1 <= ncols <= GRID_COLUMNS, dividing the points): x + a c
    and y + a s once per row, l s and l c once per column, then each point's
    (x + a c) - l s and (y + a s) + l c, the same IEEE operations as v_retina's, so the same
    cells. :func:`evoimrl.lifetime.run.lanes_cover` lets only such a retina into the lanes."""
    if not (_retina_guard(D, raster, ahead, lateral, scale, active) and _integers(ncols)):
        return None

    def impl(context, builder, sig, args):
        (vx, vy, vc, vs), scale, vrow, live, keys, ras, ahd, lat = _retina_start(
            context, builder, sig, args)
        nc = context.cast(builder, args[6], sig.args[6], types.int64)
        # each column's l s and l c, the 4 lanes in one vector each
        ls = cgutils.alloca_once(builder, _V4, size=GRID_COLUMNS)
        lc = cgutils.alloca_once(builder, _V4, size=GRID_COLUMNS)
        with cgutils.for_range(builder, nc) as loop:
            lt = _splat(builder, builder.load(builder.gep(lat.data, [loop.index])))
            builder.store(builder.fmul(lt, vs), builder.gep(ls, [loop.index]))
            builder.store(builder.fmul(lt, vc), builder.gep(lc, [loop.index]))
        points = cgutils.unpack_tuple(builder, ahd.shape, 1)[0]
        with cgutils.for_range(builder, builder.sdiv(points, nc)) as rows:
            first = builder.mul(rows.index, nc)
            a = _splat(builder, builder.load(builder.gep(ahd.data, [first])))
            tx = builder.fadd(vx, builder.fmul(a, vc))
            ty = builder.fadd(vy, builder.fmul(a, vs))
            with cgutils.for_range(builder, nc) as cols:
                px = builder.fsub(tx, builder.load(builder.gep(ls, [cols.index])))
                py = builder.fadd(ty, builder.load(builder.gep(lc, [cols.index])))
                _retina_point(builder, px, py, scale, vrow, builder.add(first, cols.index),
                              live, keys, ras)
        return context.make_tuple(builder, sig.return_type, [builder.load(k) for k in keys])
    sig = types.UniTuple(types.int64, LANES)(D, raster, ahead, lateral, scale, active, ncols)
    return sig, impl


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: a new pattern is rare
def _lane_fill(w, L, key, cur, n_cur, fill, experts):
    work = L.work
    return adult_commands(w.P, L.A, L.EH, work.ckeys, work.cvals, fill, key, cur, n_cur,
                            work.y, work.a, L.rng, len(experts))


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _lane_slot(w, L, key, cur, n_cur, fill, experts):
    """:func:`kernels.adult_commands`: the probe in line, a new pattern by a call."""
    ckeys = L.work.ckeys
    mask = np.uint64(ckeys.shape[0] - 1)
    i = np.uint64((key * -7046029254386353131) >> 48) & mask
    while ckeys[i] != key:
        if ckeys[i] == -1:
            return _lane_fill(w, L, key, cur, n_cur, fill, experts)
        i = (i + np.uint64(1)) & mask
    prefetch_row(L.work.cvals, i)  # (read by v_move, after the choice)
    return np.int64(i), fill


# a call: the table full and a new pattern
@numba.njit(cache=True, _nrt=False, error_model="numpy")
def _lane_computed_move(w, L, D, l, k, cur, n_cur):
    """Lane l's move with a computed command (:func:`kernels._act_and_move`, slot -1)."""
    work = L.work
    pose = work.pose
    _lane_pose_out(D, l, pose)
    expert_act(L.A, L.EH, k, cur, n_cur, 0.0, work.y, work.a, L.rng)
    turn, dist = motor(w.P, work.a, L.rng)
    move(pose, turn, dist, w.P[P_ARENA], w.P[P_MARGIN], L.rng)
    _lane_pose_in(D, l, pose)


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: rare
def _lane_fold(L, D, l, which, clear, experts):
    """A fold of lane l's lazy traces (:func:`kernels._fold`): which 0 the actor's, 1 the
    evaluator's, 2 both (:func:`kernels.traces_end_packed`), the lane-major scalars synced."""
    ne = len(experts)
    ts, G = L.work.ts, L.work.G
    ts[TS_C_A], ts[TS_BETA_A], ts[TS_C_V], ts[TS_BETA_V] = D[LN_CA + l], D[LN_BA + l], \
        D[LN_CV + l], D[LN_BV + l]
    if which == 0:
        _fold(G, 0, G, ne, ne, ts, TS_C_A, TS_BETA_A, clear)
    elif which == 1:
        _fold(G, 2 * ne, G, 2 * ne + 1, 1, ts, TS_C_V, TS_BETA_V, clear)
    else:
        traces_end_packed(G, ts, ne)
    D[LN_CA + l], D[LN_BA + l], D[LN_CV + l], D[LN_BV + l] = ts[TS_C_A], ts[TS_BETA_A], \
        ts[TS_C_V], ts[TS_BETA_V]


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: rare
def _lane_wall(L, D, l):
    """Lane l hit a wall (:func:`kernels.move_turned`): it stays and turns randomly."""
    pose = L.work.pose
    set_heading(pose, _wrap(D[LN_H + l] + 2.0 * math.pi * L.rng.random() - math.pi))
    D[LN_H + l], D[LN_C + l], D[LN_S + l] = pose[2], pose[3], pose[4]


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: rare
def _lane_back_to_start(w, L, D, l, ti):
    task = w.tasks[ti]
    pose = L.work.pose
    set_heading(pose, task[2])
    pose[0] = task[0]
    pose[1] = task[1]
    _lane_pose_in(D, l, pose)
    L.decisions[ti, 1] += 1.0


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _lane_rows(L, US, l, cur, n_cur, nxt, n_nxt, learn, experts):
    """Lane l's rows: its U (US[LN_UU + 8 l:]) added to the bias row and the current input's
    rows when it learns, then the sums over the next input's rows into US[LN_SS + 8 l:]."""
    G = L.work.G
    m = 2 * len(experts) + 2
    if learn:
        row_add_at(G, G.shape[0] - 1, US, LN_UU + 8 * l, m)
        for i in range(n_cur):
            row_add_at(G, cur[i], US, LN_UU + 8 * l, m)
    sums_into(US, LN_SS + 8 * l, G, nxt, n_nxt, experts)


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def adult_lanes(w, lanes, ti, fills, rows, experts, D, E, T, US, active):
    """Task ``ti`` of the 4 lanes, step by step in lockstep (:func:`kernels.packed_step` in
    each). Only the lanes whose bit is set in ``active`` live: the others (places of a group
    of fewer than 4 lives) do none of a lane's own work, and what the lanes share computes
    values for them that nothing uses. Returns the patterns cached and the next trace row of
    each lane."""
    ne = len(experts)
    r = adult_rules(w)
    P = w.P
    L0, L1, L2, L3 = lanes
    s0 = adult_begin(w, r, L0, ti, fills[0], rows[0], experts)
    s1 = adult_begin(w, r, L1, ti, fills[1], rows[1], experts)
    s2 = adult_begin(w, r, L2, ti, fills[2], rows[2], experts)
    s3 = adult_begin(w, r, L3, ti, fills[3], rows[3], experts)
    for li in range(LANES):
        L = lanes[li]
        st = (s0, s1, s2, s3)[li]
        pose, ts, probs = L.work.pose, L.work.ts, L.work.probs
        _lane_pose_in(D, li, pose)
        for j in range(ne):
            D[LN_Z + 4 * j + li] = probs[j]
        D[LN_CA + li], D[LN_BA + li], D[LN_CV + li], D[LN_BV + li] = ts[TS_C_A], ts[TS_BETA_A], \
            ts[TS_C_V], ts[TS_BETA_V]
        D[LN_V + li] = st[2]
    n0, n1, n2, n3 = s0[0], s1[0], s2[0], s3[0]
    k0, k1, k2, k3 = s0[1], s1[1], s2[1], s3[1]  # (the patterns)
    sn0 = sn1 = sn2 = sn3 = np.int64(0)
    tot0, tot1, tot2, tot3 = s0[5], s1[5], s2[5], s3[5]
    suc0, suc1, suc2, suc3 = s0[6], s1[6], s2[6], s3[6]
    f0, f1, f2, f3 = s0[7], s1[7], s2[7], s3[7]
    p = 0
    a0, a1, a2, a3 = (active & 1) != 0, (active & 2) != 0, (active & 4) != 0, (active & 8) != 0
    ncols = w.I[I_RETINA_COLUMNS]
    pcg = w.I[I_PCG64]  # each lane's uniforms in line when its generator is numpy's PCG64
    fast0, fast1 = is_pcg64(L0.rng, pcg), is_pcg64(L1.rng, pcg)
    fast2, fast3 = is_pcg64(L2.rng, pcg), is_pcg64(L3.rng, pcg)
    task = w.tasks[ti]
    size, margin = P[P_ARENA], P[P_MARGIN]
    scale = (P[P_INV_RES], P[P_PAD])
    step = r.lr_actor * r.entropy
    entropic = r.policy == 1 and r.entropy > 0.0
    reward = P[P_ADULT_REWARD]
    decay_a = r.gamma * r.lam_a
    decay_v = r.gamma * r.lam_v
    for t in range(r.steps):
        c0, x0 = L0.work.bufs[p], L0.work.bufs[1 - p]
        c1, x1 = L1.work.bufs[p], L1.work.bufs[1 - p]
        c2, x2 = L2.work.bufs[p], L2.work.bufs[1 - p]
        c3, x3 = L3.work.bufs[p], L3.work.bufs[1 - p]
        # each lane's one uniform of the step, for its choice (nothing else in the step draws
        # before it, so drawn first: fewer values live across the calls)
        u0 = uniform(L0.rng, fast0) * 1.0 if a0 else 0.0
        u1 = uniform(L1.rng, fast1) * 1.0 if a1 else 0.0
        u2 = uniform(L2.rng, fast2) * 1.0 if a2 else 0.0
        u3 = uniform(L3.rng, fast3) * 1.0 if a3 else 0.0
        # the commands' slots (lane by lane)
        sl0 = sl1 = sl2 = sl3 = np.int64(-1)
        if a0:
            sl0, f0 = _lane_slot(w, L0, k0, c0, n0, f0, experts)
        if a1:
            sl1, f1 = _lane_slot(w, L1, k1, c1, n1, f1, experts)
        if a2:
            sl2, f2 = _lane_slot(w, L2, k2, c2, n2, f2, experts)
        if a3:
            sl3, f3 = _lane_slot(w, L3, k3, c3, n3, f3, experts)
        # the choice: softmax over the lanes' logits (kernels.choose, policy 1), the draws
        v_softmax(D, E, experts)
        e0, e1, e2, e3 = v_pick(E, u0, u1, u2, u3, experts)
        # the move in lanes (kernels.move_turned), each lane's command from its cache
        odd = v_move(D, T, size, margin, _lane_cmd(L0, sl0, e0), _lane_cmd(L1, sl1, e1),
                     _lane_cmd(L2, sl2, e2), _lane_cmd(L3, sl3, e3)) & (active * 17)
        if odd != 0:  # a wall, or a heading beyond one turn (then kernels._wrap's loops)
            for li in range(LANES):
                if (odd >> li) & 1:
                    T[LN_NH + li] = _wrap(T[LN_NH + li])
                if (odd >> li) & 17:
                    nx, ny = T[LN_NX + li], T[LN_NY + li]
                    if (odd >> (li + LANES)) & 1:
                        D[LN_H + li] = T[LN_NH + li]
                        _lane_wall(lanes[li], D, li)
                    else:
                        D[LN_X + li] = nx
                        D[LN_Y + li] = ny
                        D[LN_H + li] = T[LN_NH + li]
                        D[LN_C + li] = T[LN_NC + li]
                        D[LN_S + li] = T[LN_NS + li]
        if a0 and sl0 < 0:
            _lane_computed_move(w, L0, D, 0, e0, c0, n0)
        if a1 and sl1 < 0:
            _lane_computed_move(w, L1, D, 1, e1, c1, n1)
        if a2 and sl2 < 0:
            _lane_computed_move(w, L2, D, 2, e2, c2, n2)
        if a3 and sl3 < 0:
            _lane_computed_move(w, L3, D, 3, e3, c3, n3)
        # the outcome (kernels._outcome)
        hits = v_outcome(D, T, task[3], task[4], r.r2, reward) & active
        sn0 += 1
        sn1 += 1
        sn2 += 1
        sn3 += 1
        d0 = (hits & 1) != 0
        d1 = (hits & 2) != 0
        d2 = (hits & 4) != 0
        d3 = (hits & 8) != 0
        cut0 = a0 and (not d0) and r.timeout > 0 and sn0 >= r.timeout
        cut1 = a1 and (not d1) and r.timeout > 0 and sn1 >= r.timeout
        cut2 = a2 and (not d2) and r.timeout > 0 and sn2 >= r.timeout
        cut3 = a3 and (not d3) and r.timeout > 0 and sn3 >= r.timeout
        anycut = cut0 or cut1 or cut2 or cut3
        if hits != 0 or anycut:
            if d0:
                tot0, suc0 = _lane_success(r, L0, ti, t, tot0, suc0)
            if d1:
                tot1, suc1 = _lane_success(r, L1, ti, t, tot1, suc1)
            if d2:
                tot2, suc2 = _lane_success(r, L2, ti, t, tot2, suc2)
            if d3:
                tot3, suc3 = _lane_success(r, L3, ti, t, tot3, suc3)
            if d0 or cut0:
                sn0 = 0
                _lane_back_to_start(w, L0, D, 0, ti)
            if d1 or cut1:
                sn1 = 0
                _lane_back_to_start(w, L1, D, 1, ti)
            if d2 or cut2:
                sn2 = 0
                _lane_back_to_start(w, L2, D, 2, ti)
            if d3 or cut3:
                sn3 = 0
                _lane_back_to_start(w, L3, D, 3, ti)
        learn = ((0 if cut0 else 1) | (0 if cut1 else 2) | (0 if cut2 else 4)
                 | (0 if cut3 else 8)) & active
        # the next input: the retina in lanes, the list of active inputs lane by lane
        k0, k1, k2, k3 = v_retina_grid(D, w.raster, w.ahead, w.lateral, scale, active,
                                       ncols)
        m0 = pattern_inputs(k0, x0) if a0 else 0
        m1 = pattern_inputs(k1, x1) if a1 else 0
        m2 = pattern_inputs(k2, x2) if a2 else 0
        m3 = pattern_inputs(k3, x3) if a3 else 0
        # the selector's update (kernels.learn_and_score), its scalars in lanes; a cut lane
        # only scores (kernels.scores). The traces' new scales (kernels._decayed_scale):
        low = v_scales(D, T, decay_a, decay_v) & learn
        if low != 0:  # below 1e-3 a learning lane folds the trace in, and its scale restarts
            for li in range(LANES):
                if (low >> li) & 1:
                    if T[LN_NCA + li] < 1e-3:
                        D[LN_CA + li] = T[LN_NCA + li]
                        _lane_fold(lanes[li], D, li, 0, False, experts)
                        T[LN_NCA + li] = 1.0
                    if T[LN_NCV + li] < 1e-3:
                        D[LN_CV + li] = T[LN_NCV + li]
                        _lane_fold(lanes[li], D, li, 1, False, experts)
                        T[LN_NCV + li] = 1.0
        v_update(D, E, T, US, e0, e1, e2, e3, step, entropic, experts)
        if a0:
            _lane_rows(L0, US, 0, c0, n0, x0, m0, not cut0, experts)
        if a1:
            _lane_rows(L1, US, 1, c1, n1, x1, m1, not cut1, experts)
        if a2:
            _lane_rows(L2, US, 2, c2, n2, x2, m2, not cut2, experts)
        if a3:
            _lane_rows(L3, US, 3, c3, n3, x3, m3, not cut3, experts)
        bad = v_learn(D, T, US, learn, r.gamma, r.lr_actor, r.lr_critic, experts) & active
        if hits != 0 or anycut:  # the traces end (kernels.traces_end_packed)
            if d0 or cut0:
                _lane_fold(L0, D, 0, 2, True, experts)
            if d1 or cut1:
                _lane_fold(L1, D, 1, 2, True, experts)
            if d2 or cut2:
                _lane_fold(L2, D, 2, 2, True, experts)
            if d3 or cut3:
                _lane_fold(L3, D, 3, 2, True, experts)
        if bad != 0:
            for li in range(LANES):
                if (bad >> li) & 1:
                    _diverged(lanes[li], ti, t, -1.0)
        n0, n1, n2, n3 = m0, m1, m2, m3
        p = 1 - p
    for li in range(LANES):
        L = lanes[li]
        ts = L.work.ts
        ts[TS_C_A], ts[TS_BETA_A], ts[TS_C_V], ts[TS_BETA_V] = D[LN_CA + li], \
            D[LN_BA + li], D[LN_CV + li], D[LN_BV + li]
        _lane_pose_out(D, li, L.work.pose)
    zero = np.int64(0)
    a0 = adult_end(r, L0, ti, (n0, k0, 0.0, zero, zero, tot0, suc0, f0, rows[0], zero), experts)
    a1 = adult_end(r, L1, ti, (n1, k1, 0.0, zero, zero, tot1, suc1, f1, rows[1], zero), experts)
    a2 = adult_end(r, L2, ti, (n2, k2, 0.0, zero, zero, tot2, suc2, f2, rows[2], zero), experts)
    a3 = adult_end(r, L3, ti, (n3, k3, 0.0, zero, zero, tot3, suc3, f3, rows[3], zero), experts)
    return (a0[0], a1[0], a2[0], a3[0]), (a0[1], a1[1], a2[1], a3[1])


@numba.njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _lane_cmd(L, slot, k):
    """Where lane L's command of expert k is in its pattern cache (:func:`v_move`)."""
    return L.work.cvals, slot, k


@numba.njit(cache=True, _nrt=False, error_model="numpy")  # a call: rare
def _lane_success(r, L, ti, t, total, successes):
    total += 1
    if t >= r.window_start:
        successes += 1
    L.curves[ti, t // r.cbin] += 1.0
    return total, successes


@numba.njit(cache=True, _nrt=False, error_model="numpy")
def lifetime_lanes(w, lanes, experts, D, E, T, US, active):
    """:func:`lifetime_kernel` of the four lanes ``lanes`` (a tuple of 4 :class:`Lane`),
    their childhoods one after the other, then each task's adulthood in lanes
    (:func:`adult_lanes`). Only the lanes whose bit is set in ``active`` live: a group of
    fewer than 4 lives fills the other places with a spare lane (each task still starts
    and ends on it, so its arrays change). Only for a setting
    :func:`evoimrl.lifetime.run.lanes_cover` accepts (:func:`lanes_cover`, and a retina of
    rows x columns that :func:`v_retina_grid` reads), with the number of experts a constant
    (a tuple ``experts``). Returns each lane's number of trace rows."""
    zero = np.int64(0)
    r0 = childhood(w, lanes[0], experts) if active & 1 else zero
    r1 = childhood(w, lanes[1], experts) if active & 2 else zero
    r2 = childhood(w, lanes[2], experts) if active & 4 else zero
    r3 = childhood(w, lanes[3], experts) if active & 8 else zero
    fills = (zero, zero, zero, zero)
    rows = (r0, r1, r2, r3)
    for ti in range(w.tasks.shape[0]):
        fills, rows = adult_lanes(w, lanes, ti, fills, rows, experts, D, E, T, US, active)
    return rows


def lanes_cover(P, I, n_inputs, n_children, n_experts, specialised=SPECIALISED):
    """Whether four lives of the setting with parameters ``P``, ``I`` can step their
    adulthood in lanes: the packed selector (both traces on, no hidden layer) with the
    softmax policy, a choice every step, the pattern cache (no motor noise), no sensor noise
    or dynamic noise region, no trace, at most 63 inputs, the hierarchy (not the flat
    baseline), no sub-selectors, 3 experts with their own kernel, and a number of the
    retina's columns (``I[I_RETINA_COLUMNS]``) that :func:`v_retina_grid` can keep and that
    divides its points (that the points are that grid, :func:`evoimrl.lifetime.run.retina_grid`
    checks)."""
    return (P[P_S_ACTOR_TRACE] > 0.0 and P[P_S_CRITIC_TRACE] > 0.0 and I[I_S_HIDDEN] == 0
            and I[I_SELECTOR_POLICY] == 1 and I[I_CONTROL] == 0 and I[I_ACTOR_CACHE] != 0
            and P[P_SENSOR_NOISE] == 0.0 and I[I_REGION_DYNAMIC] == 0
            and I[I_TRACE_EVERY] == 0 and I[I_ADULT_REQUIRES_REPEAT] == 0 and I[I_FLAT] == 0
            and n_inputs <= 63 and n_children == n_experts == LANES_EXPERTS
            and LANES_EXPERTS in specialised
            and 1 <= I[I_RETINA_COLUMNS] <= GRID_COLUMNS
            and (n_inputs // 3) % I[I_RETINA_COLUMNS] == 0)
