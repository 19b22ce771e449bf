"""The genetic algorithm over reinforcer weights (Sec. III-D), as pure functions of a seed.

Every random draw of a run comes from a stream spawned from the run seed by a fixed key, so the
result does not depend on how many workers evaluate the lifetimes or in which order:

- generation g's genomes: stream ``(GA_STREAM, g)`` (initial population for g = 0, mutations
  of generation g - 1's parents otherwise);
- the lifetime of individual i of generation g: stream ``(LIFE_STREAM, g, i)``.
"""

from __future__ import annotations

import numpy as np

from evoimrl.config import Config, EvolutionConfig
from evoimrl.genomes import random_genome

GA_STREAM = 1
LIFE_STREAM = 2


def ga_rng(seed: int, generation: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(seed, spawn_key=(GA_STREAM, generation))))


def lifetime_seed(seed: int, generation: int, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(LIFE_STREAM, generation, index))


def initial_population(cfg: Config, seed: int) -> np.ndarray:
    """(population, n_experts, inputs + 1) genomes, every weight U[-a, a] (assumption)."""
    rng = ga_rng(seed, 0)
    return np.stack([random_genome(cfg, rng) for _ in range(cfg.evolution.population)])


def select_parents(fitness: np.ndarray, n_parents: int) -> np.ndarray:
    """Indices of the ``n_parents`` fittest, best first; ties go to the lower index."""
    order = np.argsort(-np.asarray(fitness, dtype=np.float64), kind="stable")
    return order[:n_parents]


def mutate(genome: np.ndarray, ev: EvolutionConfig, rng: np.random.Generator) -> np.ndarray:
    """Sec. III-D: each weight mutates with probability ``mutation_rate`` by adding
    U[-mutation_scale, mutation_scale]. Draws one mask and one full noise array per child."""
    mask = rng.random(genome.shape) < ev.mutation_rate
    noise = rng.uniform(-ev.mutation_scale, ev.mutation_scale, size=genome.shape)
    return genome + np.where(mask, noise, 0.0)


def next_generation(genomes: np.ndarray, fitness: np.ndarray, cfg: Config, seed: int,
                    generation: int) -> tuple[np.ndarray, np.ndarray]:
    """Generation ``generation`` from the previous one's genomes and fitness.

    The best ``parents`` individuals each make ``offspring_per_parent`` mutated copies, parent
    by parent, best first (Sec. III-D: 10 x 5 = 50). With ``elitism`` e > 0 the e best parents
    are first copied unchanged and the offspring fill the remaining places. Returns (genomes,
    parent index of each new individual in the previous generation)."""
    ev = cfg.evolution
    rng = ga_rng(seed, generation)
    parents = select_parents(fitness, ev.parents)
    children, origin = [], []
    for p in parents[: ev.elitism]:
        children.append(genomes[p].copy())
        origin.append(p)
    for p in parents:
        for _ in range(ev.offspring_per_parent):
            if len(children) == ev.population:
                break
            children.append(mutate(genomes[p], ev, rng))
            origin.append(p)
    return np.stack(children), np.asarray(origin, dtype=np.int64)
