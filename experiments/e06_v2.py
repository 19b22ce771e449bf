"""Centre-weighted one-colour reinforcers (candidate handcoded_v2)."""
import os
import sys

import numpy as np

from evoimrl.config import load_config
from evoimrl.lifetime.diagnostics import skill_table
from evoimrl.lifetime.run import run_lifetime

BEST = ["selector.policy=softmax", "selector.actor_trace=0.99", "selector.critic_trace=0.99",
        "selector.lr_actor=0.2", "selector.lr_critic=0.005", "lifetime.adult_timeout=300",
        "selector.entropy=0.005"]

def genome(cfg, col_w, bias):
    g = np.zeros((3, 37))
    for k in range(3):
        for j in range(12):
            g[k, 3 * j + k] = col_w[j % 6]
        g[k, -1] = bias
    return g

profiles = {"v1": ([4, 4, 4, 4, 4, 4], -2), "centre": ([-2, 1, 4, 4, 1, -2], -2),
            "centre2": ([-4, 0, 4, 4, 0, -4], -2), "centre_only": ([0, 0, 4, 4, 0, 0], -2)}
seeds = [int(s) for s in os.environ.get("SEEDS", "1,2,3,4,5").split(",")]
for extra in sys.argv[1:] or [""]:
    for name, (w, b) in profiles.items():
        cfg = load_config("literal", overrides=BEST + extra.split())
        fs, tabs = [], []
        for s in seeds:
            r = run_lifetime(cfg, genome(cfg, w, b), s)
            fs.append(r.fitness)
            tabs.append(skill_table(cfg, r))
        tab = np.mean(tabs, 0)
        own = [tab[k, k, 0] for k in range(3)]
        oth = np.mean([tab[k, c, 0] for k in range(3) for c in range(3) if c != k])
        print(name, extra, f"fit {np.mean(fs):.3f} ±{np.std(fs):.3f}", "own on", np.round(own, 2),
              f"other {oth:.2f}",
              "speed", np.round([tab[k, k, 1] for k in range(3)], 2), flush=True)
