"""``evoimrl bench``: time the compiled lifetime kernel.

Measures, for the default lifetime (``paper`` preset: 3 experts, 6 tasks) on a reduced number
of steps with the paper's childhood : adulthood proportion:
- ns per step and steps per second per core in the GA's mode: ``evolve`` gives each job
  ``evaluate.DEFAULT_BATCH`` individuals (``run_lifetimes``), and the time of such a job
  divided by all its steps is what a GA user gets (``ns_per_step``; ``--batch`` for another
  size);
  ``ns_per_step_single`` is one lifetime alone (``run_lifetime``, as ``evoimrl lifetime``).
  Best and median of several warm runs, the two modes alternating. On x86-64 also the
  core's clock, measured just before each run in the GA's mode (``clock_ghz``, the median;
  :mod:`evoimrl.clock`), and ``cycles_per_step``, the fewest of those runs' ns per step x
  clock: what changes of the clock do not move (the machine's slow spells still do); each
  run's clock and ns per step are kept too (``clock_ghz_runs``, ``ns_per_step_runs``).
  Left out where the clock cannot be measured (:func:`evoimrl.clock.clock_ghz`);
- compile time of a fresh process with an empty numba cache (cold) and with the cache filled
  (cached), each the wall time of ``import evoimrl`` plus one tiny lifetime, and the same
  with the kernels built ahead of time when they are used (:mod:`evoimrl.lifetime.aot`;
  ``kernels_ahead_of_time`` says whether they are, and if not, why);
- the peak memory (max RSS) of a fresh process running one batch of full-length lifetimes
  (what a GA worker does), and its
  own (anonymous) memory at the end of that lifetime, as opposed to pages of the shared
  libraries it maps (most of the rest of the RSS is LLVM, whose resident share depends on
  the page cache). Linux keeps no peak of the anonymous part alone.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

from evoimrl.clock import clock_ghz
from evoimrl.config import Config, load_config
from evoimrl.evolution.evaluate import DEFAULT_BATCH

_WARM = (
    "import time; t = time.perf_counter()\n"
    "from evoimrl.config import load_config\n"
    "from evoimrl.genomes import handcoded_genome\n"
    "from evoimrl.lifetime.run import run_lifetime\n"
    "cfg = load_config('smoke'); run_lifetime(cfg, handcoded_genome(cfg), 0)\n"
    "print(time.perf_counter() - t)\n"
)

_FULL = (
    "import resource, sys\n"
    "from evoimrl.config import load_config\n"
    "from evoimrl.genomes import handcoded_genome\n"
    "from evoimrl.lifetime.run import run_lifetimes\n"
    "cfg = load_config(sys.argv[1], sys.argv[3] or None, sys.argv[4:]); b = int(sys.argv[2])\n"
    "run_lifetimes(cfg, [handcoded_genome(cfg)] * b, list(range(b)))\n"
    "anon = -1.0\n"
    "try:\n"
    "    for line in open('/proc/self/smaps_rollup'):\n"
    "        if line.startswith('Anonymous:'): anon = int(line.split()[1]) / 1024.0\n"
    "except OSError: pass\n"
    "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, anon)\n"
)


def _python(code: str, *args: str, env: dict[str, str] | None = None) -> list[float]:
    """Numbers on the last line printed by ``code`` run in a fresh interpreter."""
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         env=env, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"bench subprocess failed: {out.stderr.strip().splitlines()[-1:]}")
    return [float(x) for x in out.stdout.strip().splitlines()[-1].split()]


def compile_times() -> tuple[float, float]:
    """(cold, cached) start-up seconds of a fresh process running a tiny lifetime with
    numba's kernels (an empty numba cache, then the one it filled; no kernels ahead of
    time, as those are looked for in that cache: evoimrl.lifetime.aot)."""
    with tempfile.TemporaryDirectory(prefix="evoimrl-numba-") as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        env.pop("EVOIMRL_AOT_DIR", None)
        cold = _python(_WARM, env=env)[0]
        cached = _python(_WARM, env=env)[0]
    return cold, cached


def time_kernel(cfg: Config, repeats: int = 5, seed: int = 0,
                batch: int = DEFAULT_BATCH) -> dict[str, Any]:
    """Wall time of ``repeats`` warm batches of ``batch`` lifetimes of ``cfg`` and of
    ``repeats`` single lifetimes, alternating; ns per step of the best and median of each."""
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import run_lifetime, run_lifetimes
    from evoimrl.world.world import build_world

    genome = handcoded_genome(cfg)
    n_tasks = len(build_world(cfg.world, cfg.robot).tasks)
    steps = cfg.childhood_steps + n_tasks * cfg.lifetime.adulthood_steps_per_task
    run_lifetimes(cfg, [genome] * batch, list(range(batch)))  # compile or load from cache
    run_lifetime(cfg, genome, seed)
    together, alone, clocks = [], [], []
    for r in range(repeats):
        seeds = [seed + batch * r + i for i in range(batch)]
        clocks.append(clock_ghz())
        t = time.perf_counter()
        run_lifetimes(cfg, [genome] * batch, seeds)
        together.append((time.perf_counter() - t) / batch)
        t = time.perf_counter()
        run_lifetime(cfg, genome, seeds[0])
        alone.append(time.perf_counter() - t)
    best = min(together)
    out = {"steps": float(steps), "batch": float(batch), "ns_per_step": best / steps * 1e9,
           "ns_per_step_median": statistics.median(together) / steps * 1e9,
           "steps_per_second": steps / best,
           "ns_per_step_single": min(alone) / steps * 1e9,
           "ns_per_step_single_median": statistics.median(alone) / steps * 1e9}
    if all(g is not None for g in clocks):  # the cycles of each run at the clock before it
        ns = [t / steps * 1e9 for t in together]
        out["clock_ghz"] = statistics.median(clocks)
        out["cycles_per_step"] = min(t * g for t, g in zip(ns, clocks, strict=True))
        out["clock_ghz_runs"] = clocks
        out["ns_per_step_runs"] = ns
    return out


def bench_steps(child_per_expert: int = 20_000, adult_per_task: int = 100_000
                ) -> tuple[str, ...]:
    """The overrides that shorten a lifetime to the bench lifetime's length (by default 1/5 of
    the paper's, in its proportion)."""
    return (f"lifetime.childhood_steps_per_expert={child_per_expert}",
            f"lifetime.adulthood_steps_per_task={adult_per_task}",
            f"lifetime.fitness_window={min(adult_per_task, 50_000)}")


def run_bench(preset: str = "paper", overrides: tuple[str, ...] = (), repeats: int = 5,
              child_per_expert: int = 20_000, adult_per_task: int = 100_000,
              compile: bool = True, memory: bool = True,
              batch: int = DEFAULT_BATCH, config_file: str | None = None) -> dict[str, Any]:
    """``config_file`` (a TOML file, as ``--config``) applies after the preset, then the
    reduced step counts, then ``overrides``."""
    cfg = load_config(preset, config_file,
                      overrides=(*bench_steps(child_per_expert, adult_per_task), *overrides))
    from evoimrl.lifetime import aot

    out: dict[str, Any] = {"preset": preset, "n_experts": cfg.experts.n_experts,
                           "repeats": repeats, "kernels_ahead_of_time": aot.status()}
    out.update(time_kernel(cfg, repeats, batch=batch))
    if compile:
        out["compile_cold_s"], out["compile_cached_s"] = compile_times()
        if out["kernels_ahead_of_time"].startswith("used"):
            out["start_up_ahead_of_time_s"] = _python(_WARM)[0]
    if memory:
        rss, anon = _python(_FULL, preset, str(batch), config_file or "", *overrides)
        out["full_lifetime_max_rss_mb"] = rss
        if anon >= 0:
            out["full_lifetime_anonymous_mb"] = anon
    return out


def format_bench(r: dict[str, Any]) -> str:
    lines = [
        f"lifetime kernel ({r['preset']} preset, {r['n_experts']} experts, "
        f"{int(r['steps']):,} steps, best of {r['repeats']})",
        f"  ns per step        {r['ns_per_step']:8.1f}   (median {r['ns_per_step_median']:.1f}; "
        f"per core, jobs of {int(r['batch'])} as in evolve)",
        f"  steps per second   {r['steps_per_second']:12,.0f}",
        f"  ns per step alone  {r['ns_per_step_single']:8.1f}   (median "
        f"{r['ns_per_step_single_median']:.1f}; one lifetime, as evoimrl lifetime)",
    ]
    if "kernels_ahead_of_time" in r:
        lines.append(f"  kernels ahead of time: {r['kernels_ahead_of_time']}")
    if "cycles_per_step" in r:
        lines.append(f"  cycles per step    {r['cycles_per_step']:8.1f}   (fewest; clock "
                     f"median {r['clock_ghz']:.2f} GHz, {min(r['clock_ghz_runs']):.2f}-"
                     f"{max(r['clock_ghz_runs']):.2f}, measured before each run)")
    if "compile_cold_s" in r:
        lines.append(f"  start-up, cold     {r['compile_cold_s']:8.2f} s  (empty numba cache)")
        lines.append(f"  start-up, cached   {r['compile_cached_s']:8.2f} s  (numba's cache)")
    if "start_up_ahead_of_time_s" in r:
        lines.append(f"  start-up, ahead of time {r['start_up_ahead_of_time_s']:5.2f} s")
    if "full_lifetime_max_rss_mb" in r:
        lines.append(f"  full lifetime RSS  {r['full_lifetime_max_rss_mb']:8.1f} MB (max, whole "
                     f"process, a job of {int(r['batch'])} full lifetimes)")
    if "full_lifetime_anonymous_mb" in r:
        lines.append(f"    of which own     {r['full_lifetime_anonymous_mb']:8.1f} MB (anonymous, "
                     "at the end; the rest: shared libraries)")
    return "\n".join(lines)
