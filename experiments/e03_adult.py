"""Adulthood only, with hand-built linear followers: which selector rules learn?"""
import os
import sys
import time

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime.run import run_lifetime

GAIN, SEARCH = float(os.environ.get("GAIN", 3)), float(os.environ.get("SEARCH", 0))
SEEDS = tuple(int(s) for s in os.environ.get("SEEDS", "1").split(","))
def run(over, seeds=SEEDS, steps=500_000):
    cfg = load_config("literal", overrides=["lifetime.childhood_steps_per_expert=0",
        f"lifetime.adulthood_steps_per_task={steps}", "lifetime.fitness_window=50000"] + over)
    A = np.array([linear_follower(cfg, c, GAIN, SEARCH) for c in range(3)])
    fs = []
    for s in seeds:
        r = run_lifetime(cfg, handcoded_genome(cfg), s, actors=A)
        fs.append(r.fitness)
    c = r.curves.mean(0)
    return np.mean(fs), r.successes, c[::max(1, len(c)//10)]

grid = [l.split() for l in sys.argv[1:]] or [[]]
for over in grid:
    t = time.time()
    f, succ, curve = run(over)
    print(f"{f:.3f}", succ, np.round(curve, 0), " ".join(over), f"{time.time()-t:.1f}s", flush=True)
