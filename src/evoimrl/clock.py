"""The core's clock while a benchmark runs, measured, not read from the system.

A virtual machine's reported frequency says little about the cycles it gets. The clock is
timed here on a chain of dependent integer additions in x86-64 inline assembly, one cycle
each on every x86-64 processor, which the compiler can neither shorten nor vectorise. So
``ns per step x GHz`` is the cycles a step took: a number that does not move with the clock.
It still moves in a virtual machine's slow spells (on the project's machine the same
lifetime took 450 to 610 cycles per step from one spell to the next at about the same clock:
docs/performance.md). On other processors :func:`clock_ghz` returns None."""

from __future__ import annotations

import math
import platform
import time

import numba
import numpy as np
from llvmlite import binding, ir
from numba import types
from numba.extending import intrinsic

ADDS = 4  # dependent additions per call of _adds

binding.initialize_native_asmparser()  # numba does not, and inline assembly needs it


def available() -> bool:
    """Whether this processor runs the chain (x86-64)."""
    return platform.machine().lower() in ("x86_64", "amd64")


@intrinsic
def _adds(typingctx, x):
    """``x`` doubled ADDS times by ADDS dependent additions (x86-64 inline assembly)."""
    def impl(context, builder, signature, args):
        fty = ir.FunctionType(ir.IntType(64), [ir.IntType(64)])
        asm = ir.InlineAsm(fty, "\n\t".join(["addq $0, $0"] * ADDS), "=r,0", side_effect=True)
        return builder.call(asm, [args[0]])
    return types.int64(types.int64), impl


@numba.njit(_nrt=False, error_model="numpy")
def add_chain(n):
    """1 doubled ADDS x ``n`` times, one dependent addition after the other (wraps to 0 after
    64 doublings)."""
    x = np.int64(1)
    for _ in range(n):
        x = _adds(x)
    return x


def clock_ghz(additions: int = 20_000_000, repeats: int = 3) -> float | None:
    """The core's clock in GHz: ``additions`` dependent additions timed ``repeats`` times,
    the fastest (about 7 ms each at 3 GHz); None on a processor other than x86-64."""
    if not available():
        return None
    n = max(1, additions // ADDS)
    add_chain(1)  # compile
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        add_chain(n)
        best = min(best, time.perf_counter() - t)
    return ADDS * n / best / 1e9
