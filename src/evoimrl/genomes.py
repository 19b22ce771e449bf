"""The genome in one place: what it is, how it is made, checked, saved and loaded.

A robot's genome is the weights of its reinforcers (Sec. III-C (a), Sec. III-D): an array of
shape :func:`genome_shape` = ``(experts.n_experts, robot.n_inputs + 1)``, one row per expert,
the bias last, so ``r_k(x) = 2 sigmoid(genome[k] . [x, 1]) - 1``
(:func:`evoimrl.learners.reinforcer.reinforcer_output`). Genomes are made at random (the GA's
first generation) or by hand (:func:`handcoded_genome`), and stored as plain files: ``.npz``
without pickle, or JSON, so a genome file from elsewhere can never execute code. The GA's
operator on genomes, mutation, is in :mod:`evoimrl.evolution.ga`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from evoimrl.config import Config, ConfigError


def genome_shape(cfg: Config) -> tuple[int, int]:
    """(experts, inputs + 1): one reinforcer weight vector per expert, bias last."""
    return cfg.experts.n_experts, cfg.robot.n_inputs + 1


def check_genome(cfg: Config, genome: np.ndarray) -> np.ndarray:
    """The genome as a contiguous float array, or ConfigError if its shape or values are bad."""
    g = np.asarray(genome, dtype=np.float64)
    want = genome_shape(cfg)
    if g.shape != want:
        raise ConfigError(f"genome: shape must be {want} (experts.n_experts x inputs+1), "
                          f"got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ConfigError("genome: weights must be finite")
    return np.ascontiguousarray(g)


def random_genome(cfg: Config, rng: np.random.Generator) -> np.ndarray:
    """Every weight U[-a, a], a = evolution.genome_init (the GA's initial genomes)."""
    a = cfg.evolution.genome_init
    return rng.uniform(-a, a, size=genome_shape(cfg))


def handcoded_genome(cfg: Config, weight: float = 4.0, bias: float = -2.0) -> np.ndarray:
    """Assumption (model.md#hand-coded-reinforcers): expert k rewards colour c = k mod 3:
    +weight on every sampling point's c receptor, bias ``bias``, others 0 (r ~ +0.76 with one
    point of colour c in view, ~ -0.76 with none)."""
    n, d = genome_shape(cfg)
    g = np.zeros((n, d))
    for k in range(n):
        g[k, k % 3: d - 1: 3] = weight
        g[k, -1] = bias
    return g


def save_genome(path: str | Path, genome: np.ndarray, **meta: float | int | str) -> None:
    path = Path(path)
    if path.suffix == ".json":
        path.write_text(json.dumps({"genome": np.asarray(genome).tolist(), **meta}) + "\n")
    else:
        np.savez(path, genome=np.asarray(genome, dtype=np.float64),
                 **{k: np.asarray(v) for k, v in meta.items()})


def load_genome(path: str | Path, cfg: Config) -> np.ndarray:
    """Load the ``genome`` array of an ``.npz`` or ``.json`` file and check its shape."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"--genome {path}: file not found")
    try:
        if path.suffix == ".json":
            data = json.loads(path.read_text())
            if not isinstance(data, dict) or "genome" not in data:
                raise ConfigError(f"--genome {path}: JSON must be an object with key 'genome'")
            g = np.asarray(data["genome"], dtype=np.float64)
        else:
            with np.load(path, allow_pickle=False) as npz:
                if "genome" not in npz.files:
                    raise ConfigError(f"--genome {path}: no array 'genome' (has "
                                      f"{', '.join(npz.files) or 'nothing'})")
                g = np.asarray(npz["genome"], dtype=np.float64)
    except ConfigError:
        raise
    except (ValueError, OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"--genome {path}: unreadable ({type(e).__name__}: {e})") from None
    return check_genome(cfg, g)
