"""Where a pool worker's memory goes: its resident set stage by stage, and by mapping.

    python benchmarks/worker_memory.py [--preset paper] [--set SECTION.KEY=VALUE ...]
        [--numba] [--out FILE.json]

A fresh process does what a worker of ``evoimrl evolve`` does, stage by stage: Python and
numpy, numba, the package as a spawned worker imports it (``evoimrl.cli``, the console script's
module), the kernels' module, then one job of 4 lives of the preset, full length unless
``--set`` shortens them. The job runs the kernels built ahead of time when they are used
(``kernels_ahead_of_time`` says whether: :mod:`evoimrl.lifetime.aot`); with ``--numba``
(``EVOIMRL_AOT=0``), or when they are not, numba's CPU target is set up first (what the first
call of any compiled function does; stage ``numba_target``) and the kernel ``run_lifetimes``
picks is loaded from numba's cache and run. The pages of a life's pattern cache's commands
count once its patterns touch them, so a short life shows less of it. After the job,
``malloc_trim`` (glibc), then each loaded numba kernel's LLVM module that numba keeps for
linking dropped (``loaded_kernels`` gives its bitcode's size; writing that bitcode out raises
the stage's VmHWM), to measure what it holds. After each stage it reads ``/proc/self/status``
(VmRSS and its anonymous and file-backed parts, VmHWM); after the job ``/proc/self/smaps`` by
mapping (each library's resident, private dirty and anonymous MiB). File-backed pages count in
VmRSS as far as the page cache holds them and the process touched (or the kernel mapped around)
them, and a library's pages still dirty in the page cache (just installed, not yet written
back) count as private dirty: the resident set of one same run differs from machine to machine,
and the anonymous memory is the part the process itself makes. Linux only; the numba cache must
hold the kernel (``python -m evoimrl.lifetime.warm``).
"""

from __future__ import annotations

import collections
import ctypes
import gc
import os
import sys
from pathlib import Path

from _emit import Parser, cpu, emit, proc_kb, refuse, summary  # benchmarks/_emit.py

MIB = 1024.0


def _status() -> dict:
    """VmRSS and VmHWM, and VmRSS's anonymous and file-backed (and shared-memory) parts, from
    one reading of /proc/self/status."""
    names = {"VmRSS": "VmRSS", "VmHWM": "VmHWM", "RssAnon": "anonymous",
             "RssFile": "file_backed", "RssShmem": "shared_memory"}
    kb = proc_kb(Path("/proc/self/status").read_text())
    return {names[k]: round(v / MIB, 1) for k, v in kb.items() if k in names}


def _by_mapping(top: int = 8) -> list[dict]:
    """The ``top`` mappings by resident MiB, the segments of one file summed per permission."""
    rows: dict[tuple[str, str], collections.Counter] = collections.defaultdict(
        collections.Counter)
    key = ("?", "?")
    for line in Path("/proc/self/smaps").read_text().splitlines():
        parts = line.split()
        if parts and "-" in parts[0] and not parts[0].endswith(":"):
            name = " ".join(parts[5:]) if len(parts) > 5 else "[anonymous]"
            key = (Path(name).name if name.startswith("/") else name, parts[1])
        elif parts and parts[0] in ("Rss:", "Private_Dirty:", "Anonymous:"):
            rows[key][parts[0].rstrip(":")] += int(parts[1])
    ranked = sorted(rows.items(), key=lambda kv: -kv[1]["Rss"])[:top]
    return [{"mapping": name, "perms": perms, "rss": round(c["Rss"] / MIB, 1),
             "private_dirty": round(c["Private_Dirty"] / MIB, 1),
             "anonymous": round(c["Anonymous"] / MIB, 1)} for (name, perms), c in ranked]


def _libc_trim():
    """glibc, whose ``malloc_trim`` gives the heap's free pages back; None elsewhere."""
    try:
        libc = ctypes.CDLL(None)
        libc.malloc_trim  # noqa: B018 (glibc only)
    except (OSError, AttributeError):
        return None
    return libc


def _release_shared_modules(kernels) -> list[dict]:
    """Each kernel loaded from numba's cache, with the size of the LLVM module numba keeps
    parsed beside it for linking into later compiles (numba's private ``_shared_module``);
    that module is then dropped, to measure what it holds. (The process is only measured
    after this: a later compile that links the kernel would fail.)"""
    out = []
    for name in dir(kernels):
        dispatcher = getattr(kernels, name)
        for cres in getattr(dispatcher, "overloads", {}).values():
            lib = cres.library
            module = getattr(lib, "_shared_module", None)
            row = {"kernel": name}
            if module is not None:
                row["shared_module_bitcode_bytes"] = len(module.as_bitcode())
                lib._shared_module = None
            out.append(row)
    gc.collect()
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--preset", default="paper")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--numba", action="store_true",
                   help="numba's kernels, not those built ahead of time (EVOIMRL_AOT=0)")
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if args.numba:
        os.environ["EVOIMRL_AOT"] = "0"
    if not Path("/proc/self/smaps").exists():
        refuse("needs Linux's /proc/self/smaps")
    stages = {}
    import numpy as np  # noqa: F401
    stages["python_numpy"] = _status()
    import numba  # noqa: F401
    stages["numba"] = _status()
    import evoimrl.cli  # noqa: F401
    stages["evoimrl_cli"] = _status()
    from evoimrl.presets import PRESETS  # (before the kernels and the job: the stages' imports
    if args.preset not in PRESETS:      # are a second's work, and the package's first)
        refuse(f"--preset: {args.preset!r}: one of {', '.join(PRESETS)}")
    from evoimrl.config import load_config
    from evoimrl.errors import ConfigError
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import kernels  # noqa: F401
    from evoimrl.lifetime.run import run_lifetimes
    stages["kernels_module"] = _status()
    from evoimrl.lifetime import aot

    ahead = aot.status()
    if not ahead.startswith("used"):
        from numba.core.registry import cpu_target  # what any compiled function's first call
        cpu_target.target_context.refresh()        # sets up
        cpu_target.typing_context.refresh()
        stages["numba_target"] = _status()
    from evoimrl.world.world import build_world
    try:
        cfg = load_config(args.preset, overrides=args.set)
        build_world(cfg.world, cfg.robot)
    except ConfigError as e:
        refuse(str(e))
    run_lifetimes(cfg, [handcoded_genome(cfg)] * 4, [0, 1, 2, 3])
    stages["one_job_of_4"] = _status()
    by_mapping = _by_mapping()  # (the process after the job, before the stages below)
    libc = _libc_trim()
    if libc is not None:
        libc.malloc_trim(0)
        stages["malloc_trim"] = _status()
    shared = _release_shared_modules(kernels)
    if shared:
        if libc is not None:
            libc.malloc_trim(0)
        stages["shared_modules_released"] = _status()
    result = {"command": "python benchmarks/worker_memory.py " + " ".join(sys.argv[1:]),
              "cpu": cpu(), "preset": args.preset, "overrides": args.set, "unit": "MiB",
              "kernels_ahead_of_time": ahead,
              "package": str(Path(evoimrl.cli.__file__).parents[1]), "stages": stages,
              "by_mapping": by_mapping, "loaded_kernels": shared}
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
