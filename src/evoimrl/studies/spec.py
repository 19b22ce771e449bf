"""A study file: a base preset, seeds, and named conditions, each a set of ``--set`` overrides.

::

    name = "childhood-rewards"
    preset = "paper"                 # base preset of every condition
    seeds = [1, 2, 3, 4, 5]          # or {first = 1, count = 10}

    heldout_seeds = {first = 1000001, count = 10}   # evolve kinds: the final genomes' test
    heldout_top = 5                  # ... the final population's best this many are tested
                                     # (a condition may set its own heldout_top)

    [conditions.surprise]
    kind = "lifetimes"               # one lifetime per seed with a fixed genome
    genome = "handcoded"             # "handcoded", "random" (drawn from the seed) or a file
    config = "configs/six_experts.toml"   # optional, relative to the study file
    set = ["selector.child_reward=surprise"]
    seeds = [1, 2]                   # optional: this condition's own seeds

    [conditions.evolved]
    kind = "evolve"                  # a GA run per seed, its final genomes tested on
    set = ["evolution.generations=20"]   # the held-out lifetime seeds

Kinds: ``lifetimes`` and ``evolve``, and the ECAL 2007 baselines, which are those two with
the settings of :data:`KIND_SETTINGS` applied before the condition's own ``set``:
``flat_ac`` (lifetimes of the flat actor-critic), ``evolution_only`` (evolve the actors and
each task's selector, no learning) and ``evolved_behaviours`` (evolve the actors; the
selector learns in adulthood).

    [[compare]]                      # Mann-Whitney U, Cliff's delta, Holm-corrected p
    a = "surprise"
    b = "none"
    metric = "fitness"               # default

Every value is checked when the file is read; a bad one raises ConfigError naming it.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evoimrl.config import Config, ConfigError, load_config

# kind -> (what runs it, the settings it applies before the condition's own)
KIND_SETTINGS: dict[str, tuple[str, tuple[str, ...]]] = {
    "lifetimes": ("lifetimes", ()),
    "evolve": ("evolve", ()),
    "flat_ac": ("lifetimes", ("lifetime.controller=flat",
                              "lifetime.childhood_steps_per_expert=0")),
    "evolution_only": ("evolve", ("evolution.genome=actors_and_selectors",
                                  "lifetime.childhood_steps_per_expert=0",
                                  "selector.lr_actor=0", "selector.lr_critic=0")),
    "evolved_behaviours": ("evolve", ("evolution.genome=actors",
                                      "lifetime.childhood_steps_per_expert=0")),
}
KINDS = tuple(KIND_SETTINGS)
GENOMES = ("handcoded", "random", "followers")  # followers: hand-built linear trail
# followers as the experts' actors (evolution.genome = actors; learners.expert.linear_follower)
# per-run columns of runs.csv summarised and comparable; for evolve kinds ``fitness`` is the
# final best genome's mean over the held-out lifetime seeds (studies.run)
METRICS = ("fitness", "specialisation", "noise_share", "skilled", "time_to_skill",
           "max_share", "ga_best", "ga_mean", "first_gen_best", "first_gen_mean",
           "heldout_top", "heldout_random", "one_colour", "colours", "selector_match",
           "colours_followed", "specific_experts", "n_experts", "n_experts_mean",
           "decisions_per_trial", "option_steps")
HELDOUT_FIRST = 1_000_001  # default held-out lifetime seeds: 10 from here


@dataclass(frozen=True)
class Condition:
    name: str
    kind: str
    genome: str  # "handcoded", "random" or a path (resolved)
    config: Config
    overrides: tuple[str, ...]  # the kind's settings, then the condition's own
    config_file: str | None
    seeds: tuple[int, ...] | None = None  # None: the study's
    heldout_top: int | None = None  # None: the study's

    @property
    def runner(self) -> str:
        """``lifetimes`` or ``evolve``."""
        return KIND_SETTINGS[self.kind][0]


@dataclass(frozen=True)
class Comparison:
    a: str
    b: str
    metric: str = "fitness"


@dataclass(frozen=True)
class Study:
    name: str
    preset: str
    seeds: tuple[int, ...]
    conditions: tuple[Condition, ...]
    comparisons: tuple[Comparison, ...]
    text_hash: str  # of the file's text: a resumed study must be the same study
    heldout_seeds: tuple[int, ...] = tuple(range(HELDOUT_FIRST, HELDOUT_FIRST + 10))
    heldout_top: int = 5

    def seeds_of(self, cond: Condition) -> tuple[int, ...]:
        return cond.seeds if cond.seeds is not None else self.seeds

    def top_of(self, cond: Condition) -> int:
        return cond.heldout_top if cond.heldout_top is not None else self.heldout_top


def _seeds(value: Any, where: str = "seeds") -> tuple[int, ...]:
    if isinstance(value, list) and value and all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value):
        if len(set(value)) != len(value):
            raise ConfigError(f"{where}: must not repeat a seed")
        return tuple(value)
    if isinstance(value, dict) and set(value) == {"first", "count"} and all(
            isinstance(value[k], int) and value[k] >= (1 if k == "count" else 0)
            for k in ("first", "count")):
        return tuple(range(value["first"], value["first"] + value["count"]))
    raise ConfigError(f"{where}: must be a list of distinct integers >= 0 or "
                      f"{{first = N, count = M}}, got {value!r}")


def load_study(path: str | Path) -> Study:
    """Read and check a study file."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"study {path}: is a directory, expected a .toml file")
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except FileNotFoundError:
        raise ConfigError(f"study {path}: file not found") from None
    except UnicodeDecodeError:
        raise ConfigError(f"study {path}: not a text file (UTF-8 TOML expected)") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"study {path}: not valid TOML ({e})") from None
    allowed = {"name", "preset", "seeds", "conditions", "compare", "heldout_seeds",
               "heldout_top"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown key in study {path}; allowed: "
                          f"{', '.join(sorted(allowed))}")
    preset = data.get("preset", "paper")
    if "seeds" not in data:
        raise ConfigError(f"seeds: missing in study {path}")
    seeds = _seeds(data["seeds"])
    heldout = _seeds(data.get("heldout_seeds", {"first": HELDOUT_FIRST, "count": 10}),
                     "heldout_seeds")
    top = data.get("heldout_top", 5)
    if not isinstance(top, int) or isinstance(top, bool) or top < 1:
        raise ConfigError(f"heldout_top: must be an integer >= 1, got {top!r}")
    conds = data.get("conditions")
    if not isinstance(conds, dict) or not conds:
        raise ConfigError(f"conditions: study {path} needs at least one [conditions.NAME]")
    conditions = tuple(_condition(name, c, preset, path.parent) for name, c in conds.items())
    names = {c.name for c in conditions}
    comparisons = []
    for i, c in enumerate(data.get("compare", [])):
        where = f"compare[{i}]"
        if not isinstance(c, dict) or not {"a", "b"} <= set(c) or set(c) - {"a", "b",
                                                                            "metric"}:
            raise ConfigError(f"{where}: must be a table with a, b and optionally metric")
        for k in ("a", "b"):
            if c[k] not in names:
                raise ConfigError(f"{where}.{k}: must be one of the conditions "
                                  f"({', '.join(sorted(names))}), got {c[k]!r}")
        metric = c.get("metric", "fitness")
        if metric not in METRICS:
            raise ConfigError(f"{where}.metric: must be one of {', '.join(METRICS)}, "
                              f"got {metric!r}")
        comparisons.append(Comparison(c["a"], c["b"], metric))
    for c in conditions:
        mine = c.heldout_top if c.heldout_top is not None else top
        if c.runner == "evolve" and mine > c.config.evolution.population:
            where = f"conditions.{c.name}.heldout_top" if c.heldout_top else "heldout_top"
            raise ConfigError(f"{where}: must be at most conditions.{c.name}'s "
                              f"evolution.population ({c.config.evolution.population}), "
                              f"got {mine}")
    return Study(name=str(data.get("name", path.stem)), preset=preset, seeds=seeds,
                 conditions=conditions, comparisons=tuple(comparisons),
                 text_hash=hashlib.sha256(text.encode()).hexdigest()[:16],
                 heldout_seeds=heldout, heldout_top=top)


def _condition(name: str, c: Any, preset: str, base: Path) -> Condition:
    where = f"conditions.{name}"
    if not isinstance(c, dict):
        raise ConfigError(f"{where}: must be a table")
    allowed = {"kind", "genome", "config", "set", "seeds", "preset", "heldout_top"}
    unknown = sorted(set(c) - allowed)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key; allowed: "
                          f"{', '.join(sorted(allowed))}")
    kind = c.get("kind", "lifetimes")
    if kind not in KINDS:
        raise ConfigError(f"{where}.kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    genome = c.get("genome", "handcoded")
    if not isinstance(genome, str):
        raise ConfigError(f"{where}.genome: must be handcoded, random, followers or a file "
                          "path")
    if genome not in GENOMES:
        gpath = (base / genome).resolve()
        if not gpath.is_file():
            raise ConfigError(f"{where}.genome: {genome!r} is not handcoded, random, "
                              "followers or a file")
        genome = str(gpath)
    overrides = c.get("set", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise ConfigError(f"{where}.set: must be a list of \"section.key=value\" strings")
    overrides = [*KIND_SETTINGS[kind][1], *overrides]
    seeds = _seeds(c["seeds"], f"{where}.seeds") if "seeds" in c else None
    top = c.get("heldout_top")
    if top is not None and (not isinstance(top, int) or isinstance(top, bool) or top < 1):
        raise ConfigError(f"{where}.heldout_top: must be an integer >= 1, got {top!r}")
    cfile = c.get("config")
    if cfile is not None:
        if not isinstance(cfile, str):
            raise ConfigError(f"{where}.config: must be a file path")
        cfile = str((base / cfile).resolve())
    preset = c.get("preset", preset)
    if not isinstance(preset, str):
        raise ConfigError(f"{where}.preset: must be a preset name")
    try:
        cfg = load_config(preset, cfile, overrides)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    if genome == "followers" and cfg.evolution.genome != "actors":
        raise ConfigError(f"{where}.genome: followers are actors; set evolution.genome=actors "
                          "and lifetime.childhood_steps_per_expert=0")
    if KIND_SETTINGS[kind][0] == "evolve" and "genome" in c:
        raise ConfigError(f"{where}.genome: a {kind} condition evolves its genomes; drop "
                          "genome")
    if genome in ("handcoded", "random") and cfg.evolution.genome != "reinforcers" \
            and KIND_SETTINGS[kind][0] == "lifetimes":
        raise ConfigError(f"{where}.genome: {genome} genomes are reinforcers; with "
                          f"evolution.genome = {cfg.evolution.genome} give a genome file")
    return Condition(name, kind, genome, cfg, tuple(overrides), cfile, seeds, top)
