"""Item 2 per task: hand-built followers, adulthood only, paper preset (+ variants)."""
import sys

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime.run import run_lifetime

for line in sys.argv[1:] or [""]:
    cfg = load_config("paper", overrides=["lifetime.childhood_steps_per_expert=0"] + line.split())
    A = np.array([linear_follower(cfg, c) for c in range(3)])
    rs = [run_lifetime(cfg, handcoded_genome(cfg), s, actors=A) for s in range(1, 11)]
    frac = np.array([r.successes / r.max_successes for r in rs])
    t50 = [[int(np.argmax(c >= 0.5 * c[-5:].mean())) for c in r.curves] for r in rs]
    print(f"fit {np.mean([r.fitness for r in rs]):.3f}",
          "per-task min over seeds", np.round(frac.min(0), 2),
          "tasks < 0.3:", int((frac < 0.3).sum()), "/60",
          "median bins(10k) to half level", int(np.median(t50)), line, flush=True)
