"""Running a study: every condition x seed as a job on any executor, results as plain files.

Files written to the study directory (each rewritten atomically as results arrive, so a study
killed at any time loses at most the jobs in flight, and ``resume`` finishes with the same
files):

- ``study.json``: the study's name, file hash, seeds, conditions (with each configuration's
  hash), package version and commit;
- ``runs.csv``: one row per (condition, seed): the lifetime's fitness, successes per task and
  childhood measures (docs of :mod:`evoimrl.lifetime.childhood`), and its wall time;
- ``summary.csv`` and ``summary.md``: per condition and metric, n, mean, sd and the 95 %
  bootstrap CI of the mean (:mod:`evoimrl.studies.stats`);
- ``tests.csv``: the comparisons the study declares (Mann-Whitney U, Cliff's delta,
  Holm-corrected p).

A job's result depends only on its condition and seed, so 1 worker, 2 workers and a Dask
cluster give the same files (but for the wall times).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import subprocess
import sys
import time
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evoimrl import __version__
from evoimrl.config import ConfigError, config_from_dict
from evoimrl.evolution.rundir import atomic_write
from evoimrl.studies.spec import METRICS, Condition, Study
from evoimrl.studies.stats import compare, holm, summary

GENOME_STREAM = 3  # a "random" condition's genome: SeedSequence(seed, spawn_key=(3,))


@dataclass(frozen=True)
class StudyJob:
    condition: str
    seed: int
    config: dict[str, Any]  # Config.to_dict()
    genome: np.ndarray


def condition_genome(cond: Condition, seed: int) -> np.ndarray:
    from evoimrl.genomes import handcoded_genome, load_genome, random_genome

    if cond.genome == "handcoded":
        return handcoded_genome(cond.config)
    if cond.genome == "random":
        rng = np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed, spawn_key=(GENOME_STREAM,))))
        return random_genome(cond.config, rng)
    return load_genome(cond.genome, cond.config)


def run_job(job: StudyJob) -> dict[str, Any]:
    """One lifetime: its fitness, successes per task and childhood measures."""
    from evoimrl.lifetime.run import run_lifetime
    from evoimrl.world.world import build_world

    cfg = config_from_dict(job.config)
    t0 = time.perf_counter()
    res = run_lifetime(cfg, job.genome, job.seed, measures=True)
    row: dict[str, Any] = {"condition": job.condition, "seed": job.seed, "kind": "lifetimes",
                           "fitness": res.fitness}
    for t, s in zip(build_world(cfg.world, cfg.robot).tasks, res.successes, strict=True):
        row[f"successes_{t.name}"] = int(s)
    choices = res.stats[:, 0]
    row["max_share"] = float(choices.max() / max(1.0, choices.sum()))
    row.update(childhood_row(res))
    row["diverged"] = int(res.diverged is not None)
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    return row


def childhood_row(res: Any) -> dict[str, Any]:
    """The childhood measures of a lifetime, as flat columns (empty when not measured)."""
    ch = getattr(res, "childhood", None)
    if not ch:
        return {}
    tts = [t for t in ch.get("time_to_skill", []) if t is not None]
    return {"specialisation": ch["specialisation"],
            "noise_share": ch["noise_share"] if ch["noise_share"] is not None else "",
            "skilled": len(tts),  # experts that met the follower targets in childhood
            "time_to_skill": float(np.mean(tts)) if tts else ""}  # mean over those


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).parent)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def _config_hash(cond: Condition) -> str:
    return hashlib.sha256(cond.config.to_toml().encode()).hexdigest()[:16]


def study_meta(study: Study) -> dict[str, Any]:
    return {"name": study.name, "study_hash": study.text_hash, "preset": study.preset,
            "seeds": list(study.seeds), "version": __version__, "commit": _commit(),
            "conditions": {c.name: {"kind": c.kind, "genome": c.genome,
                                    "set": list(c.overrides), "config": c.config_file,
                                    "config_hash": _config_hash(c)}
                           for c in study.conditions}}


def _csv(rows: list[dict[str, Any]]) -> str:
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _fmt(r.get(k, "")) for k in cols})
    return buf.getvalue()


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return v


def _read_runs(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    if not path.exists():
        return {}
    out = {}
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = {}
            for k, v in r.items():
                row[k] = _parse(k, v)
            out[(row["condition"], row["seed"])] = row
    return out


def _parse(key: str, v: str) -> Any:
    if key in ("condition", "kind") or v == "":
        return v
    try:
        return int(v)
    except ValueError:
        return float(v)


class StudyProgress:
    """One line per finished job off a terminal (every ``every`` s at most), a live line on it."""

    def __init__(self, total: int, done: int, quiet: bool, every: float = 5.0) -> None:
        self.total, self.done, self.first = total, done, done
        self.quiet, self.every = quiet, every
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.tty = sys.stderr.isatty()

    def job_done(self, row: dict[str, Any]) -> None:
        self.done += 1
        if self.quiet:
            return
        now = time.perf_counter()
        if not self.tty and now - self.last < self.every and self.done < self.total:
            return
        self.last = now
        elapsed = now - self.t0
        rate = elapsed / max(1, self.done - self.first)
        eta = rate * (self.total - self.done)
        line = (f"study: {self.done}/{self.total} lifetimes ({row['condition']} seed "
                f"{row['seed']}: fitness {row['fitness']:.3f}); {elapsed:.0f} s elapsed, "
                f"ETA {eta:.0f} s")
        sys.stderr.write(("\r\x1b[2K" + line) if self.tty else line + "\n")
        if self.tty and self.done == self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def check_study_dir(study: Study, out: Path, resume: bool) -> None:
    """ConfigError unless ``out`` can start (empty or new) or resume (the same study) it."""
    out = Path(out)
    meta_path = out / "study.json"
    if resume:
        if not meta_path.exists():
            raise ConfigError(f"--resume {out}: no study.json (not a study directory)")
        try:
            old = json.loads(meta_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise ConfigError(f"--resume {out}: study.json is corrupt") from None
        if old.get("study_hash") != study.text_hash:
            raise ConfigError(f"--resume {out}: the study file differs from the one this "
                              "directory was started with")
    elif out.exists() and any(out.iterdir()):
        raise ConfigError(f"--out {out}: exists and is not empty (use --resume {out})")


def run_study(study: Study, out: Path, executor: Executor, resume: bool = False,
              quiet: bool = False) -> Path:
    """Run every (condition, seed) not yet in ``out/runs.csv``; write the study's files."""
    out = Path(out)
    meta_path, runs_path = out / "study.json", out / "runs.csv"
    check_study_dir(study, out, resume)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(meta_path, json.dumps(study_meta(study), indent=1) + "\n")
    done = _read_runs(runs_path) if resume else {}
    order = [(c.name, s) for c in study.conditions for s in study.seeds]
    conds = {c.name: c for c in study.conditions}
    todo = [key for key in order if key not in done]
    progress = StudyProgress(len(order), len(order) - len(todo), quiet)
    futures: dict[Future, tuple[str, int]] = {}

    def collect(f: Future) -> None:
        row = f.result()
        done[futures.pop(f)] = row
        atomic_write(runs_path, _csv([done[k] for k in order if k in done]))
        progress.job_done(row)

    for name, seed in todo:
        cond = conds[name]
        job = StudyJob(name, seed, cond.config.to_dict(), condition_genome(cond, seed))
        f = executor.submit(run_job, job)
        futures[f] = (name, seed)
        if f.done():  # an in-process executor has already run it
            collect(f)
    for f in as_completed(list(futures)):
        collect(f)
    rows = [done[k] for k in order]
    atomic_write(runs_path, _csv(rows))
    write_summary(study, rows, out)
    return out


def write_summary(study: Study, rows: list[dict[str, Any]], out: Path) -> None:
    summ = []
    for c in study.conditions:
        mine = [r for r in rows if r["condition"] == c.name]
        for m in METRICS:
            vals = [r[m] for r in mine if m in r and r[m] != ""]
            if vals:
                summ.append({"condition": c.name, "metric": m, **summary(vals)})
    atomic_write(out / "summary.csv", _csv(summ))
    lines = [f"# {study.name}", "", "| condition | metric | n | mean | sd | 95 % CI |",
             "|---|---|---|---|---|---|"]
    for s in summ:
        lines.append(f"| {s['condition']} | {s['metric']} | {s['n']} | {s['mean']:.3f} | "
                     f"{s['sd']:.3f} | [{s['ci_low']:.3f}, {s['ci_high']:.3f}] |")
    atomic_write(out / "summary.md", "\n".join(lines) + "\n")
    tests = []
    for cmp in study.comparisons:
        a = [r[cmp.metric] for r in rows if r["condition"] == cmp.a and r.get(cmp.metric) != ""
             and cmp.metric in r]
        b = [r[cmp.metric] for r in rows if r["condition"] == cmp.b and r.get(cmp.metric) != ""
             and cmp.metric in r]
        tests.append({"a": cmp.a, "b": cmp.b, "metric": cmp.metric, "n_a": len(a),
                      "n_b": len(b), "mean_a": float(np.mean(a)) if a else math.nan,
                      "mean_b": float(np.mean(b)) if b else math.nan, **compare(a, b)})
    if tests:
        for t, p in zip(tests, holm([t["p"] if not math.isnan(t["p"]) else 1.0
                                     for t in tests]), strict=True):
            t["p_holm"] = p
    atomic_write(out / "tests.csv", _csv(tests) if tests else "a,b,metric\n")
