"""``evoimrl figures``: every figure of a run directory or of one genome."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from evoimrl.config import Config
from evoimrl.evolution.rundir import RunDir

FIGURES = ("floor", "childhood", "childhood_measures", "adult_trials", "reinforcers",
           "selector", "fitness")


def read_generations(run_dir: Path) -> dict[str, np.ndarray]:
    return RunDir(run_dir).read_generations()


def load_run(run_dir: Path) -> tuple[Config, np.ndarray, int]:
    """(config, best genome, its lifetime seed) of a run directory."""
    cfg, genome, seed, _ = RunDir(run_dir).best_replay()
    return cfg, genome, seed


def draw_all(cfg: Config, genome: np.ndarray, seed: int, out_dir: Path,
             generations: list[dict[str, np.ndarray]] | None = None,
             formats: tuple[str, ...] = ("png", "svg"), quiet: bool = False) -> list[Path]:
    """Replay the genome's lifetime (sampled every 5 steps, as the paper's Fig. 3) and draw."""
    from evoimrl.lifetime.run import run_lifetime
    from evoimrl.plots import figures as F

    def say(msg: str) -> None:
        if not quiet:
            print(msg, file=sys.stderr, flush=True)

    say(f"replaying the lifetime (seed {seed}) ...")
    res = run_lifetime(cfg, genome, seed, trace_every=5, measures=True)
    say(f"  fitness {res.fitness:.4f}")
    jobs = [("floor", lambda: F.fig_floor(cfg)),
            ("childhood", lambda: F.fig_childhood(cfg, res)),
            ("childhood_measures", lambda: F.fig_childhood_measures(cfg, res)),
            ("adult_trials", lambda: F.fig_adult_trials(cfg, res)),
            ("reinforcers", lambda: F.fig_reinforcers(cfg, genome)),
            ("selector", lambda: F.fig_selector(cfg, res))]
    if generations:
        jobs.append(("fitness", lambda: F.fig_fitness(generations)))
    paths: list[Path] = []
    for i, (name, make) in enumerate(jobs, 1):
        say(f"[{i}/{len(jobs)}] {name}")
        paths += F.save(make(), out_dir, name, formats)
    return paths
