"""Headline numbers for items 1-3 with the ``paper`` preset (literal + PAPER_DEVIATIONS)."""
import json
import sys

import numpy as np

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome, random_genome
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime.diagnostics import is_follower, skill_table
from evoimrl.lifetime.run import run_lifetime

out = {}
cfg = load_config("paper")
# item 1 + 3: hand-coded reinforcers, whole life, seeds 1-5 (and 1-10)
fs, skills = [], []
for s in range(1, 11):
    r = run_lifetime(cfg, handcoded_genome(cfg), s)
    fs.append(r.fitness)
    t = skill_table(cfg, r)
    skills.append([[t[k, k, 0], t[k, k, 1], np.mean([t[k, c, 0] for c in range(3) if c != k])]
                   for k in range(3)])
    print("seed", s, f"fitness {r.fitness:.3f}",
          "skill (own on, speed, other on)", np.round(skills[-1], 2).tolist(),
          "curve T0..T5 first 5 bins", r.curves[:, :5].astype(int).tolist(), flush=True)
out["handcoded_fitness"] = fs
out["handcoded_skill"] = skills
print(f"item 3: hand-coded fitness seeds 1-5: {np.mean(fs[:5]):.3f} ± {np.std(fs[:5]):.3f}; "
      f"seeds 1-10: {np.mean(fs):.3f} ± {np.std(fs):.3f}")
sk = np.array(skills)
print(f"item 1: own on-colour mean {sk[:, :, 0].mean():.3f} min {sk[:, :, 0].min():.3f}; "
      f"speed mean {sk[:, :, 1].mean():.2f} min {sk[:, :, 1].min():.2f}; "
      f"other-colour on {sk[:, :, 2].mean():.3f}; all experts skilled in "
      f"{sum(all(is_follower(*e[:2]) for e in s) for s in sk):d}/10 seeds")
# item 2: hand-built followers, adulthood only
cfg2 = load_config("paper", overrides=["lifetime.childhood_steps_per_expert=0"])
A = np.array([linear_follower(cfg2, c, 3.0, 0.0) for c in range(3)])
f2, curves = [], []
for s in range(1, 11):
    r = run_lifetime(cfg2, handcoded_genome(cfg2), s, actors=A)
    f2.append(r.fitness)
    curves.append(r.curves.mean(0))
c = np.mean(curves, 0)
out["followers_adult_fitness"] = f2
print(f"item 2: followers adult-only fitness {np.mean(f2):.3f} ± {np.std(f2):.3f} "
      f"min {np.min(f2):.2f}")
print("item 2: mean curve (successes/10k, avg task) bins 0,1,2,4,9,19,49:",
      np.round(c[[0, 1, 2, 4, 9, 19, 49]], 1).tolist())
cfgl = load_config("literal", overrides=["lifetime.childhood_steps_per_expert=0"])
fl = [run_lifetime(cfgl, handcoded_genome(cfgl), s, actors=A).fitness for s in range(1, 6)]
print(f"item 2 (literal rules, same followers): {np.mean(fl):.3f} ± {np.std(fl):.3f}")
# item 3: random genomes
if "--random" in sys.argv:
    rng = np.random.default_rng(2007)
    fr = []
    for i in range(50):
        g = random_genome(cfg, rng)
        fr.append(run_lifetime(cfg, g, 1000 + i).fitness)
    out["random_fitness"] = fr
    q = np.percentile(fr, [0, 10, 25, 50, 75, 90, 100])
    print(f"item 3: random genomes (50): mean {np.mean(fr):.3f} ± {np.std(fr):.3f}; "
          f"min/10/25/50/75/90/max {np.round(q, 3).tolist()}; "
          f">= 0.6: {int(np.sum(np.array(fr) >= 0.6)):d}")
    frl = []
    rng = np.random.default_rng(2007)
    cl = load_config("literal")
    for i in range(50):
        frl.append(run_lifetime(cl, random_genome(cl, rng), 1000 + i).fitness)
    out["random_fitness_literal"] = frl
    print(f"item 3 (literal): random genomes mean {np.mean(frl):.3f} ± {np.std(frl):.3f} "
          f"max {np.max(frl):.3f}")
with open("experiments/e10_headline.json", "w") as fh:
    json.dump(out, fh, indent=1)
