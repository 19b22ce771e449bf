import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.diagnostics import skill_table, trial_starts
from evoimrl.lifetime.run import run_lifetime

cfg = load_config("literal")
print("trials per colour", [trial_starts(cfg, c).shape[0] for c in range(3)])
r = run_lifetime(cfg, handcoded_genome(cfg), 1)
print("fitness", r.fitness)
print(np.round(skill_table(cfg, r), 3))
print("speed bias", r.actors[:, 1, -1], "turn bias", r.actors[:, 0, -1])
