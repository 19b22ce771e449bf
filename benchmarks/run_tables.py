"""The cost of a run directory's tables as a run grows: ``RunDir.write_tables`` after each
generation, with this checkout's ``RunDir`` and, optionally, an earlier revision's.

    python benchmarks/run_tables.py [--generations 200] [--population 50] [--before REV]
                                    [--out FILE.json]

Each generation is synthetic: random genomes (3 x 37, the default genome's shape), fitness,
successes on 6 tasks, parents and seeds from one generator (seed 0), so every variant writes
the same files. For each variant the script saves every generation and rebuilds the tables
after it, as ``evoimrl evolve`` does, in a fresh temporary run directory, and reports the
total time, the first and the last generation's ``write_tables`` time. ``--before REV``
also times the ``RunDir`` of ``src/evoimrl/evolution/rundir.py`` at that git revision (read
with ``git show``, imported beside this checkout's package), and checks that both variants
wrote the same tables. No lifetime runs: this times the files alone.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _emit import Parser, emit, positive, refuse, summary  # benchmarks/_emit.py

ROOT = Path(__file__).resolve().parents[1]
RUNDIR = "src/evoimrl/evolution/rundir.py"
TABLES = ("generations.csv", "individuals.csv", "best.json")


def _revision_module(rev: str, where: Path):
    """The rundir module of git revision ``rev``, imported from a copy in ``where``."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{RUNDIR}"],
                          capture_output=True, text=True, check=True).stdout
    path = where / "rundir_before.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("rundir_before", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _time(run_dir_class, generation_class, generations: int, population: int,
          where: Path) -> tuple[dict, dict[str, bytes]]:
    rng = np.random.default_rng(0)
    names = [f"T{i}" for i in range(6)]
    path = where / "run"
    (path / "genomes").mkdir(parents=True)
    run = run_dir_class(path)
    first = last = 0.0
    t0 = time.perf_counter()
    for g in range(generations):
        gen = generation_class(rng.normal(size=(population, 3, 37)), rng.random(population),
                               rng.integers(0, 50, (population, 6)),
                               rng.integers(0, 10, population),
                               rng.integers(0, 2 ** 62, population), 1.0)
        run.save_generation(g, gen)
        t = time.perf_counter()
        run.write_tables(g + 1, names)
        last = time.perf_counter() - t
        if g == 0:
            first = last
    total = time.perf_counter() - t0
    files = {f: (path / f).read_bytes() for f in TABLES}
    return {"total_s": round(total, 3), "first_write_tables_ms": round(first * 1e3, 2),
            "last_write_tables_ms": round(last * 1e3, 2)}, files


def main() -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--generations", type=positive, default=200)
    p.add_argument("--population", type=positive, default=50)
    p.add_argument("--before", metavar="REV", help="also time this git revision's RunDir")
    p.add_argument("--out", help="also write the JSON object to this file")
    args = p.parse_args()
    if args.before is not None:
        ok = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e",
                             f"{args.before}:{RUNDIR}"], capture_output=True)
        if ok.returncode != 0:
            refuse(f"--before: {args.before!r} is not a git revision with {RUNDIR}")
    sys.path.insert(0, str(ROOT / "src"))
    from evoimrl.evolution import rundir

    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    out = {"what": "RunDir.write_tables after each generation of a synthetic run",
           "generations": args.generations, "population": args.population,
           "command": " ".join(["python benchmarks/run_tables.py", *sys.argv[1:]])}
    with tempfile.TemporaryDirectory() as tmp:
        here, files = _time(rundir.RunDir, rundir.Generation, args.generations,
                            args.population, Path(tmp) / "this")
        out[f"this checkout ({commit})"] = here
        if args.before is not None:
            mod = _revision_module(args.before, Path(tmp))
            before, old = _time(mod.RunDir, mod.Generation, args.generations,
                                args.population, Path(tmp) / "before")
            out[f"before ({args.before})"] = before
            out["same_tables"] = old == files
    return emit(out, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
