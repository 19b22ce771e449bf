"""The lifetime kernels built ahead of time against numba's, in one process, job by job.

    python benchmarks/aot_vs_numba.py [--rounds R] [--preset paper] [--set SECTION.KEY=VALUE ...]
        [--out FILE.json]

One process lives ``R`` jobs of ``evaluate.DEFAULT_BATCH`` lives (hand-coded reinforcers, the
bench lifetime's length: ``evoimrl bench``) with the kernels built ahead of time
(:mod:`evoimrl.lifetime.aot`) and ``R`` with numba's (``EVOIMRL_AOT=0`` set between jobs),
alternating and each pair with the same seeds, so that the two meet the same machine a second
apart (the machine's slow spells move whole minutes). Reports each job's ns per step, the
medians, the per-pair ratio numba / ahead of time (its median, and how many pairs each side
won), and whether every pair of jobs lived the same lives bit for bit. Needs the module built
(``python -m evoimrl.lifetime.warm``); run it on an otherwise idle machine, pinned to a core
(``taskset -c 1``).
"""

from __future__ import annotations

import os
import statistics
import sys
import time

from _emit import Parser, cpu, emit, refuse, summary, writable_out  # benchmarks/_emit.py


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--rounds", type=int, default=25)
    p.add_argument("--preset", default="paper")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if not 1 <= args.rounds <= 10_000:
        refuse(f"--rounds: {args.rounds} is not in [1, 10000]")
    if args.out is not None:
        writable_out(args.out)
    from evoimrl.bench import bench_steps
    from evoimrl.config import load_config
    from evoimrl.errors import ConfigError
    from evoimrl.evolution.evaluate import DEFAULT_BATCH
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import aot
    from evoimrl.lifetime.run import run_lifetimes
    from evoimrl.presets import PRESETS
    from evoimrl.world.world import build_world

    if args.preset not in PRESETS:
        refuse(f"--preset: {args.preset!r}: one of {', '.join(PRESETS)}")
    try:
        cfg = load_config(args.preset, overrides=[*bench_steps(), *args.set])
        n_tasks = len(build_world(cfg.world, cfg.robot).tasks)
    except ConfigError as e:
        refuse(str(e))
    os.environ[aot.AOT_ENV] = "1"
    status = aot.status()
    if not status.startswith("used"):
        refuse(f"the kernels built ahead of time are {status}")
    served = []
    kernel = aot.kernel

    def counted(name: str, args: tuple):
        fn = kernel(name, args)
        served.append(fn is not None)
        return fn

    aot.kernel = counted  # (run_lifetimes looks it up at each call)
    steps = DEFAULT_BATCH * (cfg.childhood_steps + n_tasks * cfg.lifetime.adulthood_steps_per_task)
    genomes = [handcoded_genome(cfg)] * DEFAULT_BATCH

    def job(ahead: bool, seeds: list[int]) -> tuple[float, list[float]]:
        os.environ[aot.AOT_ENV] = "1" if ahead else "0"
        served.clear()
        t = time.perf_counter()
        lives = run_lifetimes(cfg, genomes, seeds)
        ns = (time.perf_counter() - t) / steps * 1e9
        if ahead and not (served and all(served)):
            refuse(f"the module built ahead of time did not serve every call of {args.preset} "
                   f"with {args.set} (not built for these argument types)")
        return ns, [r.fitness for r in lives] + [float(r.curves.sum()) for r in lives]

    job(True, list(range(DEFAULT_BATCH)))  # each side's kernel loaded before the clock
    job(False, list(range(DEFAULT_BATCH)))
    ahead, numba_, same = [], [], True
    for r in range(args.rounds):
        seeds = [DEFAULT_BATCH * (r + 1) + i for i in range(DEFAULT_BATCH)]
        first, second = (True, False) if r % 2 == 0 else (False, True)
        a = job(first, seeds)
        b = job(second, seeds)
        (ahead if first else numba_).append(a[0])
        (ahead if second else numba_).append(b[0])
        same = same and a[1] == b[1]
        print(f"round {r + 1}: ahead of time {ahead[-1]:.1f}, numba {numba_[-1]:.1f} ns per step",
              file=sys.stderr, flush=True)
    ratios = [n / a for n, a in zip(numba_, ahead, strict=True)]
    result = {"command": "python benchmarks/aot_vs_numba.py " + " ".join(sys.argv[1:]),
              "cpu": cpu(), "preset": args.preset, "set": args.set, "rounds": args.rounds,
              "batch": DEFAULT_BATCH, "steps_per_job": steps, "kernels_ahead_of_time": status,
              "ahead_of_time_ns_per_step": [round(x, 2) for x in ahead],
              "numba_ns_per_step": [round(x, 2) for x in numba_],
              "ahead_of_time_median": round(statistics.median(ahead), 2),
              "numba_median": round(statistics.median(numba_), 2),
              "numba_over_ahead_of_time_median": round(statistics.median(ratios), 4),
              "pairs_ahead_of_time_faster": sum(x > 1 for x in ratios),
              "same_lives": same}
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
