"""Load the compiled lifetime kernel ahead of use, and say so when it must be compiled.

numba compiles the kernel on its first call and keeps the machine code in its cache
(``__pycache__`` beside ``kernels.py``, or ``NUMBA_CACHE_DIR``); later processes load it in
well under a second. A fresh install or an edit of ``kernels.py`` means compiling again,
which takes minutes: the kernel for the presets' 3 experts, and the first time another
number of experts is used, the one kernel for every other number (``kernels.experts_tag``).
``make install`` runs ``python -m evoimrl.lifetime.warm`` so that the first command after
it does not wait; a command that does have to compile says so on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
from collections.abc import Iterator
from typing import Any

# loading from the cache takes 0.4-0.5 s: a first call still running after this is compiling
NOTICE_AFTER_S = 3.0
EXPECTED = "2 to 7 minutes on an idle 2-core machine, longer on a busy one"

_loaded: set[tuple[str, int]] = set()
_announced: set[int] = set()


def _notice(what: str) -> None:
    print(f"evoimrl: compiling the {what} (once per install; {EXPECTED}) ...",
          file=sys.stderr, flush=True)


SPECIALISE_ENV = "EVOIMRL_SPECIALISE"
MAX_CHILDREN = 40  # 32 experts and 8 sub-selectors (the config's limits)


def specialised() -> tuple[int, ...]:
    """The numbers of the selector's children N (experts.n_experts + selector.sub_selectors;
    without sub-selectors the number of experts) with a compiled kernel of their own, N a
    constant in it: ``EVOIMRL_SPECIALISE`` (numbers separated by commas), by default 3. Every
    other number runs the one kernel that reads N at run time. Lives are the same bit for bit
    either way; a kernel of its own costs one more compilation and runs faster (6 experts:
    1,223 instead of 1,618 instructions per adult step, docs/performance.md). Raises
    ConfigError for a value that is not such a list."""
    from evoimrl.errors import ConfigError
    from evoimrl.lifetime.kernels import SPECIALISED

    raw = os.environ.get(SPECIALISE_ENV, "").strip()
    if not raw:
        return SPECIALISED
    try:
        numbers = tuple(sorted({int(t) for t in raw.split(",")}))
    except ValueError:
        numbers = ()
    if not numbers or not all(1 <= n <= MAX_CHILDREN for n in numbers):
        raise ConfigError(f"{SPECIALISE_ENV}={raw!r}: must be numbers of children "
                          f"(experts.n_experts + selector.sub_selectors) in [1, {MAX_CHILDREN}] "
                          "separated by commas (e.g. 3,6)")
    return numbers


def _served(n_experts: int) -> int:
    from evoimrl.lifetime.kernels import compiled_for

    return compiled_for(n_experts, specialised())


@contextlib.contextmanager
def compile_notice(kernel: str, n_experts: int) -> Iterator[None]:
    """Around the first call of ``kernel`` for ``n_experts`` in this process: if it has not
    returned after ``NOTICE_AFTER_S`` (it is compiling, not loading from the cache), say so
    on stderr."""
    from evoimrl.lifetime.kernels import kernel_name

    served = _served(n_experts)
    key = (kernel, served)
    if key in _loaded or served in _announced:
        yield
        _loaded.add(key)
        return
    what = f"{kernel} for {kernel_name(n_experts, specialised())}"
    timer = threading.Timer(NOTICE_AFTER_S, _notice, (what,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
    _loaded.add(key)


def announced(n_experts: int) -> None:
    """The caller has said that the lifetime kernel for ``n_experts`` will compile: no second
    notice from :func:`compile_notice`."""
    _announced.add(_served(n_experts))


def ensure_compiled(kernel: Any, args: tuple, what: str, n_experts: int) -> None:
    """Load the numba ``kernel``'s machine code for these arguments' types from the cache, or
    compile it, before the (long) call itself: only this part is timed by
    :func:`compile_notice`, so a long first lifetime is not taken for a compilation."""
    if (what, _served(n_experts)) in _loaded:
        return
    sig = tuple(kernel.typeof_pyval(a) for a in args)
    with compile_notice(what, n_experts):
        kernel.compile(sig)


def warm_up(n_experts: int = 3) -> None:
    """Load (or compile) the lifetime kernel for ``n_experts`` experts with one tiny lifetime:
    the kernel of its own for a number of :func:`specialised` (by default 3), or the one for
    every other number (see ``kernels.experts_tag``)."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import run

    cfg = load_config("smoke", overrides=[f"experts.n_experts={n_experts}"])
    run.run_lifetimes(cfg, [handcoded_genome(cfg)], [0])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evoimrl.lifetime.warm",
                                description="Compile (or load) the lifetime kernel into "
                                "numba's cache.")
    p.add_argument("n_experts", type=int, nargs="*", default=[3],
                   help="numbers of experts to compile for (default 3, the presets'; any "
                   "other number compiles the kernel that serves every other number)")
    args = p.parse_args(argv)
    bad = [n for n in args.n_experts if not 1 <= n <= 32]
    if bad:
        p.exit(2, f"n_experts: {bad[0]} is not in [1, 32]\n")
    from evoimrl.errors import ConfigError

    try:
        specialised()
    except ConfigError as e:
        p.exit(2, f"{e}\n")
    for n in args.n_experts:
        warm_up(n)
    return 0


if __name__ == "__main__":
    sys.exit(main())
