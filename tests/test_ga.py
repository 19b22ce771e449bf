"""The genetic algorithm's operators (Sec. III-D)."""

import numpy as np

from evoimrl.config import load_config
from evoimrl.evolution.ga import (
    initial_population,
    lifetime_seed,
    mutate,
    next_generation,
    select_parents,
)


def test_the_best_are_selected_ties_to_the_lower_index():
    np.testing.assert_array_equal(select_parents(np.array([0.1, 0.5, 0.5, 0.2]), 3), [1, 2, 3])


def test_mutation_touches_about_ten_percent_by_at_most_one():
    cfg = load_config("paper")
    g = np.zeros((200, 37))
    m = mutate(g, cfg.evolution, np.random.default_rng(0))
    changed = m != 0
    assert 0.09 < changed.mean() < 0.11
    assert np.abs(m).max() <= 1.0
    assert np.abs(m[changed]).mean() > 0.4  # U[-1, 1]: mean |x| = 0.5


def test_paper_generation_is_ten_parents_times_five_offspring():
    cfg = load_config("paper")
    pop = initial_population(cfg, 3)
    assert pop.shape == (50, 3, 37) and np.abs(pop).max() <= 1.0
    fitness = np.arange(50, dtype=float)
    new, origin = next_generation(pop, fitness, cfg, 3, 1)
    assert new.shape == pop.shape
    np.testing.assert_array_equal(origin, np.repeat(np.arange(49, 39, -1), 5))
    assert not any(np.array_equal(new[i], pop[origin[i]]) for i in range(50))  # no elitism


def test_elitism_copies_the_best_unchanged():
    cfg = load_config("paper", overrides=["evolution.elitism=2"])
    pop = initial_population(cfg, 3)
    new, origin = next_generation(pop, np.arange(50.0), cfg, 3, 1)
    np.testing.assert_array_equal(new[0], pop[49])
    np.testing.assert_array_equal(new[1], pop[48])
    assert len(new) == 50 and origin[2] == 49


def test_generations_depend_only_on_seed_and_index():
    cfg = load_config("paper")
    a = next_generation(initial_population(cfg, 5), np.arange(50.0), cfg, 5, 4)[0]
    b = next_generation(initial_population(cfg, 5), np.arange(50.0), cfg, 5, 4)[0]
    c = next_generation(initial_population(cfg, 5), np.arange(50.0), cfg, 5, 3)[0]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    def first_word(*key):
        return lifetime_seed(*key).generate_state(1)[0]

    assert first_word(1, 2, 3) == first_word(1, 2, 3)
    assert first_word(1, 2, 3) != first_word(1, 3, 2)
