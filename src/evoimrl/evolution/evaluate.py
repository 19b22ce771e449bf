"""Evaluating one individual: a picklable job, run by any ``concurrent.futures``-style executor
(a local process pool, a Dask cluster, or in-process)."""

from __future__ import annotations

import functools
import tomllib
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from typing import Any

import numpy as np

from evoimrl.config import Config, config_from_dict


@dataclass(frozen=True)
class Job:
    generation: int
    index: int
    config_toml: str  # the resolved configuration, as saved in the run directory
    genome: np.ndarray
    seed: int  # the lifetime seed (derived from the run seed, generation and index)


@functools.lru_cache(maxsize=4)
def _config(text: str) -> Config:
    return config_from_dict(tomllib.loads(text))


def evaluate(job: Job) -> dict[str, Any]:
    """Run the individual's lifetime; return its fitness and successes per task."""
    from evoimrl.lifetime.run import run_lifetime

    res = run_lifetime(_config(job.config_toml), job.genome, job.seed)
    return {"generation": job.generation, "index": job.index, "fitness": res.fitness,
            "successes": res.successes.astype(int).tolist()}


def warm_up(n_experts: int = 3) -> None:
    """Load (or compile) the lifetime kernel for ``n_experts`` experts, so that the first job
    is not slowed down. The number of experts is part of the kernel's compiled type: each
    number is its own compilation (see ``kernels.experts_tag``)."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import run

    cfg = load_config("smoke", overrides=[f"experts.n_experts={n_experts}"])
    run.run_lifetime(cfg, handcoded_genome(cfg), 0)


class InlineExecutor(Executor):
    """Runs each job when submitted, in this process (``--workers 1``)."""

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def, override]
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001 - delivered through the future
            f.set_exception(e)
        return f
