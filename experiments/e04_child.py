"""Childhood only, hand-coded one-colour reinforcers: do experts become colour followers?"""
import os
import sys
import time

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.diagnostics import skill_table
from evoimrl.lifetime.run import run_lifetime


def run(over, seed):
    cfg = load_config("literal", overrides=["lifetime.adulthood_steps_per_task=1",
        "lifetime.fitness_window=1", "lifetime.curve_bin=1"] + over)
    r = run_lifetime(cfg, handcoded_genome(cfg), seed)
    tab = skill_table(cfg, r)
    own = np.array([tab[k, k % 3] for k in range(cfg.experts.n_experts)])
    other = np.array([[tab[k, c, 0] for c in range(3) if c != k % 3] for k in range(3)]).mean()
    return own, other, r

seeds = [int(s) for s in os.environ.get("SEEDS", "1").split(",")]
for line in sys.argv[1:] or [""]:
    over = line.split()
    t = time.time()
    res = [run(over, s) for s in seeds]
    own = np.mean([r[0] for r in res], axis=0)
    print("on", np.round(own[:, 0], 2), "speed", np.round(own[:, 1], 2),
          f"other-colour on {np.mean([r[1] for r in res]):.2f}",
          "choices", res[-1][2].stats[:, 0].astype(int),
          line, f"{time.time()-t:.1f}s", flush=True)
