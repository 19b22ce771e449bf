"""Where the GA's jobs spend their time, sampled: jobs of 4 bench lives (the lanes kernel)
under ``perf record``, each sample's address mapped onto the compiled kernel's disassembly.

    python benchmarks/sampled.py [--jobs 30] [--set SECTION.KEY=VALUE ...] [--asm FILE.txt]
                                 [--min 0.05] [--out FILE.json]

Needs ``perf`` and ``objdump``. perf samples by a timer (``-e cpu-clock``, every 50 us of CPU
time), which works on a virtual machine without hardware counters, as this project's is. The
life loads the kernels from numba's cache (compile them first: ``make install`` or ``python
-m evoimrl.lifetime.warm``; a kernel not there compiles in the sampled process, before the
jobs are timed), writes the lanes kernel's object code (read from numba's cache index, in
``NUMBA_CACHE_DIR`` when it is set, else beside the kernel's file) and the address it was
loaded at, then lives ``--jobs`` jobs of 4 lives (``run_lifetimes`` as ``evolve`` runs them:
the bench lifetime, hand-coded reinforcers, seeds 8 onwards). Only the samples taken while
the jobs run count. Prints their shares: by shared object (the lanes kernel, other compiled
code, libm, numpy's generator, Python, the operating system), by function of the kernel, and
the kernel's hottest runs of instructions (contiguous code); ``--asm`` writes every
instruction with at least ``--min`` per cent of the samples beside its disassembly. A timer's
sample lands on the instruction waiting to retire when it fires, often the one after a slow
load: read a share as where the step waits, not as the cost of that instruction. Pin it to a
core (``taskset -c 1``) on an otherwise idle machine. A ``--set`` whose lives do not live in
lanes is refused.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from _emit import Parser, emit, positive, refuse, summary  # benchmarks/_emit.py
from hot_spots import _disassembly, _elf, _run, _short  # benchmarks/hot_spots.py

PERIOD_NS = 50_000  # perf's sampling period, ns of CPU time


def _config(sets: list[str]):
    from evoimrl.bench import bench_steps
    from evoimrl.config import load_config

    return load_config("paper", overrides=(*bench_steps(), *sets))


def _life(dump: str, jobs: int, sets: list[str]) -> None:
    """In the sampled process: load the lanes kernel, write its code and where it was
    loaded, then live the jobs between two monotonic-clock marks."""
    import pickle

    from numba.core.config import CACHE_DIR

    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import kernels as K
    from evoimrl.lifetime.run import run_lifetimes

    cfg = _config(sets)
    genome = handcoded_genome(cfg)
    run_lifetimes(cfg, [genome] * 4, [0, 1, 2, 3])
    lived = set(K.lifetime_lanes.overloads)
    # numba's cache: NUMBA_CACHE_DIR when set (the newest index there), else beside the file
    root = Path(CACHE_DIR) if CACHE_DIR else Path(K.__file__).parent / "__pycache__"
    indexes = list(root.rglob("kernels.lifetime_lanes-*.nbi"))
    if not indexes:
        raise SystemExit(f"sampled.py: no cached lanes kernel under {root}")
    index = max(indexes, key=lambda f: f.stat().st_mtime)
    with index.open("rb") as f:  # numba's own pickles (its cache), not a user's file
        pickle.load(f)
        _, overloads = pickle.loads(f.read())
    key, data = next((k, d) for k, d in overloads.items() if k[0] in lived)
    code = _elf(pickle.loads((index.parent / data).read_bytes()))
    Path(dump + ".o").write_bytes(code)
    symbols, _ = _disassembly(Path(dump + ".o"))
    name = next(iter(symbols))
    cres = next(c for s, c in K.lifetime_lanes.overloads.items() if s == key[0])
    base = cres.library.get_pointer_to_function(name) - symbols[name]
    start = time.clock_gettime(time.CLOCK_MONOTONIC)
    for r in range(jobs):
        run_lifetimes(cfg, [genome] * 4, [8 + 4 * r + i for i in range(4)])
    end = time.clock_gettime(time.CLOCK_MONOTONIC)
    Path(dump + ".json").write_text(json.dumps({"base": base, "start": start, "end": end}))


def _object_kind(dso: str) -> str:
    for kind, pattern in (("other compiled code", r"\[JIT\]|\[unknown\]"),
                          ("libm", r"libm[.-]"),
                          ("numpy generator", r"_pcg64|_generator|_common|_bounded"),
                          ("python", r"libpython|python3"), ("operating system", r"kernel"),
                          ("llvm", r"llvmlite")):
        if re.search(pattern, dso):
            return kind
    return "other"


def _tally(script: str, where: dict) -> tuple[Counter, Counter]:
    """From ``perf script -F time,ip,dso``'s lines: the samples taken between
    ``where["start"]`` and ``where["end"]`` (seconds), by kind of shared object, and those in
    the kernel's code (``where["base"]``, ``where["size"]`` bytes) by offset."""
    by_object: Counter = Counter()
    at: Counter = Counter()
    for line in script.splitlines():
        m = re.match(r"\s*([\d.]+):\s+([0-9a-f]+)\s+\((.*)\)", line)
        if not m or not where["start"] <= float(m.group(1)) <= where["end"]:
            continue
        off = int(m.group(2), 16) - where["base"]
        kind = "lanes kernel" if 0 <= off < where["size"] else _object_kind(m.group(3))
        by_object[kind] += 1
        if kind == "lanes kernel":
            at[off] += 1
    return by_object, at


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--jobs", type=positive, default=30, help="jobs of 4 lives sampled")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change the bench lifetime's configuration (repeatable)")
    p.add_argument("--asm", help="write the sampled disassembly to this text file")
    p.add_argument("--min", type=float, default=0.05,
                   help="in --asm, instructions with at least this per cent of the samples")
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--life", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.life:
        _life(args.life, args.jobs, args.set)
        return 0
    if not args.min >= 0:  # (nan too)
        refuse(f"--min: {args.min} is not a share >= 0")
    for tool in ("perf", "objdump"):
        if shutil.which(tool) is None:
            refuse(f"needs {tool}, which is not on PATH")
    from evoimrl.errors import ConfigError

    try:
        cfg = _config(args.set)
    except ConfigError as e:
        refuse(str(e))
    from evoimrl.lifetime.run import _setting, lanes_cover
    from evoimrl.world.world import build_world

    if not lanes_cover(cfg, _setting(cfg, build_world(cfg.world, cfg.robot), 0)):
        refuse("--set: this lifetime does not live in lanes (evoimrl.lifetime.run.lanes_cover),"
               " so there is no lanes kernel to sample")
    with tempfile.TemporaryDirectory() as tmp:
        dump, data = str(Path(tmp) / "code"), str(Path(tmp) / "perf.data")
        print(f"sampling {args.jobs} jobs of 4 lives ...", file=sys.stderr)
        _run(["perf", "record", "-q", "-e", "cpu-clock", "-c", str(PERIOD_NS), "-k",
              "CLOCK_MONOTONIC", "-o", data, "--", sys.executable, str(Path(__file__).resolve()),
              "--life", dump, "--jobs", str(args.jobs), *[f"--set={s}" for s in args.set]])
        where = json.loads(Path(dump + ".json").read_text())
        script = _run(["perf", "script", "-i", data, "-F", "time,ip,dso"]).stdout
        symbols, code = _disassembly(Path(dump + ".o"))
    where["size"] = code[-1][0] + 16  # the code's end in .ltext (as hot_spots.py takes it)
    by_object, at = _tally(script, where)
    total = sum(by_object.values())
    if total == 0:
        raise SystemExit("sampled.py: perf took no samples while the jobs ran")
    ends = sorted(symbols.values()) + [code[-1][0] + 16]
    owners = sorted((off, next(e for e in ends if e > off), _short(s))
                    for s, off in symbols.items())
    by_function: Counter = Counter()
    for off, n in at.items():
        by_function[next((name for a, b, name in owners if a <= off < b), "?")] += n
    share = {off: 100.0 * n / total for off, n in at.items()}
    runs: list[list] = []  # contiguous sampled code: gaps of at most 4 unsampled instructions
    gap = 99
    for off, _text in code:
        if off in share:
            if gap > 4:
                runs.append([off, off, 0.0])
            runs[-1][1] = off
            runs[-1][2] += share[off]
            gap = 0
        else:
            gap += 1
    if args.asm:
        lines = [f"# per cent of {total} samples of {args.jobs} jobs of 4 bench lives, "
                 f"instructions with >= {args.min} %; offset, function, share"]
        last = None
        for off, text in code:
            s = share.get(off, 0.0)
            if s < args.min:
                continue
            if last is not None and off - last > 32:
                lines.append("")
            fn = next((name for a, b, name in owners if a <= off < b), "?")
            lines.append(f"{off:6x}  {fn[:18]:18s} {s:6.2f}  {text}")
            last = off
        Path(args.asm).parent.mkdir(parents=True, exist_ok=True)
        Path(args.asm).write_text("\n".join(lines) + "\n")
    result = {
        "command": "python benchmarks/sampled.py " + " ".join(
            sys.argv[1:] if argv is None else argv),
        "jobs": args.jobs, "set": args.set, "samples": total,
        "sample_period_us": PERIOD_NS / 1000,
        "seconds_per_job": round((where["end"] - where["start"]) / args.jobs, 4),
        "share_by_object": {k: round(100.0 * v / total, 2) for k, v in by_object.most_common()},
        "kernel_share_by_function": {k: round(100.0 * v / total, 2)
                                     for k, v in by_function.most_common(12)},
        "hottest_runs": [{"from": f"{a:x}", "to": f"{b:x}", "share": round(s, 2)}
                         for a, b, s in sorted(runs, key=lambda r: -r[2])[:16]],
    }
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
