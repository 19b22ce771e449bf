"""Running a study: every condition x seed as a job on any executor, results as plain files.

Files written to the study directory (each rewritten atomically as results arrive, so a study
killed at any time loses at most the jobs in flight, and ``resume`` finishes with the same
files):

- ``study.json``: the study's name, file hash, seeds, conditions (with each configuration's
  hash), package version and the commit that started it (``resumed_with``: the commits of
  later resumptions, if different);
- ``runs.csv``: one row per (condition, seed). A ``lifetimes`` condition: the lifetime's
  fitness, successes per task and childhood measures (docs of
  :mod:`evoimrl.lifetime.childhood`), and its wall time. An ``evolve`` condition (a GA run
  per seed, its run directory in ``runs/CONDITION-sSEED``): ``fitness`` is the final best
  genome's mean fitness over the study's held-out lifetime seeds (``heldout_seeds``, never
  used by the GA: checked), ``heldout_top`` the mean over the final population's best
  ``heldout_top`` genomes (the study's or the condition's number), ``heldout_random`` that
  of the run seed's random genome (the GA's
  starting point) on the same seeds; ``ga_best`` and ``ga_mean`` the final generation's best
  and mean as the GA saw them (one noisy lifetime each: the best overstates), the first
  generations (1-based) whose best and mean reached 0.6 (``first_gen_best``,
  ``first_gen_mean``, empty if never), the final best's successes per task in the GA, its
  reinforcers' verdicts (model.md#reinforcer-verdicts: ``verdicts``, ``one_colour`` the
  fraction rewarding one colour, ``colours`` how many colours they cover),
  ``selector_match`` (:func:`evoimrl.lifetime.diagnostics.selector_match` on the first
  held-out lifetime), the experts that live in the final best genome and on average in the
  final population (``n_experts``, ``n_experts_mean``; ``experts.max_experts``), the
  selector's adult choices per trial over the best genome's held-out lifetimes
  (``decisions_per_trial``; with a choice every step, the steps per trial) and, with
  ``selector.control = persist``, the best genome's mean steps per choice 1 / beta over its
  living experts (``option_steps``), and the wall time of the GA and the tests. A
  ``lifetimes`` row of the hierarchy also has ``n_experts`` and ``decisions_per_trial``;
- ``heldout.csv``: every held-out lifetime (condition, seed, genome, lifetime seed, fitness);
- ``generations.csv``: every GA run's best and mean fitness per generation (``generation``
  counted from 1, the generations done; a run directory's own ``generations.csv`` counts
  from 0);
- ``summary.csv`` and ``summary.md``: per condition and metric, n, mean, sd and the 95 %
  bootstrap CI of the mean (:mod:`evoimrl.studies.stats`), rewritten after the lifetimes and
  after every GA run (a study stopped early has those of its finished runs);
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
from collections.abc import Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evoimrl import __version__
from evoimrl.config import ConfigError, config_from_dict
from evoimrl.evolution.rundir import atomic_write
from evoimrl.studies.spec import KIND_SETTINGS, METRICS, Condition, Study
from evoimrl.studies.stats import compare, holm, summary

GENOME_STREAM = 3  # a "random" condition's genome: SeedSequence(seed, spawn_key=(3,))
TRACE_EVERY = 25  # adult steps between trace rows of the selector_match lifetime
THRESHOLD = 0.6  # first_gen_*: the low end of the paper's 0.6-0.8 (Sec. IV)


@dataclass(frozen=True)
class StudyJob:
    condition: str
    seed: int
    config: dict[str, Any]  # Config.to_dict()
    genome: np.ndarray
    kind: str = "lifetimes"


def condition_genome(cond: Condition, seed: int) -> np.ndarray:
    from evoimrl.genomes import handcoded_genome, load_genome

    if cond.genome == "handcoded":
        return handcoded_genome(cond.config)
    if cond.genome == "followers":
        from evoimrl.learners.expert import linear_follower

        cfg = cond.config
        return np.concatenate([linear_follower(cfg, k % 3)
                               for k in range(cfg.experts.n_experts)])
    if cond.genome == "random":
        return seed_random_genome(cond.config, seed)
    return load_genome(cond.genome, cond.config)


def seed_random_genome(cfg: Any, seed: int) -> np.ndarray:
    """The random genome of ``seed``: SeedSequence(seed, spawn_key=(GENOME_STREAM,))."""
    from evoimrl.genomes import random_genome

    return random_genome(cfg, np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(seed, spawn_key=(GENOME_STREAM,)))))


def run_job(job: StudyJob) -> dict[str, Any]:
    """One lifetime: its fitness, successes per task and childhood measures."""
    from evoimrl.lifetime.run import run_lifetime
    from evoimrl.world.world import build_world

    cfg = config_from_dict(job.config)
    t0 = time.perf_counter()
    res = run_lifetime(cfg, job.genome, job.seed, measures=True)
    row: dict[str, Any] = {"condition": job.condition, "seed": job.seed, "kind": job.kind,
                           "fitness": res.fitness}
    for t, s in zip(build_world(cfg.world, cfg.robot).tasks, res.successes, strict=True):
        row[f"successes_{t.name}"] = int(s)
    if cfg.childhood_steps > 0:
        choices = res.stats[:, 0]
        row["max_share"] = float(choices.max() / max(1.0, choices.sum()))
        row.update(childhood_row(res))
    if cfg.lifetime.controller == "hierarchy":
        row["n_experts"] = len(res.experts)
        row["decisions_per_trial"] = res.decisions_per_trial()
    row["diverged"] = int(res.diverged is not None)
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    return row


def childhood_row(res: Any) -> dict[str, Any]:
    """The childhood measures of a lifetime, as flat columns (empty when not measured)."""
    ch = getattr(res, "childhood", None)
    if not ch:
        return {}
    measured = "time_to_skill" in ch  # not with experts.hidden > 0
    tts = [t for t in ch.get("time_to_skill", []) if t is not None]
    return {"specialisation": ch["specialisation"],
            "noise_share": ch["noise_share"] if ch["noise_share"] is not None else "",
            # experts that met the follower targets in childhood ("": not measured)
            "skilled": len(tts) if measured else "",
            "time_to_skill": float(np.mean(tts)) if tts else ""}  # mean over those


def _commit() -> str:
    """The checkout's commit, ``+modified`` when its code or study files differ from it."""
    here = Path(__file__).parent
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=here)
        if out.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ":/src", ":/studies"], capture_output=True, text=True,
                               timeout=5, cwd=here)
        return out.stdout.strip() + ("+modified" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def _config_hash(cond: Condition) -> str:
    return hashlib.sha256(cond.config.to_toml().encode()).hexdigest()[:16]


def study_meta(study: Study) -> dict[str, Any]:
    return {"name": study.name, "study_hash": study.text_hash, "preset": study.preset,
            "seeds": list(study.seeds), "version": __version__, "commit": _commit(),
            "conditions": {c.name: {"kind": c.kind, "genome": c.genome,
                                    "preset": c.config.preset,
                                    "set": list(c.overrides), "config": c.config_file,
                                    "config_hash": _config_hash(c)}
                           for c in study.conditions}}


def _csv(rows: list[dict[str, Any]], columns: Sequence[str] = ()) -> str:
    """CSV text of ``rows``: ``columns``, or every key in order of appearance."""
    cols: list[str] = list(columns)
    for r in rows if not columns else ():
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _fmt(r.get(k, "")) for k in cols})
    return buf.getvalue()


def write_csv(path: Path, rows: list[dict[str, Any]], columns: Sequence[str]) -> Path:
    """``rows`` written atomically to ``path`` as CSV with these ``columns``."""
    atomic_write(path, _csv(rows, columns))
    return path


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return v


def _read_runs(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    return {(r["condition"], r["seed"]): r for r in _read_rows(path)}


def runs_saved(out: Path) -> int:
    """How many (condition, seed) runs ``out/runs.csv`` holds (0 without one)."""
    return len(_read_runs(Path(out) / "runs.csv"))


def _read_rows(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: _parse(k, v) for k, v in r.items()} for r in csv.DictReader(f)]


def _parse(key: str, v: str) -> Any:
    if key in ("condition", "kind", "genome", "verdicts") or v == "":
        return v
    try:
        return int(v)
    except ValueError:
        return float(v)


class StudyProgress:
    """One line per finished job off a terminal (every ``every`` s at most), a live line on it;
    the ETA weighs each job by its simulated steps (a GA run counts all its lifetimes) and
    measures the pace from the first job finished on, so the workers' start-up (loading the
    kernels) does not count as work. It is shown once that pace has been watched for as long
    as the first job took to finish: jobs run side by side finish close together, and a
    shorter window would count them as done at once."""

    def __init__(self, total: int, done: int, units: float, done_units: float, quiet: bool,
                 every: float = 5.0) -> None:
        self.total, self.done = total, done
        self.units, self.done_units = units, done_units
        self.quiet, self.every = quiet, every
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.tty = sys.stderr.isatty()
        self.t_first: float | None = None  # when the first job of this session finished
        self.units_first = 0.0

    def job_done(self, row: dict[str, Any], units: float) -> None:
        self.done += 1
        self.done_units += units
        now = time.perf_counter()
        if self.t_first is None:
            self.t_first, self.units_first = now, self.done_units
        if self.quiet:
            return
        if not self.tty and now - self.last < self.every and self.done < self.total:
            return
        self.last = now
        elapsed = now - self.t0
        left = self.units - self.done_units
        if self.done >= self.total or left <= 0:
            eta = "ETA 0 s"
        elif (self.done_units <= self.units_first
              or now - self.t_first < self.t_first - self.t0):
            eta = "ETA pending"
        else:
            rate = (now - self.t_first) / (self.done_units - self.units_first)
            eta = f"ETA {rate * left:.0f} s"
        what = "GA run" if KIND_SETTINGS[row["kind"]][0] == "evolve" else "lifetime"
        line = (f"study: {self.done}/{self.total} runs ({row['condition']} seed "
                f"{row['seed']}, {what}: fitness {row['fitness']:.3f}); {elapsed:.0f} s "
                f"elapsed, {eta}")
        sys.stderr.write(("\r\x1b[2K" + line) if self.tty else line + "\n")
        if self.tty and self.done == self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def job_units(study: Study, cond: Condition) -> float:
    """A (condition, seed)'s simulated steps, in millions: the ETA's weights."""
    from evoimrl.world.world import build_world

    cfg = cond.config
    life = cfg.childhood_steps + len(build_world(cfg.world, cfg.robot).tasks) * \
        cfg.lifetime.adulthood_steps_per_task
    if cond.runner == "lifetimes":
        return life / 1e6
    ev = cfg.evolution
    tests = (study.top_of(cond) + (ev.genome == "reinforcers")) * len(study.heldout_seeds)
    return life * (ev.population * ev.generations * ev.lifetimes_per_genome + tests) / 1e6


@dataclass(frozen=True)
class HeldoutJob:
    condition: str
    seed: int  # the GA run's seed
    genome_label: str  # best, top2, ..., random
    config: dict[str, Any]
    genome: np.ndarray
    lifetime_seed: int
    match: bool  # also measure selector_match (needs a trace)


def run_heldout(job: HeldoutJob) -> dict[str, Any]:
    """One held-out lifetime of a GA run's genome."""
    from evoimrl.lifetime.run import run_lifetime

    cfg = config_from_dict(job.config)
    res = run_lifetime(cfg, job.genome, job.lifetime_seed,
                       trace_every=TRACE_EVERY if job.match else 0)
    row: dict[str, Any] = {"condition": job.condition, "seed": job.seed,
                           "genome": job.genome_label, "lifetime_seed": job.lifetime_seed,
                           "fitness": res.fitness}
    if cfg.lifetime.controller == "hierarchy":
        row["decisions_per_trial"] = res.decisions_per_trial()
    if job.match:
        from evoimrl.lifetime.diagnostics import selector_match

        m = selector_match(cfg, res)
        row["selector_match"] = m["match"] if m["match"] is not None else ""
        row["colours_followed"] = m["colours_followed"]
        row["specific_experts"] = m["specific_experts"]
    return row


def verdict_columns(cfg: Any, genome: np.ndarray) -> dict[str, Any]:
    """The reinforcer verdicts of a genome of reinforcers (model.md#reinforcer-verdicts)."""
    from evoimrl.learners.reinforcer import colour_patterns, reinforcer_verdict

    if cfg.evolution.genome != "reinforcers":
        return {}
    pats = colour_patterns(cfg.robot.retina_rows, cfg.robot.retina_columns,
                           cfg.world.trail_width)
    from evoimrl.genomes import living_reinforcers

    v = [reinforcer_verdict(w, pats) for w in living_reinforcers(cfg, genome)[1]]
    single = [x for x in v if x in ("red", "green", "blue")]
    return {"verdicts": "/".join(v), "one_colour": len(single) / len(v),
            "colours": len(set(single))}


def gene_columns(cfg: Any, genomes: np.ndarray, best: int) -> dict[str, Any]:
    """What the beyond-the-paper genes of a final population say: the experts that live in
    the best genome (``n_experts``) and on average (``n_experts_mean``); with prolonged
    control the best genome's mean steps in control per choice over its living experts,
    1 / beta_k (``option_steps``)."""
    from evoimrl.genomes import existing_experts, realise, termination

    if cfg.evolution.genome != "reinforcers":
        return {}
    alive = [len(existing_experts(cfg, g)) for g in genomes]
    out: dict[str, Any] = {"n_experts": alive[best], "n_experts_mean": float(np.mean(alive))}
    if cfg.selector.control == "persist":
        sub_cfg, sub = realise(cfg, genomes[best])
        out["option_steps"] = float(np.mean(1.0 / termination(sub_cfg, sub)))
    return out


def _first_generation(values: list[float]) -> int | str:
    return next((g + 1 for g, v in enumerate(values) if v >= THRESHOLD), "")


def evolve_run(study: Study, cond: Condition, seed: int, out: Path, executor: Executor,
               quiet: bool, label: str = "") -> tuple[dict[str, Any], list[dict[str, Any]],
                                     list[dict[str, Any]]]:
    """One GA run of an evolve condition (resumed if its directory has a checkpoint), then its
    final genomes on the held-out seeds. Returns (runs.csv row, held-out rows, generation
    rows)."""
    from evoimrl.evolution.ga import select_parents
    from evoimrl.evolution.rundir import RunDir
    from evoimrl.evolution.runner import evolve
    from evoimrl.world.world import build_world

    cfg = cond.config
    rd = RunDir(out / "runs" / f"{cond.name}-s{seed}", "--resume")
    evolve(cfg, rd, seed, executor, resume=rd.has_checkpoint(), quiet=quiet, label=label)
    t0 = time.perf_counter()
    gens = [rd.load_generation(g) for g in range(cfg.evolution.generations)]
    used = {int(s) for g in gens for s in g.seed}
    clash = used & set(study.heldout_seeds)
    if clash:
        raise RuntimeError(f"heldout_seeds: {sorted(clash)[0]} was a lifetime seed of the GA "
                           f"run {rd.path}; choose other held-out seeds")
    last = gens[-1]
    top = select_parents(last.fitness, study.top_of(cond))
    genomes = [(("best" if r == 0 else f"top{r + 1}"), last.genomes[i])
               for r, i in enumerate(top)]
    if cfg.evolution.genome == "reinforcers":
        genomes.append(("random", seed_random_genome(cfg, seed)))
    conf = cfg.to_dict()
    jobs = [HeldoutJob(cond.name, seed, label, conf, g, ls,
                       label == "best" and j == 0 and cfg.lifetime.controller == "hierarchy")
            for label, g in genomes for j, ls in enumerate(study.heldout_seeds)]
    futures = [executor.submit(run_heldout, job) for job in jobs]
    held = [f.result() for f in futures]

    def mean_of(labels: set[str]) -> float:
        return float(np.mean([h["fitness"] for h in held if h["genome"] in labels]))

    best_i = int(top[0])
    names = [t.name for t in build_world(cfg.world, cfg.robot).tasks]
    row: dict[str, Any] = {"condition": cond.name, "seed": seed, "kind": cond.kind,
                           "fitness": mean_of({"best"}),
                           "heldout_top": mean_of({lab for lab, _ in genomes
                                                   if lab != "random"})}
    if cfg.evolution.genome == "reinforcers":
        row["heldout_random"] = mean_of({"random"})
    bests = [float(g.fitness.max()) for g in gens]
    means = [float(g.fitness.mean()) for g in gens]
    row.update({"ga_best": bests[-1], "ga_mean": means[-1],
                "first_gen_best": _first_generation(bests),
                "first_gen_mean": _first_generation(means)})
    for t, sc in zip(names, last.successes[best_i], strict=True):
        row[f"successes_{t}"] = int(sc)
    row.update(verdict_columns(cfg, last.genomes[best_i]))
    row.update(gene_columns(cfg, last.genomes, best_i))
    dpt = [h["decisions_per_trial"] for h in held
           if h["genome"] == "best" and "decisions_per_trial" in h]
    if dpt:
        row["decisions_per_trial"] = float(np.mean(dpt))
    matched = [h for h in held if "selector_match" in h]
    if matched:
        for k in ("selector_match", "colours_followed", "specific_experts"):
            row[k] = matched[0][k]
    row["wall_s"] = round(sum(g.wall_s for g in gens) + time.perf_counter() - t0, 3)
    gen_rows = [{"condition": cond.name, "seed": seed, "generation": g + 1, "best": b,
                 "mean": m} for g, (b, m) in enumerate(zip(bests, means, strict=True))]
    return row, held, gen_rows


def read_study_json(out: Path, label: str) -> dict[str, Any]:
    """``out/study.json``, or ConfigError naming ``label`` if it is missing or corrupt."""
    meta_path = Path(out) / "study.json"
    if not meta_path.is_file():
        raise ConfigError(f"{label} {out}: no study.json (not a study directory)")
    try:
        return json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ConfigError(f"{label} {out}: study.json is corrupt") from None


def check_study_dir(study: Study, out: Path, resume: bool) -> None:
    """ConfigError unless ``out`` can start (empty or new) or resume (the same study) it."""
    out = Path(out)
    if resume:
        old = read_study_json(out, "--resume")
        if old.get("study_hash") != study.text_hash:
            raise ConfigError(f"--resume {out}: the study file differs from the one this "
                              "directory was started with")
    elif out.exists() and any(out.iterdir()):
        raise ConfigError(f"--out {out}: exists and is not empty (use --resume {out})")


def run_study(study: Study, out: Path, executor: Executor, resume: bool = False,
              quiet: bool = False) -> Path:
    """Run every (condition, seed) not yet in ``out/runs.csv``; write the study's files.
    ``lifetimes`` conditions run first, all at once on the executor; then each GA run in
    turn, its generations on the executor."""
    out = Path(out)
    meta_path, runs_path = out / "study.json", out / "runs.csv"
    check_study_dir(study, out, resume)
    out.mkdir(parents=True, exist_ok=True)
    meta = study_meta(study)
    if resume:  # the commit that started the study stays; later ones are listed
        old = read_study_json(out, "--resume")
        later = [c for c in [*old.get("resumed_with", []), meta["commit"]]
                 if c != old.get("commit")]
        meta["commit"], meta["resumed_with"] = old.get("commit"), list(dict.fromkeys(later))
    atomic_write(meta_path, json.dumps(meta, indent=1) + "\n")
    done = _read_runs(runs_path) if resume else {}
    order = [(c.name, s) for c in study.conditions for s in study.seeds_of(c)]
    keep = set(done)
    held = [h for h in _read_rows(out / "heldout.csv")
            if (h["condition"], h["seed"]) in keep] if resume else []
    gen_rows = [h for h in _read_rows(out / "generations.csv")
                if (h["condition"], h["seed"]) in keep] if resume else []
    conds = {c.name: c for c in study.conditions}
    units = {c.name: job_units(study, c) for c in study.conditions}
    todo = [key for key in order if key not in done]
    progress = StudyProgress(len(order), len(order) - len(todo),
                             sum(units[n] for n, _ in order),
                             sum(units[n] for n, _ in order if (n, _) in done), quiet)

    def save() -> None:
        atomic_write(runs_path, _csv([done[k] for k in order if k in done]))
        key = {k: i for i, k in enumerate(order)}
        atomic_write(out / "heldout.csv", _csv(sorted(
            held, key=lambda h: (key[(h["condition"], h["seed"])], str(h["genome"]),
                                 h["lifetime_seed"]))))
        atomic_write(out / "generations.csv", _csv(sorted(
            gen_rows, key=lambda h: (key[(h["condition"], h["seed"])], h["generation"]))))

    futures: dict[Future, tuple[str, int]] = {}

    def collect(f: Future) -> None:
        row = f.result()
        key = futures.pop(f)
        done[key] = row
        save()
        progress.job_done(row, units[key[0]])

    for name, seed in todo:
        cond = conds[name]
        if cond.runner != "lifetimes":
            continue
        job = StudyJob(name, seed, cond.config.to_dict(), condition_genome(cond, seed),
                       cond.kind)
        f = executor.submit(run_job, job)
        futures[f] = (name, seed)
        if f.done():  # an in-process executor has already run it
            collect(f)
    for f in as_completed(list(futures)):
        collect(f)
    # the summary and tests of what is done so far, rewritten after every GA run: a study
    # stopped before its end still has them (each row says its n)
    write_summary(study, [done[k] for k in order if k in done], out)
    for name, seed in todo:
        cond = conds[name]
        if cond.runner != "evolve":
            continue
        row, h, g = evolve_run(study, cond, seed, out, executor, quiet,
                               f"study {progress.done + 1}/{progress.total} {name} seed {seed}: ")
        done[(name, seed)] = row
        held += h
        gen_rows += g
        save()
        write_summary(study, [done[k] for k in order if k in done], out)
        progress.job_done(row, units[name])
    rows = [done[k] for k in order]
    save()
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
    ga = [r for r in rows if r.get("verdicts")]
    if ga:
        lines += ["", "Reinforcer verdicts of each GA run's final best genome "
                  "(docs/model.md#reinforcer-verdicts):", "",
                  "| condition | seed | verdicts | one colour | colours covered |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['condition']} | {r['seed']} | {r['verdicts']} | "
                  f"{r['one_colour']:.2f} | {r['colours']} |" for r in ga]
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
