"""The cold compile of the lifetime kernels, part by part: what ``make install`` waits for.

    python benchmarks/compile_parts.py [--out FILE.json]

Compiles, each in a fresh process with an empty numba cache of its own, two at a time (as
``make install`` runs its two processes on 2 cores): first the lanes kernel for 3 experts
alone beside the kernel of one lifetime for 3 experts alone, then both 3-expert kernels in
one process (``both_3``, what ``python -m evoimrl.lifetime.warm`` compiles in one of its
processes) beside the kernel for every other number of experts (``single_1``, its other
process). Each part is a ``smoke`` lifetime: ``run_lifetime`` (the kernel of one lifetime),
``run_lifetimes`` of one life (the lanes kernel). Reports each part's wall, user and system
time and the compile's own seconds; ``install_s`` is the longer of the second pair, and
``three_processes_at_least_s`` what the 3-expert kernels in two processes of their own
would take at least beside the other number's (one core then runs two of the three
processes: the two shortest, at best). Takes about 10
minutes; the machine should be otherwise idle.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _emit import Parser, cpu, emit, summary  # benchmarks/_emit.py

PAIRS = ((("lanes", 3), ("single", 3)), (("both", 3), ("single", 1)))


def _part(part: str, n: int) -> None:
    """In this process: compile (or load) the ``part`` of the kernels for ``n`` experts,
    and print the seconds it took as JSON."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import run

    cfg = load_config("smoke", overrides=[f"experts.n_experts={n}"])
    t0 = time.perf_counter()
    if part in ("single", "both"):
        run.run_lifetime(cfg, handcoded_genome(cfg), 0)
    t1 = time.perf_counter()
    if part in ("lanes", "both"):
        run.run_lifetimes(cfg, [handcoded_genome(cfg)], [0])
    t2 = time.perf_counter()
    print(json.dumps({"single_s": round(t1 - t0, 1), "lanes_s": round(t2 - t1, 1)}))


def _pair(pair, tmp: str) -> dict:
    procs = {}
    for part, n in pair:
        cache = tempfile.mkdtemp(dir=tmp)
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        start = time.perf_counter()
        procs[f"{part}_{n}"] = (start, subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--part", part, "--n", str(n)],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True))
    out = {}
    names = {proc.pid: name for name, (_, proc) in procs.items()}
    while names:  # each part's times when it ends (its one line of output is short)
        pid, status, usage = os.wait4(-1, 0)
        if pid not in names:
            continue
        name = names.pop(pid)
        start, proc = procs[name]
        wall = time.perf_counter() - start
        if status != 0:
            raise SystemExit(f"compile_parts.py: the part {name} failed")
        out[name] = {"wall_s": round(wall, 1), "user_s": round(usage.ru_utime, 1),
                     "sys_s": round(usage.ru_stime, 1), **json.loads(proc.stdout.read())}
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--part", choices=("single", "lanes", "both"), help=argparse.SUPPRESS)
    p.add_argument("--n", type=int, default=3, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.part:
        _part(args.part, args.n)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        pairs = []
        for pair in PAIRS:
            print(f"compiling {' and '.join(f'{a}_{n}' for a, n in pair)} ...",
                  file=sys.stderr)
            pairs.append(_pair(pair, tmp))
    three = sorted([pairs[0]["lanes_3"]["wall_s"], pairs[0]["single_3"]["wall_s"],
                    pairs[1]["single_1"]["wall_s"]])
    result = {"machine": cpu(), "cpus": os.cpu_count(), "pairs": pairs,
              "install_s": max(v["wall_s"] for v in pairs[1].values()),
              "three_processes_at_least_s": round(three[0] + three[1], 1)}
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
