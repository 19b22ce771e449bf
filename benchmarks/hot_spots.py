"""Where an adult (or childhood) step's instructions are: valgrind's count of every
instruction of the compiled lifetime kernel, per step, beside its disassembly.

    python benchmarks/hot_spots.py [--phase adult|childhood] [--set SECTION.KEY=VALUE ...]
                                   [--cache DIR] [--asm FILE.txt] [--min 0.5]
                                   [--out FILE.json]

Needs ``valgrind`` and ``objdump``. The lives and the arithmetic are those of
``instruction_count.py`` (a shortened ``paper`` lifetime with hand-coded reinforcers, 10,000
and 30,000 adult steps per task, the kernel compiled for valgrind's CPU), here under
``valgrind --tool=callgrind --dump-instr=yes``, which counts each instruction's executions.
The life also writes the compiled lifetime kernel's machine code (the object file numba
keeps for its cache) and the address its ``adulthood_task`` was loaded at, so each counted
address maps onto an instruction of ``objdump -d``. Per adult step: the instructions of
every function of that object (the lifetime kernel and the functions compiled with it,
``adulthood_task`` and ``childhood`` among them) that the longer life executes more often,
each function's share, the hottest runs of instructions (contiguous code executed at least
``--min`` times per adult step: a loop, a straight stretch), and (``--asm``) the disassembly
of every instruction executed at least ``--min`` times per adult step, with its count, in
address order. ``--phase childhood`` counts per childhood step instead, over the two lives
of ``instruction_count.py --phase childhood`` (20,000 and 60,000 childhood steps per
expert). ``--cache`` keeps the
compiled kernel between runs (numba's cache directory for valgrind's CPU; without it, a
temporary one: 5-10 minutes of compiling). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

from _emit import Parser, emit, refuse, summary  # benchmarks/_emit.py
from instruction_count import (
    CHILD_SMALL,
    PHASES,
    SMALL,
    _life,
    checked_tasks,
    phase_lives,
    phase_steps,
    valgrind_env,
)


def _elf(obj: object) -> bytes | None:
    """The first ELF object file in a nested tuple/list (numba's cached overload)."""
    if isinstance(obj, bytes) and obj[:4] == b"\x7fELF":
        return obj
    if isinstance(obj, (tuple, list)):
        for item in obj:
            found = _elf(item)
            if found is not None:
                return found
    return None


def _dump_code(path: str, cache: str) -> None:
    """After a life: the lifetime kernel's object code, read from numba's cache in ``cache``
    (numba keeps none in memory for a kernel it loaded; the index and data files are
    numba's own pickles, and their layout is not a public API), and the address its adult
    task was loaded at. The kernel with N a constant when there is one, else the any-N
    kernel."""
    import pickle

    from numba.core import types

    from evoimrl.lifetime import kernels as K

    index = max(Path(cache).rglob("kernels.lifetime_kernel-*.nbi"),
                key=lambda f: f.stat().st_mtime)
    with index.open("rb") as f:
        pickle.load(f)  # numba's version
        _, overloads = pickle.loads(f.read())
    lived = set(K.lifetime_kernel.overloads)  # the kernels this life ran
    key, data = sorted(((k, d) for k, d in overloads.items() if k[0] in lived),
                       key=lambda kv: not isinstance(kv[0][0][-1], types.UniTuple))[0]
    code = _elf(pickle.loads((index.parent / data).read_bytes()))
    Path(path + ".o").write_bytes(code)
    symbols = _run(["objdump", "-t", path + ".o"]).stdout
    name = next(line.split()[-1] for line in symbols.splitlines()
                if " F " in line and _short(line.split()[-1]) == "adulthood_task")
    cres = next(c for s, c in K.lifetime_kernel.overloads.items() if s == key[0])
    address = cres.library.get_pointer_to_function(name)
    Path(path + ".json").write_text(json.dumps({"symbol": name, "address": address}))


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    """subprocess.run with check: a failure ends the script with one line (the command's
    last line of error output), exit code 1, not a traceback."""
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True, **kwargs)
    except subprocess.CalledProcessError as e:
        last = (e.stderr or "").strip().splitlines()[-1:] or ["(no error output)"]
        print(f"{Path(sys.argv[0]).name}: {Path(cmd[0]).name} failed: {last[0]}",
              file=sys.stderr)
        raise SystemExit(1) from None


def _counts(path: Path) -> dict[int, int]:
    """Instruction address -> executions, from a callgrind file written with
    --dump-instr=yes --compress-pos=no (cost lines 'ADDRESS LINE COUNT'; the line after a
    'calls=' line is the callee's inclusive cost, skipped)."""
    counts: dict[int, int] = defaultdict(int)
    after_call = False
    for line in path.read_text().splitlines():
        if line.startswith("calls="):
            after_call = True
            continue
        m = re.fullmatch(r"0x([0-9a-f]+) \d+ (\d+)", line.strip())
        if m and not after_call:
            counts[int(m.group(1), 16)] += int(m.group(2))
        after_call = False
    return counts


def _disassembly(obj: Path) -> tuple[dict[str, int], list[tuple[int, str]]]:
    """(function symbol -> offset in .ltext, [(offset, instruction text)]) of the object."""
    symbols = {}
    for line in _run(["objdump", "-t", str(obj)]).stdout.splitlines():
        parts = line.split()
        if len(parts) >= 6 and parts[2] == "F" and parts[3] == ".ltext":
            symbols[parts[-1]] = int(parts[0], 16)
    code = []
    for line in _run(["objdump", "-d", "--no-show-raw-insn", "-M", "intel", "-j", ".ltext",
                      str(obj)]).stdout.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(.*)", line)
        if m:  # jump targets as offsets, without the long mangled names
            text = re.sub(r"<[^>]*?(\+0x[0-9a-f]+)?>", lambda t: f"<{t.group(1) or ''}>",
                          m.group(2).strip())
            code.append((int(m.group(1), 16), text))
    return symbols, code


def _short(symbol: str) -> str:
    """The Python name in a numba symbol (``..._ZN7evoimrl8lifetime7kernels14adulthood_task
    B2...``: length-prefixed parts); a wrapper keeps its prefix."""
    m = re.search(r"kernels(\d+)", symbol)
    if not m:
        return symbol[:40]
    name = symbol[m.end():m.end() + int(m.group(1))]
    return ("cfunc." if symbol.startswith("cfunc.") else
            "cpython." if "cpython" in symbol[:m.start()] else "") + name


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--asm", help="write the counted disassembly to this text file")
    p.add_argument("--min", type=float, default=0.5,
                   help="in --asm, instructions executed at least this often per step")
    p.add_argument("--phase", choices=PHASES, default="adult",
                   help="count per adult step (default) or per childhood step")
    p.add_argument("--cache", help="numba's cache directory for valgrind's CPU (kept)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change the lifetime's configuration (repeatable)")
    p.add_argument("--life", type=int, help=argparse.SUPPRESS)
    p.add_argument("--dump", help=argparse.SUPPRESS)
    p.add_argument("--child", type=int, default=CHILD_SMALL, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.life is not None:
        _life(args.life, args.set, args.child)
        if args.dump:
            _dump_code(args.dump, os.environ["NUMBA_CACHE_DIR"])
        return 0
    if args.min < 0:
        refuse(f"--min: {args.min} is not a count >= 0")
    tasks = checked_tasks(args.set, ("valgrind", "objdump"))
    me = [sys.executable, str(Path(__file__).resolve())]
    sets = [f"--set={s}" for s in args.set]
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or str(Path(tmp) / "cache")
        env = valgrind_env(cache)
        print("compiling (or loading) the kernel for valgrind's CPU ...", file=sys.stderr)
        _run(me + ["--life", str(SMALL), *sets], env=env)
        per: list[dict[int, int]] = []
        where: list[dict] = []
        for i, (adult, kid) in enumerate(phase_lives(args.phase)):
            print(f"valgrind, {adult} adult steps per task, {kid} childhood steps per expert"
                  " ...", file=sys.stderr)
            out = Path(tmp) / f"cg.{i}"
            dump = str(Path(tmp) / f"code.{i}")
            _run(["valgrind", "--tool=callgrind", "--dump-instr=yes", "--compress-pos=no",
                  "--compress-strings=no", f"--callgrind-out-file={out}", *me, "--life",
                  str(adult), "--child", str(kid), "--dump", dump, *sets], env=env)
            per.append(_counts(out))
            where.append(json.loads(Path(dump + ".json").read_text()))
        symbols, code = _disassembly(Path(str(Path(tmp) / "code.1") + ".o"))
    extra = phase_steps(args.phase, args.set, tasks)
    unit = f"{args.phase} step"
    start = symbols[where[1]["symbol"]]
    ends = sorted(symbols.values()) + [code[-1][0] + 16]
    owner = {}  # offset -> function
    for sym, off in sorted(symbols.items(), key=lambda kv: kv[1]):
        end = next(e for e in ends if e > off)
        owner[off] = (_short(sym), end)
    by_function: dict[str, float] = defaultdict(float)
    rows = []
    total = 0.0
    for off, text in code:
        counted = []
        for i in range(2):
            base = where[i]["address"] - start  # where .ltext was loaded in that run
            counted.append(per[i].get(base + off, 0))
        n = (counted[1] - counted[0]) / extra
        if n <= 0:
            continue
        fn = next((name for o, (name, end) in owner.items() if o <= off < end), "?")
        by_function[fn] += n
        total += n
        rows.append((off, fn, n, text))
    if args.asm:
        lines = [f"# instructions per {unit} of the compiled lifetime kernel ({total:.1f} in "
                 f"all), executed >= {args.min} times per step; offset, function, count"]
        last = None
        for off, fn, n, text in rows:
            if n < args.min:  # a gap: the next listed instruction starts a new run
                if last is not None:
                    lines.append("")
                last = None
                continue
            if last is not None and off - last > 16:
                lines.append("")
            lines.append(f"{off:6x}  {fn[:18]:18s} {n:8.2f}  {text}")
            last = off
        Path(args.asm).parent.mkdir(parents=True, exist_ok=True)
        Path(args.asm).write_text("\n".join(lines) + "\n")
    blocks: list[list] = []  # runs of instructions executed >= --min times, gaps < 16 bytes
    last = None
    for off, _fn, n, _text in rows:
        if n < args.min:
            last = None
            continue
        if last is None or off - last > 16:
            blocks.append([off, 0, 0.0])
        blocks[-1][1] += 1
        blocks[-1][2] += n
        last = off
    per_unit = "per_" + unit.replace(" ", "_")
    result = {unit.replace(" ", "_") + "s": extra, "set": args.set,
              "instructions_" + per_unit: round(total, 1),
              "hottest_runs": [{"offset": f"{o:x}", "instructions": k,
                                per_unit: round(c, 1)}
                               for o, k, c in sorted(blocks, key=lambda b: -b[2])[:8]],
              "by_function": {k: round(v, 1) for k, v in
                              sorted(by_function.items(), key=lambda kv: -kv[1])}}
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
