import sys
import numpy as np
from evoimrl.config import load_config
from evoimrl.learners.reinforcer import handcoded_genome
from evoimrl.lifetime.run import run_lifetime
from evoimrl.lifetime.diagnostics import expert_skill
over = sys.argv[1].split() if len(sys.argv) > 1 else []
cfg = load_config("literal", overrides=["lifetime.adulthood_steps_per_task=1", "lifetime.fitness_window=1", "lifetime.curve_bin=1"] + over)
r = run_lifetime(cfg, handcoded_genome(cfg), 1)
np.set_printoptions(precision=2, suppress=True, linewidth=150)
for k in range(3):
    A = r.actors[k]
    print("expert", k, "turn w on own colour (near row L->R | far row)", A[0, k:36:3], "bias %.2f" % A[0, -1])
    print("          speed w on own colour", A[1, k:36:3], "bias %.2f" % A[1, -1])
    print("          other colours turn", A[0, (k+1)%3:36:3].round(1), A[0, (k+2)%3:36:3].round(1))
    print("  ", {c: {kk: round(v, 2) for kk, v in expert_skill(cfg, r, k, c).items()} for c in range(3)})
