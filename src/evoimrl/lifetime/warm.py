"""Load the compiled lifetime kernel ahead of use, and say so when it must be compiled.

numba compiles the kernel on its first call and keeps the machine code in its cache
(``__pycache__`` beside ``kernels.py``, or ``NUMBA_CACHE_DIR``); later processes load it in
well under a second. A fresh install or an edit of ``kernels.py`` means compiling again,
which takes minutes: the kernel for the presets' 3 experts, and the first time another
number of experts is used, the one kernel for every other number (``kernels.experts_tag``).
``make install`` runs ``python -m evoimrl.lifetime.warm`` so that the first command after it
does not wait (and then links the compiled kernels into one extension module, which
processes use without setting up numba's compiler: :mod:`evoimrl.lifetime.aot`); a command
that does have to compile says so on stderr. Kernels that must compile compile at the same
time, one process each (:func:`warm_all`), their saves into numba's cache taken in turn
(:func:`install_cache_lock`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Any

try:
    import fcntl  # the lock on numba's cache (install_cache_lock)
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

# loading from the cache takes 0.4-0.5 s: a first call still running after this is compiling
NOTICE_AFTER_S = 3.0
# ... unless the cache's index lists the kernel: then a slow load (a busy machine, a process
# traced by tracemalloc: over 3 s) is still a load, and only a call still running after this,
# numba recompiling a kernel it could not load, is taken for a compilation
NOTICE_CACHED_AFTER_S = 30.0
EXPECTED = "2 to 9 minutes on an idle 2-core machine, longer on a busy one"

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


def kernel_cached(n_experts: int) -> bool | None:
    """Whether numba's on-disk cache holds the lifetime kernel for ``n_experts`` experts,
    built for this machine from the current sources. ``None`` when that cannot be told (numba's
    cache layout is not a public API)."""
    try:
        import numba

        from evoimrl.lifetime import kernels as K

        # the type of the kernel's last argument tells which compiled kernel a signature is
        tag = numba.typeof(K.experts_tag(n_experts, specialised()))
        kernels = [(K.lifetime_kernel, -1)]  # (dispatcher, the tag's place in a signature)
        if _lanes(n_experts):
            kernels.append((K.lifetime_lanes, 2))
        return all(_has(disp, at, tag) for disp, at in kernels)
    except Exception:  # noqa: BLE001 - a notice must never break a command
        return None


def _lanes(n_experts: int) -> bool:
    """Whether lives with ``n_experts`` children can live in lanes (kernels.lanes_cover)."""
    from evoimrl.lifetime import kernels as K

    return n_experts == K.LANES_EXPERTS and K.LANES_EXPERTS in specialised()


def _has(disp: Any, at: int, tag: Any) -> bool:
    """Whether the dispatcher ``disp`` has a signature with ``tag`` at ``at``, compiled in
    this process or in numba's on-disk cache for this machine and the current sources."""
    if any(sig[at] == tag for sig in disp.overloads):  # compiled in this process
        return True
    index = disp._cache._cache_file._load_index()  # {} when missing or stale (source stamp)
    magic = disp.targetctx.codegen().magic_tuple()
    # (keys: signature, target machine, source hashes)
    return any(key[1] == magic and key[0][at] == tag for key in index)


def _served(n_experts: int) -> int:
    from evoimrl.lifetime.kernels import compiled_for

    return compiled_for(n_experts, specialised())


@contextlib.contextmanager
def compile_notice(kernel: str, n_experts: int) -> Iterator[None]:
    """Around the first call of ``kernel`` for ``n_experts`` in this process: if it has not
    returned after ``NOTICE_AFTER_S`` (it is compiling, not loading from the cache), say so
    on stderr; after ``NOTICE_CACHED_AFTER_S`` when numba's cache lists the kernel
    (:func:`kernel_cached`)."""
    from evoimrl.lifetime.kernels import kernel_name

    served = _served(n_experts)
    key = (kernel, served)
    if key in _loaded or served in _announced:
        yield
        _loaded.add(key)
        return
    what = f"{kernel} for {kernel_name(n_experts, specialised())}"
    after = NOTICE_CACHED_AFTER_S if kernel_cached(n_experts) is True else NOTICE_AFTER_S
    timer = threading.Timer(after, _notice, (what,))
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
    every other number (see ``kernels.experts_tag``), into numba's cache (not from a module
    built ahead of time: :func:`evoimrl.lifetime.aot.numba_only`)."""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import aot, run

    cfg = load_config("smoke", overrides=[f"experts.n_experts={n_experts}"])
    with aot.numba_only():  # numba's kernels, even where a module built ahead of time serves
        run.run_lifetime(cfg, handcoded_genome(cfg), 0)  # kernels.lifetime_kernel
        if _lanes(n_experts):  # and the lives in lanes (kernels.lifetime_lanes)
            run.run_lifetimes(cfg, [handcoded_genome(cfg)], [0])


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


SAVE_LOCK = "evoimrl-cache-save.lock"  # beside numba's index files


def _locked(method: Any, exclusive: bool = True) -> Any:
    """numba's cache ``save`` (``exclusive``) or ``load`` (shared) wrapped in a lock on a file
    beside the index, held for the whole call: a save reads, changes and rewrites the index
    and then writes the data file; a load reads the index, then the data file it names."""
    mode = fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH

    def locked(self: Any, *args: Any) -> Any:
        try:
            lock = open(os.path.join(self._cache_path, SAVE_LOCK), "a")  # noqa: SIM115
        except OSError:  # a cache numba cannot write into anyway: as numba would
            return method(self, *args)
        with lock:
            fcntl.flock(lock.fileno(), mode)  # released when the file closes
            return method(self, *args)

    locked.evoimrl_locked = True  # type: ignore[attr-defined]
    return locked


def install_cache_lock() -> None:
    """Make this process's saves into numba's cache take turns with other processes' saves
    and loads (idempotent). numba reads a function's cache index, adds an entry and rewrites
    it at every save, then writes the data file: two processes saving different signatures
    of one function at the same moment both read the index without the other's entry, so the
    entry written first is lost, and both can pick the same data file name, so an entry can
    name the other signature's machine code (measured: of 300 saves by two processes, 21-110
    lost and 8-23 wrong without the lock, results/compile_time/cache_race_2026-12-17.json); and a
    load between a save's index and its data file can read a data file left by older
    sources. Saves take an exclusive lock, loads a shared one, so processes that compile at
    the same time (``warm_all``, pool or Dask workers, on one cache directory) are safe.
    Without ``fcntl`` (not POSIX) nothing changes, and ``warm_all`` compiles one kernel at a
    time."""
    if fcntl is None:  # pragma: no cover - not POSIX
        return
    from numba.core import caching

    cls = caching.IndexDataCacheFile
    if not getattr(cls.save, "evoimrl_locked", False):
        cls.save = _locked(cls.save)
    if not getattr(cls.load, "evoimrl_locked", False):
        cls.load = _locked(cls.load, exclusive=False)


def _compile_apart(numbers: Sequence[int], jobs: int) -> None:
    """Compile the kernels of ``numbers`` in up to ``jobs`` processes at a time (each
    ``python -m evoimrl.lifetime.warm --apart N``, its cache saves locked). Raises
    RuntimeError naming the number and the last line of its error if one fails."""
    import evoimrl

    # the children import this very package, wherever this process found it
    root = os.path.dirname(os.path.dirname(os.path.abspath(evoimrl.__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [root, *filter(None, [os.environ.get("PYTHONPATH")])]))
    running: list[tuple[int, subprocess.Popen]] = []
    failed: list[str] = []
    pending = list(numbers)

    def reap(one: tuple[int, subprocess.Popen]) -> None:
        n, proc = one
        _, err = proc.communicate()
        if proc.returncode != 0:
            last = (err.strip().splitlines() or ["(no message)"])[-1]
            failed.append(f"{n} children: {last}")

    while pending or running:
        while pending and len(running) < jobs:
            n = pending.pop(0)
            running.append((n, subprocess.Popen(
                [sys.executable, "-m", "evoimrl.lifetime.warm", "--apart", str(n)],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)))
        reap(running.pop(0))
    if failed:
        raise RuntimeError("compiling the lifetime kernel failed for " + "; ".join(failed))


def warm_all(numbers: Sequence[int], jobs: int | None = None, announce: bool = True) -> None:
    """Compile into numba's cache the lifetime kernel of each number of children in ``numbers``
    that is not there yet (one number per compiled kernel: ``run.kernel_numbers``; the
    numbers are passed to :func:`warm_up`). When more than one must compile, they compile at
    the same time in up to ``jobs`` processes (default: the cores available; if a process
    fails, they compile here, one at a time); one kernel compiles here. A kernel already in
    the cache is not loaded here: each process that lives a lifetime loads the kernels it
    uses when it first needs them (a kernel loaded through numba costs a process memory,
    about 75 MiB for the first, the kernels built ahead of time a few: docs/performance.md),
    and one that cannot tell (:func:`kernel_cached` is None) loads it. ``announce``: print
    the compile notice for each kernel that must compile (a caller that printed its own,
    :func:`evoimrl.compile_notice.notice_compile`, passes False)."""
    from evoimrl.lifetime.kernels import kernel_name

    one: dict[int, int] = {}
    for n in numbers:
        one.setdefault(_served(n), n)  # one number per kernel
    numbers = list(one.values())
    todo = [n for n in numbers if kernel_cached(n) is False]
    jobs = max(1, jobs or available_cores())
    if announce:
        for n in todo:
            _notice(f"lifetime kernel for {kernel_name(n, specialised())}")
            announced(n)
    if len(todo) > 1 and jobs > 1 and fcntl is not None:
        try:
            _compile_apart(todo, min(jobs, len(todo)))
        except RuntimeError as e:  # compiled here instead, where an error shows in full
            print(f"evoimrl: {e}; compiling here, one kernel at a time", file=sys.stderr,
                  flush=True)
    for n in numbers:
        if kernel_cached(n) is not True:
            warm_up(n)


def default_numbers(cores: int | None = None) -> list[int]:
    """What ``python -m evoimrl.lifetime.warm`` (``make install``) compiles: every
    :func:`specialised` number that a number of experts can be (at most 32) and, with 2 or
    more ``cores`` (default: the cores available), the smallest other number, for the kernel
    that runs every other number; the kernels then compile at the same time. On one core
    that one is left to its first use, as compiling it would double the install's wait."""
    own = [n for n in specialised() if n <= 32]
    if (cores or available_cores()) < 2 and own:
        return own
    other = next((n for n in range(1, 33) if n not in own), None)
    return sorted(own if other is None else [*own, other])


def main(argv: list[str] | None = None) -> int:
    from evoimrl.errors import OneLineParser

    p = OneLineParser(prog="python -m evoimrl.lifetime.warm",
                                description="Compile (or load) the lifetime kernels into "
                                "numba's cache, then build them ahead of time into one "
                                "extension module (evoimrl.lifetime.aot).")
    p.add_argument("n_experts", type=int, nargs="*",
                   help="numbers of experts to compile for (default: 3, the presets', and "
                   "with 2 or more cores one other number, for the kernel that serves every "
                   "other number)")
    p.add_argument("--jobs", type=int, default=None,
                   help="kernels compiled at the same time, one process each (default: the "
                   "cores available)")
    p.add_argument("--no-aot", action="store_true",
                   help="do not build the kernels ahead of time afterwards "
                   "(evoimrl.lifetime.aot; also EVOIMRL_AOT=0)")
    p.add_argument("--apart", type=int, help=argparse.SUPPRESS)  # one of warm_all's processes
    args = p.parse_args(argv)
    bad = [n for n in [*args.n_experts, *([] if args.apart is None else [args.apart])]
           if not 1 <= n <= 32]
    if bad:
        p.exit(2, f"n_experts: {bad[0]} is not in [1, 32]\n")
    if args.jobs is not None and args.jobs < 1:
        p.exit(2, f"--jobs: {args.jobs} is not a positive number of processes\n")
    from evoimrl.errors import ConfigError

    try:
        specialised()
    except ConfigError as e:
        p.exit(2, f"{e}\n")
    if args.apart is not None:
        announced(args.apart)  # the parent said it
        warm_up(args.apart)  # (its cache saves locked: evoimrl.lifetime.run)
        return 0
    warm_all(args.n_experts or default_numbers(), args.jobs)
    from evoimrl.lifetime import aot

    if aot.enabled() and not args.no_aot:  # then link them into one module (aot.build)
        aot.build()
    return 0


if __name__ == "__main__":
    # run as the imported module, not as __main__: the rest of the package imports
    # evoimrl.lifetime.warm, and the notices' bookkeeping must be that module's
    from evoimrl.lifetime.warm import main as _main

    sys.exit(_main())
