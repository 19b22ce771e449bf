"""Instructions per adult step of the lifetime kernel, counted by valgrind.

    python benchmarks/instruction_count.py [--out FILE.json]

Needs ``valgrind``. Lives a shortened ``paper`` lifetime (hand-coded reinforcers, seed 5,
20,000 childhood steps per expert) twice under ``valgrind --tool=cachegrind
--branch-sim=yes``, with 10,000 and with 30,000 adult steps per task, and divides the
difference of the two counts by the 120,000 extra adult steps. The kernel is compiled first,
outside valgrind, for valgrind's virtual CPU (``NUMBA_CPU_NAME=haswell`` with an explicit
feature list, in a cache directory of its own): numba's cache is keyed on the CPU, so under
valgrind it would otherwise compile again, which takes hours there. Counts: the compiled
kernel (code without symbols, ``???``) and its branches, and libm's ``exp``. Prints one JSON
object. Takes 5-10 minutes.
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

from _emit import emit, refuse  # benchmarks/_emit.py (scripts run as python benchmarks/X.py)

FEATURES = ("+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+f16c,+fma,+fxsr,+lzcnt,+mmx,+movbe,"
            "+popcnt,+sse,+sse2,+sse3,+sse4.1,+sse4.2,+ssse3,+xsave")
SMALL, LARGE = 10_000, 30_000


def _life(adult_steps: int) -> None:
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import run_lifetime

    cfg = load_config("paper", overrides=[f"lifetime.adulthood_steps_per_task={adult_steps}",
                                          "lifetime.fitness_window=1000",
                                          "lifetime.childhood_steps_per_expert=20000"])
    print(run_lifetime(cfg, handcoded_genome(cfg), seed=5).fitness)


def _tasks() -> int:
    from evoimrl.config import load_config
    from evoimrl.world.world import build_world

    cfg = load_config("paper")
    return len(build_world(cfg.world, cfg.robot).tasks)


def _counts(path: Path) -> dict[str, int]:
    """Instructions of the code without symbols (the compiled kernel) and of libm's exp, and
    the kernel's branches (conditional and indirect)."""
    out = subprocess.run(["cg_annotate", "--auto=no", str(path)], check=True,
                         capture_output=True, text=True).stdout
    counts = {"kernel": 0, "exp": 0, "kernel_branches": 0}
    for line in out.splitlines():
        tokens = line.split()  # counts, their percentages, then file:function
        nums = [int(t.replace(",", "")) for t in tokens[:-1] if re.fullmatch(r"\d[\d,]*", t)]
        if len(nums) < 5:
            continue
        name = tokens[-1]
        if name == "???:???":  # columns Ir Bc Bcm Bi Bim
            counts["kernel"] += nums[0]
            counts["kernel_branches"] += nums[1] + nums[3]
        elif re.search(r"(e_exp|w_exp)", name):
            counts["exp"] += nums[0]
    return counts


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--life", type=int, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.life is not None:
        _life(args.life)
        return 0
    missing = [t for t in ("valgrind", "cg_annotate") if shutil.which(t) is None]
    if missing:
        refuse(f"needs {' and '.join(missing)} on the PATH (install valgrind)")
    me = [sys.executable, str(Path(__file__).resolve())]
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CPU_NAME="haswell", NUMBA_CPU_FEATURES=FEATURES,
                   NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
        print("compiling the kernel for valgrind's CPU ...", file=sys.stderr)
        subprocess.run(me + ["--life", str(SMALL)], env=env, check=True, capture_output=True)
        counts = {}
        for steps in (SMALL, LARGE):
            print(f"valgrind, {steps} adult steps per task ...", file=sys.stderr)
            out = Path(tmp) / f"cg.{steps}"
            subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no",
                            "--branch-sim=yes", f"--cachegrind-out-file={out}", *me,
                            "--life", str(steps)], env=env, check=True, capture_output=True)
            counts[steps] = _counts(out)
    extra = _tasks() * (LARGE - SMALL)
    result = {"adult_steps": extra,
              "kernel_instructions_per_adult_step":
                  round((counts[LARGE]["kernel"] - counts[SMALL]["kernel"]) / extra),
              "libm_exp_instructions_per_adult_step":
                  round((counts[LARGE]["exp"] - counts[SMALL]["exp"]) / extra),
              "kernel_branches_per_adult_step":
                  round((counts[LARGE]["kernel_branches"] - counts[SMALL]["kernel_branches"])
                        / extra)}
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
