"""Say so on stderr before a command waits for numba to compile the lifetime kernel.

The kernel is compiled once per number of experts (part of its type) and cached on disk next to
``lifetime/kernels.py`` (or in ``NUMBA_CACHE_DIR``). When no cached build fits this machine, the
sources and that number of experts, the first lifetime of a process compiles it: tens of
seconds without output. :func:`kernel_cached` looks in numba's cache index without compiling
anything; :func:`notice_compile` prints one line when the cache will not be used.
"""

from __future__ import annotations

import sys


def kernel_cached(n_experts: int) -> bool | None:
    """Whether numba's on-disk cache holds the lifetime kernel for ``n_experts`` experts,
    built for this machine from the current sources. ``None`` when that cannot be told (numba's
    cache layout is not a public API)."""
    try:
        from evoimrl.lifetime import kernels as K

        disp = K.lifetime_kernel
        if disp.overloads:  # compiled in this process already
            return True
        cache = disp._cache
        index = cache._cache_file._load_index()  # {} when missing or stale (source stamp)
        magic = disp.targetctx.codegen().magic_tuple()
        for key in index:  # (signature, target machine, source hashes)
            sig, target = key[0], key[1]
            if target == magic and getattr(sig[-1], "count", None) == n_experts:
                return True
        return False
    except Exception:  # noqa: BLE001 - a notice must never break a command
        return None


def notice_compile(n_experts: int, quiet: bool = False) -> bool:
    """Print one line on stderr if the lifetime kernel is about to be compiled; return whether
    it was printed."""
    from evoimrl.lifetime import warm

    if quiet or kernel_cached(n_experts) is not False:
        return False
    print(f"evoimrl: compiling the lifetime kernel for {n_experts} experts (once per install "
          f"and number of experts; {warm.EXPECTED}) ...", file=sys.stderr, flush=True)
    warm.announced(n_experts)  # the kernel's own notice stays silent
    return True
