"""Lockstep check (not a test): the kernel and the plain reference, same seed, short life,
with the new levers on; compares final weights and successes."""
import sys

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.reference import ReferenceState, adulthood_step, childhood_step, start_task
from evoimrl.lifetime.run import as_generator, build_world, initial_state, run_lifetime


def reference(cfg, genome, seed):
    rng = as_generator(seed)
    st0 = initial_state(cfg, rng)
    w = build_world(cfg)
    st = ReferenceState(pose=st0.pose.copy(), A=st0.A.copy(), V=st0.V.copy(), SU=st0.SU.copy(),
                        su=st0.su.copy())
    for t in range(cfg.childhood_steps):
        childhood_step(cfg, w.floor, genome, st, t, rng)
    actors = st.A.copy()
    succ = []
    for task in w.tasks:
        start_task(cfg, w.floor, task, st, rng)
        n = 0
        for t in range(cfg.lifetime.adulthood_steps_per_task):
            _, done = adulthood_step(cfg, w.floor, task, st, rng)
            n += done and t >= cfg.lifetime.adulthood_steps_per_task - cfg.lifetime.fitness_window
        succ.append(n)
    return actors, st.SU, np.array(succ)

over = ["lifetime.childhood_steps_per_expert=700", "lifetime.adulthood_steps_per_task=3000",
        "lifetime.fitness_window=3000", "lifetime.curve_bin=1000"] + sys.argv[1:]
cfg = load_config("literal", overrides=over)
g = handcoded_genome(cfg)
fast = run_lifetime(cfg, g, 11)
A, SU, succ = reference(cfg, g, 11)
print("actors max diff", np.abs(fast.actors - A).max(),
      "selector max diff", np.abs(fast.selector - SU).max(),
      "successes", fast.successes, succ)
