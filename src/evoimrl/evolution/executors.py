"""Where lifetimes run: in-process, on a local process pool, or on a Dask cluster. The GA
receives a ``concurrent.futures.Executor`` and does not know which."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

from evoimrl.config import ConfigError
from evoimrl.evolution.evaluate import InlineExecutor


def _exit_with_parent(parent: int, every: float) -> None:
    while True:
        time.sleep(every)
        if os.getppid() != parent:  # the parent died (killed, crashed): nobody wants our work
            os._exit(0)


def _leave_quietly(signum: int, frame: Any) -> None:
    os._exit(128 + signum)


def _pool_worker(parent: int) -> None:
    """Initializer of a pool worker: leave when the parent process dies (a killed ``evolve``
    would otherwise leave its workers waiting forever). Ctrl-C (which reaches the whole
    process group) ends a worker at once and without a traceback: the
    parent says what was kept and how to go on, and the workers hold nothing to save. The
    kernels (compiled before the pool starts: ``warm.warm_all``) are loaded from the cache by
    the first job that needs each: a worker loads only those its jobs use (each costs its
    memory: docs/performance.md)."""
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:  # (ignored: the parent's too)
        signal.signal(signal.SIGINT, _leave_quietly)
    threading.Thread(target=_exit_with_parent, args=(parent, 1.0), daemon=True).start()


def local_executor(workers: int) -> Executor:
    """``workers`` = 1: in this process; otherwise a pool of fresh (spawned) processes that
    load the compiled kernels their jobs use (compile them beforehand: ``warm.warm_all``)
    and exit if this process dies."""
    if workers == 1:
        return InlineExecutor()
    ctx = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_pool_worker,
                               initargs=(os.getpid(),))


def dask_executor(address: str, timeout: float = 10.0) -> tuple[Executor, Any]:
    """(executor, client) for a running Dask scheduler at ``address``."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs Dask: pip install -e '.[dask]' in the evoimrl "
                          "clone") from None
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as e:
        raise ConfigError(f"--scheduler {address}: cannot reach the scheduler "
                          f"({type(e).__name__}: {e})") from None
    return client.get_executor(), client


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


def executor_factory(workers: int) -> Callable[[], Executor]:
    return lambda: local_executor(workers)
