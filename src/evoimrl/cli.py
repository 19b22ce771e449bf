"""The ``evoimrl`` command line.

Every sub-command but ``study`` (its study file holds the configuration) and ``report`` (it
reads a run's or a study's own) takes ``--preset``, ``--config FILE.toml`` and ``--set
section.key=value``.
Bad input prints one line ``evoimrl: error: ...`` naming the field and exits with code 2, before
any work starts (output paths and optional dependencies are checked first).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evoimrl import __version__
from evoimrl.config import PRESETS, Config, ConfigError, load_config
from evoimrl.errors import OneLineParser
from evoimrl.evolution.rundir import RunDir


class _Parser(OneLineParser):  # every subcommand's refusal as "evoimrl: error: ..."
    label = "evoimrl"


# --- arguments -------------------------------------------------------------------------------

def _add_config_args(p: argparse.ArgumentParser, run_note: str = "") -> None:
    """--preset, --config, --set. The preset's default is None so that a command can tell
    whether the user gave one (a run directory brings its own configuration)."""
    p.add_argument("--preset", default=None, choices=list(PRESETS),
                   help=f"parameter preset (default: paper{run_note})")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file of [section] key = value")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override one field (repeatable)")


def _config_given(args: argparse.Namespace) -> bool:
    return args.preset is not None or args.config is not None or bool(args.overrides)


def _config(args: argparse.Namespace) -> Config:
    return load_config(args.preset or "paper", args.config, args.overrides)


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return v


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return v


def _writable(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (tried, not guessed: root passes
    ``os.access`` on read-only file systems)."""
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".evoimrl-check-"):
            return True
    except OSError:
        return False


def _check_out_file(path: str | Path, arg: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Refuse an output file that cannot be written, before any work starts."""
    out = Path(path)
    if suffixes and out.suffix not in suffixes:
        raise ConfigError(f"{arg} {out}: must end in {' or '.join(suffixes)}")
    if out.is_dir():
        raise ConfigError(f"{arg} {out}: is a directory; give a file name")
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise ConfigError(f"{arg} {out}: {parent} is a file, not a folder")
    if not parent.is_dir():
        raise ConfigError(f"{arg} {out}: folder {parent} does not exist")
    if not _writable(parent) or (out.exists() and not os.access(out, os.W_OK)):
        raise ConfigError(f"{arg} {out}: not writable")
    return out


def _check_out_dir(path: str | Path, arg: str) -> Path:
    """Refuse an output folder that cannot be created or written, before any work starts."""
    path = Path(path)
    p = path
    while not p.exists() and p.parent != p:
        p = p.parent
    if not p.is_dir():
        raise ConfigError(f"{arg} {path}: {p} is a file, not a folder")
    if not _writable(p):
        raise ConfigError(f"{arg} {path}: not writable")
    return path


def _check_scheduler(address: str) -> None:
    """A Dask address: [tcp|tls|ucx|ws|wss]://HOST:PORT or HOST:PORT."""
    rest = address
    if "://" in address:
        scheme, rest = address.split("://", 1)
        if scheme not in ("tcp", "tls", "ucx", "ws", "wss"):
            raise ConfigError(f"--scheduler {address!r}: the protocol must be tcp, tls, ucx, ws "
                              "or wss (e.g. tcp://10.0.0.5:8786)")
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"--scheduler {address!r}: must be HOST:PORT with a port in 1-65535 "
                          "(e.g. tcp://10.0.0.5:8786)")


def _say(args: argparse.Namespace, msg: str) -> None:
    if not getattr(args, "quiet", False):
        print(f"evoimrl: {msg}", file=sys.stderr, flush=True)


def _compile_notice(args: argparse.Namespace, n_experts: int) -> None:
    from evoimrl.compile_notice import notice_compile

    notice_compile(n_experts, quiet=getattr(args, "quiet", False))


# --- what a command replays ------------------------------------------------------------------

def _genome(args: argparse.Namespace, cfg: Config) -> np.ndarray:
    from evoimrl.genomes import handcoded_genome, load_genome, random_genome

    if args.genome:
        return load_genome(args.genome, cfg)
    if args.reinforcers == "handcoded":
        return handcoded_genome(cfg)
    # random reinforcers: drawn from a stream of their own, spawned from the seed
    seed = 0 if args.seed is None else args.seed
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    return random_genome(cfg, rng)


@dataclass(frozen=True)
class Source:
    """What a command replays: configuration, genome, lifetime seed and, when the genome is the
    best of a run directory, that run and its record (best.json)."""

    cfg: Config
    genome: np.ndarray
    seed: int
    run: RunDir | None = None
    best: dict[str, Any] | None = None
    note: str = ""  # what is replayed, said on stderr once every input is checked

    def announce(self, args: argparse.Namespace) -> None:
        if self.note:
            _say(args, self.note)


def _source(args: argparse.Namespace, command: str) -> Source:
    """RUN_DIR, --genome FILE or --reinforcers. A run's best individual (RUN_DIR, or its
    best.npz / best.json as --genome) is replayed exactly, with the run's config.toml and
    recorded lifetime seed, unless --preset/--config/--set (--genome only) or --seed say
    otherwise. ``Source.announce`` says on stderr what is replayed."""
    from evoimrl.genomes import check_genome_for, read_genome

    run_dir = getattr(args, "run_dir", None)
    reinforcers = getattr(args, "reinforcers", None)
    if sum(bool(x) for x in (run_dir, args.genome, reinforcers)) > 1:
        raise ConfigError(f"{command}: give one of RUN_DIR, --genome FILE, --reinforcers")
    if not (run_dir or args.genome or reinforcers):
        raise ConfigError(f"{command}: give RUN_DIR, --genome FILE or --reinforcers "
                          "{handcoded,random}")
    if run_dir:
        if _config_given(args):
            raise ConfigError("--preset/--config/--set: RUN_DIR is replayed with the run's own "
                              "config.toml; drop them, or give --genome RUN_DIR/best.npz with "
                              "them")
        run: RunDir | None = RunDir(run_dir)
        assert run is not None
        cfg, genome, seed, best = run.best_replay()
    elif args.genome and not _config_given(args) and RunDir.of_best_file(args.genome):
        run = RunDir.of_best_file(args.genome)
        assert run is not None
        raw = read_genome(args.genome)
        cfg = run.read_config()
        best = run.read_best()
        genome = check_genome_for(args.genome, raw, cfg)
        seed = best["seed"]
    else:
        cfg = _config(args)
        note = ""
        if args.genome and RunDir.of_best_file(args.genome):
            note = f"--genome {args.genome} is a run's best individual, run here with " \
                   "--preset/--config/--set as given; drop them to replay it with the run's " \
                   "config and seed"
        return Source(cfg, _genome(args, cfg), 0 if args.seed is None else args.seed,
                      note=note)
    what = f"the best individual of {run.path} (generation {best['generation']}, index " \
           f"{best['index']}, recorded fitness {best['fitness']:.4f})"
    if args.seed is not None and args.seed != seed:
        note = f"replaying {what} with the run's config.toml and lifetime seed {args.seed} " \
               f"(--seed; the recorded fitness is for seed {seed})"
        seed = args.seed
    else:
        note = f"replaying {what} with the run's config.toml and its lifetime seed {seed}"
    return Source(cfg, genome, seed, run, best, note)


# --- commands --------------------------------------------------------------------------------

def cmd_lifetime(args: argparse.Namespace) -> int:
    from evoimrl.lifetime.run import run_lifetime
    from evoimrl.world.world import build_world

    if args.trace_out and not args.trace_every:
        raise ConfigError("--trace-out: needs --trace-every K with K >= 1 (record every K "
                          "steps, e.g. 10)")
    if args.trace_every and not args.trace_out:
        raise ConfigError("--trace-every: needs --trace-out FILE.csv (where to write the trace)")
    if args.trace_out:
        _check_out_file(args.trace_out, "--trace-out", (".csv",))
    src = _source(args, "lifetime")
    cfg = src.cfg
    world = build_world(cfg.world, cfg.robot)
    src.announce(args)
    _compile_notice(args, cfg.experts.n_experts + cfg.selector.sub_selectors)
    res = run_lifetime(cfg, src.genome, src.seed, trace_every=args.trace_every,
                       measures=args.json)
    if args.trace_out and res.trace is not None:
        from evoimrl.lifetime.kernels import T_COLUMNS, T_HEADING
        # headings in degrees, as the Gymnasium environment's info["pose"]; the unit is named
        trace = res.trace.copy()
        trace[:, T_HEADING] = np.degrees(trace[:, T_HEADING])
        header = ",".join("heading_deg" if i == T_HEADING else c for i, c in enumerate(T_COLUMNS))
        np.savetxt(args.trace_out, trace, delimiter=",", header=header, comments="", fmt="%.6g")
    if args.json:
        out = res.to_dict()
        out.update(seed=src.seed, preset=cfg.preset, tasks=[t.name for t in world.tasks])
        if src.run is not None and src.best is not None:
            out.update(run_dir=str(src.run.path), recorded_fitness=src.best["fitness"])
        print(json.dumps(out))
        return 0
    print(f"fitness {res.fitness:.4f}  (seed {src.seed}, preset {cfg.preset})")
    if res.diverged:
        d = res.diverged
        print(f"  diverged: {d['network']}'s weights became non-finite in {d['phase']} at step "
              f"{d['step']:,} (fitness 0); smaller learning rates avoid it")
    for t, s, m in zip(world.tasks, res.successes, res.max_successes, strict=True):
        print(f"  {t.name}: {int(s):4d} / {int(m)} successes in the last "
              f"{cfg.lifetime.fitness_window:,} steps")
    ch = res.childhood
    if ch is not None and cfg.childhood_steps > 0:
        print(f"  childhood: specialisation {ch['specialisation']:.3f} (colour under the "
              f"retina vs chosen expert, last 10 %)"
              + (f", noise share {ch['noise_share']:.3f}" if ch["noise_share"] is not None
                 else ""))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from evoimrl.bench import bench_steps, format_bench, run_bench

    preset = args.preset or "paper"
    load_config(preset, args.config, args.overrides)  # the user's values, validated first
    try:  # then the configuration the bench runs (its shortened lifetime), before timing
        cfg = load_config(preset, args.config, (*bench_steps(), *args.overrides))
    except ConfigError as e:
        raise ConfigError(f"{e} (the bench lifetime sets {', '.join(bench_steps())})") from None
    _compile_notice(args, cfg.experts.n_experts + cfg.selector.sub_selectors)
    if not args.no_compile:
        print("evoimrl: bench also times a cold compile and a full lifetime in fresh processes "
              "(minutes on a busy machine; --no-compile skips them)", file=sys.stderr,
              flush=True)
    r = run_bench(preset, tuple(args.overrides), repeats=args.repeats,
                  compile=not args.no_compile, memory=not args.no_compile,
                  config_file=args.config,
                  **({} if args.batch is None else {"batch": args.batch}))
    print(json.dumps(r) if args.json else format_bench(r))
    return 0


def _check_executor_args(args: argparse.Namespace) -> None:
    """--scheduler is an address; --workers goes with local workers only."""
    if args.scheduler is not None:
        _check_scheduler(args.scheduler)
        if args.workers is not None:
            raise ConfigError("--workers: local workers only; with --scheduler the Dask "
                              "cluster's workers evaluate")


def _start_executor(args: argparse.Namespace, n_experts: list[int]
                    ) -> tuple[Any, Any, Any, str]:
    """(executor, Dask client or None, a factory of a new local pool or None, where): the
    Dask cluster of --scheduler, or local workers after each compiled kernel the run uses
    (``n_experts``: one number of children per kernel, ``run.kernel_numbers``) is in numba's
    cache, compiled here, once, before they start if it was not (several to compile: at the
    same time, ``warm.warm_all``); each worker then loads from the cache the kernels its
    jobs use."""
    from evoimrl.evolution.executors import (
        dask_executor,
        default_workers,
        executor_factory,
        local_executor,
    )

    if args.scheduler:
        executor, client = dask_executor(args.scheduler)
        return executor, client, None, f"Dask scheduler {args.scheduler}"
    from evoimrl.lifetime.warm import warm_all
    # kernels that must compile: announced, then compiled at the same time
    warm_all(n_experts, announce=not getattr(args, "quiet", False))
    workers = args.workers or default_workers()
    return (local_executor(workers), None, executor_factory(workers),
            f"{workers} local worker{'s' if workers > 1 else ''}")


def _stop_executor(executor: Any, client: Any) -> None:
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # Dask's ClientExecutor has no cancel_futures
        executor.shutdown(wait=False)
    if client is not None:
        client.close()


def cmd_evolve(args: argparse.Namespace) -> int:
    from evoimrl.evolution.runner import evolve

    if args.resume and args.out:
        raise ConfigError("--resume and --out: give one of them (resume continues its own DIR)")
    _check_executor_args(args)
    if args.resume:
        run = RunDir(args.resume, "--resume")
        saved = run.read_config()
        cfg = load_config(args.preset or saved.preset, args.config, args.overrides) \
            if _config_given(args) else saved
        saved_seed = run.read_seed()
        seed = saved_seed if args.seed is None else args.seed
    else:
        cfg = _config(args)
        seed = 0 if args.seed is None else args.seed
        run = RunDir(args.out or f"runs/{cfg.preset}-seed{seed}", "--out")
        _check_out_dir(run.path, "--out")
    from evoimrl.world.world import build_world
    build_world(cfg.world, cfg.robot)  # validate the world before starting anything
    if args.resume:
        done = run.check_resumable(cfg.to_toml(), seed)
        for g in range(done):  # every table is rebuilt from these: check them before any work
            run.load_generation(g)
        if done >= cfg.evolution.generations:
            if not args.quiet:
                print(f"{run.path}: all {done} generations already done", file=sys.stderr)
            return 0
    else:
        run.check_new()
    from evoimrl.lifetime.run import kernel_numbers

    executor, client, restart, where = _start_executor(args, kernel_numbers(cfg))
    if not args.quiet:
        print(f"evolving {cfg.evolution.generations} generations x {cfg.evolution.population} "
              f"individuals (preset {cfg.preset}, seed {seed}) on {where} -> {run.path}",
              file=sys.stderr)
    try:
        evolve(cfg, run, seed, executor, resume=bool(args.resume), restart=restart,
               quiet=args.quiet)
    except KeyboardInterrupt:
        if run.has_checkpoint():
            print(f"evoimrl: interrupted; continue with: evoimrl evolve --resume {run.path}",
                  file=sys.stderr)
        else:
            print("evoimrl: interrupted before the run directory was written", file=sys.stderr)
        return 130
    finally:
        _stop_executor(executor, client)
    if not args.quiet:
        best = run.read_best()
        print(f"done: best fitness {best['fitness']:.4f} (generation {best['generation']}, "
              f"index {best['index']}); results in {run.path}", file=sys.stderr)
        print(f"next: evoimrl report {run.path}   (figures and an HTML page)\n"
              f"      evoimrl lifetime {run.path}   (replay the best individual)",
              file=sys.stderr)
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    from evoimrl.studies.run import check_study_dir, run_study
    from evoimrl.studies.spec import load_study

    if bool(args.resume) == bool(args.out):
        raise ConfigError("--out DIR or --resume DIR: give exactly one")
    study = load_study(args.study)
    out = Path(args.resume or args.out)
    _check_out_dir(out, "--resume" if args.resume else "--out")
    check_study_dir(study, out, bool(args.resume))
    _check_executor_args(args)
    n = sum(len(study.seeds_of(c)) for c in study.conditions)
    n_ga = sum(len(study.seeds_of(c)) for c in study.conditions if c.runner == "evolve")
    from evoimrl.lifetime.run import kernel_numbers

    executor, client, _, where = _start_executor(
        args, kernel_numbers(*(c.config for c in study.conditions)))
    _say(args, f"study {study.name}: {len(study.conditions)} conditions, {n} runs "
         f"({n_ga} GA runs, {n - n_ga} lifetimes) on {where} -> {out}")
    try:
        run_study(study, out, executor, resume=bool(args.resume), quiet=args.quiet)
    except KeyboardInterrupt:
        from evoimrl.studies.run import runs_saved

        try:
            saved = f" with {runs_saved(out)} of {n} runs saved"
        except (ConfigError, OSError, ValueError):  # runs.csv unreadable: say only how to go on
            saved = ""
        print(f"evoimrl: interrupted{saved}; continue with: evoimrl study {args.study} "
              f"--resume {out}", file=sys.stderr)
        return 130
    finally:
        _stop_executor(executor, client)
    _say(args, f"done: {out}/summary.md, runs.csv, tests.csv\n"
         f"next: evoimrl report {out}   (figures and an HTML page)")
    return 0


def _formats(text: str) -> tuple[str, ...]:
    formats = tuple(f.strip() for f in text.split(",") if f.strip())
    bad = [f for f in formats if f not in ("png", "svg", "pdf")]
    if bad or not formats:
        raise ConfigError(f"--format: must be a comma-separated list of png, svg, pdf, got "
                          f"{text!r}")
    return formats


def _need_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ConfigError("figures need matplotlib: pip install -e '.[plots]' in the evoimrl "
                          "clone") from None


def cmd_figures(args: argparse.Namespace) -> int:
    from evoimrl.plots.make import draw_all

    formats = _formats(args.format)
    _need_matplotlib()
    src = _source(args, "figures")  # reads only: a broken RUN_DIR is named as such
    gens = [src.run.read_generations()] if src.run is not None else None
    if args.out:
        out = _check_out_dir(Path(args.out), "--out")
    elif args.run_dir:
        out = _check_out_dir(RunDir(args.run_dir).figures_dir, "RUN_DIR")
    else:
        out = _check_out_dir(Path("figures"), "--out (default ./figures)")
    src.announce(args)
    _compile_notice(args, src.cfg.experts.n_experts + src.cfg.selector.sub_selectors)
    paths = draw_all(src.cfg, src.genome, src.seed, out, gens, formats, args.quiet)
    if not args.quiet:
        print(f"wrote {len(paths)} files to {out}", file=sys.stderr)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from evoimrl.plots.report import build_report

    _need_matplotlib()
    formats = _formats(args.format)
    if "png" not in formats:
        raise ConfigError(f"--format: the report embeds the PNG files, so the list must "
                          f"include png, got {args.format!r}")
    if (Path(args.run_dir) / "study.json").is_file():  # a study directory
        from evoimrl.plots.study import build_study_report, check_study_results

        if formats != ("png",):
            raise ConfigError(f"--format: a study's report draws its figures as png only, "
                              f"got {args.format!r}")

        check_study_results(Path(args.run_dir))
        out = _check_out_file(args.out if args.out else Path(args.run_dir) / "report.html",
                              "--out", (".html",))
        _check_out_dir(Path(args.run_dir) / "figures", "STUDY_DIR")
        build_study_report(Path(args.run_dir), out, args.quiet)
        return 0
    run = RunDir(args.run_dir)
    cfg, _, _, _ = run.best_replay()  # a clear error for a broken run, before drawing
    run.read_generations()
    out = _check_out_file(args.out if args.out else run.report_file, "--out", (".html",))
    _check_out_dir(run.figures_dir, "RUN_DIR")
    _compile_notice(args, cfg.experts.n_experts + cfg.selector.sub_selectors)
    build_report(run.path, out, args.quiet, formats)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from evoimrl.plots.animate import animate

    if args.steps < args.every:
        raise ConfigError(f"--steps: must be >= --every ({args.every}, the steps per frame), "
                          f"got {args.steps}")
    out = _check_out_file(args.out, "--out", (".gif", ".mp4"))
    if out.suffix == ".mp4":
        try:
            import imageio.v2  # noqa: F401
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ConfigError("--out .mp4 needs imageio and imageio-ffmpeg: pip install -e "
                              "'.[video]' imageio-ffmpeg in the evoimrl clone (or write a "
                              ".gif)") from None
    else:
        try:
            import PIL  # noqa: F401
        except ImportError:
            raise ConfigError("--out .gif needs Pillow: pip install -e '.[plots]' in the evoimrl "
                              "clone") from None
    src = _source(args, "animate")
    from evoimrl.world.world import build_world
    names = [t.name for t in build_world(src.cfg.world, src.cfg.robot).tasks]
    if args.phase not in ("child-start", "child-end", *names):
        raise ConfigError(f"--phase: must be child-start, child-end or one of {names}, "
                          f"got {args.phase!r}")
    src.announce(args)
    _compile_notice(args, src.cfg.experts.n_experts + src.cfg.selector.sub_selectors)
    animate(src.cfg, src.genome, src.seed, out, args.phase, args.steps, args.every, args.fps,
            args.quiet)
    return 0


def cmd_diagnose(args: argparse.Namespace) -> int:
    from evoimrl.lifetime.diagnostics import (
        FOLLOWER_ON_COLOUR,
        FOLLOWER_SPEED,
        followed_colours,
        skill_table,
    )
    from evoimrl.lifetime.run import child_names, run_lifetime
    from evoimrl.world.floor import COLOUR_NAMES
    from evoimrl.world.world import build_world

    src = _source(args, "diagnose")
    cfg = src.cfg
    tasks = build_world(cfg.world, cfg.robot).tasks
    src.announce(args)
    _compile_notice(args, cfg.experts.n_experts + cfg.selector.sub_selectors)
    res = run_lifetime(cfg, src.genome, src.seed, measures=True)
    skills = skill_table(cfg, res)
    n = cfg.experts.n_experts
    names = child_names(cfg)  # the selector's children: experts, then any sub-selectors
    ch = res.childhood
    if args.json:
        print(json.dumps({
            "fitness": res.fitness, "seed": src.seed,
            "successes": res.successes.astype(int).tolist(),
            "max_successes": res.max_successes.astype(int).tolist(),
            "skills": [{COLOUR_NAMES[c]: {"on_colour": skills[k, c, 0],
                                          "speed": skills[k, c, 1]} for c in range(3)}
                       for k in range(n)],
            "childhood": {**ch, **{key: [
                {"choices": int(res.stats[k, 0]), "learning_steps": int(res.stats[k, 1]),
                 "mean_surprise": res.stats[k, 2] / max(1.0, res.stats[k, 1])}
                for k in ks] for key, ks in (("experts", range(n)),
                                             ("sub_selectors", range(n, len(names))))
                if ks or key == "experts"}},
            "diverged": res.diverged,
            "curve_bin": cfg.lifetime.curve_bin,
            "curves": {t.name: res.curves[i].astype(int).tolist() for i, t in enumerate(tasks)},
        }))
        return 0
    print(f"fitness {res.fitness:.4f} (seed {src.seed}, preset {cfg.preset})\n")
    print("Each expert driving alone after childhood, on the trails of each colour:")
    print("  on-colour fraction / mean speed (cm/step); targets for a follower: "
          f">= {FOLLOWER_ON_COLOUR}, >= {FOLLOWER_SPEED}")
    print("            " + "".join(f"{c:>16}" for c in COLOUR_NAMES))
    for k in range(n):
        cells = "".join(f"{skills[k, c, 0]:9.2f} / {skills[k, c, 1]:4.2f}" for c in range(3))
        good = [COLOUR_NAMES[c] for c in followed_colours(skills, k)]
        print(f"  expert {k}  {cells}   follows: {', '.join(good) or 'none'}")
    print(f"\nChildhood ({cfg.selector.child_reward} rewards the selector): choices, "
          "learning steps (chosen twice in a row), mean surprise, time to skill (step), "
          "P(expert | colour under the retina) in the last 10 %")
    w = max(len(name) for name in names)
    print("  " + " " * (40 + w) + "".join(f"{c:>7}" for c in COLOUR_NAMES))
    for k, name in enumerate(names):
        ls = res.stats[k, 1]
        tts = ch["time_to_skill"][k] if "time_to_skill" in ch else "-"  # not measured
        cells = "".join("      -" if v is None else f"{v:7.2f}" for v in ch["assignment"][k])
        print(f"  {name:<{w}}  {int(res.stats[k, 0]):9,d} {int(ls):9,d} "
              f"{res.stats[k, 2] / max(1.0, ls):+9.4f} {'never' if tts is None else tts:>9}"
              f"{cells}")
    print(f"  specialisation (normalised mutual information, colour vs expert): "
          f"{ch['specialisation']:.3f}"
          + (f"; share of childhood with the retina in the noise region: "
             f"{ch['noise_share']:.3f}" if ch["noise_share"] is not None else ""))
    if res.diverged:
        d = res.diverged
        print(f"  diverged: {d['network']}'s weights became non-finite in {d['phase']} at "
              f"step {d['step']:,} (fitness 0)")
    from evoimrl.world.tasks import max_successes
    bin_max = max_successes(tasks[0], cfg.lifetime.curve_bin, cfg.world.target_radius,
                            cfg.robot.max_speed)
    print(f"\nAdulthood: successes per {cfg.lifetime.curve_bin:,} steps "
          f"(straight-line maximum {bin_max} for {tasks[0].name})")
    for i, t in enumerate(tasks):
        c = res.curves[i].astype(int)
        shown = c if len(c) <= 10 else c[np.linspace(0, len(c) - 1, 10).astype(int)]
        print(f"  {t.name}  " + " ".join(f"{v:4d}" for v in shown)
              + f"   last window {int(res.successes[i])}/{int(res.max_successes[i])}")
    return 0


# --- the parser ------------------------------------------------------------------------------

_RUN_DIR_HELP = "an evoimrl evolve directory: replay its best individual with the run's " \
                "config.toml and lifetime seed"
_GENOME_HELP = "reinforcer weights (.npz or .json); a run's best.npz / best.json is replayed " \
               "with the run's config and seed unless --preset/--config/--set are given"
_REINF_HELP = "hand-coded one-colour reinforcers, or random ones drawn from --seed"
_SEED_HELP = "lifetime seed (default 0; a run's recorded seed when replaying a run)"
_RUN_NOTE = "; a run's config.toml when replaying a run"


def _add_source_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help=_RUN_DIR_HELP)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--reinforcers", choices=["handcoded", "random"], help=_REINF_HELP)
    src.add_argument("--genome", metavar="FILE", help=_GENOME_HELP)
    p.add_argument("--seed", type=_seed, default=None, help=_SEED_HELP)
    _add_config_args(p, _RUN_NOTE)


def _add_executor_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=_positive, default=None,
                   help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://10.0.0.5:8786 (needs the dask extra: "
                   "pip install -e '.[dask]')")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="evoimrl", description="Evolved internal reinforcers for an intrinsically "
                "motivated RL robot (Schembri, Mirolli & Baldassarre, ICDL 2007).")
    p.add_argument("--version", action="version", version=f"evoimrl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    lt = sub.add_parser("lifetime", help="run one full lifetime and print its fitness",
                        description="Run one robot's life (childhood, then every task) and "
                        "print fitness and successes per task. Give RUN_DIR, --genome FILE or "
                        "--reinforcers.")
    _add_source_args(lt)
    lt.add_argument("--json", action="store_true", help="print one JSON object")
    lt.add_argument("--trace-every", type=_seed, default=0, metavar="K",
                    help="record the pose (x, y in cm, heading in degrees), chosen expert and "
                    "surprise every K >= 1 steps (with --trace-out)")
    lt.add_argument("--trace-out", metavar="FILE.csv",
                    help="write the trace as CSV (with --trace-every)")
    lt.set_defaults(func=cmd_lifetime)

    dg = sub.add_parser("diagnose", help="why a lifetime fails: expert skills, learning curves",
                        description="Run one lifetime and print each expert's skill at "
                        "following each colour alone after childhood, childhood statistics, "
                        "and each task's learning curve. Give RUN_DIR, --genome FILE or "
                        "--reinforcers.")
    _add_source_args(dg)
    dg.add_argument("--json", action="store_true", help="print one JSON object")
    dg.set_defaults(func=cmd_diagnose)

    b = sub.add_parser("bench", help="time the compiled lifetime kernel (ns per step)",
                       description="Time the lifetime of the configuration on a reduced number "
                       "of steps: ns per step (per core in evolve's jobs, and one lifetime "
                       "alone), steps per second; on x86-64 the core's clock and the cycles "
                       "per step; compile time cold and cached and the memory of a full "
                       "lifetime (both skipped with --no-compile).")
    _add_config_args(b)
    b.add_argument("--repeats", type=_positive, default=5, help="timed runs (default 5)")
    b.add_argument("--batch", type=_positive, default=None,
                   help="lifetimes per job (default: evolve's)")
    b.add_argument("--no-compile", action="store_true",
                   help="skip the compile-time and memory measurements (subprocesses)")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=cmd_bench)

    e = sub.add_parser("evolve", help="evolve the reinforcers (the paper's experiment)",
                       description="Run the genetic algorithm over the reinforcer weights, "
                       "evaluating lifetimes on local cores or a Dask cluster. The run "
                       "directory is resumable after a crash.")
    _add_config_args(e, "; with --resume, the run's config.toml")
    e.add_argument("--out", metavar="DIR", help="new run directory (default runs/PRESET-seedS)")
    e.add_argument("--resume", metavar="DIR", help="continue the run in DIR")
    e.add_argument("--seed", type=_seed, default=None,
                   help="run seed (default 0; with --resume, the run's)")
    _add_executor_args(e)
    e.set_defaults(func=cmd_evolve)

    st = sub.add_parser("study", help="run a study file: conditions x seeds, with statistics",
                        description="Run every condition of a study file (a base preset, "
                        "seeds, and conditions: --set overrides plus a kind, lifetimes, "
                        "evolve, flat_ac, evolution_only or evolved_behaviours) for every "
                        "seed, on local cores or a Dask cluster, into DIR: runs.csv, "
                        "heldout.csv (GA runs' final genomes on held-out lifetime seeds), "
                        "generations.csv, summary.csv/md (mean, sd, 95 % bootstrap CI), "
                        "tests.csv (Mann-Whitney U, Cliff's delta, Holm). Resumable after a "
                        "crash; evoimrl report DIR draws it.")
    st.add_argument("study", metavar="FILE.toml", help="the study file (e.g. studies/smoke.toml)")
    st.add_argument("--out", metavar="DIR", help="new study directory")
    st.add_argument("--resume", metavar="DIR", help="finish the study in DIR")
    _add_executor_args(st)
    st.set_defaults(func=cmd_study)

    f = sub.add_parser("figures", help="draw the paper's figures for a run or a genome",
                       description="Fig. 1 (floor and tasks), Fig. 3 (trajectories in childhood "
                       "and one trial per task in adulthood, a marker per expert), fitness per "
                       "generation, reinforcer weights, selector probabilities. Give RUN_DIR, "
                       "--genome FILE or --reinforcers.")
    _add_source_args(f)
    f.add_argument("--out", metavar="DIR",
                   help="output folder (default RUN_DIR/figures, or ./figures)")
    f.add_argument("--format", default="png,svg", help="png,svg,pdf (default png,svg)")
    f.add_argument("--quiet", action="store_true", help="no progress output")
    f.set_defaults(func=cmd_figures)

    r = sub.add_parser("report", help="one self-contained HTML page of a run or a study",
                       description="Draw the figures of RUN_DIR and write RUN_DIR/report.html: "
                       "figures embedded, the paper's claims beside the run's, the "
                       "per-generation table and the configuration. For a study directory "
                       "(evoimrl study --out DIR): its summary, comparisons, reinforcer "
                       "verdicts and figures.")
    r.add_argument("run_dir", metavar="RUN_DIR", help="an evoimrl evolve or study directory")
    r.add_argument("--out", metavar="FILE.html", help="default RUN_DIR/report.html")
    r.add_argument("--format", default="png",
                   help="the formats of a run's figures in RUN_DIR/figures, a list with png "
                        "(embedded): png,svg draws what evoimrl figures draws too (default "
                        "png; a study's report: png only)")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.set_defaults(func=cmd_report)

    a = sub.add_parser("animate", help="a GIF or MP4 of the robot with its retina",
                       description="Replay a lifetime and animate the robot, its retina "
                       "points and the chosen expert's colour. Give RUN_DIR, --genome FILE or "
                       "--reinforcers.")
    _add_source_args(a)
    a.add_argument("--phase", default="child-end",
                   help="child-start, child-end, or a task name such as T0 (default child-end)")
    a.add_argument("--steps", type=_positive, default=600, help="steps shown (default 600)")
    a.add_argument("--every", type=_positive, default=3, help="steps per frame (default 3)")
    a.add_argument("--fps", type=_positive, default=20, help="frames per second (default 20)")
    a.add_argument("--out", default="robot.gif",
                   help="FILE.gif, or FILE.mp4 with imageio-ffmpeg (default robot.gif)")
    a.add_argument("--quiet", action="store_true", help="no progress output")
    a.set_defaults(func=cmd_animate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from evoimrl.lifetime.warm import specialised

        specialised()  # a bad EVOIMRL_SPECIALISE is refused before any work
        return int(args.func(args))
    except ConfigError as e:
        print(f"evoimrl: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("evoimrl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `evoimrl lifetime ... | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
