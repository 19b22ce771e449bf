"""Headline numbers of the paper preset re-measured with the released kernel (lazy traces,
fused updates): hand-coded reinforcers over seeds 1-10, the expert-skill targets, and 50 random
genomes (the GA's starting population of seed 0).

    python experiments/e13_main_kernel_check.py
"""

import numpy as np

from evoimrl.config import load_config
from evoimrl.evolution.ga import initial_population
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.diagnostics import expert_skill
from evoimrl.lifetime.run import run_lifetime

cfg = load_config("paper")
fit, skilled = [], 0
for seed in range(1, 11):
    r = run_lifetime(cfg, handcoded_genome(cfg), seed)
    fit.append(r.fitness)
    sk = [expert_skill(cfg, r, k, k) for k in range(3)]
    ok = all(s["on_colour"] >= 0.8 and s["speed"] >= 1.5 for s in sk)
    skilled += ok
    print(f"seed {seed}: fitness {r.fitness:.3f}  own colour on/speed "
          + " ".join(f"{s['on_colour']:.2f}/{s['speed']:.2f}" for s in sk))
f = np.array(fit)
print(f"hand-coded: seeds 1-5 {f[:5].mean():.3f} ± {f[:5].std():.3f}; seeds 1-10 "
      f"{f.mean():.3f} ± {f.std():.3f}; all experts skilled in {skilled}/10")
pop = initial_population(cfg, 0)
rf = np.array([run_lifetime(cfg, g, 1000 + i).fitness for i, g in enumerate(pop)])
print(f"50 random genomes: mean {rf.mean():.3f} ± {rf.std():.3f}, median {np.median(rf):.3f}, "
      f"max {rf.max():.3f}, >= 0.6: {(rf >= 0.6).sum()}")
