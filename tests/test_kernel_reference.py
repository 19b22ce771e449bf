"""The compiled kernel and the plain reference follow the same trajectory and learn the same
weights from the same random generator."""

import numba
import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome, random_genome
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.reference import reference_lifetime
from evoimrl.lifetime.run import as_generator, initial_state, run_lifetime

SHORT = ["lifetime.childhood_steps_per_expert=700", "lifetime.adulthood_steps_per_task=600",
         "lifetime.fitness_window=300", "lifetime.curve_bin=100"]

VARIANTS = {
    "literal": [],
    "softmax+traces": ["selector.policy=softmax", "selector.actor_trace=0.9",
                       "selector.critic_trace=0.5", "experts.actor_rule=gaussian"],
    # long traces (the lazy trace rescales itself) with the other levers of the paper preset
    "paper-levers": ["selector.policy=softmax", "selector.actor_trace=0.99",
                     "selector.critic_trace=0.99", "selector.entropy=0.01",
                     "selector.child_reward_scale=0.1", "experts.init_speed_bias=3.0",
                     "lifetime.adult_timeout=150"],
    "paper-preset": ["preset-paper"],
    "noise": ["robot.sensor_noise=0.05", "robot.motor_noise_turn_deg=3.0",
              "robot.motor_noise_speed=0.2"],
    "repeat-rule": ["lifetime.adult_requires_repeat=true", "world.tasks=star6"],
    "squares": ["world.floor=squares", "world.tasks=squares4"],
    # the paper preset's fast paths (pattern cache, packed selector) in other settings
    "paper-6-experts": ["preset-paper", "experts.n_experts=6"],
    "paper-sensor-noise": ["preset-paper", "robot.sensor_noise=0.05"],
    "paper-motor-noise": ["preset-paper", "robot.motor_noise_turn_deg=3.0"],
    "paper-repeat-rule": ["preset-paper", "lifetime.adult_requires_repeat=true"],
    "literal-with-traces": ["selector.actor_trace=0.9", "selector.critic_trace=0.9"],
    # the selector's childhood rewards (learners/intrinsic.py), at full strength
    "child-none": ["preset-paper", "selector.child_reward=none"],
    "child-prediction-error": ["preset-paper", "selector.child_reward=prediction_error",
                               "selector.child_reward_scale=1", "selector.predictor_lr=0.05"],
    "child-competence-progress": ["preset-paper", "selector.child_reward=competence_progress",
                                  "selector.child_reward_scale=1", "selector.progress_fast=0.2",
                                  "selector.progress_slow=0.02"],
    "child-surprise-positive": ["preset-paper", "selector.child_reward=surprise_positive",
                                "selector.child_reward_scale=1"],
    "child-surprise-corrected": ["preset-paper", "selector.child_reward=surprise_corrected",
                                 "selector.child_reward_scale=1", "selector.progress_fast=0.5",
                                 "selector.progress_slow=0.05"],
    "useless-random": ["preset-paper", "experts.n_experts=6", "experts.useless_reinforcers=2",
                       "experts.useless_kind=random"],
    "useless-constant": ["experts.n_experts=6", "experts.useless_reinforcers=3"],
    # a dynamic noise region (readings drawn at every step), with and without sensor noise
    "noise-dynamic": ["preset-paper", "world.noise_region=[0, 0, 140, 140]",
                      "world.noise_region_mode=dynamic", "world.noise_region_density=0.5"],
    "noise-dynamic-sensor": ["world.noise_region=[60, 40, 200, 200]",
                             "world.noise_region_mode=dynamic", "robot.sensor_noise=0.05"],
    "noise-fixed": ["preset-paper", "world.noise_region=[0, 0, 140, 140]"],
}


def reference_childhood(cfg, trace):
    """The childhood measures from the reference's trace (definitions of
    evoimrl.lifetime.childhood): counts of (expert, colour under the retina) in the window,
    choices per bin, steps with the retina's centre in the noise region."""
    import math

    from evoimrl.lifetime.childhood import WINDOW, measures
    from evoimrl.world.robot import colour_context, in_region, retina_centre
    from evoimrl.world.world import build_world

    floor = build_world(cfg.world, cfg.robot).floor
    n, steps = cfg.experts.n_experts, cfg.childhood_steps
    start = steps - math.ceil(WINDOW * steps)
    counts = np.zeros((n, 5))
    bins = np.zeros((n, max(1, math.ceil(steps / cfg.lifetime.curve_bin))))
    noise = 0
    a, lat = retina_centre(cfg.robot)
    for phase, t, x, y, h, k, *_ in trace:
        if phase != -1:
            continue
        t, k = int(t), int(k)
        if t >= start:
            counts[k, colour_context(floor, cfg.robot, x, y, h)] += 1
        bins[k, t // cfg.lifetime.curve_bin] += 1
        cx = x + a * math.cos(h) - lat * math.sin(h)
        cy = y + a * math.sin(h) + lat * math.cos(h)
        noise += in_region(cfg.world.noise_region, cx, cy)
    return measures(counts, bins, noise, steps, bool(cfg.world.noise_region))


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("genome_kind", ["handcoded", "random"])
def test_kernel_matches_reference_step_by_step(variant, genome_kind):
    overrides = VARIANTS[variant]
    preset = "literal"
    if overrides[:1] == ["preset-paper"]:
        preset, overrides = "paper", overrides[1:]
    cfg = load_config(preset, overrides=SHORT + overrides)
    genome = (handcoded_genome(cfg) if genome_kind == "handcoded"
              else random_genome(cfg, np.random.default_rng(7)))
    fast = run_lifetime(cfg, genome, seed=11, trace_every=1)
    ref = reference_lifetime(cfg, genome, seed=11)
    ft, rt = fast.trace, ref["trace"]
    assert ft.shape == rt.shape
    # the same expert at every step, the same poses, the same surprise
    np.testing.assert_array_equal(ft[:, K.T_EXPERT], rt[:, K.T_EXPERT])
    np.testing.assert_allclose(ft[:, [K.T_X, K.T_Y, K.T_HEADING]],
                               rt[:, [K.T_X, K.T_Y, K.T_HEADING]], atol=1e-9)
    np.testing.assert_allclose(ft[:, K.T_SURPRISE], rt[:, K.T_SURPRISE], atol=1e-9,
                               equal_nan=True)
    np.testing.assert_array_equal(ft[:, K.T_SUCCESS], rt[:, K.T_SUCCESS])
    np.testing.assert_allclose(fast.actors, ref["actors"], atol=1e-9)
    np.testing.assert_allclose(fast.evaluators, ref["evaluators"], atol=1e-9)
    np.testing.assert_allclose(fast.selector, ref["selector"], atol=1e-9)
    np.testing.assert_array_equal(fast.successes, ref["successes"])
    assert fast.childhood == reference_childhood(cfg, rt)
    assert fast.diverged is None
    # the comparison is not vacuous: the actors learned and the robot moved
    start = initial_state(cfg, as_generator(11))
    assert np.abs(fast.actors - start.A).max() > 1e-4
    assert np.ptp(ft[:, K.T_X]) > 5.0


FOLLOWERS = {
    "literal": ("literal", []),
    "paper": ("paper", []),
    "paper-6-experts": ("paper", ["experts.n_experts=6"]),
    "paper-traces-literal-policy": ("paper", ["selector.policy=literal", "selector.entropy=0"]),
}


@pytest.mark.parametrize("variant", list(FOLLOWERS))
def test_kernel_matches_reference_in_lives_that_reach_targets(variant):
    """Experts that start as hand-built trail followers reach targets in every phase of a
    short life: the success branches (reward, return to the start, terminal value) are
    compared too."""
    preset, overrides = FOLLOWERS[variant]
    cfg = load_config(preset, overrides=[
        "lifetime.childhood_steps_per_expert=300", "lifetime.adulthood_steps_per_task=1500",
        "lifetime.fitness_window=750", "lifetime.curve_bin=100", *overrides])
    n = cfg.experts.n_experts
    followers = np.stack([linear_follower(cfg, k % 3) for k in range(n)])
    genome = handcoded_genome(cfg)
    fast = run_lifetime(cfg, genome, seed=11, trace_every=1, actors=followers)
    ref = reference_lifetime(cfg, genome, seed=11, actors=followers)
    ft, rt = fast.trace, ref["trace"]
    np.testing.assert_array_equal(ft[:, K.T_EXPERT], rt[:, K.T_EXPERT])
    np.testing.assert_allclose(ft[:, [K.T_X, K.T_Y, K.T_HEADING]],
                               rt[:, [K.T_X, K.T_Y, K.T_HEADING]], atol=1e-9)
    np.testing.assert_array_equal(ft[:, K.T_SUCCESS], rt[:, K.T_SUCCESS])
    np.testing.assert_array_equal(fast.successes, ref["successes"])
    np.testing.assert_allclose(fast.actors, ref["actors"], atol=1e-9)
    np.testing.assert_allclose(fast.selector, ref["selector"], atol=1e-9)
    per_task = [ft[ft[:, K.T_PHASE] == t][:, K.T_SUCCESS].max() for t in range(6)]
    assert sum(per_task) >= 10 and fast.successes.sum() >= 3, per_task
    # the selector's actor and evaluator at the end of every task: the kernel lived with the
    # first m tasks only (the same random stream up to there)
    from evoimrl.lifetime import run as R
    from evoimrl.world.world import build_world

    world = build_world(cfg.world, cfg.robot)
    for m in range(1, len(world.tasks) + 1):
        lane = R._prepare(cfg, world, genome, 11, 0, followers)
        setting = R._setting(cfg, world, 0)._replace(tasks=world.task_array[:m].copy())
        K.lifetime_kernel(setting, lane, K.experts_tag(cfg.experts.n_experts))
        got = np.concatenate([lane.SU.T, lane.su.T])
        np.testing.assert_allclose(got, ref["selectors"][m - 1], atol=1e-9)


def test_kernel_matches_reference_when_the_pattern_cache_is_full(monkeypatch):
    """A 16-slot pattern table fills after 12 patterns; the commands of the patterns met
    after that are computed directly, and the life is still the reference's."""
    small = []

    def actor_cache(n):
        small.append((np.full(16, -1, dtype=np.int64), np.zeros((16, 4 * n))))
        return small[-1]

    monkeypatch.setattr(K, "actor_cache", actor_cache)
    cfg = load_config("paper", overrides=SHORT)
    genome = handcoded_genome(cfg)
    fast = run_lifetime(cfg, genome, seed=11, trace_every=1)
    ref = reference_lifetime(cfg, genome, seed=11)
    assert (small[-1][0] != -1).sum() == 12  # the table filled
    np.testing.assert_array_equal(fast.trace[:, K.T_EXPERT], ref["trace"][:, K.T_EXPERT])
    np.testing.assert_allclose(fast.trace[:, [K.T_X, K.T_Y, K.T_HEADING]],
                               ref["trace"][:, [K.T_X, K.T_Y, K.T_HEADING]], atol=1e-9)
    np.testing.assert_allclose(fast.selector, ref["selector"], atol=1e-9)
    np.testing.assert_array_equal(fast.successes, ref["successes"])


def test_the_dynamic_region_draws_fresh_readings():
    """Inside a dynamic region the same place reads differently from visit to visit; the
    fixed texture reads the same."""
    cfg = load_config("paper", overrides=SHORT + ["world.noise_region=[0, 0, 240, 240]",
                                                  "world.noise_region_mode=dynamic"])
    res = run_lifetime(cfg, handcoded_genome(cfg), seed=3, measures=False)
    # the whole arena is the region (the retina centre, 19 cm ahead, can look past a wall)
    assert res.childhood["noise_share"] > 0.9
    from evoimrl.lifetime.reference import _sense
    from evoimrl.world.world import build_world

    floor = build_world(cfg.world, cfg.robot).floor
    rng = np.random.default_rng(0)
    pose = np.array([120.0, 120.0, 0.3])
    reads = {tuple(_sense(cfg, floor, pose, rng)) for _ in range(20)}
    assert len(reads) > 10
    fixed = load_config("paper", overrides=["world.noise_region=[0, 0, 240, 240]"])
    ffloor = build_world(fixed.world, fixed.robot).floor
    assert len({tuple(_sense(fixed, ffloor, pose, rng)) for _ in range(20)}) == 1


@pytest.mark.parametrize("overrides,phase,network", [
    (["experts.lr_critic=1e6"], "childhood", "expert"),
    (["selector.child_reward=none", "selector.lr_critic=1e6", "selector.lr_actor=1e6"], "T0",
     "selector"),
])
def test_a_diverging_life_says_where_and_scores_zero(overrides, phase, network):
    cfg = load_config("paper", overrides=SHORT + overrides)
    res = run_lifetime(cfg, handcoded_genome(cfg), seed=11)
    assert res.fitness == 0.0
    assert res.diverged["phase"] == phase and res.diverged["network"].startswith(network)
    assert res.diverged["step"] >= 0
    healthy = run_lifetime(load_config("paper", overrides=SHORT), handcoded_genome(cfg), 11)
    assert healthy.diverged is None


def _arrays(x, path="lane"):
    """Every array of a lane (nested named tuples), by its path."""
    if isinstance(x, np.ndarray):
        yield path, x
    elif isinstance(x, tuple):
        for name, v in zip(getattr(x, "_fields", range(len(x))), x, strict=True):
            yield from _arrays(v, f"{path}.{name}")


@pytest.mark.parametrize("variant", ["paper-preset", "literal", "paper-sensor-noise",
                                     "noise-dynamic", "softmax+traces", "persist"])
def test_the_any_n_kernel_lives_the_3_expert_kernels_life_bit_for_bit(variant):
    """3 experts have a kernel of their own (N a constant); any other number runs the kernel
    that reads N at run time. Given 3 experts, that kernel lives the same life, bit for bit:
    every weight, trace row, count and the generator's state."""
    from evoimrl.lifetime import run as R
    from evoimrl.world.world import build_world

    over = (["preset-paper", "selector.control=persist"] if variant == "persist"
            else VARIANTS[variant])
    preset = "paper" if "preset-paper" in over else "literal"
    cfg = load_config(preset, overrides=SHORT + [o for o in over if o != "preset-paper"])
    assert cfg.experts.n_experts == 3 and K.compiled_for(3) == 3
    world = build_world(cfg.world, cfg.robot)
    genome = random_genome(cfg, np.random.default_rng(4))
    lanes = []
    for tag in (K.experts_tag(3), np.zeros(3, dtype=np.int8)):
        lane = R._prepare(cfg, world, genome, 11, 1, None)
        rows = K.lifetime_kernel(R._setting(cfg, world, 1), lane, tag)
        lanes.append((rows, dict(_arrays(lane)), lane.rng.bit_generator.state))
    (rows_a, a, state_a), (rows_b, b, state_b) = lanes
    assert rows_a == rows_b > 1000
    assert a.keys() == b.keys()
    for path in a:
        assert np.array_equal(a[path], b[path], equal_nan=True), path
    assert state_a == state_b
    assert a["lane.successes"].sum() + np.abs(a["lane.SU"]).sum() > 0  # it lived


def test_numbers_of_experts_other_than_3_share_one_compiled_kernel():
    assert K.experts_tag(3) == (0, 0, 0)
    tags = [K.experts_tag(n) for n in (1, 2, 4, 6, 32)]
    assert {numba.typeof(t) for t in tags} == {numba.typeof(tags[0])}
    assert [len(t) for t in tags] == [1, 2, 4, 6, 32]
    assert [K.compiled_for(n) for n in (1, 3, 6)] == [0, 3, 0]
    assert K.kernel_name(6) == "any number of experts but 3"

