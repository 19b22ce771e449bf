import numpy as np

from evoimrl.config import load_config
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime.diagnostics import expert_skill

cfg = load_config("literal")
for gain in (4.0, 8.0):
    for search in (2.0, 4.0, 8.0):
      for stop in (0.0, 3.0, 6.0):
        A = np.array([linear_follower(cfg, c, gain, search) for c in range(3)])
        for c in range(3):
            A[c, 1, -1] = 3.0 - stop
            A[c, 1, c:36:3] = stop / 4
        res = [expert_skill(cfg, A, k, k) for k in range(3)]
        print(gain, search, stop, [(round(r["on_colour"], 3), round(r["speed"], 2)) for r in res])
