"""A cold compile of the lifetime kernel, function by function.

    python benchmarks/compile_time.py [N_EXPERTS] [--out FILE.json]

Runs ``evoimrl.lifetime.warm.warm_up(N)`` (default 3) in a fresh process with an empty
``NUMBA_CACHE_DIR``, so everything compiles, and reads numba's own timers for every compiled
function of ``evoimrl.lifetime.kernels``: the time under the compile lock (the function's
whole compilation, the functions it calls included) and under the LLVM lock, one entry per
compiled signature (a function compiled twice, e.g. once for a literal argument type, shows
twice). Prints one JSON object (and writes it to ``--out``): wall and CPU seconds of the
whole warm-up, and the functions, slowest first.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from _emit import Parser, emit, summary  # benchmarks/_emit.py


def _child(n_experts: int) -> dict:
    import numba

    from evoimrl.lifetime import kernels, warm

    wall, cpu = time.perf_counter(), time.process_time()
    warm.warm_up(n_experts)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    functions = []
    for name in dir(kernels):
        f = getattr(kernels, name)
        if not isinstance(f, numba.core.registry.CPUDispatcher):
            continue
        for meta in f.get_metadata().values():
            timers = meta.get("timers", {})
            functions.append({"function": name,
                              "compile_s": round(timers.get("compiler_lock", 0.0), 1),
                              "llvm_s": round(timers.get("llvm_lock", 0.0), 1)})
    functions.sort(key=lambda r: -r["compile_s"])
    return {"n_experts": n_experts, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "numba": numba.__version__, "functions": functions}


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("n_experts", type=int, nargs="?", default=3)
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.n_experts < 1:
        p.error("n_experts: must be >= 1")
    if args.child:
        print(json.dumps(_child(args.n_experts)))
        return 0
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, __file__, str(args.n_experts), "--child"],
                             env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.stderr.write(out.stderr)
        return out.returncode
    result = json.loads(out.stdout.strip().splitlines()[-1])
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
