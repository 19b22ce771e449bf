"""The kernel's ``exp`` against libm's: the same values, and what each costs.

    python benchmarks/exp_values.py [--values N] [--out FILE.json]

Compares ``kernels.exp_inplace`` (vector instructions, the kernel's softmax) and
``kernels.exp_inline`` (one value in line, its sigmoids) with numba's ``math.exp`` (a call of
the C library's ``exp``) bit for bit on N values of each of five kinds: the softmax's
arguments (uniform on [-40, 0]), a normal of standard deviation 3, uniform on [-800, 800]
(past the range the algorithm scales apart, |x| >= 512, where libm is called), arbitrary bit
patterns, and tiny numbers (|x| < 1e-14). Then times each over 10^7 values of [-20, 0] (ns per
value, best of 5: a loop of independent values, so throughput). Prints one JSON object.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
from _emit import Parser, cpu, emit, refuse, summary  # benchmarks/_emit.py

from evoimrl.lifetime import kernels as K


@numba.njit(_nrt=False, error_model="numpy")
def _vector(a):
    K.exp_inplace(a, a.shape[0])


@numba.njit(_nrt=False, error_model="numpy")
def _inline(a):
    for i in range(a.shape[0]):
        a[i] = K.exp_inline(a[i])


@numba.njit(_nrt=False, error_model="numpy")
def _libm(a):
    for i in range(a.shape[0]):
        a[i] = math.exp(a[i])


def _differ(a: np.ndarray, b: np.ndarray) -> int:
    """Values whose bits differ (two nans count as equal)."""
    nan = np.isnan(a) & np.isnan(b)
    return int(np.count_nonzero((a.view(np.uint64) != b.view(np.uint64)) & ~nan))


def main() -> int:
    ap = Parser(description=summary(__doc__))
    ap.add_argument("--values", type=int, default=10_000_000, help="values of each kind")
    ap.add_argument("--out", help="also write the JSON object to this file")
    args = ap.parse_args()
    if args.values < 1:
        refuse(f"--values must be a positive number of values, not {args.values}")
    rng = np.random.default_rng(2026)
    n = args.values
    kinds = {
        "uniform [-40, 0]": rng.uniform(-40.0, 0.0, n),
        "normal, sd 3": rng.normal(0.0, 3.0, n),
        "uniform [-800, 800]": rng.uniform(-800.0, 800.0, n),
        "bit patterns": rng.integers(0, 2 ** 64, n, dtype=np.uint64).view(np.float64),
        "tiny": rng.uniform(-1e-14, 1e-14, n),
    }
    compared = {}
    for name, x in kinds.items():
        want = x.copy()
        _libm(want)
        got = {}
        for label, f in (("vector", _vector), ("inline", _inline)):
            y = x.copy()
            f(y)
            got[label] = _differ(y, want)
        compared[name] = {"values": n, "differing_vector": got["vector"],
                          "differing_inline": got["inline"]}
    x = rng.uniform(-20.0, 0.0, 10_000_000)
    timing = {}
    for label, f in (("vector", _vector), ("inline", _inline), ("libm", _libm)):
        best = math.inf
        for _ in range(5):
            y = x.copy()
            t = time.perf_counter()
            f(y)
            best = min(best, time.perf_counter() - t)
        timing[label] = round(best / len(x) * 1e9, 2)
    return emit({"compared_with_libm": compared, "ns_per_value": timing,
                 "machine": cpu()}, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
