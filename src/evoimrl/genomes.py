"""The genome in one place: what it is, how it is made, checked, saved and loaded.

A robot's genome is the weights of its reinforcers (Sec. III-C (a), Sec. III-D): an array of
shape :func:`genome_shape` = ``(experts.n_experts, robot.n_inputs + 1)``, one row per expert,
the bias last, so ``r_k(x) = 2 sigmoid(genome[k] . [x, 1]) - 1``
(:func:`evoimrl.learners.reinforcer.reinforcer_output`).

Beyond the paper, two options add genes to each expert's row, after the bias, in this order
(:func:`expert_genes`):

- ``exists`` (with ``experts.max_experts`` = M > 0): the genome has M rows and expert k lives
  iff its gene is > 0 (if none is, the expert with the largest gene lives: a robot has at least
  one); :func:`realise` gives the configuration and genome of the experts that live;
- ``termination`` (with ``selector.control = persist``): expert k hands control back to the
  selector after a step with probability beta_k = sigmoid(gene) (:func:`termination`).

With ``selector.sub_selectors`` = G > 0 (a two-level hierarchy,
docs/model.md#recursive-hierarchy) the genome has N + G rows: the experts' reinforcers, then
those of the G sub-selectors (each row with the same genes: a sub-selector is a child of the
selector, as an expert is).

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

HANDCODED_TERMINATION = -3.0  # a hand-coded genome's termination gene: beta = 0.047, a mean
# of 1 / beta = 21 steps in control


def expert_genes(cfg: Config) -> tuple[str, ...]:
    """The genes of each expert's row after its reinforcer's weights, in column order."""
    return tuple(name for name, on in (("exists", cfg.experts.max_experts > 0),
                                       ("termination", cfg.selector.control == "persist"))
                 if on)


def genome_shape(cfg: Config) -> tuple[int, int]:
    """(rows, inputs + 1 + genes): with ``evolution.genome = reinforcers`` one reinforcer
    weight vector per expert (``experts.max_experts`` of them when set), bias last, then the
    expert's genes (:func:`expert_genes`); see the module's docs for the other kinds."""
    n, d = cfg.experts.n_experts, cfg.robot.n_inputs + 1
    kind = cfg.evolution.genome
    if kind == "reinforcers":
        rows = (cfg.experts.max_experts or n) + cfg.selector.sub_selectors
        return rows, d + len(expert_genes(cfg))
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
        return g[:, :cfg.robot.n_inputs + 1], None, None
    actors = g[: 2 * n].reshape(n, 2, d).copy()
    selectors = None
    if cfg.evolution.genome == "actors_and_selectors":
        selectors = g[2 * n:].reshape(-1, n, d).copy()
    return np.zeros((n, d)), actors, selectors


def gene(cfg: Config, genome: np.ndarray, name: str) -> np.ndarray:
    """Column ``name`` (:func:`expert_genes`) of a checked genome, one value per expert."""
    genes = expert_genes(cfg)
    if name not in genes:
        raise ValueError(f"gene {name!r}: not in this configuration's genome {genes}")
    return np.asarray(genome)[:, cfg.robot.n_inputs + 1 + genes.index(name)].copy()


def existing_experts(cfg: Config, genome: np.ndarray) -> np.ndarray:
    """The indices of the experts that live: all, or with ``experts.max_experts`` those whose
    ``exists`` gene is > 0 (at least the one with the largest gene)."""
    if cfg.experts.max_experts == 0:  # (not one per genome row: evolved actors have two,
        # and sub-selectors rows of their own)
        return np.arange(cfg.experts.n_experts)
    g = gene(cfg, genome, "exists")
    idx = np.flatnonzero(g > 0)
    return idx if len(idx) else np.array([int(np.argmax(g))])


def realise(cfg: Config, genome: np.ndarray) -> tuple[Config, np.ndarray]:
    """The configuration and genome of the experts that live (:func:`existing_experts`):
    with ``experts.max_experts`` = 0 the arguments themselves; else ``experts.n_experts`` =
    the number alive, ``max_experts`` = 0, and their rows without the ``exists`` gene."""
    if cfg.experts.max_experts == 0:
        return cfg, genome
    g = check_genome(cfg, genome)
    idx = existing_experts(cfg, g)
    col = cfg.robot.n_inputs + 1 + expert_genes(cfg).index("exists")
    return lived_experts_config(cfg, len(idx)), np.delete(g[idx], col, axis=1)


def lived_experts_config(cfg: Config, n: int) -> Config:
    """``cfg`` for a robot of the ``n`` experts that live: ``experts.n_experts`` = n,
    ``max_experts`` = 0."""
    from dataclasses import replace

    return replace(cfg, experts=replace(cfg.experts, n_experts=n, max_experts=0))


def living_reinforcers(cfg: Config, genome: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(indices, reinforcer weights (n, inputs + 1)) of the experts that live, genes left out:
    what the verdicts and the reinforcer figure read."""
    idx = existing_experts(cfg, genome)
    return idx, genome_parts(cfg, genome)[0][idx]


def termination(cfg: Config, genome: np.ndarray) -> np.ndarray:
    """beta_k, the probability that expert k hands control back after a step: 1 (a choice
    every step) unless ``selector.control = persist``, then sigmoid(termination gene)."""
    g = np.asarray(genome)
    if cfg.selector.control != "persist":
        return np.ones(g.shape[0])
    return 1.0 / (1.0 + np.exp(-gene(cfg, g, "termination")))


def check_genome(cfg: Config, genome: np.ndarray) -> np.ndarray:
    """The genome as a contiguous float array, or ConfigError if its shape or values are bad."""
    g = np.asarray(genome, dtype=np.float64)
    want = genome_shape(cfg)
    if g.shape != want:
        rows = {"reinforcers": "experts.max_experts" if cfg.experts.max_experts
                else "experts.n_experts + selector.sub_selectors"
                if cfg.selector.sub_selectors else "experts.n_experts",
                "actors": "2 x experts.n_experts",
                "actors_and_selectors": "(2 + tasks) x experts.n_experts"}
        genes = "".join(f" + {name}" for name in expert_genes(cfg))
        raise ConfigError(f"genome: shape must be {want} ({rows[cfg.evolution.genome]} x "
                          f"inputs+1{genes}, evolution.genome = {cfg.evolution.genome}), got "
                          f"{g.shape}")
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
    point of colour c in view, ~ -0.76 with none). Sub-selector g (``selector.sub_selectors``,
    the rows after the experts') rewards the pair of colours g mod 3 and (g + 1) mod 3 alike
    (docs/model.md#recursive-hierarchy)."""
    if cfg.evolution.genome != "reinforcers":
        raise ConfigError(f"genome handcoded: hand-coded genomes are reinforcers; "
                          f"evolution.genome is {cfg.evolution.genome}")
    n, cols = genome_shape(cfg)
    d = cfg.robot.n_inputs + 1
    g = np.zeros((n, cols))
    n_exp = n - cfg.selector.sub_selectors
    for k in range(n):
        for c in ((k % 3,) if k < n_exp else ((k - n_exp) % 3, (k - n_exp + 1) % 3)):
            g[k, c: d - 1: 3] = weight
        g[k, d - 1] = bias
    genes = expert_genes(cfg)
    if "exists" in genes:  # the first experts.n_experts live
        g[:, d + genes.index("exists")] = np.where(np.arange(n) < cfg.experts.n_experts, 1.0,
                                                   -1.0)
    if "termination" in genes:
        g[:, d + genes.index("termination")] = HANDCODED_TERMINATION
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
