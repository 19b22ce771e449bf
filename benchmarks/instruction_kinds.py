"""An adult (or childhood) step's instructions by kind, from the counted disassembly of
``hot_spots.py``.

    python benchmarks/hot_spots.py [--phase childhood] --asm FILE.txt
    python benchmarks/instruction_kinds.py FILE.txt [--out FILE.json]

Each line of ``FILE.txt`` (offset, function, executions per step, instruction; only
instructions executed at least ``hot_spots.py --min`` times per step) is put in one kind by
its mnemonic and operands, first match first: an operand on the stack (``[rsp...]``: a
``mov`` to it is a spill, a ``mov`` from it a reload, any other instruction with such an
operand a reload folded into it), an operand addressed from ``rbp`` (the arguments' fields
the function reads from its caller's frame: arrays' data pointers and sizes), a jump, a
compare or test, a floating-point or vector instruction (``v...``; split into scalar
doubles, 256-bit and other), any other instruction. Prints one JSON object.

``lanes_bound``: what lifetimes in the LANES lanes of one vector (AVX2: 4 doubles) could
share, as instructions saved per lifetime's step and as a fraction of the step's
instructions (the listing's "(N in all)"), three ways, each including the one before:
every scalar double at 1/LANES of its cost; also the kind "other scalar instructions";
every instruction at 1/LANES (the listed ones of every kind and the rarer ones below the
listing's threshold) except the 256-bit ones, which already hold 4 doubles of one lifetime,
and of those a quarter (the softmax's 3 exps fill 3 of a vector's 4 lanes; 4 lifetimes' 12
would fill 3 vectors instead of 4). Only the last is an upper bound; it counts every jump,
compare, spill and address as shared, which loops, probes and cells that differ from lane to
lane are not, and lanes add gathers, scatters and masks. For a childhood listing the same
bound is of childhoods in lanes (measured slower: docs/performance.md, "Childhood in lanes").
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

from _emit import Parser, emit, refuse, summary  # benchmarks/_emit.py

LANES = 4  # doubles in one AVX2 vector


def kinds(lines: list[str]) -> dict:
    """Executions per step by kind, of the listing's instruction lines (per adult step, or
    per childhood step when the listing's header says so; the keys name the unit)."""
    unit = "childhood_step" if lines and "per childhood step" in lines[0] else "adult_step"
    kind: Counter = Counter()
    vec: Counter = Counter()
    listed = 0.0
    for line in lines:
        parts = line.split(None, 3)
        if line.startswith("#") or len(parts) < 4:
            continue
        count, ins = float(parts[2]), parts[3].strip()
        listed += count
        op, _, args = ins.partition(" ")
        first = args.split(",")[0]
        if "[rsp" in args:
            if op.startswith(("mov", "vmov")):
                kind["spills (stores to the stack)" if "[rsp" in first else
                     "reloads (loads from the stack)"] += count
            else:
                kind["reloads folded into other instructions (a stack operand)"] += count
        elif re.search(r"\[rbp\+0x", args):
            kind["arguments' fields read from the caller's frame (rbp)"] += count
        elif op.startswith("j"):
            kind["jumps and branches"] += count
        elif op in ("cmp", "test"):
            kind["compares and tests"] += count
        elif op.startswith("v"):
            kind["floating-point and vector instructions"] += count
            vec["256-bit (ymm)" if "ymm" in args else
                "scalar doubles (...sd)" if op.endswith("sd") else "128-bit and other"] += count
        else:
            kind["other scalar instructions"] += count
    out = {f"listed_per_{unit}": round(listed, 1),
           "by_kind": {k: round(v, 1) for k, v in kind.most_common()},
           "floating_point_and_vector_split": {k: round(v, 1) for k, v in vec.most_common()}}
    total = re.search(r"\(([0-9.]+) in all\)", lines[0]) if lines else None
    if total:
        step = float(total.group(1))
        share = 1.0 - 1.0 / LANES
        first = share * vec["scalar doubles (...sd)"]
        second = first + share * kind["other scalar instructions"]
        ymm = vec["256-bit (ymm)"]
        third = share * (step - ymm) + ymm / LANES
        out["lanes_bound"] = {
            "lanes": LANES, f"instructions_per_{unit}": step,
            "saved_scalar_doubles_shared": round(first, 1),
            "saved_also_other_scalar_shared": round(second, 1),
            "saved_at_most_all_but_full_vectors": round(third, 1),
            "fraction_scalar_doubles_shared": round(first / step, 3),
            "fraction_also_other_scalar_shared": round(second / step, 3),
            "fraction_at_most_all_but_full_vectors": round(third / step, 3)}
    return out


def main() -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("asm", help="the listing of hot_spots.py --asm")
    p.add_argument("--out", help="also write the JSON object to this file")
    args = p.parse_args()
    path = Path(args.asm)
    if not path.is_file():
        refuse(f"asm: {args.asm} is not a file (write it with hot_spots.py --asm)")
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        refuse(f"asm: {args.asm} cannot be read as text ({type(e).__name__})")
    if not lines or not lines[0].startswith(("# instructions per adult step",
                                             "# instructions per childhood step")):
        refuse(f"asm: {args.asm} is not a listing of hot_spots.py --asm")
    return emit(kinds(lines), args.out)


if __name__ == "__main__":
    raise SystemExit(main())
