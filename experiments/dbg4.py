import sys
import numpy as np
from evoimrl.config import load_config
from evoimrl.learners.reinforcer import handcoded_genome
from evoimrl.lifetime.run import run_lifetime
from evoimrl.lifetime.diagnostics import skill_table
BEST = ("selector.policy=softmax selector.actor_trace=0.99 selector.critic_trace=0.99 "
        "selector.lr_actor=0.2 selector.lr_critic=0.005 lifetime.adult_timeout=300 "
        "selector.entropy=0.005").split()
over = BEST + sys.argv[2:]
cfg = load_config("literal", overrides=over)
for seed in map(int, sys.argv[1].split(",")):
    r = run_lifetime(cfg, handcoded_genome(cfg), seed)
    # adult-only replay with the same experts, different adult seeds
    cfg2 = load_config("literal", overrides=over + ["lifetime.childhood_steps_per_expert=0"])
    f2 = [run_lifetime(cfg2, handcoded_genome(cfg), 100 + s, actors=r.actors).fitness for s in range(3)]
    print(seed, "fit %.2f" % r.fitness, r.successes, "replay adult fits", np.round(f2, 2), "childhood choices", r.stats[:, 0].astype(int))
    print(np.round(skill_table(cfg, r)[:, :, 0], 2))
