"""Cost of the operations a lifetime step is made of, compiled the way the kernel is.

    python benchmarks/primitives.py

Reports ns per call of: ``exp`` in a dependent chain (its latency, as on the kernel's chain
of work from one step to the next), ``sin`` and ``cos`` of one angle in a dependent chain, and
one uniform and one normal draw from the numpy generator the kernel uses (throughput: draws do
not depend on the robot's state). On x86-64 also the core's clock while it runs
(``clock_ghz``): a chain of dependent integer additions, one cycle each, in inline assembly
the compiler cannot shorten. Prints one JSON object.
"""

from __future__ import annotations

import json
import math
import platform
import time

import numba
import numpy as np
from llvmlite import binding, ir
from numba import types
from numba.extending import intrinsic

ADDS = 4  # dependent additions per call of _adds


@intrinsic
def _adds(typingctx, x):
    """``x`` doubled ADDS times by ADDS dependent additions (x86-64 inline assembly)."""
    def impl(context, builder, signature, args):
        fty = ir.FunctionType(ir.IntType(64), [ir.IntType(64)])
        asm = ir.InlineAsm(fty, "\n\t".join(["addq $0, $0"] * ADDS), "=r,0", side_effect=True)
        return builder.call(asm, [args[0]])
    return types.int64(types.int64), impl


@numba.njit(_nrt=False, error_model="numpy")
def _add_chain(n):
    x = np.int64(1)
    for _ in range(n):
        x = _adds(x)
    return x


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
    if platform.machine().lower() in ("x86_64", "amd64"):
        binding.initialize_native_asmparser()  # (numba does not: inline assembly needs it)
        _add_chain(10)
        best = math.inf
        for _ in range(repeats):
            t = time.perf_counter()
            _add_chain(n)
            best = min(best, time.perf_counter() - t)
        out["clock_ghz"] = round(ADDS * n / best / 1e9, 3)
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
