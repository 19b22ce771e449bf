"""The kernel's fast paths agree with the plain functions they replace: the adult pattern cache,
turning by rotation, the fused selector update on the packed selector, the input bit mask,
and the childhood's fused steps."""

import math

import numba
import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.run import kernel_params
from evoimrl.world.world import build_world

D = 37  # 36 inputs + bias


def _active(rng, k):
    idx = np.sort(rng.choice(D - 1, size=k, replace=False))
    buf = np.zeros(D + 3, dtype=np.int64)
    buf[:k] = idx
    return buf, k


def _key(active, n):
    return int(sum(1 << int(i) for i in active[:n]))


def test_sense_key_is_the_bit_mask_of_the_active_inputs():
    cfg = load_config("paper")
    world = build_world(cfg.world, cfg.robot)
    P, _ = kernel_params(cfg)
    rng = np.random.default_rng(0)
    active = np.zeros(D + 3, dtype=np.int64)
    seen = set()
    for _ in range(300):
        h = rng.uniform(0, 2 * math.pi)
        pose = np.array([rng.uniform(20, 220), rng.uniform(20, 220), h, math.cos(h), math.sin(h)])
        n, key = K.sense_key(pose, world.raster, P[K.P_INV_RES], P[K.P_PAD], world.ahead,
                             world.lateral, active, 0.0, rng)
        assert key == _key(active, n)
        assert n == K.sense(pose, world.raster, P[K.P_INV_RES], P[K.P_PAD], world.ahead,
                            world.lateral, active, 0.0, rng)
        seen.add(n)
    assert max(seen) > 0  # the robot saw trails: the comparison is not vacuous


@pytest.mark.parametrize("retina", [
    (),  # 2 x 6 points, 36 inputs: the pattern (vector arithmetic), then its set bits
    ("robot.retina_columns=[10.0, 6.0, 2.0, -2.0, -6.0]",),  # 10 points: a scalar remainder
    ("robot.retina_rows=[16.0, 19.0, 22.0, 25.0]",)])  # 24 points, 72 inputs: branch-free
def test_sense_reads_the_retina_of_the_plain_world_in_input_order(retina):
    from evoimrl.world.robot import read_retina

    cfg = load_config("paper", overrides=list(retina))
    world = build_world(cfg.world, cfg.robot)
    P, _ = kernel_params(cfg)
    rng = np.random.default_rng(1)
    active = np.zeros(cfg.robot.n_inputs + 4, dtype=np.uint64)
    lit = 0
    for _ in range(300):
        h = rng.uniform(0, 2 * math.pi)
        x, y = rng.uniform(30, 210, size=2)
        pose = np.array([x, y, h, math.cos(h), math.sin(h)])
        n = K.sense(pose, world.raster, P[K.P_INV_RES], P[K.P_PAD], world.ahead,
                    world.lateral, active, 0.0, rng)
        want = np.flatnonzero(read_retina(world.floor, cfg.robot, x, y, h))
        assert active[:n].tolist() == want.tolist()
        lit += n
    assert lit > 300  # trails were seen: the comparison is not vacuous


@pytest.mark.parametrize("ne", [1, 3])
def test_adult_commands_are_the_actors_commands_and_the_table_fills_safely(ne):
    cfg = load_config("paper")
    P, _ = kernel_params(cfg)
    rng = np.random.default_rng(1)
    A = rng.normal(size=(D, 2 * ne))
    EH = K.expert_layers(ne, D, 0)  # no hidden layer
    ckeys, cvals = K.actor_cache(ne)
    y, a = np.zeros(2), np.zeros(2)
    fill = 0
    slots = {}
    for _ in range(50):
        act, n = _active(rng, int(rng.integers(0, 9)))
        key = _key(act, n)
        slot, fill = K.adult_commands(P, A, EH, ckeys, cvals, fill, key, act, n, y, a, rng, ne)
        assert slot >= 0 and ckeys[slot] == key
        slots[key] = slot
        for k in range(ne):
            K.expert_act(A, EH, k, act, n, 0.0, y, a, rng)
            turn, dist = K.motor(P, a, rng)
            np.testing.assert_array_equal(cvals[slot, 4 * k:4 * k + 4],
                                          [turn, dist, math.cos(turn), math.sin(turn)])
    assert fill == len(slots)
    # a second lookup finds the same slot and stores nothing new
    for key, slot in slots.items():
        again, fill2 = K.adult_commands(P, A, EH, ckeys, cvals, fill, key, act, 0, y, a, rng, ne)
        assert (again, fill2) == (slot, fill)
    # a small table stops storing at 3/4 and reports -1 for a new pattern
    ckeys, cvals = np.full(8, -1, dtype=np.int64), np.zeros((8, 4 * ne))
    fill = 0
    for key in range(1, 7):
        slot, fill = K.adult_commands(P, A, EH, ckeys, cvals, fill, key, act, 0, y, a, rng, ne)
        assert slot >= 0
    assert fill == 6
    assert K.adult_commands(P, A, EH, ckeys, cvals, fill, 99, act, 0, y, a, rng, ne) == (-1, 6)
    assert K.adult_commands(P, A, EH, ckeys, cvals, fill, 3, act, 0, y, a, rng, ne)[0] >= 0


@pytest.mark.parametrize("x", [100.0, 224.0])  # free move, wall hit
def test_move_turned_matches_move(x):
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(100):
        h, turn, dist = rng.uniform(0, 2 * math.pi), rng.uniform(-0.5, 0.5), rng.uniform(0, 2)
        p1 = np.array([x, 100.0, h, math.cos(h), math.sin(h)])
        p2 = p1.copy()
        r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
        hit1 = K.move(p1, turn, dist, 240.0, 15.0, r1)
        hit2 = K.move_turned(p2, turn, math.cos(turn), math.sin(turn), dist, 240.0, 15.0, r2)
        assert hit1 == hit2
        hits += hit1
        np.testing.assert_allclose(p2, p1, atol=1e-12)
        assert r1.random() == r2.random()  # the same draws were made
    assert (hits > 0) == (x > 200)  # both cases happen


@pytest.mark.parametrize("x", [100.0, 224.0])  # free move, wall hit
def test_move_gives_the_cosine_and_sine_of_the_new_heading_exactly(x):
    """The compiled move's cosine and sine of its new heading are math.cos's and math.sin's,
    bit for bit, and a move is stopped exactly when its target is outside the walls."""
    rng = np.random.default_rng(6)
    hits = 0
    for _ in range(20_000):
        h, turn, dist = rng.uniform(0, 2 * math.pi), rng.uniform(-0.6, 0.6), rng.uniform(0, 2)
        p = np.array([x, 100.0, h, math.cos(h), math.sin(h)])
        hit = K.move(p, turn, dist, 240.0, 15.0, np.random.default_rng(1))
        assert p[3] == math.cos(p[2]) and p[4] == math.sin(p[2])
        h1 = K._wrap(h + turn)
        tx, ty = x + dist * math.cos(h1), 100.0 + dist * math.sin(h1)
        assert hit == (not (15.0 <= tx <= 225.0 and 15.0 <= ty <= 225.0))
        hits += hit
    assert (hits > 0) == (x > 200)  # both cases happen


def _values(W, E, beta, active, n):
    rows = np.r_[active[:n], D - 1]
    return (W[rows] + beta * E[rows]).sum(axis=0)


@pytest.mark.parametrize("policy", [0, 1])
@pytest.mark.parametrize("lam,entropy", [(0.7, 0.0), (0.3, 0.05), (0.99, 0.005)])
def test_learn_and_score_matches_selector_learn(policy, lam, entropy):
    """Ten transitions (one terminal; lambda 0.3 makes the lazy traces fold) give the same true
    weights, next logits and next evaluation on both paths: the plain one on SU, su, EU, eu,
    the fused one on the packed selector."""
    ne, gamma, lr_c, lr_a = 3, 0.99, 0.05, 0.2
    rng = np.random.default_rng(5)
    SU, su = rng.normal(size=(D, ne)), rng.normal(size=(D, 1))
    a = [SU.copy(), su.copy(), np.zeros((D, ne)), np.zeros((D, 1)), np.array([1.0, 0, 1, 0])]
    G, ts = K.packed_selector(ne, D), np.array([1.0, 0, 1, 0])
    K.pack_selector(SU, su, G, ne)
    grad_a = np.zeros(2 * ne + 5)
    probs_b = np.zeros(2 * ne + 5)
    cur, n_cur = _active(rng, 4)
    v_cur = K.scores(G, ts, cur, n_cur, probs_b, ne)
    for step in range(10):
        nxt, n_nxt = _active(rng, int(rng.integers(0, 8)))
        terminal = step == 6
        reward = 1.0 if terminal else 0.1 * rng.normal()
        # the choice on cur, the same on both paths
        probs_a = np.zeros(2 * ne + 5)
        K.select(a[0], a[2], a[4], cur, n_cur, policy, probs_a, np.random.default_rng(step), ne)
        k = K.choose(policy, ne, probs_b, np.random.default_rng(step))
        np.testing.assert_allclose(probs_b[:2 * ne], probs_a[:2 * ne], atol=1e-12)
        K.selector_learn(*a, cur, n_cur, nxt, n_nxt, probs_a, k, reward, terminal, gamma, lr_c,
                         lr_a, lam, lam, policy, entropy, grad_a, ne)
        v_cur = K.learn_and_score(G, ts, cur, n_cur, nxt, n_nxt, probs_b, k, reward, terminal,
                                  v_cur, gamma, lr_c, lr_a, lam, lam, policy, entropy, ne)
        # true weights agree
        np.testing.assert_allclose(G[:, :ne] + ts[1] * G[:, ne:2 * ne], a[0] + a[4][1] * a[2],
                                   atol=1e-12)
        np.testing.assert_allclose(G[:, 2 * ne] + ts[3] * G[:, 2 * ne + 1],
                                   (a[1] + a[4][3] * a[3])[:, 0], atol=1e-12)
        # the fused path's outputs on nxt are those of the updated weights
        np.testing.assert_allclose(probs_b[:ne], _values(a[0], a[2], a[4][1], nxt, n_nxt),
                                   atol=1e-12)
        assert math.isclose(v_cur, _values(a[1], a[3], a[4][3], nxt, n_nxt)[0], abs_tol=1e-12)
        if terminal:
            K.traces_end(*a)
            K.traces_end_packed(G, ts, ne)
            assert not G[:, ne:2 * ne].any() and not G[:, 2 * ne + 1].any()
        cur, n_cur = nxt, n_nxt
    K.traces_end(*a)
    K.traces_end_packed(G, ts, ne)
    SU_b, su_b = np.zeros((D, ne)), np.zeros((D, 1))
    K.unpack_selector(G, SU_b, su_b, ne)
    np.testing.assert_allclose(SU_b, a[0], atol=1e-12)
    np.testing.assert_allclose(su_b, a[1], atol=1e-12)
    assert np.abs(SU_b - SU).max() > 1e-3  # the weights moved


def test_pack_and_unpack_are_inverse_and_clear_the_traces():
    ne = 4
    rng = np.random.default_rng(0)
    SU, su = rng.normal(size=(D, ne)), rng.normal(size=(D, 1))
    G = rng.normal(size=(D, 2 * ne + 2))  # stale content is overwritten
    K.pack_selector(SU, su, G, ne)
    assert not G[:, ne:2 * ne].any() and not G[:, 2 * ne + 1].any()
    SU2, su2 = np.zeros_like(SU), np.zeros_like(su)
    K.unpack_selector(G, SU2, su2, ne)
    assert np.array_equal(SU2, SU) and np.array_equal(su2, su)


def test_the_stack_scratch_holds_the_largest_selector_the_config_allows():
    """``stack_scratch`` is not bounds-checked: it must hold the packed selector's 2 C + 2
    columns (and the choice's 2 C + 5 entries) for the most children C = experts plus
    sub-selectors that the config accepts."""
    from evoimrl.config import ConfigError

    load_config("paper", overrides=["experts.n_experts=32"])
    load_config("paper", overrides=["selector.sub_selectors=8"])
    for bad in ("experts.n_experts=33", "selector.sub_selectors=9"):
        with pytest.raises(ConfigError):
            load_config("paper", overrides=[bad])
    assert K.STACK_SCRATCH >= 2 * (32 + 8) + 5


def test_the_vector_intrinsics_add_rows_and_refuse_arrays_they_would_misread():
    import numba
    from numba.core.errors import TypingError

    @numba.njit
    def add(G, r, U, m):
        K.row_add(G, r, U, m)

    @numba.njit
    def acc(S, G, r, m):
        K.row_sum(S, G, r, m)

    rng = np.random.default_rng(2)
    G, U = rng.normal(size=(3, 10)), rng.normal(size=10)
    for m in (10, 8, 6, 3):  # whole vectors of 4 and the rest one by one
        want = G.copy()
        want[1, :m] += U[:m]
        add(G, 1, U, m)
        assert np.array_equal(G, want)
        S = rng.normal(size=10)
        before = S.copy()
        acc(S, G, 2, m)
        assert np.array_equal(S[:m], before[:m] + G[2, :m]) and np.array_equal(S[m:], before[m:])
    with pytest.raises(TypingError):
        add(G[:, ::2], 0, U, 4)  # not contiguous: the intrinsic would read the wrong numbers
    with pytest.raises(TypingError):
        acc(S, G.T, 0, 2)


def test_the_commands_prefetch_emits_two_prefetches_and_changes_nothing():
    import numba
    from numba.core.errors import TypingError

    @numba.njit
    def fetch(a, r):
        K.prefetch_row(a, r)
        return a[r, 0]

    cvals = np.arange(4 * 12, dtype=np.float64).reshape(4, 12)  # 96-byte rows, as 3 experts'
    before = cvals.copy()
    assert fetch(cvals, 3) == 36.0 and np.array_equal(cvals, before)
    asm = fetch.inspect_asm(fetch.signatures[0])
    assert asm.count("prefetcht0") == 2  # the row's first and last byte

    @numba.njit
    def hint(a, r):
        K.prefetch_row(a, r)

    with pytest.raises(TypingError):
        hint(cvals[:, ::2], 0)  # not contiguous: its rows are not where the hint would point
    with pytest.raises(TypingError):
        hint(cvals[0], 0)
    # the pattern cache's commands start on a cache line, so each 96-byte row spans two lines
    for ne in (3, 4, 7):
        keys, table = K.actor_cache(ne)
        assert table.ctypes.data % 64 == 0 and table.flags.c_contiguous
        assert table.shape == (K.CACHE_SLOTS, 4 * ne) and not table.any() and (keys == -1).all()


@numba.njit(cache=False)
def _uniforms(rng, address, n):
    """n pairs of uniforms: the first of each by kernels.uniform (in line when rng is
    numpy's PCG64 and ``address`` its next_double's), the second through numpy."""
    out = np.empty(2 * n)
    fast = K.is_pcg64(rng, address)
    for i in range(n):
        out[2 * i] = K.uniform(rng, fast)
        out[2 * i + 1] = rng.random()
    return out, fast


@pytest.mark.parametrize("seed", [0, 1, 2**63 + 5])
def test_uniforms_in_line_are_numpys_pcg64_stream(seed):
    """Uniforms drawn in line and through numpy interleave as numpy's one stream, from any
    state (a 32-bit draw left buffered in it too), and leave the generator in numpy's state."""
    if K.pcg64_address() == 0:
        pytest.skip("this numpy's PCG64 is not the one the kernel draws in line")
    ours, numpys = (np.random.Generator(np.random.PCG64(seed)) for _ in range(2))
    for g in (ours, numpys):
        g.integers(0, 7, dtype=np.uint32)  # (a buffered 32-bit half: not a double's)
    got, fast = _uniforms(ours, K.pcg64_address(), 2000)
    assert fast
    np.testing.assert_array_equal(got, numpys.random(4000))
    assert ours.bit_generator.state == numpys.bit_generator.state


@pytest.mark.parametrize("bit_generator", [np.random.Philox, np.random.MT19937,
                                           np.random.PCG64DXSM, np.random.PCG64])
def test_other_bit_generators_and_no_address_draw_through_numpy(bit_generator):
    address = 0 if bit_generator is np.random.PCG64 else K.pcg64_address()
    ours, numpys = (np.random.Generator(bit_generator(3)) for _ in range(2))
    got, fast = _uniforms(ours, address, 500)
    assert not fast
    np.testing.assert_array_equal(got, numpys.random(1000))


@numba.njit(cache=False)
def _normals(rng, address, n):
    """n normals by kernels.normal (its draws in line when rng is numpy's PCG64 and
    ``address`` its next_double's), each followed by a uniform in line."""
    out = np.empty(2 * n)
    fast = K.is_pcg64(rng, address)
    for i in range(n):
        out[2 * i] = K.normal(rng, fast)
        out[2 * i + 1] = K.uniform(rng, fast)
    return out, fast


@pytest.mark.parametrize("seed", [3, 4])
def test_normals_in_line_are_numpys_normals(seed):
    """kernels.normal with its draws in line gives numpy's normals (its ziggurat, the tail
    beyond its last step included) and leaves numpy's state; another bit generator's go
    through numba's own."""
    if K.pcg64_address() == 0 or not K.ZIGGURAT:
        pytest.skip("this numpy's PCG64 or numba's tables are not the ones the kernel uses")
    n = 300_000
    ours, numpys = (np.random.Generator(np.random.PCG64(seed)) for _ in range(2))
    got, fast = _normals(ours, K.pcg64_address(), n)
    assert fast
    want = np.empty(2 * n)
    for i in range(n):
        want[2 * i] = numpys.normal()
        want[2 * i + 1] = numpys.random()
    np.testing.assert_array_equal(got, want)
    assert ours.bit_generator.state == numpys.bit_generator.state
    assert (np.abs(got[0::2]) > 3.6541528853610088).sum() > 10  # the tail's draws were met
    other, again = (np.random.Generator(np.random.Philox(seed)) for _ in range(2))
    got, fast = _normals(other, K.pcg64_address(), 1000)
    assert not fast
    np.testing.assert_array_equal(got, [f() for _ in range(1000)
                                        for f in (again.normal, again.random)])


def test_the_settings_carry_this_processs_pcg64_address():
    """numpy's PCG64 here keeps its state as the intrinsics read it (pcg64_address checks
    it), so the settings carry the address of its next_double."""
    import ctypes
    import sys
    if sys.platform != "linux":
        pytest.skip("numpy's PCG64 layout is checked against the one of Linux builds")
    cfg = load_config("paper")
    _, I = kernel_params(cfg)  # noqa: E741
    bg = np.random.PCG64(1)
    assert I[K.I_PCG64] == K.pcg64_address() == ctypes.cast(
        bg.ctypes.next_double, ctypes.c_void_p).value != 0


def test_exp_in_line_and_in_vector_instructions_is_libms_exp_bit_for_bit():
    import numba
    from numba.core.errors import TypingError

    @numba.njit
    def vexp(a, m):
        K.exp_inplace(a, m)

    @numba.njit
    def libm(a):  # numba's math.exp: a call of the C library's exp
        for i in range(a.shape[0]):
            a[i] = math.exp(a[i])

    @numba.njit
    def one_by_one(a):
        for i in range(a.shape[0]):
            a[i] = K.exp_inline(a[i])

    def bits(x, m=None):
        a, b, c = x.copy(), x.copy(), x.copy()
        vexp(a, len(a) if m is None else m)
        libm(b)
        one_by_one(c)
        assert same(c, b)
        return a, b

    def same(a, b):
        nan = np.isnan(b)
        return (np.array_equal(np.isnan(a), nan)
                and np.array_equal(a[~nan].view(np.uint64), b[~nan].view(np.uint64)))

    rng = np.random.default_rng(3)
    # the algorithm in plain Python, each fused operation rounded once (exact rationals)
    x = np.concatenate([rng.uniform(-40.0, 0.0, 3000), rng.uniform(-511.0, 511.0, 3000),
                        rng.uniform(-1e-12, 1e-12, 500)])
    a = x.copy()
    vexp(a, len(a))
    assert np.array_equal(a, [_glibc_exp(v) for v in x])
    if not _libm_is_glibc_fma():
        pytest.skip("this machine's libm is not glibc's exp with fused multiply-adds")
    edges = [0.0, -0.0, 5e-324, -5e-324, 2.0 ** -54, -2.0 ** -54, 2.0 ** -55, 1e-17, 1.0, -1.0,
             -708.5, -745.1, -746.0, 709.7, 710.0, 511.999, -511.999, 512.0, -512.0, 1000.0,
             -1000.0, np.inf, -np.inf, np.nan]
    assert same(*bits(np.array(edges)))
    # the softmax's arguments (z - max z <= 0), wide ranges, and arbitrary bit patterns
    for x in (rng.uniform(-40.0, 0.0, 400_000), rng.normal(0.0, 3.0, 400_000),
              rng.uniform(-800.0, 800.0, 400_000),
              rng.integers(0, 2 ** 64, 400_000, dtype=np.uint64).view(np.float64)):
        assert same(*bits(x))
    # whole vectors and a last, partial one; the array past m is left as it was
    for m in range(10):
        x = rng.uniform(-5.0, 0.0, 12)
        a, b = bits(x, m)
        assert same(a[:m], b[:m]) and np.array_equal(a[m:], x[m:])
    # the table is glibc's: 2^(k/128) = H (1 + T)
    t = np.array(K.EXP_TABLE, dtype=np.uint64)
    k = np.arange(128)
    h = (t[1::2] + (k.astype(np.uint64) << np.uint64(45))).view(np.float64)
    assert np.allclose(h * (1.0 + t[0::2].view(np.float64)), 2.0 ** (k / 128), rtol=1e-15)
    with pytest.raises(TypingError):
        vexp(np.zeros((2, 4)), 4)  # a 2-d array: the intrinsic would read it as one row
    with pytest.raises(TypingError):
        one_by_one(np.zeros(3, dtype=np.float32))


def _fma(a, b, c):
    from fractions import Fraction

    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _glibc_exp(x):
    """glibc's exp (FMA variant) for |x| < 512 in plain Python: the kernel's algorithm."""
    import struct

    if abs(x) < 2.0 ** -54:
        return 1.0 + x
    kd = _fma(x, K.EXP_INV_LN2_N, K.EXP_SHIFT)
    ki = struct.unpack("<Q", struct.pack("<d", kd))[0]
    kd -= K.EXP_SHIFT
    r = _fma(kd, K.EXP_NEG_LN2_LO_N, _fma(kd, K.EXP_NEG_LN2_HI_N, x))
    i = 2 * (ki % 128)
    tail = struct.unpack("<d", struct.pack("<Q", K.EXP_TABLE[i]))[0]
    scale = struct.unpack("<d", struct.pack("<Q", (K.EXP_TABLE[i + 1] + (ki << 45)) % 2 ** 64))[0]
    c2, c3, c4, c5 = K.EXP_POLY
    r2 = r * r
    tmp = _fma(r2 * r2, _fma(r, c5, c4), _fma(_fma(r, c3, c2), r2, tail + r))
    return _fma(scale, tmp, scale)


def _libm_is_glibc_fma():
    """glibc 2.28 or later (its exp is this algorithm) on a processor with FMA and AVX2 (the
    variant it runs there)."""
    import platform
    from pathlib import Path

    lib, version = platform.libc_ver()
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return (lib == "glibc" and tuple(int(v) for v in version.split(".")[:2]) >= (2, 28)
            and "fma" in flags and "avx2" in flags)


def _same_lanes(a, b, variant):
    """Every array of lanes a and b (by its path) and their generators' states: the same."""
    from test_kernel_reference import _arrays  # tests/test_kernel_reference.py

    arrays_a, arrays_b = dict(_arrays(a)), dict(_arrays(b))
    assert arrays_a.keys() == arrays_b.keys()
    for path in arrays_a:
        assert np.array_equal(arrays_a[path], arrays_b[path], equal_nan=True), (variant, path)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


LIFE_VARIANTS = {
    "paper": [],
    "literal": None,
    "no-entropy": ["selector.entropy=0"],
    "prediction-error": ["selector.child_reward=prediction_error",
                         "experts.useless_reinforcers=1", "experts.useless_kind=random"],
    "competence-progress": ["selector.child_reward=competence_progress",
                            "experts.actor_rule=gaussian"],
    "surprise-corrected": ["selector.child_reward=surprise_corrected",
                           "world.noise_region=[0, 0, 140, 140]",
                           "world.noise_region_mode=dynamic"],
    "surprise-positive": ["selector.child_reward=surprise_positive", "robot.sensor_noise=0.05",
                          "robot.motor_noise_turn_deg=3.0"],
    "4-experts": ["experts.n_experts=4"],  # the kernel that reads N at run time
    "diverging": ["experts.lr_critic=1e6"],  # an expert's evaluator stops being finite
}


@pytest.mark.parametrize("variant", list(LIFE_VARIANTS))
def test_a_life_with_the_fused_childhood_steps_is_its_life_without_them(variant):
    """kernels.lifetime_kernel with the childhood's fused steps (kernels.child_select,
    child_learn_fused, child_act) and with I_CHILD_PLAIN (the separate functions every
    step): every array of the lane (weights, counts, curves, trace rows, the actors'
    snapshots, the divergence record), the generator's state and the rows, the same bits."""
    from evoimrl.genomes import random_genome
    from evoimrl.lifetime import run as R

    short = ["lifetime.childhood_steps_per_expert=4000", "lifetime.adulthood_steps_per_task=500",
             "lifetime.fitness_window=500", "lifetime.curve_bin=500"]
    extra = LIFE_VARIANTS[variant]
    cfg = (load_config("literal", overrides=short) if extra is None
           else load_config("paper", overrides=short + extra))
    world = build_world(cfg.world, cfg.robot)
    genome = random_genome(cfg, np.random.default_rng(8))
    lanes = []
    for plain in (0, 1):
        w = R._setting(cfg, world, 7, measures=True)  # trace rows and actor snapshots
        w.I[K.I_CHILD_PLAIN] = plain
        lane = R._prepare(cfg, world, genome, 12, 7, None, measures=True)
        rows = K.lifetime_kernel(w, lane, K.experts_tag(cfg.experts.n_experts))
        lanes.append((rows, lane))
    (rows_a, a), (rows_b, b) = lanes
    assert rows_a == rows_b > 0
    _same_lanes(a, b, variant)
    assert a.stats[:, 1].sum() > 1000  # learning steps: the fused ones ran
    assert a.child.snaps.shape[0] >= 2
    assert (a.child.diverged[0] == -1.0) == (variant == "diverging")  # in childhood
