"""How a study's lives use a recursive hierarchy (docs/model.md#recursive-hierarchy).

    python -m evoimrl.studies.hierarchy STUDY.toml STUDY_DIR [--condition NAME ...]

For each seed of each named condition of the selector's hierarchy (default: every one) of a
finished (or partly finished) study, one life again: a ``lifetimes`` condition's genome on
its seed (the study's own life, so its fitness is the one in ``runs.csv``), an ``evolve``
condition's final best genome on the study's first held-out lifetime seed; traced every
``TRACE_EVERY`` steps. Writes ``STUDY_DIR/hierarchy.csv``, per life: ``fitness``;
``sub_share``, the fraction of the traced adult choices of every task's fitness window that
went to a sub-selector (empty without sub-selectors); ``routes_expert`` and ``routes_sub``,
how many tasks some expert, and some sub-selector, drives alone from the start to the
target (:func:`evoimrl.lifetime.diagnostics.routes_alone`). The study file must be the one
the directory was made with (its hash is checked); GA runs not finished are skipped.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from evoimrl.config import ConfigError
from evoimrl.studies.spec import Study, load_study

COLUMNS = ("condition", "seed", "lifetime_seed", "fitness", "sub_share", "routes_expert",
           "routes_sub")
TRACE_EVERY = 10


def _lives(study: Study, out: Path, cond: Any):
    """(seed, genome, lifetime seed) of each life of ``cond`` to replay."""
    from evoimrl.evolution.ga import select_parents
    from evoimrl.evolution.rundir import RunDir
    from evoimrl.studies.run import condition_genome

    for seed in study.seeds_of(cond):
        if cond.kind == "evolve":
            rd = RunDir(out / "runs" / f"{cond.name}-s{seed}")
            last = cond.config.evolution.generations - 1
            if not rd.gen_file(last).is_file():
                continue
            gen = rd.load_generation(last)
            yield seed, gen.genomes[int(select_parents(gen.fitness, 1)[0])], \
                study.heldout_seeds[0]
        else:
            yield seed, condition_genome(cond, seed), seed


def hierarchy_row(cfg: Any, genome: np.ndarray, lifetime_seed: int) -> dict[str, Any]:
    """The columns of one life (module docstring) but its condition and seeds."""
    from evoimrl.lifetime import kernels as K
    from evoimrl.lifetime.diagnostics import routes_alone
    from evoimrl.lifetime.run import run_lifetime

    res = run_lifetime(cfg, genome, lifetime_seed, trace_every=TRACE_EVERY)
    n = cfg.experts.n_experts
    tr = res.trace
    start = cfg.lifetime.adulthood_steps_per_task - cfg.lifetime.fitness_window
    window = tr[(tr[:, K.T_PHASE] >= 0) & (tr[:, K.T_STEP] >= start)]
    routes = routes_alone(cfg, res) > 0
    return {"fitness": res.fitness,
            "sub_share": float((window[:, K.T_EXPERT] >= n).mean())
            if cfg.selector.sub_selectors else "",
            "routes_expert": int(routes[:n].any(axis=0).sum()),
            "routes_sub": int(routes[n:].any(axis=0).sum()) if cfg.selector.sub_selectors
            else ""}


def run_hierarchy(study: Study, out: Path, conditions: list[str] | None = None,
                  progress: bool = True) -> list[dict[str, Any]]:
    """The rows of every life of ``conditions`` (module docstring)."""
    from evoimrl.studies.run import read_study_json

    meta = read_study_json(out, "STUDY_DIR")
    if meta.get("study_hash") != study.text_hash:
        raise ConfigError(f"STUDY_DIR {out}: made with another study file than this one")
    ok = {c.name: c for c in study.conditions if c.kind in ("lifetimes", "evolve")
          and c.config.lifetime.controller == "hierarchy"
          and c.config.experts.hidden == 0}
    for name in conditions or []:
        if name not in ok:
            raise ConfigError(f"--condition: must be a lifetimes or evolve condition of the "
                              f"hierarchy with 2-layer experts ({', '.join(ok)}), got {name!r}")
    rows = []
    for name in conditions or list(ok):
        cond = ok[name]
        for seed, genome, lseed in _lives(study, out, cond):
            row = {"condition": name, "seed": seed, "lifetime_seed": lseed,
                   **hierarchy_row(cond.config, genome, lseed)}
            rows.append(row)
            if progress:
                print(f"hierarchy: {name} seed {seed}: fitness {row['fitness']:.3f}, "
                      f"sub-selectors' share {row['sub_share'] or '-'}, routes driven alone "
                      f"by an expert {row['routes_expert']}, by a sub-selector "
                      f"{row['routes_sub'] if row['routes_sub'] != '' else '-'}",
                      file=sys.stderr, flush=True)
    return rows


def write_hierarchy(out: Path, rows: list[dict[str, Any]]) -> Path:
    from evoimrl.studies.run import write_csv

    return write_csv(out / "hierarchy.csv", rows, COLUMNS)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evoimrl.studies.hierarchy",
                                description="How a study's lives use their sub-selectors.")
    p.add_argument("study", metavar="STUDY.toml")
    p.add_argument("out", metavar="STUDY_DIR")
    p.add_argument("--condition", action="append", help="a condition (repeatable; default: "
                   "every lifetimes and evolve condition of the hierarchy)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    try:
        study = load_study(args.study)
        rows = run_hierarchy(study, Path(args.out), args.condition, not args.quiet)
    except ConfigError as e:
        print(f"evoimrl: {e}", file=sys.stderr)
        return 2
    path = write_hierarchy(Path(args.out), rows)
    print(f"hierarchy: {len(rows)} lives -> {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
