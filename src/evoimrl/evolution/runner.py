"""``evoimrl evolve``: run the GA generation by generation, evaluating individuals on any
``concurrent.futures``-style executor, and keep the run directory resumable."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from evoimrl import __version__
from evoimrl.config import Config
from evoimrl.evolution.evaluate import DEFAULT_BATCH, Job, evaluate, make_jobs
from evoimrl.evolution.ga import initial_population, lifetime_seed, next_generation
from evoimrl.evolution.rundir import Generation, RunDir
from evoimrl.progress import GenerationProgress


def lifetime_int_seed(seed: int, generation: int, index: int) -> int:
    """A plain integer lifetime seed (so ``evoimrl lifetime --seed`` can replay it), derived
    from the run seed, generation and index alone."""
    state = lifetime_seed(seed, generation, index).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


def evaluate_all(executor: Executor, jobs: list[Job], on_result: Callable[[dict], None],
                 restart: Callable[[], Executor] | None = None) -> tuple[Executor, list[dict]]:
    """Evaluate every job; one result per individual, in index order. If the executor breaks
    (a local worker process was killed) and ``restart`` is given, the unfinished jobs go to a
    new one."""
    results: dict[int, dict] = {}
    done: set[int] = set()
    while len(done) < len(jobs):
        pending = [n for n in range(len(jobs)) if n not in done]
        futures: dict[Future, int] = {executor.submit(evaluate, jobs[n]): n for n in pending}
        try:
            for f in as_completed(futures):
                for r in f.result():
                    results[r["index"]] = r
                    on_result(r)
                done.add(futures[f])
        except BrokenProcessPool:
            if restart is None:
                raise
            executor = restart()
    return executor, [results[i] for i in sorted(results)]


def evolve(cfg: Config, run: RunDir, seed: int, executor: Executor, *, resume: bool = False,
           restart: Callable[[], Executor] | None = None, quiet: bool = False,
           task_names: list[str] | None = None, batch: int = DEFAULT_BATCH,
           label: str = "") -> dict[str, Any]:
    """Evolve ``cfg.evolution.generations`` generations into ``run``. With ``resume``, continue
    after the last completed generation; the config and seed must be those of the run.
    ``batch``: individuals per job (the results do not depend on it); ``label`` prefixes the
    progress lines."""
    from evoimrl.world.world import build_world

    if batch < 1:
        raise ValueError(f"batch must be at least 1, got {batch}")
    config_toml = cfg.to_toml()
    names = task_names or [t.name for t in build_world(cfg.world, cfg.robot).tasks]
    ev = cfg.evolution
    if resume:
        start = run.check_resumable(config_toml, seed)
    else:
        run.create(config_toml, seed, {"evoimrl": __version__, "tasks": names})
        start = 0
    progress = GenerationProgress(ev.generations, ev.population, start, quiet=quiet,
                                  label=label)
    prev = run.load_generation(start - 1) if start > 0 else None
    for g in range(start, ev.generations):
        t0 = time.perf_counter()
        if prev is None:
            genomes = initial_population(cfg, seed)
            parent = np.full(ev.population, -1, dtype=np.int64)
        else:
            genomes, parent = next_generation(prev.genomes, prev.fitness, cfg, seed, g)
        seeds = np.array([lifetime_int_seed(seed, g, i) for i in range(len(genomes))],
                         dtype=np.int64)
        jobs = make_jobs(g, config_toml, genomes, seeds, batch)
        progress.start_generation(g)
        executor, results = evaluate_all(executor, jobs,
                                         lambda r: progress.individual_done(r["fitness"]),
                                         restart)
        fitness = np.array([r["fitness"] for r in results])
        successes = np.array([r["successes"] for r in results], dtype=np.int64)
        diverged = [r for r in results if r.get("diverged")]
        if diverged:  # fitness 0 already; say so once per generation
            first = diverged[0]["diverged"]
            print(f"evoimrl: warning: generation {g + 1}: {len(diverged)} of {len(results)} "
                  f"lifetimes diverged (weights no longer finite; fitness 0), e.g. individual "
                  f"{diverged[0]['index']}: {first['network']} in {first['phase']} at step "
                  f"{first['step']}", file=sys.stderr)
        wall = time.perf_counter() - t0
        prev = Generation(genomes, fitness, successes, parent, seeds, wall)
        run.save_generation(g, prev)
        run.write_tables(g + 1, names)
        run.write_checkpoint(g + 1, config_toml, seed)
        progress.end_generation(float(fitness.max()), float(fitness.mean()), wall)
    return {"generations": ev.generations, "best": float(prev.fitness.max()) if prev else None}
