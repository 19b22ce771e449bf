"""The paper preset's deviations from the literal rules, each on a hand-computed example."""

import math

import numpy as np

from evoimrl.config import load_config
from evoimrl.learners.reinforcer import handcoded_genome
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
    # zero TD error (no reward, zero values): only the entropy term acts
    selector_update(U, u, EU, eu, x, x, before, 1, 0.0, True, 0.99, 0.1, 0.1, 0.0, 0.0,
                    "softmax", entropy=1.0)
    after = choice_probabilities(U, x, "softmax")[1]
    assert after[0] < before[0] and after[1] > before[1]
    np.testing.assert_allclose(U[:, 2], 2 * np.eye(3)[0] + 0.1 * entropy_gradient(before))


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
