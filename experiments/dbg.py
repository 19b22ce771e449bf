import numpy as np
from evoimrl.config import load_config
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime.diagnostics import expert_skill, trial_starts
cfg = load_config("literal")
A = np.array([linear_follower(cfg, c, 0.0, 0.0) for c in range(3)])
print(expert_skill(cfg, A, 0, 0))
print(trial_starts(cfg,0)[:6])
