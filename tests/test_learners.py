"""Each learning rule on a tiny hand-computed example, in the reference and in the kernel."""

import math

import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.learners.expert import expert_update, surprise
from evoimrl.learners.reinforcer import reinforcer_output
from evoimrl.learners.selector import actor_factor, choose, selector_update
from evoimrl.lifetime import kernels as K

# two inputs + bias; x_prev = [1, 0], x = [0, 1]
X_PREV, X = np.array([1.0, 0.0]), np.array([0.0, 1.0])
ACT_PREV, ACT = np.array([0, 0, 0], dtype=np.int64), np.array([1, 0, 0], dtype=np.int64)


def test_reinforcer_output_range_and_handcoded_values(literal):
    g = handcoded_genome(literal)
    x = np.zeros(36)
    assert math.isclose(reinforcer_output(g[0], x), 2 / (1 + math.exp(2)) - 1)  # ~ -0.76
    x[3 * 4 + 0] = 1  # one red point
    assert math.isclose(reinforcer_output(g[0], x), 2 / (1 + math.exp(-2)) - 1)  # ~ +0.76
    assert math.isclose(reinforcer_output(g[1], x), 2 / (1 + math.exp(2)) - 1)  # green expert
    assert g.shape == (3, 37) and g[2, 2] == 4.0 and g[2, 0] == 0.0 and g[2, -1] == -2.0


def test_expert_surprise_and_updates_by_hand():
    R = np.zeros(3)  # r = 2 sigmoid(0) - 1 = 0
    v = np.array([0.5, 1.0, 0.0])  # V(x_prev) = 0.5, V(x) = 1.0
    A = np.zeros((2, 3))
    y_prev, a_prev = np.array([0.5, 0.5]), np.array([0.7, 0.5])
    assert math.isclose(surprise(R, v, X_PREV, X, 0.9), 0.4)
    s = expert_update(R, A, v, X_PREV, X, a_prev, y_prev, 0.9, 0.009, 0.009, "literal")
    assert math.isclose(s, 0.4)
    np.testing.assert_allclose(v, [0.5 + 0.0036, 1.0, 0.0036])  # v += 0.009 * s * [1, 0, 1]
    # turn unit: (a - y) y (1 - y) = 0.2 * 0.25 = 0.05 -> += 0.009 * 0.4 * 0.05 = 1.8e-4
    np.testing.assert_allclose(A, [[1.8e-4, 0.0, 1.8e-4], [0.0, 0.0, 0.0]])
    A2, v2 = np.zeros((2, 3)), np.array([0.5, 1.0, 0.0])
    expert_update(R, A2, v2, X_PREV, X, a_prev, y_prev, 0.9, 0.009, 0.009, "gaussian")
    np.testing.assert_allclose(A2[0], [0.009 * 0.4 * 0.2, 0.0, 0.009 * 0.4 * 0.2])


def test_negative_surprise_moves_the_actor_away_from_the_action():
    R, v, A = np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros((2, 3))  # s = 0 + 0 - 1 = -1
    s = expert_update(R, A, v, X_PREV, X, np.array([0.9, 0.5]), np.array([0.5, 0.5]), 0.9,
                      0.1, 0.1, "literal")
    assert s == -1.0 and A[0, 0] < 0 and A[0, 2] < 0 and A[0, 1] == 0


@pytest.mark.parametrize("rule,code", [("literal", 0), ("gaussian", 1)])
def test_kernel_expert_learn_matches_hand_values(rule, code):
    # input-major (D, N): one expert, weights as in the hand example above
    R = np.zeros((3, 1))
    V = np.array([[0.5], [1.0], [0.0]])
    A = np.zeros((3, 2))
    r = K.reinforcement(R, 0, ACT, 1, 1, 0, False, np.random.default_rng(0))  # 2 sigmoid(0) - 1
    assert r == 0.0
    s = K.expert_learn(A, V, K.expert_layers(1, 3, 0), 0, ACT_PREV, 1, ACT, 1, np.array([0.7, 0.5]),
                       np.array([0.5, 0.5]), r, 0.9, 0.009, 0.009, code)
    assert math.isclose(s, 0.4)
    np.testing.assert_allclose(V[:, 0], [0.5036, 1.0, 0.0036])
    want = 1.8e-4 if rule == "literal" else 0.009 * 0.4 * 0.2
    np.testing.assert_allclose(A[:, 0], [want, 0.0, want])
    np.testing.assert_allclose(A[:, 1], 0.0)


def test_selector_literal_factor_and_choice():
    U = np.zeros((3, 3))  # p = sigmoid(0) = 0.5 for every expert
    out, prob = choose(U, X, "literal", 0.0)[1], None
    np.testing.assert_allclose(out, [0.5, 0.5, 0.5])
    assert choose(U, X, "literal", 0.0)[0] == 0
    assert choose(U, X, "literal", 0.5)[0] == 1  # u * sum p = 0.75 -> second third
    assert choose(U, X, "literal", 0.99)[0] == 2
    g = actor_factor(np.array([0.5, 0.2, 0.9]), 1, "literal")
    np.testing.assert_allclose(g, [0.0, 0.8 * 0.2 * 0.8, 0.0])  # (1 - p) p (1 - p)
    g = actor_factor(np.array([0.5, 0.3, 0.2]), 0, "softmax")
    np.testing.assert_allclose(g, [0.5, -0.3, -0.2])  # [j == k] - pi_j
    del prob


def test_selector_td_update_by_hand():
    U, u = np.zeros((3, 3)), np.array([0.2, 0.4, 0.0])  # V(x_prev) = 0.2, V(x) = 0.4
    EU, eu = np.zeros_like(U), np.zeros_like(u)
    out = np.array([0.5, 0.5, 0.5])
    d = selector_update(U, u, EU, eu, X_PREV, X, out, 2, 1.0, False, 0.99, 0.05, 0.05, 0.0, 0.0,
                        "literal")
    assert math.isclose(d, 1.0 + 0.99 * 0.4 - 0.2)
    np.testing.assert_allclose(u, [0.2 + 0.05 * d, 0.4, 0.05 * d])
    np.testing.assert_allclose(U[2], [0.05 * d * 0.125, 0.0, 0.05 * d * 0.125])
    np.testing.assert_allclose(U[:2], 0.0)
    # a success ends the episode: the value after it is 0
    U, u = np.zeros((3, 3)), np.array([0.2, 0.4, 0.0])
    d = selector_update(U, u, EU, eu, X_PREV, X, out, 2, 1.0, True, 0.99, 0.05, 0.05, 0.0, 0.0,
                        "literal")
    assert math.isclose(d, 1.0 - 0.2)


def test_selector_eligibility_traces_accumulate_and_decay():
    U, u = np.zeros((2, 3)), np.zeros(3)
    EU, eu = np.zeros_like(U), np.zeros_like(u)
    out = np.array([0.5, 0.5])
    # no reward, zero values: delta = 0, but the traces record x_prev
    selector_update(U, u, EU, eu, X_PREV, X, out, 0, 0.0, False, 0.5, 0.1, 0.1, 0.8, 0.6,
                    "softmax")
    np.testing.assert_allclose(EU, [[0.5, 0, 0.5], [-0.5, 0, -0.5]])
    np.testing.assert_allclose(eu, [1, 0, 1])
    np.testing.assert_allclose(U, 0.0)
    # reward 1 on the next transition: traces decay by gamma * lambda, then add x~ = [0, 1, 1]
    d = selector_update(U, u, EU, eu, X, X_PREV, out, 0, 1.0, False, 0.5, 0.1, 0.1, 0.8, 0.6,
                        "softmax")
    assert d == 1.0
    np.testing.assert_allclose(eu, [0.3, 1, 1.3])
    np.testing.assert_allclose(u, 0.1 * np.array([0.3, 1, 1.3]))
    np.testing.assert_allclose(EU[0], [0.2, 0.5, 0.7])
    np.testing.assert_allclose(U[0], 0.1 * np.array([0.2, 0.5, 0.7]))


@pytest.mark.parametrize("policy,lam", [(0, 0.0), (1, 0.0), (0, 0.7), (1, 0.7)])
def test_kernel_selector_learn_matches_reference(policy, lam):
    rng = np.random.default_rng(4)
    n, d = 3, 37
    U, u = rng.normal(size=(n, d)), rng.normal(size=d)
    EU, eu = rng.normal(size=(n, d)) * (lam > 0), rng.normal(size=d) * (lam > 0)
    prev = np.array([3, 7, 30] + [0] * 37, dtype=np.int64)
    cur = np.array([4, 7] + [0] * 38, dtype=np.int64)
    xp, xc = np.zeros(36), np.zeros(36)
    xp[[3, 7, 30]] = 1
    xc[[4, 7]] = 1
    out = np.array([0.6, 0.3, 0.1])
    name = ["literal", "softmax"][policy]
    Uk, uk, EUk, euk = U.T.copy(), u.reshape(d, 1).copy(), EU.T.copy(), eu.reshape(d, 1).copy()
    ts = np.array([1.0, 0.0, 1.0, 0.0])  # lazy traces: scale c, coefficient beta
    for step in range(3):  # several steps, so that the lazy trace bookkeeping is exercised
        dk = K.selector_learn(Uk, uk, EUk, euk, ts, prev, 3, cur, 2, out, 1, 0.3, False, 0.99,
                              0.05, 0.2, lam, lam, policy, 0.0, np.zeros(n + 5), n)
        dr = selector_update(U, u, EU, eu, xp, xc, out, 1, 0.3, False, 0.99, 0.05, 0.2, lam,
                             lam, name)
        assert math.isclose(dk, dr), step
        # true weights W + beta E, true traces c E
        np.testing.assert_allclose((Uk + ts[1] * EUk).T, U, atol=1e-12)
        np.testing.assert_allclose(uk[:, 0] + ts[3] * euk[:, 0], u, atol=1e-12)
        if lam > 0:
            np.testing.assert_allclose(ts[0] * EUk.T, EU, atol=1e-12)
            np.testing.assert_allclose(ts[2] * euk[:, 0], eu, atol=1e-12)
    K.traces_end(Uk, uk, EUk, euk, ts)  # folding makes the weights explicit
    np.testing.assert_allclose(Uk.T, U, atol=1e-12)
    assert ts.tolist() == [1.0, 0.0, 1.0, 0.0]


def test_selector_learns_to_prefer_a_rewarded_expert():
    """Sanity of the softmax rule: reward only after choosing expert 2 -> its share grows."""
    cfg = load_config("literal")
    del cfg
    rng = np.random.default_rng(0)
    U, u = np.zeros((3, 3)), np.zeros(3)
    EU, eu = np.zeros_like(U), np.zeros_like(u)
    for _ in range(2000):
        k, out = choose(U, X, "softmax", rng.random())
        selector_update(U, u, EU, eu, X, X, out, k, 1.0 if k == 2 else 0.0, True, 0.99, 0.1, 0.1,
                        0.0, 0.0, "softmax")
    _, out = choose(U, X, "softmax", 0.5)
    assert out[2] > 0.9


def test_follower_rule_needs_both_targets():
    from evoimrl.lifetime.diagnostics import followed_colours, is_follower

    assert is_follower(0.8, 1.5) and is_follower(1.0, 1.99)
    assert not is_follower(0.79, 2.0) and not is_follower(1.0, 1.49)
    table = np.array([[[1.0, 1.9], [0.7, 1.9], [0.9, 1.2]],
                      [[0.5, 0.5], [0.85, 1.6], [0.95, 1.5]]])
    assert followed_colours(table, 0) == [0] and followed_colours(table, 1) == [1, 2]


# --- the selector's childhood rewards (learners/intrinsic.py), by hand ---

def test_prediction_error_is_the_size_of_the_predictors_error_then_it_learns():
    from evoimrl.learners.intrinsic import prediction_error

    w = np.array([0.5, 0.0, 0.25])  # two inputs + bias
    x = np.array([1.0, 0.0])
    e = prediction_error(w, x, -0.5, 0.1)  # prediction 0.75, reward -0.5
    assert e == pytest.approx(1.25)
    np.testing.assert_allclose(w, [0.5 - 0.125, 0.0, 0.25 - 0.125])  # w += 0.1 (-1.25) x~
    assert prediction_error(w, x, 0.5, 0.0) == pytest.approx(0.0)  # now predicts 0.5


def test_competence_progress_is_fast_minus_slow_context_competence():
    from evoimrl.learners.intrinsic import competence_progress

    Cf, Cs = np.zeros((2, 5)), np.zeros((2, 5))
    Cf[1, 3], Cs[1, 3] = 2.0, 1.0  # competence of the next context
    # expert 1 in context 0 -> context 3, reward 0.5, gamma 0.9:
    # Cf[1, 0] = 0.5 (0.5 + 0.9 * 2) = 1.15, Cs[1, 0] = 0.1 (0.5 + 0.9 * 1) = 0.14
    g = competence_progress(Cf, Cs, 1, 0, 3, 0.5, 0.9, 0.5, 0.1)
    assert g == pytest.approx(1.15 - 0.14)
    assert Cf[1, 0] == pytest.approx(1.15) and Cs[1, 0] == pytest.approx(0.14)
    assert Cf[0].sum() == 0 and Cs[0].sum() == 0  # other experts untouched


def test_corrected_surprise_subtracts_the_running_mean():
    from evoimrl.learners.intrinsic import surprise_corrected

    B = np.zeros((1, 5))
    assert surprise_corrected(B, 0, 2, -0.8, 0.25) == pytest.approx(-0.8)
    assert B[0, 2] == pytest.approx(-0.2)
    assert surprise_corrected(B, 0, 2, -0.8, 0.25) == pytest.approx(-0.6)  # -0.8 - (-0.2)
    assert B[0, 2] == pytest.approx(-0.35)


def test_colour_context_of_bits():
    from evoimrl.world.robot import context_of_bits

    assert [context_of_bits(b) for b in (1, 2, 4, 0, 3, 5, 6, 7)] == [0, 1, 2, 3, 4, 4, 4, 4]


# --- reinforcer verdicts (model.md#reinforcer-verdicts) ---

def _patterns():
    from evoimrl.learners.reinforcer import colour_patterns

    return colour_patterns((17.0, 21.0), (10.0, 6.0, 2.0, -2.0, -6.0, -10.0), 6.0)


def test_colour_patterns_light_the_trail_under_the_axis():
    p = _patterns()
    assert np.flatnonzero(p["trail_green"]).tolist() == [3 * 2 + 1, 3 * 3 + 1, 3 * 8 + 1,
                                                         3 * 9 + 1]
    assert p["full_blue"].sum() == 12 and p["full_blue"][2::3].all() and p["none"].sum() == 0


def test_verdicts_of_hand_built_reinforcers():
    from evoimrl.learners.reinforcer import reinforcer_verdict

    p = _patterns()
    for c, name in enumerate(("red", "green", "blue")):
        w = np.zeros(37)
        w[c:36:3], w[-1] = 4.0, -2.0  # the hand-coded reinforcer of colour c
        assert reinforcer_verdict(w, p) == name
    both = np.zeros(37)
    both[0:36:3] = both[1:36:3] = 4.0  # red and green alike
    both[-1] = -2.0
    assert reinforcer_verdict(both, p) == "mixed"
    assert reinforcer_verdict(np.zeros(37), p) == "none"  # r = 0 everywhere
    weak = np.zeros(37)
    weak[2:36:3], weak[-1] = 0.05, 0.0  # prefers blue, by far less than the margin
    assert reinforcer_verdict(weak, p) == "none"
    averse = np.zeros(37)
    averse[0:36:3], averse[-1] = -4.0, 2.0  # punishes red, indifferent to the rest
    assert reinforcer_verdict(averse, p) == "none"


def test_a_specific_follower_beats_its_other_colours():
    from evoimrl.lifetime.diagnostics import follows_specifically

    follower = np.array([[[1.0, 1.9], [0.66, 1.9], [0.66, 1.9]]])
    straight = np.array([[[0.82, 1.99], [0.7, 1.99], [0.72, 1.99]]])  # passes the targets
    assert follows_specifically(follower, 0, 0) and not follows_specifically(follower, 0, 1)
    assert not follows_specifically(straight, 0, 0)  # 0.82 - 0.71 < 0.15


@pytest.mark.parametrize("mode,want", [
    ("surprise", -0.4),                      # s itself
    ("surprise_positive", 0.0),              # max(s, 0)
    ("surprise_corrected", -0.4 - 0.1),      # s - b, b = 0.1
    ("prediction_error", abs(0.5 - 0.3)),    # |r - w . x~|, w . x~ = 0.2 + 0.1
    # fast 0 + 0.5 (0.5 + 0.9 * 1 - 0) = 0.7, slow 1 + 0.1 (0.5 + 0.9 * 2 - 1) = 1.13
    ("competence_progress", 0.7 - 1.13),
])
def test_kernel_childhood_reward_by_hand(mode, want):
    """The compiled signals (kernels.child_signal) on one hand-made learning step: expert 0
    from context 1 to context 3, reinforcement r = 0.5, surprise s = -0.4, one active input."""
    from evoimrl.config import CHILD_REWARDS

    P = np.zeros(K.N_P)
    P[K.P_E_GAMMA], P[K.P_PROGRESS_FAST], P[K.P_PROGRESS_SLOW] = 0.9, 0.5, 0.1
    P[K.P_PREDICTOR_LR] = 0.5
    ch = K.childhood_space(1, 3, 10, 10, 0)
    ch.C[2, 0, 1] = 0.1  # surprise baseline of expert 0 in context 1
    ch.C[0, 0, 3], ch.C[1, 0, 3] = 1.0, 2.0  # fast and slow competence of the next context
    ch.C[1, 0, 1] = 1.0  # slow competence of this context (fast: 0)
    ch.Wp[0, 0], ch.Wp[2, 0] = 0.2, 0.1  # predictor: input 0 and bias
    prev = np.array([0, 0, 0, 0, 0, 0], dtype=np.int64)
    got = K.child_signal(P, CHILD_REWARDS[mode], ch, 0, 1, 3, prev, 1, 0.5, -0.4)
    assert got == pytest.approx(want)
    if mode == "prediction_error":  # w += 0.5 * e * x~ on the active input and the bias
        np.testing.assert_allclose(ch.Wp[:, 0], [0.2 + 0.1, 0.0, 0.1 + 0.1])
    if mode == "surprise_corrected":  # b += 0.1 (s - b)
        assert ch.C[2, 0, 1] == pytest.approx(0.1 + 0.1 * (-0.4 - 0.1))
