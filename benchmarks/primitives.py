"""Cost of the operations a lifetime step is made of, compiled the way the kernel is.

    python benchmarks/primitives.py [--n CALLS] [--repeats R]

Reports ns per call of: ``exp`` in a dependent chain (its latency, as on the kernel's chain
of work from one step to the next), ``sin`` and ``cos`` of one angle in a dependent chain, and
one uniform and one normal draw from the numpy generator the kernel uses (throughput: draws do
not depend on the robot's state). On x86-64 also the core's clock while it runs
(``clock_ghz``, :func:`evoimrl.clock.clock_ghz`). Prints one JSON object.
"""

from __future__ import annotations

import json
import math
import time

import numba
import numpy as np
from _emit import Parser, positive, summary  # benchmarks/_emit.py

from evoimrl.clock import MIN_ADDITIONS, clock_ghz


@numba.njit(_nrt=False, error_model="numpy")
def _exp_chain(n):
    x = 0.1
    for _ in range(n):
        x = math.exp(-x)
    return x


@numba.njit(_nrt=False, error_model="numpy")
def _sincos_chain(n):
    x = 0.1
    for _ in range(n):
        x = math.sin(x) + math.cos(x)
    return x


@numba.njit(_nrt=False, error_model="numpy")
def _uniforms(rng, n):
    s = 0.0
    for _ in range(n):
        s += rng.random()
    return s


@numba.njit(_nrt=False, error_model="numpy")
def _normals(rng, n):
    s = 0.0
    for _ in range(n):
        s += rng.normal()
    return s


def main(n: int = 10_000_000, repeats: int = 3) -> dict[str, float]:
    rng = np.random.Generator(np.random.PCG64(1))
    cases = {"exp_chain_ns": (_exp_chain, ()), "sin_plus_cos_chain_ns": (_sincos_chain, ()),
             "uniform_draw_ns": (_uniforms, (rng,)), "normal_draw_ns": (_normals, (rng,))}
    out = {}
    for name, (fn, args) in cases.items():
        fn(*args, 10)  # compile
        best = math.inf
        for _ in range(repeats):
            t = time.perf_counter()
            fn(*args, n)
            best = min(best, time.perf_counter() - t)
        out[name] = round(best / n * 1e9, 2)
    ghz = clock_ghz(max(n, MIN_ADDITIONS), repeats)
    if ghz is not None:
        out["clock_ghz"] = round(ghz, 3)
    return out


if __name__ == "__main__":
    ap = Parser(description=summary(__doc__))
    ap.add_argument("--n", type=positive, default=10_000_000, help="calls timed per case")
    ap.add_argument("--repeats", type=positive, default=3, help="timings per case, the fastest")
    a = ap.parse_args()
    print(json.dumps(main(a.n, a.repeats)))
