import numpy as np
from evoimrl.config import load_config
from evoimrl.learners.expert import linear_follower
from evoimrl.learners.reinforcer import handcoded_genome
from evoimrl.lifetime.run import run_lifetime
from evoimrl.lifetime import kernels as K
cfg = load_config("literal", overrides=["lifetime.childhood_steps_per_expert=0", "selector.policy=softmax", "selector.actor_trace=0.5", "selector.critic_trace=0.5", "selector.lr_actor=2.0", "selector.lr_critic=0.01"])
A = np.array([linear_follower(cfg, c, 3, 0) for c in range(3)])
r = run_lifetime(cfg, handcoded_genome(cfg), 1, actors=A, trace_every=50)
tr = r.trace
for ti in range(6):
    t = tr[(tr[:, K.T_PHASE] == ti) & (tr[:, K.T_STEP] >= 450000)]
    print(ti, r.successes[ti], "experts", np.bincount(t[:, K.T_EXPERT].astype(int), minlength=3),
          "x range", np.percentile(t[:, K.T_X], [5, 50, 95]).round(0), "y", np.percentile(t[:, K.T_Y], [5, 50, 95]).round(0))
    print("   last positions", t[-8:, K.T_X].round(0), t[-8:, K.T_Y].round(0))
