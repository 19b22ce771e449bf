"""Evaluating individuals: a picklable job of one or a few individuals, run by any
``concurrent.futures``-style executor (a local process pool, a Dask cluster, or in-process).
Each individual of a job lives with its own generator (``lifetime.run.run_lifetimes``),
exactly as it would alone, so results do not depend on how a generation is cut into jobs."""

from __future__ import annotations

import functools
import itertools
import tomllib
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from typing import Any

import numpy as np

from evoimrl.config import Config, config_from_dict

# individuals per job: a job's lives of the paper preset's adult path live four at a time
# in the lanes of vector instructions (lifetime.run.run_lifetimes), their adult steps in 0.8
# of the time alone (docs/performance.md, "Four lifetimes in the lanes")
DEFAULT_BATCH = 4


@dataclass(frozen=True)
class Job:
    generation: int
    indices: tuple[int, ...]  # the individuals' indices in the generation
    config_toml: str  # the resolved configuration, as saved in the run directory
    genomes: np.ndarray  # (len(indices), N, D + 1)
    seeds: tuple[int, ...]  # the lifetime seeds (from the run seed, generation and index)


def make_jobs(generation: int, config_toml: str, genomes: np.ndarray, seeds: np.ndarray,
              batch: int = DEFAULT_BATCH) -> list[Job]:
    """The generation's individuals in order, ``batch`` to a job, then the 1 to ``batch`` - 1
    left over in two jobs (the larger first) when there are 2 or more: the generation's last
    jobs are its shortest, and two workers end the generation side by side (in lanes a job
    of 2 lives takes about 0.6 of the time of 4 and a job of 1 about 0.45, docs/performance.md;
    one job of the leftovers would run on one worker while the others wait)."""
    if batch < 1:
        raise ValueError(f"batch must be at least 1, got {batch}")
    n, left = len(genomes), len(genomes) % batch
    sizes = [batch] * (n // batch) + ([left - left // 2, left // 2] if left >= 2 else
                                      [left] * left)
    starts = list(itertools.accumulate(sizes, initial=0))[:-1]
    return [Job(generation, tuple(range(i, i + m)), config_toml, genomes[i:i + m],
                tuple(int(s) for s in seeds[i:i + m]))
            for i, m in zip(starts, sizes, strict=True)]


@functools.lru_cache(maxsize=4)
def _config(text: str) -> Config:
    return config_from_dict(tomllib.loads(text))


def repeat_seeds(seed: int, k: int) -> list[int | np.random.SeedSequence]:
    """The seeds of an individual's ``k`` lifetimes (``evolution.lifetimes_per_genome``): its
    lifetime seed, then ``SeedSequence(seed, spawn_key=(j,))`` for j = 1 .. k - 1."""
    return [seed, *(np.random.SeedSequence(seed, spawn_key=(j,)) for j in range(1, k))]


def evaluate(job: Job) -> list[dict[str, Any]]:
    """Run the job's lifetimes; for each individual its fitness (the mean over its
    ``evolution.lifetimes_per_genome`` lifetimes) and successes per task (summed over them)."""
    from evoimrl.lifetime.run import run_lifetimes

    cfg = _config(job.config_toml)
    k = cfg.evolution.lifetimes_per_genome
    genomes = [g for g in job.genomes for _ in range(k)]
    seeds = [s for seed in job.seeds for s in repeat_seeds(seed, k)]
    results = run_lifetimes(cfg, genomes, seeds)
    out = []
    for n, i in enumerate(job.indices):
        mine = results[n * k:(n + 1) * k]
        diverged = next((r.diverged for r in mine if r.diverged), None)
        out.append({"generation": job.generation, "index": i,
                    "fitness": float(np.mean([r.fitness for r in mine])),
                    "successes": np.sum([r.successes for r in mine], axis=0).astype(int).tolist(),
                    "diverged": diverged})
    return out


def warm_up(n_experts: int = 3) -> None:
    """Load (or compile) the lifetime kernel for ``n_experts`` experts, so that the first job
    is not slowed down (:func:`evoimrl.lifetime.warm.warm_up`)."""
    from evoimrl.lifetime import warm

    warm.warm_up(n_experts)


class InlineExecutor(Executor):
    """Runs each job when submitted, in this process (``--workers 1``)."""

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def, override]
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001 - delivered through the future
            f.set_exception(e)
        return f
