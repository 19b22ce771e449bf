"""The paper preset's deviations from the literal rules, each on a hand-computed example."""

import math

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.learners.selector import entropy_gradient, selector_update
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.run import as_generator, initial_state, run_lifetime
from evoimrl.world.world import build_world


def test_entropy_gradient_by_hand():
    pi = np.array([0.5, 0.25, 0.25])
    h = 0.5 * math.log(2) + 2 * 0.25 * math.log(4)  # entropy 1.0397
    want = [-0.5 * (math.log(0.5) + h), -0.25 * (math.log(0.25) + h),
            -0.25 * (math.log(0.25) + h)]
    np.testing.assert_allclose(entropy_gradient(pi), want)
    assert abs(entropy_gradient(pi).sum()) < 1e-15  # moves probability, not the logits' sum
    np.testing.assert_allclose(entropy_gradient(np.full(3, 1 / 3)), 0.0, atol=1e-15)  # maximum


def test_entropy_bonus_moves_the_choice_toward_uniform():
    U, u = np.zeros((3, 3)), np.zeros(3)
    U[0] = [0.0, 0.0, 2.0]  # expert 0 favoured by its bias
    x = np.array([0.0, 0.0])
    EU, eu = np.zeros_like(U), np.zeros_like(u)
    from evoimrl.learners.selector import choice_probabilities
    before = choice_probabilities(U, x, "softmax")[1]
    e2 = math.exp(2.0)
    pi = [e2 / (e2 + 2), 1 / (e2 + 2), 1 / (e2 + 2)]  # 0.7870, 0.1065, 0.1065
    np.testing.assert_allclose(before, pi)
    h = -sum(p * math.log(p) for p in pi)
    grad = [-p * (math.log(p) + h) for p in pi]  # dH/dz_j = -pi_j (log pi_j + H), by hand
    # zero TD error (no reward, zero values): only the entropy term acts, lr 0.1, weight 1
    selector_update(U, u, EU, eu, x, x, before, 1, 0.0, True, 0.99, 0.1, 0.1, 0.0, 0.0,
                    "softmax", entropy=1.0)
    after = choice_probabilities(U, x, "softmax")[1]
    assert after[0] < before[0] and after[1] > before[1]
    np.testing.assert_allclose(U[:, 2], [2.0 + 0.1 * grad[0], 0.1 * grad[1], 0.1 * grad[2]])
    np.testing.assert_allclose(U[:, :2], 0.0)  # inputs that were off are not touched


# --- selector.policy: softmax with its policy gradient against the literal delta rule ---

def _one_rewarded_step(policy, lr_actor=0.1, lr_critic=0.005):
    """Two experts, one input that is on (x~ = [1, 1]), zero weights, expert 0 chosen and
    rewarded 1 at a terminal step: the TD error is exactly 1."""
    from evoimrl.learners.selector import choice_probabilities

    U, u = np.zeros((2, 2)), np.zeros(2)
    x = np.array([1.0])
    out = choice_probabilities(U, x, policy)[0]
    delta = selector_update(U, u, np.zeros_like(U), np.zeros_like(u), x, x, out, 0, 1.0, True,
                            0.99, lr_critic, lr_actor, 0.0, 0.0, policy)
    return delta, U, u


def test_softmax_policy_gradient_by_hand():
    delta, U, u = _one_rewarded_step("softmax")
    assert delta == 1.0
    # pi = (0.5, 0.5); U_j += lr delta ([j == k] - pi_j) x~
    np.testing.assert_allclose(U, [[0.05, 0.05], [-0.05, -0.05]])
    np.testing.assert_allclose(u, [0.005, 0.005])  # u += lr_critic delta x~, lr_critic 0.005


def test_literal_delta_rule_by_hand():
    delta, U, u = _one_rewarded_step("literal", lr_critic=0.05)
    assert delta == 1.0
    # p = sigmoid(0) = 0.5; only the chosen unit: (1 - p) p (1 - p) = 0.125
    np.testing.assert_allclose(U, [[0.0125, 0.0125], [0.0, 0.0]])
    np.testing.assert_allclose(u, [0.05, 0.05])


# --- selector.actor_trace, selector.critic_trace: credit for the step before the reward ---

def test_eligibility_traces_credit_the_earlier_input_by_hand():
    from evoimrl.learners.selector import choice_probabilities

    lam, gamma, lr = 0.99, 0.99, 0.1
    U, u = np.zeros((2, 3)), np.zeros(3)
    EU, eu = np.zeros_like(U), np.zeros_like(u)
    a, b = np.array([1.0, 0.0]), np.array([0.0, 1.0])  # input 0 on, then input 1 on
    out = choice_probabilities(U, a, "softmax")[0]
    # step 1: a -> b, no reward, zero values: delta 0, the traces remember a
    assert selector_update(U, u, EU, eu, a, b, out, 0, 0.0, False, gamma, lr, lr, lam, lam,
                           "softmax") == 0.0
    # step 2: b -> target, reward 1, terminal: delta 1
    assert selector_update(U, u, EU, eu, b, b, out, 0, 1.0, True, gamma, lr, lr, lam, lam,
                           "softmax") == 1.0
    gl = gamma * lam  # 0.9801
    np.testing.assert_allclose(u, [lr * gl, lr * 1.0, lr * (gl + 1.0)])  # a, b, bias
    np.testing.assert_allclose(U[0], [lr * 0.5 * gl, lr * 0.5, lr * 0.5 * (gl + 1.0)])
    np.testing.assert_allclose(U[1], -U[0])
    # without traces the earlier input gets nothing
    U0, u0 = np.zeros((2, 3)), np.zeros(3)
    selector_update(U0, u0, EU, eu, b, b, out, 0, 1.0, True, gamma, lr, lr, 0.0, 0.0, "softmax")
    assert u0[0] == 0.0 and U0[0, 0] == 0.0


# --- experts.lr_actor, experts.noise_start ---

def test_expert_update_by_hand():
    from evoimrl.learners.expert import expert_update

    R = np.array([0.0, math.log(3.0)])  # r = 2 sigmoid(ln 3) - 1 = 2 * 0.75 - 1 = 0.5
    A, v = np.zeros((2, 2)), np.zeros(2)
    x = np.array([1.0])
    y, a = np.array([0.5, 0.5]), np.array([1.0, 0.5])  # turned more than the actor's mean
    s = expert_update(R, A, v, x, x, a, y, 0.9, 0.009, 0.03, "literal")
    assert math.isclose(s, 0.5)  # surprise = r + 0.9 * 0 - 0
    # A_o += lr_actor s (a_o - y_o) y_o (1 - y_o) x~: 0.03 * 0.5 * 0.5 * 0.25 = 0.001875
    np.testing.assert_allclose(A, [[0.001875, 0.001875], [0.0, 0.0]])
    np.testing.assert_allclose(v, [0.0045, 0.0045])  # v += 0.009 * 0.5 * x~


def test_action_noise_starts_at_noise_start_and_falls_linearly():
    import evoimrl.lifetime.reference as R
    from evoimrl.learners.expert import actor_output

    cfg = load_config("smoke", overrides=["experts.noise_start=0.15"])
    floor = build_world(cfg.world, cfg.robot).floor
    steps = cfg.childhood_steps
    for t, sigma in [(0, 0.15), (steps // 2, 0.075)]:
        init = initial_state(cfg, as_generator(1))
        st = R.ReferenceState(pose=init.pose.copy(), A=init.A.copy(), V=init.V.copy(),
                              SU=init.SU.copy(), su=init.su.copy())
        k, _ = R.childhood_step(cfg, floor, handcoded_genome(cfg), st, t, as_generator(5))
        draws = as_generator(5)
        draws.random()  # the choice of the expert (no sensor noise: no other draw before)
        noise = np.array([draws.normal(), draws.normal()])
        want = np.clip(st.y_prev + sigma * noise, 0.0, 1.0)
        np.testing.assert_allclose(st.a_prev, want)
        np.testing.assert_array_equal(st.y_prev, actor_output(init.A[k], st.x_prev))


def test_initial_speed_bias_is_added_to_the_translation_units_only():
    cfg = load_config("literal", overrides=["experts.init_speed_bias=5.0"])
    st = initial_state(cfg, as_generator(3))
    base = initial_state(load_config("literal"), as_generator(3))
    np.testing.assert_allclose(st.A[:, 1, -1], base.A[:, 1, -1] + 5.0)
    np.testing.assert_array_equal(st.A[:, 0, :], base.A[:, 0, :])
    np.testing.assert_array_equal(st.A[:, 1, :-1], base.A[:, 1, :-1])
    np.testing.assert_array_equal(st.pose, base.pose)  # the same draws


def test_adult_timeout_puts_the_robot_back_at_the_start():
    # literal experts barely move: no success in 7 steps, so every 7th step resets the pose
    cfg = load_config("smoke", overrides=["lifetime.adult_timeout=7",
                                          "experts.init_speed_bias=5.0"])
    res = run_lifetime(cfg, handcoded_genome(cfg), 2, trace_every=1)
    task = build_world(cfg.world, cfg.robot).tasks[0]
    rows = res.trace[res.trace[:, K.T_PHASE] == 0]
    starts = np.hypot(rows[:, K.T_X] - task.start[0], rows[:, K.T_Y] - task.start[1]) < 1e-9
    assert starts[0]
    assert rows[:, K.T_SUCCESS].max() == 0  # no success: every start comes from the timeout
    np.testing.assert_array_equal(np.flatnonzero(starts)[:5], [0, 7, 14, 21, 28])


def test_child_reward_scale_scales_the_selectors_childhood_reward(monkeypatch):
    """The selector's childhood reward is child_reward_scale x the chosen expert's surprise."""
    import evoimrl.lifetime.reference as R

    cfg = load_config("smoke", overrides=["selector.child_reward_scale=0.25"])
    seen = []
    real = R.selector_update

    def spy(*args, **kwargs):
        seen.append(args[8])  # the reward argument
        return real(*args, **kwargs)

    monkeypatch.setattr(R, "selector_update", spy)
    init = initial_state(cfg, as_generator(1))
    st = R.ReferenceState(pose=init.pose.copy(), A=init.A.copy(), V=init.V.copy(),
                          SU=init.SU.copy(), su=init.su.copy())
    floor = build_world(cfg.world, cfg.robot).floor
    rng = as_generator(2)
    surprises = []
    for t in range(300):
        k, s = R.childhood_step(cfg, floor, handcoded_genome(cfg), st, t, rng)
        if not math.isnan(s):
            surprises.append(s)
    assert len(seen) == len(surprises) > 10
    np.testing.assert_allclose(seen, 0.25 * np.array(surprises))


def test_childhood_traces_off_means_no_traces_in_childhood_only(monkeypatch):
    """selector.childhood_traces = false: the selector's childhood updates get trace decay 0
    (plain TD), its adult updates the configured traces."""
    import evoimrl.lifetime.reference as R

    cfg = load_config("smoke", overrides=["selector.childhood_traces=false",
                                          "lifetime.childhood_steps_per_expert=100",
                                          "lifetime.adulthood_steps_per_task=50",
                                          "lifetime.fitness_window=50"])
    seen = []
    real = R.selector_update

    def spy(*args, **kwargs):
        seen.append((args[13], args[14]))  # lam_actor, lam_critic
        return real(*args, **kwargs)

    monkeypatch.setattr(R, "selector_update", spy)
    R.reference_lifetime(cfg, handcoded_genome(cfg), 3)
    child = seen[: sum(1 for s in seen if s == (0.0, 0.0))]
    assert child and set(child) == {(0.0, 0.0)}
    adult = seen[len(child):]
    assert adult and set(adult) == {(cfg.selector.actor_trace, cfg.selector.critic_trace)}
    assert (cfg.selector.actor_trace, cfg.selector.critic_trace) == (0.99, 0.99)
