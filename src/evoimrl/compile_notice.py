"""Say so on stderr before a command waits for numba to compile the lifetime kernel.

The kernel is compiled for the presets' 3 experts (3 is part of its type) and once more for
every other number of experts (``kernels.experts_tag``), and cached on disk next to
``lifetime/kernels.py`` (or in ``NUMBA_CACHE_DIR``). When no cached build fits this machine, the
sources and that number of experts, the first lifetime of a process compiles it: minutes
without output. :func:`kernel_cached` looks in numba's cache index without compiling
anything; :func:`notice_compile` prints one line when the cache will not be used.
"""

from __future__ import annotations

import sys

# re-exported: the check lives beside the kernel's warm-up, which uses it too
from evoimrl.lifetime.warm import kernel_cached


def notice_compile(n_experts: int, quiet: bool = False) -> bool:
    """Print one line on stderr if the lifetime kernel is about to be compiled; return whether
    it was printed."""
    from evoimrl.lifetime import warm

    if quiet or kernel_cached(n_experts) is not False:
        return False
    from evoimrl.lifetime.kernels import kernel_name

    name = kernel_name(n_experts, warm.specialised())
    print(f"evoimrl: compiling the lifetime kernel for {name} (once per "
          f"install; {warm.EXPECTED}) ...", file=sys.stderr, flush=True)
    warm.announced(n_experts)  # the kernel's own notice stays silent
    return True
