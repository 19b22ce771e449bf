"""The ``evoimrl`` command line.

Every sub-command takes ``--preset``, ``--config FILE.toml`` and ``--set section.key=value``.
Bad input prints one line ``evoimrl: error: ...`` naming the field and exits with code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from evoimrl import __version__
from evoimrl.config import PRESETS, Config, ConfigError, load_config


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"evoimrl: error: {message}\n")


def _add_config_args(p: argparse.ArgumentParser, preset_default: str | None = "paper") -> None:
    """--preset, --config, --set. ``preset_default=None`` lets a command tell whether the
    user gave a preset (evolve --resume takes the run's own)."""
    p.add_argument("--preset", default=preset_default, choices=list(PRESETS),
                   help="parameter preset (default: paper)")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file of [section] key = value")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override one field (repeatable)")


def _config(args: argparse.Namespace) -> Config:
    return load_config(args.preset, args.config, args.overrides)


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return v


def _genome(args: argparse.Namespace, cfg: Config) -> np.ndarray:
    from evoimrl.genomes import load_genome
    from evoimrl.learners.reinforcer import handcoded_genome, random_genome

    if args.genome:
        return load_genome(args.genome, cfg)
    if args.reinforcers == "handcoded":
        return handcoded_genome(cfg)
    # random reinforcers: drawn from a stream of their own, spawned from the seed
    rng = np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(1,)))
    return random_genome(cfg, rng)


def cmd_lifetime(args: argparse.Namespace) -> int:
    from evoimrl.lifetime.run import build_world, run_lifetime

    cfg = _config(args)
    genome = _genome(args, cfg)
    world = build_world(cfg)
    res = run_lifetime(cfg, genome, args.seed, trace_every=args.trace_every)
    if args.trace_out and res.trace is not None:
        from evoimrl.lifetime.kernels import T_COLUMNS
        np.savetxt(args.trace_out, res.trace, delimiter=",", header=",".join(T_COLUMNS),
                   comments="", fmt="%.6g")
    if args.json:
        out = res.to_dict()
        out.update(seed=args.seed, preset=cfg.preset, tasks=[t.name for t in world.tasks])
        print(json.dumps(out))
        return 0
    print(f"fitness {res.fitness:.4f}  (seed {args.seed}, preset {cfg.preset})")
    for t, s, m in zip(world.tasks, res.successes, res.max_successes, strict=True):
        print(f"  {t.name}: {int(s):4d} / {int(m)} successes in the last "
              f"{cfg.lifetime.fitness_window:,} steps")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from evoimrl.bench import format_bench, run_bench

    load_config(args.preset, None, args.overrides)  # validate before timing
    r = run_bench(args.preset, tuple(args.overrides), repeats=args.repeats,
                  compile=not args.no_compile, memory=not args.no_compile,
                  **({} if args.batch is None else {"batch": args.batch}))
    print(json.dumps(r) if args.json else format_bench(r))
    return 0


def _positive(text: str) -> int:
    v = _seed(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v


def cmd_evolve(args: argparse.Namespace) -> int:
    import json as _json
    import tomllib

    from evoimrl.config import config_from_dict
    from evoimrl.evolution.executors import (
        dask_executor,
        default_workers,
        executor_factory,
        local_executor,
    )
    from evoimrl.evolution.rundir import RunDir
    from evoimrl.evolution.runner import evolve

    if args.resume and args.out:
        raise ConfigError("--resume and --out: give one of them (resume continues its own DIR)")
    asked = args.preset is not None or args.config is not None or args.overrides
    if args.resume:
        run = RunDir(args.resume)
        saved = config_from_dict(tomllib.loads(run.saved_config()))
        cfg = load_config(args.preset or saved.preset, args.config, args.overrides) if asked \
            else saved
        try:
            saved_seed = int(_json.loads((run.path / "run.json").read_text())["seed"])
        except (OSError, ValueError, KeyError) as e:
            raise ConfigError(f"--resume {run.path}: run.json is missing or corrupt ({e})") \
                from None
        seed = saved_seed if args.seed is None else args.seed
    else:
        cfg = load_config(args.preset or "paper", args.config, args.overrides)
        seed = 0 if args.seed is None else args.seed
        run = RunDir(args.out or f"runs/{cfg.preset}-seed{seed}")
    from evoimrl.lifetime.run import build_world
    build_world(cfg)  # validate the world before starting anything
    if args.resume:
        done = run.check_resumable(cfg.to_toml(), seed)
        if done >= cfg.evolution.generations:
            if not args.quiet:
                print(f"{run.path}: all {done} generations already done", file=sys.stderr)
            return 0
    else:
        run.check_new()
    client = None
    restart = None
    if args.scheduler:
        executor, client = dask_executor(args.scheduler)
        where = f"Dask scheduler {args.scheduler}"
    else:
        from evoimrl.evolution.evaluate import warm_up
        n = cfg.experts.n_experts
        warm_up(n)  # compile (or load) the kernel once here, before the workers start
        workers = args.workers or default_workers()
        executor, restart = local_executor(workers, n), executor_factory(workers, n)
        where = f"{workers} local worker{'s' if workers > 1 else ''}"
    if not args.quiet:
        print(f"evolving {cfg.evolution.generations} generations x {cfg.evolution.population} "
              f"individuals (preset {cfg.preset}, seed {seed}) on {where} -> {run.path}",
              file=sys.stderr)
    try:
        evolve(cfg, run, seed, executor, resume=bool(args.resume), restart=restart,
               quiet=args.quiet)
    finally:
        try:
            executor.shutdown(wait=False, cancel_futures=True)
        except TypeError:  # Dask's ClientExecutor has no cancel_futures
            executor.shutdown(wait=False)
        if client is not None:
            client.close()
    if not args.quiet:
        best = _json.loads((run.path / "best.json").read_text())
        print(f"done: best fitness {best['fitness']:.4f} (generation {best['generation']}, "
              f"index {best['index']}); results in {run.path}", file=sys.stderr)
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evoimrl.plots.make import draw_all, load_run, read_generations

    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    bad = [f for f in formats if f not in ("png", "svg", "pdf")]
    if bad or not formats:
        raise ConfigError(f"--format: must be a comma-separated list of png, svg, pdf, got "
                          f"{args.format!r}")
    if args.genome:
        cfg = _config(args)
        genome = _genome(args, cfg)
        out = Path(args.out or "figures")
        paths = draw_all(cfg, genome, args.seed, out, None, formats, args.quiet)
    else:
        if args.run_dir is None:
            raise ConfigError("figures: give RUN_DIR or --genome FILE")
        run = Path(args.run_dir)
        cfg, genome, seed = load_run(run)
        out = Path(args.out) if args.out else run / "figures"
        paths = draw_all(cfg, genome, seed, out, [read_generations(run)], formats, args.quiet)
    if not args.quiet:
        print(f"wrote {len(paths)} files to {out}", file=sys.stderr)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evoimrl.plots.report import build_report

    build_report(Path(args.run_dir), Path(args.out) if args.out else None, args.quiet)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evoimrl.plots.animate import animate

    if args.genome or args.reinforcers:
        cfg, genome, seed = _config(args), None, args.seed
        genome = _genome(args, cfg)
    elif args.run_dir:
        from evoimrl.plots.make import load_run
        cfg, genome, seed = load_run(Path(args.run_dir))
    else:
        raise ConfigError("animate: give RUN_DIR, --genome FILE or --reinforcers")
    animate(cfg, genome, seed, Path(args.out), args.phase, args.steps, args.every, args.fps,
            args.quiet)
    return 0


def cmd_diagnose(args: argparse.Namespace) -> int:
    from evoimrl.lifetime.diagnostics import skill_table
    from evoimrl.lifetime.run import build_world, run_lifetime
    from evoimrl.world.floor import COLOUR_NAMES

    cfg = _config(args)
    genome = _genome(args, cfg)
    tasks = build_world(cfg).tasks
    res = run_lifetime(cfg, genome, args.seed)
    skills = skill_table(cfg, res)
    n = cfg.experts.n_experts
    if args.json:
        print(json.dumps({
            "fitness": res.fitness, "successes": res.successes.astype(int).tolist(),
            "max_successes": res.max_successes.astype(int).tolist(),
            "skills": [{COLOUR_NAMES[c]: {"on_colour": skills[k, c, 0],
                                          "speed": skills[k, c, 1]} for c in range(3)}
                       for k in range(n)],
            "childhood": [{"choices": int(res.stats[k, 0]), "learning_steps": int(res.stats[k, 1]),
                           "mean_surprise": res.stats[k, 2] / max(1.0, res.stats[k, 1])}
                          for k in range(n)],
            "curve_bin": cfg.lifetime.curve_bin,
            "curves": {t.name: res.curves[i].astype(int).tolist() for i, t in enumerate(tasks)},
        }))
        return 0
    print(f"fitness {res.fitness:.4f} (seed {args.seed}, preset {cfg.preset})\n")
    print("Each expert driving alone after childhood, on the trails of each colour:")
    print("  on-colour fraction / mean speed (cm/step); targets for a follower: >= 0.8, >= 1.5")
    print("            " + "".join(f"{c:>16}" for c in COLOUR_NAMES))
    for k in range(n):
        cells = "".join(f"{skills[k, c, 0]:9.2f} / {skills[k, c, 1]:4.2f}" for c in range(3))
        good = [COLOUR_NAMES[c] for c in range(3)
                if skills[k, c, 0] >= 0.8 and skills[k, c, 1] >= 1.5]
        print(f"  expert {k}  {cells}   follows: {', '.join(good) or 'none'}")
    print("\nChildhood: choices, learning steps (same expert twice in a row), mean surprise")
    for k in range(n):
        ls = res.stats[k, 1]
        print(f"  expert {k}  {int(res.stats[k, 0]):9,d} {int(ls):9,d} "
              f"{res.stats[k, 2] / max(1.0, ls):+9.4f}")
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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="evoimrl", description="Evolved internal reinforcers for an intrinsically "
                "motivated RL robot (Schembri, Mirolli & Baldassarre, ICDL 2007).")
    p.add_argument("--version", action="version", version=f"evoimrl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    lt = sub.add_parser("lifetime", help="run one full lifetime and print its fitness",
                        description="Run one robot's life (childhood, then every task) and "
                        "print fitness and successes per task.")
    src = lt.add_mutually_exclusive_group(required=True)
    src.add_argument("--reinforcers", choices=["handcoded", "random"],
                     help="hand-coded one-colour reinforcers, or random ones drawn from --seed")
    src.add_argument("--genome", metavar="FILE", help="reinforcer weights (.npz or .json)")
    lt.add_argument("--seed", type=_seed, default=0, help="lifetime seed (default 0)")
    _add_config_args(lt)
    lt.add_argument("--json", action="store_true", help="print one JSON object")
    lt.add_argument("--trace-every", type=_seed, default=0, metavar="K",
                    help="record the pose, chosen expert and surprise every K steps")
    lt.add_argument("--trace-out", metavar="FILE.csv", help="write the trace as CSV")
    lt.set_defaults(func=cmd_lifetime)

    dg = sub.add_parser("diagnose", help="why a lifetime fails: expert skills, learning curves",
                        description="Run one lifetime and print each expert's skill at "
                        "following each colour alone after childhood, childhood statistics, "
                        "and each task's learning curve.")
    src3 = dg.add_mutually_exclusive_group(required=True)
    src3.add_argument("--reinforcers", choices=["handcoded", "random"])
    src3.add_argument("--genome", metavar="FILE", help="reinforcer weights (.npz or .json)")
    dg.add_argument("--seed", type=_seed, default=0, help="lifetime seed (default 0)")
    _add_config_args(dg)
    dg.add_argument("--json", action="store_true", help="print one JSON object")
    dg.set_defaults(func=cmd_diagnose)

    b = sub.add_parser("bench", help="time the compiled lifetime kernel (ns per step)",
                       description="Time the default lifetime on a reduced number of steps: "
                       "ns per step, steps per second, compile time cold and cached.")
    _add_config_args(b)
    b.add_argument("--repeats", type=_seed, default=5, help="timed runs (default 5)")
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
    _add_config_args(e, preset_default=None)
    e.add_argument("--out", metavar="DIR", help="new run directory (default runs/PRESET-seedS)")
    e.add_argument("--resume", metavar="DIR", help="continue the run in DIR")
    e.add_argument("--seed", type=_seed, default=None, help="run seed (default 0)")
    e.add_argument("--workers", type=_positive, default=None,
                   help="local worker processes (default: all cores)")
    e.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://10.0.0.5:8786 (needs evoimrl[dask])")
    e.add_argument("--quiet", action="store_true", help="no progress output")
    e.set_defaults(func=cmd_evolve)

    f = sub.add_parser("figures", help="draw the paper's figures for a run or a genome",
                       description="Fig. 1 (floor and tasks), Fig. 3 (trajectories in childhood "
                       "and one trial per task in adulthood, a marker per expert), fitness per "
                       "generation, reinforcer weights, selector probabilities.")
    f.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="an evoimrl evolve directory")
    f.add_argument("--genome", metavar="FILE", help="draw for this genome instead (.npz/.json)")
    f.add_argument("--seed", type=_seed, default=0, help="lifetime seed with --genome")
    _add_config_args(f)
    f.add_argument("--out", metavar="DIR", help="output folder (default RUN_DIR/figures)")
    f.add_argument("--format", default="png,svg", help="png,svg,pdf (default png,svg)")
    f.add_argument("--quiet", action="store_true")
    f.set_defaults(func=cmd_figures, reinforcers=None)

    r = sub.add_parser("report", help="one self-contained HTML page of a run",
                       description="Draw the figures of RUN_DIR and write RUN_DIR/report.html: "
                       "figures embedded, the paper's claims beside the run's, the "
                       "per-generation table and the configuration.")
    r.add_argument("run_dir", metavar="RUN_DIR")
    r.add_argument("--out", metavar="FILE.html", help="default RUN_DIR/report.html")
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=cmd_report)

    a = sub.add_parser("animate", help="a GIF or MP4 of the robot with its retina",
                       description="Replay a lifetime and animate the robot, its retina "
                       "points and the chosen expert's colour.")
    a.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="animate the run's best genome")
    src2 = a.add_mutually_exclusive_group()
    src2.add_argument("--genome", metavar="FILE")
    src2.add_argument("--reinforcers", choices=["handcoded", "random"])
    a.add_argument("--seed", type=_seed, default=0, help="lifetime seed with --genome")
    _add_config_args(a)
    a.add_argument("--phase", default="child-end",
                   help="child-start, child-end, or a task name such as T0 (default child-end)")
    a.add_argument("--steps", type=_positive, default=600, help="steps shown (default 600)")
    a.add_argument("--every", type=_positive, default=3, help="steps per frame (default 3)")
    a.add_argument("--fps", type=_positive, default=20)
    a.add_argument("--out", default="robot.gif", help="FILE.gif or FILE.mp4")
    a.add_argument("--quiet", action="store_true")
    a.set_defaults(func=cmd_animate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ConfigError as e:
        print(f"evoimrl: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("evoimrl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
