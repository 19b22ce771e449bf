"""Two versions of the lifetime kernel timed against each other, alternating.

    python benchmarks/kernel_ab.py BEFORE AFTER [--rounds R] [--set SECTION.KEY=VALUE ...]
                                   [--preset NAME] [--out FILE.json]

BEFORE and AFTER are each a git revision of this repository (checked out into a temporary
worktree, its kernel compiled there first: 2 to 7 minutes each) or a directory holding a
checkout (its ``src/`` is used as it is, so compile it beforehand, e.g. with
``PYTHONPATH=DIR/src python -m evoimrl.lifetime.warm``). Each round runs
``evoimrl bench --no-compile --json`` once with BEFORE's sources, then once with AFTER's, in
fresh processes, so a slow spell of the machine hits both; the machine should be otherwise
idle. Prints one JSON object (and writes it to ``--out``): per version its ``ns_per_step`` and
``ns_per_step_single`` of every round, their medians, and the ratio of the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _emit import emit, refuse  # benchmarks/_emit.py (scripts run as python benchmarks/X.py)

ROOT = Path(__file__).resolve().parent.parent


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _bench(src: Path, extra: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-m", "evoimrl", "bench", "--no-compile", "--json",
                          *extra], env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def _revision(ref: str) -> str | None:
    """The short commit of ``ref`` in this repository, or None when it names none."""
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "--verify", "--quiet",
                          f"{ref}^{{commit}}"], capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else None


def _source(ref: str, tmp: Path, name: str) -> tuple[Path, str]:
    """The ``src`` directory of a checkout, and its label (the revision; ``-dirty`` when a
    directory's checkout has uncommitted changes)."""
    if Path(ref).is_dir():
        rev = subprocess.run(["git", "-C", ref, "describe", "--always", "--dirty"],
                             capture_output=True, text=True).stdout.strip()
        return Path(ref).resolve() / "src", rev or str(Path(ref).resolve())
    rev = _revision(ref)
    tree = tmp / name
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev],
                   check=True, capture_output=True)
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    print(f"compiling the kernel of {rev} ...", file=sys.stderr)
    subprocess.run([sys.executable, "-m", "evoimrl.lifetime.warm"], env=env, check=True)
    return tree / "src", rev


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", help="git revision or checkout directory")
    p.add_argument("after", help="git revision or checkout directory")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    p.add_argument("--preset", default="paper", help="bench preset (default paper)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override passed to evoimrl bench (repeatable)")
    p.add_argument("--out", help="also write the JSON object to this file")
    args = p.parse_args(argv)
    if args.rounds < 1:
        refuse("--rounds: must be >= 1")
    for name, ref in (("before", args.before), ("after", args.after)):
        if Path(ref).is_dir():
            if not (Path(ref) / "src" / "evoimrl").is_dir():
                refuse(f"{name}: {ref} is a directory but not a checkout (no src/evoimrl)")
        elif _revision(ref) is None:
            refuse(f"{name}: {ref!r} is neither a checkout directory nor a revision of "
                    f"this repository")
    extra = ["--preset", args.preset] + [a for s in args.set for a in ("--set", s)]
    with tempfile.TemporaryDirectory() as tmp:
        try:
            srcs = [_source(args.before, Path(tmp), "before"),
                    _source(args.after, Path(tmp), "after")]
            runs: dict[str, list[dict]] = {"before": [], "after": []}
            for i in range(args.rounds):
                for key, (src, _) in zip(("before", "after"), srcs, strict=True):
                    runs[key].append(_bench(src, extra))
                print(f"round {i + 1}: before {runs['before'][-1]['ns_per_step']:.1f}, "
                      f"after {runs['after'][-1]['ns_per_step']:.1f} ns per step",
                      file=sys.stderr)
        finally:
            for name in ("before", "after"):
                if (Path(tmp) / name).exists():
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                    str(Path(tmp) / name)], check=False, capture_output=True)
    result: dict = {"preset": args.preset, "set": args.set, "rounds": args.rounds,
                    "machine": _cpu(),
                    "cpus": os.cpu_count()}
    for key, (_, label) in zip(("before", "after"), srcs, strict=True):
        ns = [round(r["ns_per_step"], 1) for r in runs[key]]
        single = [round(r["ns_per_step_single"], 1) for r in runs[key]]
        result[key] = {"version": label, "ns_per_step": ns, "ns_per_step_single": single,
                       "ns_per_step_median": statistics.median(ns),
                       "ns_per_step_single_median": statistics.median(single),
                       "batch": runs[key][0]["batch"]}
    result["after_over_before"] = round(result["after"]["ns_per_step_median"]
                                        / result["before"]["ns_per_step_median"], 3)
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
