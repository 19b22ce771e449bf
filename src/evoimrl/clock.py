"""The core's clock while a benchmark runs, measured, not read from the system.

A virtual machine's reported frequency says little about the cycles it gets. The clock is
timed here on a chain of dependent integer additions in x86-64 inline assembly, one cycle
each on every x86-64 processor, which the compiler can neither shorten nor vectorise. So
``ns per step x GHz`` is the cycles a step took: a number that does not move with the clock.
It still moves in a virtual machine's slow spells (on the project's machine the same
lifetime took 450 to 610 cycles per step from one spell to the next, while the clock moved by
less than a tenth: docs/performance.md). On other processors, or when the chain cannot be
compiled or run (e.g. with ``NUMBA_DISABLE_JIT``), :func:`clock_ghz` returns None."""

from __future__ import annotations

import functools
import math
import platform
import time

import numba
import numpy as np
from llvmlite import binding, ir
from numba import types
from numba.extending import intrinsic

ADDS = 4  # dependent additions per call of _adds
MIN_ADDITIONS = 1_000_000  # below this the call's own overhead is a visible part of the time


@functools.cache
def available() -> bool:
    """Whether this processor runs the chain (x86-64) and LLVM's assembly parser, which numba
    does not initialise and inline assembly needs, could be initialised (once, here)."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        binding.initialize_native_asmparser()
    except (AttributeError, RuntimeError):  # an llvmlite without it
        return False
    return True


@intrinsic
def _adds(typingctx, x):
    """``x`` doubled ADDS times by ADDS dependent additions (x86-64 inline assembly)."""
    def impl(context, builder, signature, args):
        fty = ir.FunctionType(ir.IntType(64), [ir.IntType(64)])
        asm = ir.InlineAsm(fty, "\n\t".join(["addq $0, $0"] * ADDS), "=r,0", side_effect=True)
        return builder.call(asm, [args[0]])
    return types.int64(types.int64), impl


@numba.njit(_nrt=False, error_model="numpy")
def _chain(n):
    x = np.int64(1)
    for _ in range(n):
        x = _adds(x)
    return x


def add_chain(n: int) -> int:
    """1 doubled ADDS x ``n`` times, one dependent addition after the other (wraps to 0 after
    64 doublings). Raises RuntimeError where the chain cannot run (:func:`available`)."""
    if not available():
        raise RuntimeError("the addition chain needs x86-64 and LLVM's assembly parser")
    return int(_chain(n))


def clock_ghz(additions: int = 20_000_000, repeats: int = 3) -> float | None:
    """The core's clock in GHz: ``additions`` (>= MIN_ADDITIONS) dependent additions timed
    ``repeats`` (>= 1) times, the fastest (about 7 ms each at 3 GHz). None when the chain
    cannot be compiled or run here: another processor than x86-64, numba's JIT disabled, or
    a failure of the compiler (the clock is an extra of a benchmark, never its end)."""
    if repeats < 1:
        raise ValueError(f"clock_ghz: repeats must be >= 1, got {repeats}")
    if additions < MIN_ADDITIONS:
        raise ValueError(f"clock_ghz: additions must be >= {MIN_ADDITIONS:,}, got {additions}")
    if not available() or numba.config.DISABLE_JIT:
        return None
    n = additions // ADDS
    try:
        _chain(1)  # compile
        best = math.inf
        for _ in range(repeats):
            t = time.perf_counter()
            _chain(n)
            best = min(best, time.perf_counter() - t)
    except Exception:  # noqa: BLE001 (inline assembly the compiler refuses: no clock)
        return None
    return ADDS * n / best / 1e9 if best > 0 else None
