"""The genome in one place: what it is, how it is made, checked, saved and loaded.

A robot's genome is the weights of its reinforcers (Sec. III-C (a), Sec. III-D): an array of
shape :func:`genome_shape` = ``(experts.n_experts, robot.n_inputs + 1)``, one row per expert,
the bias last, so ``r_k(x) = 2 sigmoid(genome[k] . [x, 1]) - 1``
(:func:`evoimrl.learners.reinforcer.reinforcer_output`).

The ECAL 2007 baselines evolve other weights (``evolution.genome``), always as rows of
``inputs + 1`` weights, bias last (:func:`genome_parts` splits them):

- ``actors``: 2 N rows, expert k's turn unit (row 2 k) and speed unit (row 2 k + 1);
- ``actors_and_selectors``: those 2 N rows, then N rows of the adult selector's actor for each
  task in order (task t, expert k: row 2 N + t N + k).

Genomes are made at random (the GA's first generation) or by hand (:func:`handcoded_genome`),
and stored as plain files: ``.npz`` without pickle, or JSON, so a genome file from elsewhere
can never execute code. The GA's operator on genomes, mutation, is in
:mod:`evoimrl.evolution.ga`.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from evoimrl.config import Config, ConfigError


def genome_shape(cfg: Config) -> tuple[int, int]:
    """(rows, inputs + 1): with ``evolution.genome = reinforcers`` one reinforcer weight vector
    per expert, bias last; see the module's docs for the others."""
    n, d = cfg.experts.n_experts, cfg.robot.n_inputs + 1
    kind = cfg.evolution.genome
    if kind == "actors":
        return 2 * n, d
    if kind == "actors_and_selectors":
        from evoimrl.world.world import build_world

        return (2 + len(build_world(cfg.world, cfg.robot).tasks)) * n, d
    return n, d


def genome_parts(cfg: Config, genome: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(reinforcers (N, D), actors (N, 2, D) or None, adult selectors (T, N, D) or None) of a
    checked genome. Without evolved reinforcers they are all 0 (never used: no childhood)."""
    g = check_genome(cfg, genome)
    n, d = cfg.experts.n_experts, g.shape[1]
    if cfg.evolution.genome == "reinforcers":
        return g, None, None
    actors = g[: 2 * n].reshape(n, 2, d).copy()
    selectors = None
    if cfg.evolution.genome == "actors_and_selectors":
        selectors = g[2 * n:].reshape(-1, n, d).copy()
    return np.zeros((n, d)), actors, selectors


def check_genome(cfg: Config, genome: np.ndarray) -> np.ndarray:
    """The genome as a contiguous float array, or ConfigError if its shape or values are bad."""
    g = np.asarray(genome, dtype=np.float64)
    want = genome_shape(cfg)
    if g.shape != want:
        rows = {"reinforcers": "experts.n_experts", "actors": "2 x experts.n_experts",
                "actors_and_selectors": "(2 + tasks) x experts.n_experts"}
        raise ConfigError(f"genome: shape must be {want} ({rows[cfg.evolution.genome]} x "
                          f"inputs+1, evolution.genome = {cfg.evolution.genome}), got {g.shape}")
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
    if cfg.evolution.genome != "reinforcers":
        raise ConfigError(f"genome handcoded: hand-coded genomes are reinforcers; "
                          f"evolution.genome is {cfg.evolution.genome}")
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


def load_genome(path: str | Path, cfg: Config, arg: str = "--genome") -> np.ndarray:
    """Load the ``genome`` array of an ``.npz`` or ``.json`` file and check its shape. Any
    unreadable file is a :class:`ConfigError` naming ``arg`` and the file."""
    return check_genome_for(path, read_genome(path, arg), cfg, arg)


def check_genome_for(path: str | Path, g: np.ndarray, cfg: Config, arg: str = "--genome"
                     ) -> np.ndarray:
    try:
        return check_genome(cfg, g)
    except ConfigError as e:
        raise ConfigError(f"{arg} {path}: {e}") from None


def read_genome(path: str | Path, arg: str = "--genome") -> np.ndarray:
    """The ``genome`` array of a file, unchecked against a configuration."""
    path = Path(path)
    where = f"{arg} {path}"
    kinds = "an .npz archive with an array 'genome', or a .json object with key 'genome'"
    if path.is_dir():
        raise ConfigError(f"{where}: is a directory; expected {kinds}")
    if path.exists() and not path.is_file():  # /dev/zero, a FIFO
        raise ConfigError(f"{where}: not a regular file; expected {kinds}")
    if not path.is_file():
        raise ConfigError(f"{where}: file not found")
    try:
        head = path.open("rb").read(4)
    except OSError as e:
        raise ConfigError(f"{where}: cannot be read ({e.strerror})") from None
    if not head:
        raise ConfigError(f"{where}: the file is empty; expected {kinds}")
    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise ConfigError(f"{where}: not UTF-8 text; expected {kinds}") from None
        except json.JSONDecodeError as e:
            raise ConfigError(f"{where}: not valid JSON ({e})") from None
        if not isinstance(data, dict) or "genome" not in data:
            raise ConfigError(f"{where}: JSON must be an object with key 'genome'")
        try:
            return np.asarray(data["genome"], dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: 'genome' must be a rectangular list of lists of "
                              "numbers") from None
    if head != b"PK\x03\x04":
        raise ConfigError(f"{where}: not an .npz archive (nor a .json file); expected {kinds}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            if "genome" not in npz.files:
                raise ConfigError(f"{where}: no array 'genome' (has "
                                  f"{', '.join(npz.files) or 'nothing'})")
            raw = npz["genome"]
    except ConfigError:
        raise
    except ValueError as e:
        if "pickle" in str(e):  # an object array: never unpickled
            raise ConfigError(f"{where}: unreadable: 'genome' holds Python objects, not "
                              "numbers (such arrays are never loaded)") from None
        raise ConfigError(f"{where}: unreadable, damaged .npz archive") from None
    except (OSError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise ConfigError(f"{where}: unreadable, truncated or damaged .npz archive "
                          f"({type(e).__name__})") from None
    if raw.dtype.kind not in "biuf":
        raise ConfigError(f"{where}: unreadable: 'genome' must hold numbers, got dtype "
                          f"{raw.dtype}")
    return np.asarray(raw, dtype=np.float64)
