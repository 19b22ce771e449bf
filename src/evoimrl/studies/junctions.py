"""Junction switching of a study's GA runs (:mod:`evoimrl.lifetime.junctions`).

    python -m evoimrl.studies.junctions STUDY.toml STUDY_DIR [--condition evolve]

For each seed of an ``evolve`` condition of a finished (or partly finished) study, the final
best genome of its GA run (the one ``selector_match`` uses) lives again on the study's first
held-out lifetime seed, traced at every step (the study traces every 25th, too sparse for a
crossing of a few steps); writes ``STUDY_DIR/junctions.csv``: per run the crossings, the
fractions ``switched`` and ``before``, ``chance``, and ``match_every_step`` (the selector
match of :func:`evoimrl.lifetime.diagnostics.selector_match` over every step of the same
life). The study file must be the one the directory was made with (its hash is checked).
Runs whose GA has not finished are skipped. One lifetime at a time (a trace of every step of
a full lifetime is about 210 MB).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from evoimrl.config import ConfigError
from evoimrl.studies.spec import Study, load_study

COLUMNS = ("condition", "seed", "lifetime_seed", "crossings", "switched", "before", "chance",
           "match_every_step")


def run_junctions(study: Study, out: Path, condition: str = "evolve",
                  progress: bool = True) -> list[dict[str, Any]]:
    """The junction rows of every finished GA run of ``condition`` (module docstring)."""
    from evoimrl.evolution.ga import select_parents
    from evoimrl.evolution.rundir import RunDir
    from evoimrl.lifetime.diagnostics import selector_match, skill_table
    from evoimrl.lifetime.junctions import junction_switching
    from evoimrl.lifetime.run import run_lifetime
    from evoimrl.studies.run import read_study_json

    meta = read_study_json(out, "STUDY_DIR")
    if meta.get("study_hash") != study.text_hash:
        raise ConfigError(f"STUDY_DIR {out}: made with another study file than this one")
    cond = next((c for c in study.conditions if c.name == condition), None)
    if cond is None or cond.kind != "evolve":
        names = ", ".join(c.name for c in study.conditions if c.kind == "evolve")
        raise ConfigError(f"--condition: must be an evolve condition of the study ({names}), "
                          f"got {condition!r}")
    cfg = cond.config
    if cfg.lifetime.controller != "hierarchy":
        raise ConfigError(f"--condition {condition}: has no selector")
    rows = []
    lifetime_seed = study.heldout_seeds[0]
    for seed in study.seeds_of(cond):
        rd = RunDir(out / "runs" / f"{condition}-s{seed}")
        last = cfg.evolution.generations - 1
        if not rd.gen_file(last).is_file():
            continue
        gen = rd.load_generation(last)
        genome = gen.genomes[int(select_parents(gen.fitness, 1)[0])]
        res = run_lifetime(cfg, genome, lifetime_seed, trace_every=1)
        table = skill_table(cfg, res)
        j = junction_switching(cfg, res, table)
        m = selector_match(cfg, res)
        rows.append({"condition": condition, "seed": seed, "lifetime_seed": lifetime_seed,
                     "crossings": j["crossings"], "switched": _blank(j["switched"]),
                     "before": _blank(j["before"]), "chance": j["chance"],
                     "match_every_step": _blank(m["match"])})
        if progress:
            print(f"junctions: {condition} seed {seed}: {j['crossings']} crossings, switched "
                  f"{_fmt(j['switched'])}, before {_fmt(j['before'])} (chance "
                  f"{j['chance']:.2f})", file=sys.stderr, flush=True)
    return rows


def _blank(x: float | None) -> float | str:
    return "" if x is None else x


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def write_junctions(out: Path, rows: list[dict[str, Any]]) -> Path:
    from evoimrl.studies.run import write_csv

    return write_csv(out / "junctions.csv", rows, COLUMNS)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evoimrl.studies.junctions",
                                description="Junction switching of a study's GA runs.")
    p.add_argument("study", metavar="STUDY.toml")
    p.add_argument("out", metavar="STUDY_DIR")
    p.add_argument("--condition", default="evolve", help="an evolve condition (default evolve)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    try:
        study = load_study(args.study)
        rows = run_junctions(study, Path(args.out), args.condition, not args.quiet)
    except ConfigError as e:
        print(f"evoimrl: {e}", file=sys.stderr)
        return 2
    path = write_junctions(Path(args.out), rows)
    print(f"junctions: {len(rows)} runs -> {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
