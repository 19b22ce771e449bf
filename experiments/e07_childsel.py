"""Does the childhood selector collapse onto one expert? choices and fitness vs levers."""
import os
import sys

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.diagnostics import FOLLOWER_ON_COLOUR, skill_table
from evoimrl.lifetime.run import run_lifetime

BEST = ["selector.policy=softmax", "selector.actor_trace=0.99", "selector.critic_trace=0.99",
        "selector.lr_actor=0.2", "selector.lr_critic=0.005", "lifetime.adult_timeout=300",
        "selector.entropy=0.005"]
seeds = [int(s) for s in os.environ.get("SEEDS", "1,2,3,4,5,6,7,8,9,10").split(",")]
for line in sys.argv[1:]:
    cfg = load_config("literal", overrides=BEST + line.split())
    fs, share, own, spd = [], [], [], []
    for s in seeds:
        r = run_lifetime(cfg, handcoded_genome(cfg), s)
        fs.append(r.fitness)
        c = r.stats[:, 0] / r.stats[:, 0].sum()
        share.append(c.max())
        t = skill_table(cfg, r)
        own.append(min(t[k, k, 0] for k in range(3)))
        spd.append(min(t[k, k, 1] for k in range(3)))
    print(f"fit {np.mean(fs):.3f} ±{np.std(fs):.3f} min {np.min(fs):.2f}",
          f"max-share {np.mean(share):.2f}",
          f"worst-expert on-colour {np.mean(own):.2f} "
          f"(seeds >={FOLLOWER_ON_COLOUR}: "
          f"{np.sum(np.array(own) >= FOLLOWER_ON_COLOUR):d}/{len(seeds):d})",
          f"worst speed {np.mean(spd):.2f}", line, flush=True)
