"""Instructions per adult (or childhood) step of the lifetime kernel, counted by valgrind.

    python benchmarks/instruction_count.py [--caches] [--phase adult|childhood]
                                           [--set SECTION.KEY=VALUE ...] [--out FILE.json]

Needs ``valgrind``. Lives a shortened ``paper`` lifetime (hand-coded reinforcers, seed 5,
20,000 childhood steps per expert) twice under ``valgrind --tool=cachegrind
--branch-sim=yes``, with 10,000 and with 30,000 adult steps per task, and divides the
difference of the two counts by the 120,000 extra adult steps. With ``--phase childhood``
the two lives have 10,000 adult steps per task and 20,000 and 60,000 childhood steps per
expert, and the difference is divided by the extra childhood steps (120,000 with 3 experts).
The kernel is compiled first, outside valgrind, for valgrind's virtual CPU
(``NUMBA_CPU_NAME=haswell`` with an explicit feature list, in a cache directory of its own):
numba's cache is keyed on the CPU, so under valgrind it would otherwise compile again, which
takes hours there. Counts: the compiled kernel (code without symbols, ``???``) and its
branches, and libm's ``exp``. ``--caches`` simulates the caches instead of the branches
(``--cache-sim=yes``, with a core of the AMD EPYC (Zen 3) machine of docs/performance.md: 32
KB L1 data, 512 KB L2 as the last level, 8-way, 64-byte lines) and counts the kernel's data
reads and their L1 and L2 misses. ``--set`` changes the lifetime's configuration (e.g.
``experts.n_experts=6``). Prints one JSON object. Takes 5-10 minutes (15-20 with
``--caches``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from _emit import Parser, emit, refuse, summary  # benchmarks/_emit.py

FEATURES = ("+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+f16c,+fma,+fxsr,+lzcnt,+mmx,+movbe,"
            "+popcnt,+sse,+sse2,+sse3,+sse4.1,+sse4.2,+ssse3,+xsave")
SMALL, LARGE = 10_000, 30_000


CACHES = ("--I1=32768,8,64", "--D1=32768,8,64", "--LL=524288,8,64")  # Zen 3: L1, L2
LENGTHS = ("lifetime.adulthood_steps_per_task", "lifetime.fitness_window",
           "lifetime.childhood_steps_per_expert")  # the two lives' lengths, set here


CHILD_SMALL, CHILD_LARGE = 20_000, 60_000  # --phase childhood: childhood steps per expert


def _config(sets: list[str], adult_steps: int = SMALL, child_steps: int = CHILD_SMALL):
    from evoimrl.config import load_config

    return load_config("paper", overrides=[f"lifetime.adulthood_steps_per_task={adult_steps}",
                                           "lifetime.fitness_window=1000",
                                           f"lifetime.childhood_steps_per_expert={child_steps}",
                                           *sets])


def _life(adult_steps: int, sets: list[str], child_steps: int = CHILD_SMALL) -> None:
    import numpy as np

    from evoimrl.genomes import handcoded_genome, random_genome
    from evoimrl.lifetime.run import run_lifetime

    cfg = _config(sets, adult_steps, child_steps)
    # the hand-coded genome exists for 3 experts; other numbers: a random one (seed 5)
    genome = handcoded_genome(cfg) if cfg.experts.n_experts == 3 else \
        random_genome(cfg, np.random.default_rng(5))
    print(run_lifetime(cfg, genome, seed=5).fitness)


def _tasks(sets: list[str]) -> int:
    from evoimrl.world.world import build_world

    cfg = _config(sets)
    return len(build_world(cfg.world, cfg.robot).tasks)


PHASES = ("adult", "childhood")  # --phase: per adult step or per childhood step


def phase_lives(phase: str) -> tuple[tuple[int, int], tuple[int, int]]:
    """The two lives counted for ``phase``: (adult steps per task, childhood steps per
    expert) of each; they differ only in that phase's length."""
    if phase == "childhood":
        return (SMALL, CHILD_SMALL), (SMALL, CHILD_LARGE)
    return (SMALL, CHILD_SMALL), (LARGE, CHILD_SMALL)


def phase_steps(phase: str, sets: list[str], tasks: int) -> int:
    """The steps of ``phase`` the second life has more than the first (the divisor)."""
    if phase == "childhood":
        return _config(sets).experts.n_experts * (CHILD_LARGE - CHILD_SMALL)
    return tasks * (LARGE - SMALL)


def _counts(path: Path) -> dict[str, int]:
    """Instructions of the code without symbols (the compiled kernel) and of libm's exp, and
    the kernel's branches (conditional and indirect) or, with the cache simulation, its data
    reads and their L1 and L2 (last-level) misses."""
    out = subprocess.run(["cg_annotate", "--auto=no", str(path)], check=True,
                         capture_output=True, text=True).stdout
    counts = {"kernel": 0, "exp": 0}
    events: list[str] = []
    for line in out.splitlines():
        tokens = line.split()  # counts, their percentages, then file:function
        if not events and tokens[:1] == ["Ir"]:  # the column header: Ir Bc Bcm Bi Bim, or
            events = [t for t in tokens if t != "file:function"]  # Ir I1mr ILmr Dr D1mr ...
            continue
        nums = [int(t.replace(",", "")) for t in tokens[:-1] if re.fullmatch(r"\d[\d,]*", t)]
        if len(nums) != len(events) or not nums:
            continue
        col = dict(zip(events, nums, strict=True))
        name = tokens[-1]
        if name == "???:???":
            counts["kernel"] += col["Ir"]
            for key, names in (("kernel_branches", ("Bc", "Bi")), ("kernel_reads", ("Dr",)),
                               ("kernel_l1_read_misses", ("D1mr",)),
                               ("kernel_l2_read_misses", ("DLmr",))):
                if all(n in col for n in names):
                    counts[key] = counts.get(key, 0) + sum(col[n] for n in names)
        elif re.search(r"(e_exp|w_exp)", name):
            counts["exp"] += col["Ir"]
    return counts


def checked_tasks(sets: list[str], tools: tuple[str, ...]) -> int:
    """Before any work: refuse (one line, exit 2) a ``--set`` of a length this script sets,
    a bad configuration, or a missing tool; return the configuration's number of tasks."""
    from evoimrl.errors import ConfigError

    fixed = [s for s in sets if s.split("=")[0].strip() in LENGTHS]
    if fixed:
        refuse(f"--set {fixed[0]}: the script sets {' and '.join(LENGTHS)} itself")
    try:
        tasks = _tasks(sets)
    except ConfigError as e:
        refuse(str(e))
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        refuse(f"needs {' and '.join(missing)} on the PATH (install valgrind)")
    return tasks


def valgrind_env(cache: str) -> dict[str, str]:
    """The environment of the lives counted: the kernel compiled for valgrind's virtual CPU,
    cached in ``cache`` (numba's cache is keyed on the CPU)."""
    return dict(os.environ, NUMBA_CPU_NAME="haswell", NUMBA_CPU_FEATURES=FEATURES,
                NUMBA_CACHE_DIR=cache)


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--caches", action="store_true",
                   help="simulate the caches (L1 and L2 misses) instead of the branches")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change the lifetime's configuration (repeatable)")
    p.add_argument("--phase", choices=PHASES, default="adult",
                   help="count per adult step (default) or per childhood step")
    p.add_argument("--life", type=int, help=argparse.SUPPRESS)
    p.add_argument("--child", type=int, default=CHILD_SMALL, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.life is not None:
        _life(args.life, args.set, args.child)
        return 0
    from evoimrl.errors import ConfigError
    from evoimrl.lifetime.warm import specialised

    tasks = checked_tasks(args.set, ("valgrind", "cg_annotate"))
    try:
        kernels = specialised()
    except ConfigError as e:
        refuse(str(e))
    me = [sys.executable, str(Path(__file__).resolve())]
    sets = [f"--set={s}" for s in args.set]
    sim = ["--cache-sim=yes", "--branch-sim=no", *CACHES] if args.caches else \
        ["--cache-sim=no", "--branch-sim=yes"]
    with tempfile.TemporaryDirectory() as tmp:
        env = valgrind_env(str(Path(tmp) / "cache"))
        print("compiling the kernel for valgrind's CPU ...", file=sys.stderr)
        subprocess.run(me + ["--life", str(SMALL), *sets], env=env, check=True,
                       capture_output=True)
        counts = []
        for adult, kid in phase_lives(args.phase):
            print(f"valgrind, {adult} adult steps per task, {kid} childhood steps per expert"
                  " ...", file=sys.stderr)
            out = Path(tmp) / f"cg.{adult}.{kid}"
            subprocess.run(["valgrind", "--tool=cachegrind", *sim,
                            f"--cachegrind-out-file={out}", *me, "--life", str(adult),
                            "--child", str(kid), *sets],
                           env=env, check=True, capture_output=True)
            counts.append(_counts(out))
    extra = phase_steps(args.phase, args.set, tasks)
    unit = f"{args.phase}_step"

    def per_step(key: str) -> float:
        return (counts[1][key] - counts[0][key]) / extra

    result: dict = {f"{unit}s": extra, "set": args.set, "specialised": list(kernels),
                    f"kernel_instructions_per_{unit}": round(per_step("kernel")),
                    f"libm_exp_instructions_per_{unit}": round(per_step("exp"))}
    if args.caches:
        result["caches"] = "L1 data 32 KB, L2 (last level) 512 KB, 8-way, 64-byte lines"
        for key in ("kernel_reads", "kernel_l1_read_misses", "kernel_l2_read_misses"):
            result[f"{key}_per_{unit}"] = round(per_step(key), 2)
    else:
        result[f"kernel_branches_per_{unit}"] = round(per_step("kernel_branches"))
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
