"""Ablation: the paper preset (all deviations) minus one deviation at a time, hand-coded
reinforcers, 10 seeds. Also the literal preset and literal + all."""
import os

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime.diagnostics import skill_table
from evoimrl.lifetime.run import run_lifetime
from evoimrl.presets import PAPER_DEVIATIONS

LITERAL = load_config("literal")
seeds = [int(s) for s in os.environ.get("SEEDS", "1,2,3,4,5,6,7,8,9,10").split(",")]

def evaluate(cfg):
    fs, good, sk = [], 0, []
    for s in seeds:
        r = run_lifetime(cfg, handcoded_genome(cfg), s)
        fs.append(r.fitness)
        t = skill_table(cfg, r)
        good += all(t[k, k, 0] >= 0.8 and t[k, k, 1] >= 1.5 for k in range(3))
        sk.append([np.mean([t[k, k, 0] for k in range(3)]), np.mean([t[k, k, 1] for k in range(3)]),
                   np.mean([t[k, c, 0] for k in range(3) for c in range(3) if c != k]),
                   r.stats[:, 0].max() / r.stats[:, 0].sum()])
    return np.mean(fs), np.std(fs), good, np.mean(sk, 0)

rows = [("literal preset", load_config("literal")), ("paper preset (all)", load_config("paper"))]
for sec, fields in PAPER_DEVIATIONS.items():
    for name in fields:
        lit = getattr(getattr(LITERAL, sec), name)
        if isinstance(lit, bool):
            lit = str(lit).lower()
        over = [f"{sec}.{name}={lit}"]
        if (sec, name) == ("selector", "policy"):  # the entropy bonus exists for softmax only
            over.append("selector.entropy=0")
        rows.append((f"- {sec}.{name} (= {lit})", load_config("paper", overrides=over)))
rows += [("control: no childhood learning", load_config("paper", overrides=[
             "experts.lr_actor=0", "experts.lr_critic=0"])),
         ("control: random childhood choice (scale 0)", load_config("paper", overrides=[
             "selector.child_reward_scale=0"]))]
for label, cfg in rows:
    m, sd, good, (on, speed, other, share) = evaluate(cfg)
    print(f"{label:45s} fitness {m:.3f} ± {sd:.3f} | skilled {good}/{len(seeds)} own-on {on:.2f} "
          f"speed {speed:.2f} other-on {other:.2f} | top expert's childhood share {share:.2f}",
          flush=True)
