"""Reinforcers: the evolved part of each expert (Sec. III-C (a)).

A reinforcer is a 2-layer network from the retina to one unit in (-1, 1):
``r_k(x) = 2 sigmoid(w_k . [x, 1]) - 1``. The genome of a robot is the matrix of all its
reinforcers' weights, shape ``(n_experts, n_inputs + 1)``, bias last.
"""

from __future__ import annotations

import math

import numpy as np

from evoimrl.config import Config, ConfigError


def reinforcer_output(w: np.ndarray, x: np.ndarray) -> float:
    """r = 2 sigmoid(w . [x, 1]) - 1 for a dense binary input x."""
    z = float(np.dot(w[:-1], x) + w[-1])
    return 2.0 / (1.0 + math.exp(-z)) - 1.0


def handcoded_genome(cfg: Config, weight: float = 4.0, bias: float = -2.0) -> np.ndarray:
    """Assumption (model.md#hand-coded-reinforcers): expert k rewards colour c = k mod 3:
    +weight on every sampling point's c receptor, bias ``bias``, others 0 (r ~ +0.76 with one
    point of colour c in view, ~ -0.76 with none)."""
    n, d = cfg.experts.n_experts, cfg.robot.n_inputs + 1
    g = np.zeros((n, d))
    for k in range(n):
        g[k, k % 3: d - 1: 3] = weight
        g[k, -1] = bias
    return g


def random_genome(cfg: Config, rng: np.random.Generator) -> np.ndarray:
    """Initial genome of the GA: every weight U[-a, a], a = evolution.genome_init."""
    a = cfg.evolution.genome_init
    return rng.uniform(-a, a, size=(cfg.experts.n_experts, cfg.robot.n_inputs + 1))


def check_genome(cfg: Config, genome: np.ndarray) -> np.ndarray:
    g = np.asarray(genome, dtype=np.float64)
    want = (cfg.experts.n_experts, cfg.robot.n_inputs + 1)
    if g.shape != want:
        raise ConfigError(f"genome: shape must be {want} (experts.n_experts x inputs+1), "
                          f"got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ConfigError("genome: weights must be finite")
    return np.ascontiguousarray(g)
