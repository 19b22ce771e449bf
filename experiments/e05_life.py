"""Whole lifetime, hand-coded reinforcers, several seeds."""
import os
import sys
import time

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.diagnostics import skill_table
from evoimrl.lifetime.run import run_lifetime

BEST_ADULT = ("selector.policy=softmax selector.actor_trace=0.99 selector.critic_trace=0.99 "
              "selector.lr_actor=0.2 selector.lr_critic=0.005 lifetime.adult_timeout=300 "
              "selector.entropy=0.005")
seeds = [int(s) for s in os.environ.get("SEEDS", "1,2,3,4,5").split(",")]
for line in sys.argv[1:] or [""]:
    over = line.replace("BEST_ADULT", BEST_ADULT).split()
    cfg = load_config("literal", overrides=over)
    t = time.time()
    fs, sp, succ = [], [], []
    for s in seeds:
        r = run_lifetime(cfg, handcoded_genome(cfg), s)
        fs.append(r.fitness)
        tab = skill_table(cfg, r)
        sp.append([tab[k, k % 3, 1] for k in range(cfg.experts.n_experts)])
        succ.append(r.successes)
    print(f"fit {np.mean(fs):.3f} ±{np.std(fs):.3f}", np.round(fs, 2),
          "speed", np.round(np.mean(sp, 0), 2),
          line, f"{time.time()-t:.1f}s", flush=True)
