"""Whole lifetimes: determinism, the two-succeeding-steps rule, fitness normalisation."""

import math

import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.fitness import fitness_from_successes, max_successes_per_task
from evoimrl.lifetime.run import run_lifetime
from evoimrl.world.world import build_world


def test_same_seed_same_life_different_seed_different_life(smoke):
    g = handcoded_genome(smoke)
    a = run_lifetime(smoke, g, 5, trace_every=10)
    b = run_lifetime(smoke, g, 5, trace_every=10)
    c = run_lifetime(smoke, g, 6, trace_every=10)
    np.testing.assert_array_equal(a.trace, b.trace)
    np.testing.assert_array_equal(a.actors, b.actors)
    assert a.fitness == b.fitness
    assert not np.array_equal(a.trace[:, K.T_X], c.trace[:, K.T_X])


def test_seed_sequence_and_int_seeds_are_both_accepted(smoke):
    g = handcoded_genome(smoke)
    ss = np.random.SeedSequence(42, spawn_key=(3, 4))
    a = run_lifetime(smoke, g, ss)
    b = run_lifetime(smoke, g, np.random.SeedSequence(42, spawn_key=(3, 4)))
    assert a.fitness == b.fitness


def test_childhood_learns_only_when_the_same_expert_acts_twice_in_a_row(smoke):
    res = run_lifetime(smoke, handcoded_genome(smoke), 3, trace_every=1)
    child = res.trace[res.trace[:, K.T_PHASE] == -1]
    k = child[:, K.T_EXPERT]
    learned = ~np.isnan(child[:, K.T_SURPRISE])
    repeat = np.r_[False, k[1:] == k[:-1]]
    np.testing.assert_array_equal(learned, repeat)
    assert 0 < repeat.sum() < len(repeat)
    # stats agree: choices and learning steps per expert
    for e in range(smoke.experts.n_experts):
        assert res.stats[e, 0] == np.sum(k == e)
        assert res.stats[e, 1] == np.sum(repeat & (k == e))


def test_no_learning_when_every_rate_is_zero(smoke):
    cfg = load_config("smoke", overrides=["experts.lr_actor=0", "experts.lr_critic=0"])
    from evoimrl.lifetime.run import as_generator, initial_state
    init = initial_state(cfg, as_generator(9))
    res = run_lifetime(cfg, handcoded_genome(cfg), 9)
    np.testing.assert_array_equal(res.actors, init.A)
    np.testing.assert_array_equal(res.evaluators, init.V)


def test_maximum_successes_is_769_per_paper_task(literal):
    # d = 138.56 cm, radius 10, 2 cm/step: ceil(128.56 / 2) = 65 steps; 50,000 // 65 = 769
    mx = max_successes_per_task(literal, build_world(literal.world, literal.robot).tasks)
    np.testing.assert_array_equal(mx, [769] * 6)


def test_fitness_is_successes_over_the_maximum():
    assert fitness_from_successes(np.array([769, 0]), np.array([769, 769])) == 0.5
    assert fitness_from_successes(np.array([0, 0]), np.array([10, 10])) == 0.0
    assert math.isclose(fitness_from_successes(np.array([3, 4]), np.array([10, 10])), 0.35)


def test_successes_are_counted_only_in_the_fitness_window(smoke):
    res = run_lifetime(smoke, handcoded_genome(smoke), 2, trace_every=1)
    steps, window = smoke.lifetime.adulthood_steps_per_task, smoke.lifetime.fitness_window
    for ti in range(len(res.successes)):
        rows = res.trace[res.trace[:, K.T_PHASE] == ti]
        before_window = rows[steps - window, K.T_SUCCESS]  # successes before that step
        assert res.successes[ti] == res.curves[ti].sum() - before_window


def test_trace_rows_cover_the_whole_life(smoke):
    res = run_lifetime(smoke, handcoded_genome(smoke), 1, trace_every=7)
    n_child = math.ceil(smoke.childhood_steps / 7)
    n_adult = math.ceil(smoke.lifetime.adulthood_steps_per_task / 7)
    assert len(res.trace) == n_child + len(res.successes) * n_adult


@pytest.mark.parametrize("n_experts", [1, 4, 6])
def test_other_numbers_of_experts_run(n_experts):
    cfg = load_config("smoke", overrides=[f"experts.n_experts={n_experts}"])
    res = run_lifetime(cfg, handcoded_genome(cfg), 0)
    assert res.actors.shape == (n_experts, 2, 37)
    assert 0.0 <= res.fitness <= 1.0
