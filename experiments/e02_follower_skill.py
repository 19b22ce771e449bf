import numpy as np

from evoimrl.config import load_config
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime.diagnostics import expert_skill

cfg = load_config("literal")
for gain in (2.0, 4.0, 8.0):
    for search in (0.0, 2.0, 4.0, 8.0):
        A = np.array([linear_follower(cfg, c, gain, search) for c in range(3)])
        res = [expert_skill(cfg, A, k, k) for k in range(3)]
        print(gain, search, [(round(r["on_colour"], 3), round(r["speed"], 2)) for r in res])
