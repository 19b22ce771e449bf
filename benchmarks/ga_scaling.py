"""Parallel efficiency and per-generation overhead of ``evoimrl evolve``.

    python benchmarks/ga_scaling.py [--preset quick] [--generations 2] [--workers 2]

Runs the same GA (same seed) in-process and on a pool of ``--workers`` processes and reports:
- wall time of each, and the parallel efficiency serial / (workers x pool);
- the per-generation overhead outside the lifetimes: GA operators, seeds, writing the
  generation file, the tables and the checkpoint, timed directly on the run directory, as a
  fraction of a generation's wall time on the pool.
Prints one JSON object.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
from _emit import Parser, positive, refuse, summary  # benchmarks/_emit.py

from evoimrl.config import ConfigError, load_config
from evoimrl.evolution.evaluate import InlineExecutor, warm_up
from evoimrl.evolution.executors import local_executor
from evoimrl.evolution.ga import next_generation
from evoimrl.evolution.rundir import RunDir
from evoimrl.evolution.runner import evolve, lifetime_int_seed


def timed_run(cfg, out: Path, seed: int, executor) -> float:
    t = time.perf_counter()
    evolve(cfg, RunDir(out), seed, executor, quiet=True)
    return time.perf_counter() - t


def bookkeeping_seconds(cfg, run: RunDir, seed: int, g: int, names: list[str]) -> float:
    """Everything a generation does besides evaluating lifetimes, on real data."""
    prev = run.load_generation(g - 1)
    run.write_tables(g, names)  # as in a running GA: the earlier generations already read
    t = time.perf_counter()
    genomes, _ = next_generation(prev.genomes, prev.fitness, cfg, seed, g)
    [lifetime_int_seed(seed, g, i) for i in range(len(genomes))]
    run.save_generation(g, run.load_generation(g))
    run.write_tables(g + 1, names)
    run.write_checkpoint(g + 1, cfg.to_toml(), seed)
    return time.perf_counter() - t


def main() -> None:
    ap = Parser(description=summary(__doc__))
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--generations", type=positive, default=2)
    ap.add_argument("--workers", type=positive, default=2)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    try:
        cfg = load_config(a.preset, overrides=[f"evolution.generations={a.generations}"])
    except ConfigError as e:
        refuse(str(e))
    n = cfg.experts.n_experts
    warm_up(n)
    with tempfile.TemporaryDirectory() as d:
        serial = timed_run(cfg, Path(d) / "serial", a.seed, InlineExecutor())
        pool = local_executor(a.workers)
        pool.submit(warm_up, n).result()  # start the workers before timing
        try:
            parallel = timed_run(cfg, Path(d) / "pool", a.seed, pool)
        finally:
            pool.shutdown()
        run = RunDir(Path(d) / "pool")
        names = run.read_run_info()["tasks"]
        gen_wall = float(np.mean([run.load_generation(g).wall_s
                                  for g in range(a.generations)]))
        overhead = bookkeeping_seconds(cfg, run, a.seed, a.generations - 1, names)
        same = all(np.array_equal(RunDir(Path(d) / "serial").load_generation(g).fitness,
                                  run.load_generation(g).fitness) for g in range(a.generations))
    lifetimes = a.generations * cfg.evolution.population
    print(json.dumps({
        "preset": a.preset, "generations": a.generations, "population": cfg.evolution.population,
        "workers": a.workers, "serial_s": serial, "pool_s": parallel,
        "lifetime_s_serial": serial / lifetimes,
        "parallel_efficiency": serial / (a.workers * parallel),
        "generation_wall_s": gen_wall, "overhead_s_per_generation": overhead,
        "overhead_fraction": overhead / gen_wall, "identical_results": same}, indent=2))


if __name__ == "__main__":
    main()
