"""The parts of ``make run`` around its GA, old and new, on a finished run directory.

    python benchmarks/make_run_parts.py RUN_DIR [--repeats 3] [--out FILE.json]

- the start-up of ``evolve``'s parent before its workers start, with numba's cache filled:
  loading the 3-expert kernels (``warm.warm_up(3)``, what ``warm.warm_all`` did for every
  kernel of the run) against checking that they are in the cache (``warm.warm_all([3])``
  now);
- after the GA: ``evoimrl figures RUN_DIR`` then ``evoimrl report RUN_DIR`` (the figures drawn
  twice) against ``evoimrl report RUN_DIR --format png,svg`` (``make run`` now).

Each a fresh process: wall time and peak RSS in MiB (``wait4``), best and median of ``--repeats``,
the modes alternating. The run directory's figures and report are rewritten.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from _emit import Parser, cpu, emit, positive, refuse, spread, summary  # benchmarks/_emit.py

PY = sys.executable
EVOIMRL = [PY, "-m", "evoimrl.cli"]


def _timed(cmds: list[list[str]]) -> tuple[float, float]:
    """Wall seconds of the commands one after the other, and the largest peak RSS (MiB)."""
    t = time.perf_counter()
    peak = 0.0
    for cmd in cmds:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            print(f"make_run_parts.py: {' '.join(cmd)} exited with {proc.returncode}",
                  file=sys.stderr)
            raise SystemExit(1)
        peak = max(peak, usage.ru_maxrss / 1024.0)
    return time.perf_counter() - t, peak


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished evoimrl evolve directory")
    p.add_argument("--repeats", type=positive, default=3)
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    run = Path(args.run_dir)
    if not (run / "checkpoint.json").is_file():
        refuse(f"RUN_DIR: {run} is not an evoimrl evolve directory (no checkpoint.json)")
    r = str(run)
    modes = {
        "parent_loads_the_kernels": [[PY, "-c", "from evoimrl.lifetime.warm import warm_up; "
                                              "warm_up(3)"]],
        "parent_checks_the_cache": [[PY, "-c", "from evoimrl.lifetime.warm import warm_all; "
                                             "warm_all([3])"]],
        "figures_then_report": [[*EVOIMRL, "figures", r, "--quiet"],
                                [*EVOIMRL, "report", r, "--quiet"]],
        "report_png_svg": [[*EVOIMRL, "report", r, "--format", "png,svg", "--quiet"]],
    }
    walls: dict[str, list[float]] = {m: [] for m in modes}
    peaks: dict[str, list[float]] = {m: [] for m in modes}
    for _ in range(args.repeats):
        for mode, cmds in modes.items():
            w, m = _timed(cmds)
            walls[mode].append(w)
            peaks[mode].append(m)
    out: dict = {"command": "python benchmarks/make_run_parts.py " + " ".join(sys.argv[1:]),
                 "cpu": cpu()}
    for mode in modes:
        out[mode] = {"wall_s": spread(walls[mode], 2), "peak_rss_mib": round(max(peaks[mode]), 1)}
    return emit(out, args.out)


if __name__ == "__main__":
    sys.exit(main())
