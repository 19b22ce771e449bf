"""Typed, frozen configuration of an evoimrl run.

Every number of the model is a field here, with the value of Schembri, Mirolli & Baldassarre
(ICDL 2007) as default where the paper states it (tagged ``# Sec. ...``) and a documented
assumption where it is silent (tagged ``# assumption``). Derived quantities (step counts, maximum
successes) are properties, never typed in by hand.

A configuration is built from a preset, optionally a TOML file, and ``key=value`` overrides::

    cfg = load_config("paper", overrides=["experts.lr_actor=0.01"])

Invalid input raises :class:`ConfigError` with a one-line message naming the field.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from evoimrl.errors import ConfigError
from evoimrl.errors import require as _require
from evoimrl.presets import PRESETS, preset_updates
from evoimrl.world.config import RobotConfig, WorldConfig

__all__ = [
    "Config", "ConfigError", "ExpertConfig", "SelectorConfig", "LifetimeConfig",
    "EvolutionConfig", "RobotConfig", "WorldConfig", "load_config", "config_from_dict",
    "PRESETS", "preset_updates",
]


@dataclass(frozen=True)
class ExpertConfig:
    """Experts: reinforcer (evolved), actor and evaluator (Sec. III-C)."""

    n_experts: int = 3  # Sec. III-C / IV: 3 experts in the reported run (3-6 tested)
    discount: float = 0.9  # Sec. III-C: expert discount factor
    lr_critic: float = 0.009  # Sec. III-C: learning rate of evaluator and actor
    lr_actor: float = 0.009  # Sec. III-C
    noise_start: float = 0.3  # Sec. III-C: initial std of the action noise
    noise_end: float = 0.0  # Sec. III-C: reduced to zero during childhood (linearly: assumption)
    init_weight: float = 0.1  # assumption: actor and evaluator weights start U[-a, a]
    init_speed_bias: float = 0.0  # assumption: added to the drawn bias of every actor's
    # translation unit (sigmoid(b) * max_speed is the initial speed); 0 = half speed (literal)
    actor_rule: str = "literal"  # "literal": delta rule through the sigmoid derivative (Sec. III-C)
    # "gaussian": the Gaussian policy-gradient (a - y) without the sigmoid derivative
    useless_reinforcers: int = 0  # regime (not in the paper): the last this many experts get a
    # useless reinforcer instead of their genome's, to test whom the selector trains
    useless_kind: str = "constant"  # "constant": r = 0 always; "random": r ~ U(-1, 1) drawn
    # afresh at every learning step from the lifetime's generator
    max_experts: int = 0  # beyond the paper (its future work): 0 = the number of experts is
    # n_experts (the paper); M > 0: the genome holds M experts and an "exists" gene for each,
    # so evolution decides how many of them live (evoimrl.genomes); n_experts is then the
    # number that exist in a hand-coded genome
    hidden: int = 0  # beyond the paper (its future work): 0 = the paper's 2-layer actor and
    # evaluator per expert; H > 0: each has one hidden layer of H tanh units, trained by
    # back-propagating the same surprise (docs/model.md#deeper-networks)

    def validate(self) -> None:
        _require(1 <= self.n_experts <= 32, "experts.n_experts", "must be in [1, 32]",
                 self.n_experts)
        _require(0 <= self.discount < 1, "experts.discount", "must be in [0, 1)", self.discount)
        _require(self.lr_critic >= 0, "experts.lr_critic", "must be >= 0", self.lr_critic)
        _require(self.lr_actor >= 0, "experts.lr_actor", "must be >= 0", self.lr_actor)
        _require(self.noise_start >= 0, "experts.noise_start", "must be >= 0", self.noise_start)
        _require(self.noise_end >= 0, "experts.noise_end", "must be >= 0", self.noise_end)
        _require(self.init_weight >= 0, "experts.init_weight", "must be >= 0", self.init_weight)
        _require(abs(self.init_speed_bias) <= 20, "experts.init_speed_bias",
                 "must be in [-20, 20]", self.init_speed_bias)
        _require(self.actor_rule in ACTOR_RULES, "experts.actor_rule",
                 f"must be one of {list(ACTOR_RULES)}", self.actor_rule)
        _require(0 <= self.useless_reinforcers <= self.n_experts, "experts.useless_reinforcers",
                 "must be in [0, experts.n_experts]", self.useless_reinforcers)
        _require(self.useless_kind in USELESS_KINDS, "experts.useless_kind",
                 f"must be one of {list(USELESS_KINDS)}", self.useless_kind)
        _require(self.max_experts == 0 or self.n_experts <= self.max_experts <= 32,
                 "experts.max_experts", "must be 0 (off) or in [experts.n_experts, 32]",
                 self.max_experts)
        _require(self.max_experts == 0 or self.useless_reinforcers == 0, "experts.max_experts",
                 "must be 0 with experts.useless_reinforcers > 0", self.max_experts)
        _require(0 <= self.hidden <= 256, "experts.hidden", "must be in [0, 256]", self.hidden)


ACTOR_RULES = {"literal": 0, "gaussian": 1}
CONTROLLERS = ("hierarchy", "flat")
GENOMES = ("reinforcers", "actors", "actors_and_selectors")
SELECTOR_POLICIES = {"literal": 0, "softmax": 1}
USELESS_KINDS = {"constant": 0, "random": 1}
CONTROLS = {"step": 0, "persist": 1}
# the selector's childhood reward (docs/model.md#childhood-rewards)
CHILD_REWARDS = {"surprise": 0, "none": 1, "prediction_error": 2, "competence_progress": 3,
                 "surprise_positive": 4, "surprise_corrected": 5}


@dataclass(frozen=True)
class SelectorConfig:
    """Selector: actor choosing the expert and evaluator (Sec. III-C)."""

    discount: float = 0.99  # Sec. III-C: selector discount factor
    lr_critic: float = 0.05  # Sec. III-C: selector learning rate
    lr_actor: float = 0.05  # Sec. III-C
    init_weight: float = 0.1  # assumption: weights (and adult resets) drawn U[-a, a]
    policy: str = "literal"  # "literal": sigmoid pseudo-probabilities p_k / sum p, delta rule;
    # "softmax": softmax over the outputs, policy-gradient update of every logit
    actor_trace: float = 0.0  # eligibility-trace decay (lambda) of the actor; 0 = none (literal)
    critic_trace: float = 0.0  # eligibility-trace decay (lambda) of the critic; 0 = none (literal)
    adult_reward: float = 1.0  # Sec. III-B: reward on reaching the target
    child_reward: str = "surprise"  # Sec. III-C: the chosen expert's surprise; others:
    # docs/model.md#childhood-rewards
    child_reward_scale: float = 1.0  # multiplier on the childhood reward
    progress_fast: float = 0.01  # rate of the recent competence (competence_progress)
    progress_slow: float = 0.001  # rate of the older competence (competence_progress) and of
    # the surprise baseline (surprise_corrected)
    predictor_lr: float = 0.01  # learning rate of the reinforcer predictor (prediction_error)
    childhood_traces: bool = True  # the selector's eligibility traces (actor_trace,
    # critic_trace) also in childhood; false: only in adulthood, where the reward is delayed
    entropy: float = 0.0  # assumption (exploration): entropy-bonus weight of the softmax actor,
    # U_j += lr_actor * entropy * dH/dz_j * x~ each learning step; 0 = none (literal)
    hidden: int = 0  # beyond the paper (its future work): 0 = the paper's 2-layer actor and
    # evaluator; H > 0: each has one hidden layer of H tanh units, trained by back-propagating
    # the same errors (docs/model.md#deeper-networks)
    control: str = "step"  # "step": a choice every step (Sec. III-C); "persist" (beyond the
    # paper, its future work): the chosen expert keeps control until it terminates, with an
    # evolved termination probability per expert (docs/model.md#prolonged-control)
    sub_selectors: int = 0  # beyond the paper (its future work): 0 = one selector over the
    # experts; G > 0: a two-level hierarchy, the selector chooses among the experts and G
    # sub-selectors, each a softmax selector over the experts that learns in childhood from
    # its own evolved reinforcer (docs/model.md#recursive-hierarchy)

    def validate(self) -> None:
        _require(0 <= self.discount < 1, "selector.discount", "must be in [0, 1)", self.discount)
        _require(self.lr_critic >= 0, "selector.lr_critic", "must be >= 0", self.lr_critic)
        _require(self.lr_actor >= 0, "selector.lr_actor", "must be >= 0", self.lr_actor)
        _require(self.init_weight >= 0, "selector.init_weight", "must be >= 0", self.init_weight)
        _require(self.policy in SELECTOR_POLICIES, "selector.policy",
                 f"must be one of {list(SELECTOR_POLICIES)}", self.policy)
        _require(0 <= self.actor_trace < 1, "selector.actor_trace", "must be in [0, 1)",
                 self.actor_trace)
        _require(0 <= self.critic_trace < 1, "selector.critic_trace", "must be in [0, 1)",
                 self.critic_trace)
        _require(self.adult_reward > 0, "selector.adult_reward", "must be > 0", self.adult_reward)
        _require(self.child_reward in CHILD_REWARDS, "selector.child_reward",
                 f"must be one of {list(CHILD_REWARDS)}", self.child_reward)
        _require(self.child_reward_scale >= 0, "selector.child_reward_scale", "must be >= 0",
                 self.child_reward_scale)
        _require(0 < self.progress_fast <= 1, "selector.progress_fast", "must be in (0, 1]",
                 self.progress_fast)
        _require(0 < self.progress_slow < self.progress_fast, "selector.progress_slow",
                 "must be in (0, selector.progress_fast)", self.progress_slow)
        _require(self.predictor_lr >= 0, "selector.predictor_lr", "must be >= 0",
                 self.predictor_lr)
        _require(self.entropy >= 0, "selector.entropy", "must be >= 0", self.entropy)
        _require(self.entropy == 0 or self.policy == "softmax", "selector.entropy",
                 "needs selector.policy = softmax", self.entropy)
        _require(0 <= self.hidden <= 256, "selector.hidden", "must be in [0, 256]",
                 self.hidden)
        _require(self.control in CONTROLS, "selector.control",
                 f"must be one of {list(CONTROLS)}", self.control)
        _require(0 <= self.sub_selectors <= 8, "selector.sub_selectors", "must be in [0, 8]",
                 self.sub_selectors)


# Upper bounds that keep a lifetime's arrays (its learning curves, the childhood's skill
# snapshots) within memory and its counts within 64-bit integers: 1,000 and 2,000 times the
# paper's 100,000 childhood steps per expert and 500,000 adult steps per task.
MAX_CHILD_STEPS = 100_000_000
MAX_ADULT_STEPS = 1_000_000_000
MAX_CURVE_BINS = 1_000_000
MAX_POPULATION = 100_000
MAX_GENERATIONS = 1_000_000


@dataclass(frozen=True)
class LifetimeConfig:
    """Childhood, adulthood and fitness (Sec. III-C, III-D)."""

    childhood_steps_per_expert: int = 100_000  # Sec. III-D: 100,000 steps times the experts
    adulthood_steps_per_task: int = 500_000  # Sec. III-D: 500,000 steps times the tasks
    fitness_window: int = 50_000  # Sec. III-D: successes counted in the last 50,000 steps
    curve_bin: int = 10_000  # learning curves: successes per this many adult steps
    adult_requires_repeat: bool = False  # assumption: adult learning is not restricted to two
    # succeeding choices of one expert (that rule exists for the surprise, Sec. III-C)
    adult_timeout: int = 0  # assumption: adult steps without success after which the robot is
    # put back at the start pose, without reward or learning on that jump; 0 = never (the paper
    # only mentions the return after a success)
    controller: str = "hierarchy"  # "hierarchy": experts and selector (Sec. III-C); "flat": the
    # ECAL 2007 learning-only baseline, one actor-critic (expert 0) learning each task from
    # scratch from the extrinsic reward (needs childhood_steps_per_expert = 0)

    def validate(self) -> None:
        _require(0 <= self.childhood_steps_per_expert <= MAX_CHILD_STEPS,
                 "lifetime.childhood_steps_per_expert", f"must be in [0, {MAX_CHILD_STEPS:,}]",
                 self.childhood_steps_per_expert)
        _require(1 <= self.adulthood_steps_per_task <= MAX_ADULT_STEPS,
                 "lifetime.adulthood_steps_per_task", f"must be in [1, {MAX_ADULT_STEPS:,}]",
                 self.adulthood_steps_per_task)
        _require(1 <= self.fitness_window <= self.adulthood_steps_per_task,
                 "lifetime.fitness_window", "must be in [1, lifetime.adulthood_steps_per_task]",
                 self.fitness_window)
        _require(self.curve_bin >= 1, "lifetime.curve_bin", "must be >= 1", self.curve_bin)
        _require(-(-self.adulthood_steps_per_task // self.curve_bin) <= MAX_CURVE_BINS,
                 "lifetime.curve_bin", f"must be >= lifetime.adulthood_steps_per_task / "
                 f"{MAX_CURVE_BINS:,} (at most {MAX_CURVE_BINS:,} bins of a learning curve)",
                 self.curve_bin)
        _require(0 <= self.adult_timeout <= MAX_ADULT_STEPS, "lifetime.adult_timeout",
                 f"must be in [0, {MAX_ADULT_STEPS:,}]", self.adult_timeout)
        _require(self.controller in CONTROLLERS, "lifetime.controller",
                 f"must be one of {list(CONTROLLERS)}", self.controller)


@dataclass(frozen=True)
class EvolutionConfig:
    """Genetic algorithm over the reinforcer weights (Sec. III-D)."""

    population: int = 50  # Sec. III-D
    generations: int = 50  # Sec. III-D
    parents: int = 10  # Sec. III-D: the best 10 reproduce
    offspring_per_parent: int = 5  # Sec. III-D: 5 offspring each
    mutation_rate: float = 0.1  # Sec. III-D: 10 % of the weights mutate
    mutation_scale: float = 1.0  # Sec. III-D: by adding U[-1, 1]
    genome_init: float = 1.0  # assumption: initial genome weights U[-a, a]
    elitism: int = 0  # assumption: parents copied unchanged into the next generation (off)
    genome: str = "reinforcers"  # what evolves: "reinforcers" (Sec. III-D); the ECAL 2007
    # baselines "actors" (the experts' actors, no childhood) and "actors_and_selectors" (the
    # actors and one adult selector per task, no childhood): evoimrl.genomes
    lifetimes_per_genome: int = 1  # fitness = mean over this many lifetimes, each with its own
    # seed (Sec. III-D: one)

    def validate(self) -> None:
        _require(1 <= self.population <= MAX_POPULATION, "evolution.population",
                 f"must be in [1, {MAX_POPULATION:,}]", self.population)
        _require(1 <= self.generations <= MAX_GENERATIONS, "evolution.generations",
                 f"must be in [1, {MAX_GENERATIONS:,}]", self.generations)
        _require(1 <= self.parents <= self.population, "evolution.parents",
                 "must be in [1, evolution.population]", self.parents)
        # (children beyond the population are not made: more offspring per parent than the
        # population is allowed, and only bounded against 64-bit overflow)
        _require(1 <= self.offspring_per_parent <= MAX_POPULATION,
                 "evolution.offspring_per_parent", f"must be in [1, {MAX_POPULATION:,}]",
                 self.offspring_per_parent)
        _require(0 <= self.mutation_rate <= 1, "evolution.mutation_rate", "must be in [0, 1]",
                 self.mutation_rate)
        _require(self.mutation_scale >= 0, "evolution.mutation_scale", "must be >= 0",
                 self.mutation_scale)
        _require(self.genome_init >= 0, "evolution.genome_init", "must be >= 0",
                 self.genome_init)
        _require(0 <= self.elitism <= self.parents, "evolution.elitism",
                 "must be in [0, evolution.parents]", self.elitism)
        _require(self.genome in GENOMES, "evolution.genome", f"must be one of {list(GENOMES)}",
                 self.genome)
        _require(1 <= self.lifetimes_per_genome <= 64, "evolution.lifetimes_per_genome",
                 "must be in [1, 64]", self.lifetimes_per_genome)
        _require(self.elitism + self.parents * self.offspring_per_parent >= self.population,
                 "evolution.offspring_per_parent",
                 "parents x offspring_per_parent + elitism must be >= population",
                 self.offspring_per_parent)


@dataclass(frozen=True)
class Config:
    """A whole run: world, robot, learners, lifetime and evolution."""

    preset: str = "paper"
    world: WorldConfig = field(default_factory=WorldConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    experts: ExpertConfig = field(default_factory=ExpertConfig)
    selector: SelectorConfig = field(default_factory=SelectorConfig)
    lifetime: LifetimeConfig = field(default_factory=LifetimeConfig)
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)

    def __post_init__(self) -> None:
        for sec in SECTIONS:
            getattr(self, sec).validate()
        _require(-(-self.childhood_steps // self.lifetime.curve_bin) <= MAX_CURVE_BINS,
                 "lifetime.curve_bin", f"must be >= the childhood's steps / {MAX_CURVE_BINS:,} "
                 f"({self.childhood_steps:,} steps: at most {MAX_CURVE_BINS:,} bins of a "
                 "learning curve)", self.lifetime.curve_bin)
        # the floor raster with its border for the retina's reach (world.build_world): the
        # kernel's cell indices are 32-bit (kernels.retina_pattern, kernels.v_retina)
        w, rb = self.world, self.robot
        reach = max(math.hypot(a, b) for a in rb.retina_rows for b in rb.retina_columns)
        pad = max(1, math.ceil((reach - rb.wall_margin + 1.0) / w.raster_resolution)) + 1
        side = math.ceil(w.arena_size / w.raster_resolution) + 2 * pad
        _require(side * side < 2 ** 31, "world.raster_resolution",
                 f"is too fine for the retina's reach of {reach:g} cm: the floor raster with "
                 f"its border would have about {side * side:,} cells, more than 2^31 - 1 "
                 "(use a coarser resolution or retina points nearer the robot)",
                 w.raster_resolution)
        no_childhood = self.lifetime.childhood_steps_per_expert == 0
        _require(self.lifetime.controller == "hierarchy" or no_childhood,
                 "lifetime.childhood_steps_per_expert",
                 "must be 0 with lifetime.controller = flat (it has no childhood)",
                 self.lifetime.childhood_steps_per_expert)
        _require(self.evolution.genome == "reinforcers" or no_childhood,
                 "lifetime.childhood_steps_per_expert",
                 f"must be 0 with evolution.genome = {self.evolution.genome} (no reinforcers, "
                 "no childhood)", self.lifetime.childhood_steps_per_expert)
        _require(self.lifetime.controller == "hierarchy" or self.evolution.genome
                 == "reinforcers", "evolution.genome",
                 "must be reinforcers with lifetime.controller = flat (nothing of it evolves)",
                 self.evolution.genome)
        for name, on in (("experts.max_experts", self.experts.max_experts > 0),
                         ("selector.control", self.selector.control == "persist")):
            value = getattr(getattr(self, name.split(".")[0]), name.split(".")[1])
            _require(not on or self.evolution.genome == "reinforcers", name,
                     f"needs evolution.genome = reinforcers (its genes extend the reinforcers'"
                     f"), got {self.evolution.genome}", value)
            _require(not on or self.lifetime.controller == "hierarchy", name,
                     "needs lifetime.controller = hierarchy", value)
        _require(self.selector.hidden == 0 or (self.lifetime.controller == "hierarchy" and
                                               self.evolution.genome != "actors_and_selectors"),
                 "selector.hidden", "must be 0 with lifetime.controller = flat or "
                 "evolution.genome = actors_and_selectors (evolved 2-layer selectors)",
                 self.selector.hidden)
        _require(self.experts.hidden == 0 or self.lifetime.controller == "hierarchy",
                 "experts.hidden", "must be 0 with lifetime.controller = flat",
                 self.experts.hidden)
        _require(self.experts.hidden == 0 or self.evolution.genome == "reinforcers",
                 "experts.hidden", "needs evolution.genome = reinforcers (evolved actors are "
                 f"2-layer), got {self.evolution.genome}", self.experts.hidden)
        _require(self.selector.control == "step" or not self.lifetime.adult_requires_repeat,
                 "selector.control", "must be step with lifetime.adult_requires_repeat = true",
                 self.selector.control)
        g = self.selector.sub_selectors
        for other, clash in (("lifetime.controller = flat", self.lifetime.controller == "flat"),
                             (f"evolution.genome = {self.evolution.genome}",
                              self.evolution.genome != "reinforcers"),
                             ("experts.max_experts > 0", self.experts.max_experts > 0),
                             ("experts.hidden > 0", self.experts.hidden > 0),
                             ("selector.hidden > 0", self.selector.hidden > 0),
                             ("experts.useless_reinforcers > 0",
                              self.experts.useless_reinforcers > 0),
                             ("lifetime.childhood_steps_per_expert = 0 (untrained "
                              "sub-selectors)", no_childhood)):
            _require(g == 0 or not clash, "selector.sub_selectors",
                     f"must be 0 with {other} (docs/model.md#recursive-hierarchy)", g)

    @property
    def childhood_steps(self) -> int:
        """Sec. III-D: 100,000 steps times the number of experts (with
        ``selector.sub_selectors``: times the experts and sub-selectors, the modules that
        learn in childhood)."""
        return self.lifetime.childhood_steps_per_expert * (self.experts.n_experts
                                                           + self.selector.sub_selectors)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_toml(self) -> str:
        lines = [f'preset = "{self.preset}"']
        for sec in SECTIONS:
            lines.append(f"\n[{sec}]")
            for f in fields(getattr(self, sec)):
                lines.append(f"{f.name} = {_toml_value(getattr(getattr(self, sec), f.name))}")
        return "\n".join(lines) + "\n"


SECTIONS = ("world", "robot", "experts", "selector", "lifetime", "evolution")
_SECTION_TYPES = {
    "world": WorldConfig, "robot": RobotConfig, "experts": ExpertConfig,
    "selector": SelectorConfig, "lifetime": LifetimeConfig, "evolution": EvolutionConfig,
}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    return str(v)


def _coerce(name: str, typ: Any, value: Any) -> Any:
    """Convert a TOML value to the field's type, or raise ConfigError naming the field."""
    origin = typing.get_origin(typ)
    if typ is bool:
        _require(isinstance(value, bool), name, "must be true or false", value)
        return value
    if typ is int:
        _require(isinstance(value, int) and not isinstance(value, bool), name,
                 "must be an integer", value)
        return value
    if typ is float:
        _require(isinstance(value, (int, float)) and not isinstance(value, bool), name,
                 "must be a number", value)
        _require(math.isfinite(float(value)), name, "must be finite", value)
        return float(value)
    if typ is str:
        _require(isinstance(value, str), name, "must be a string", value)
        return value
    if origin is tuple:
        _require(isinstance(value, (list, tuple)), name, "must be a list of numbers", value)
        return tuple(_coerce(name, float, v) for v in value)
    raise ConfigError(f"{name}: unsupported type {typ!r}")


def _apply(cfg: Config, updates: dict[str, Any], source: str) -> Config:
    unknown_top = set(updates) - set(SECTIONS) - {"preset"}
    if unknown_top:
        key = sorted(unknown_top)[0]
        raise ConfigError(f"{key}: unknown section in {source}; allowed: {', '.join(SECTIONS)}")
    new_sections = {}
    for sec, vals in updates.items():
        if sec == "preset":
            continue
        if not isinstance(vals, dict):
            raise ConfigError(f"{sec}: must be a table of key = value in {source}")
        section = getattr(cfg, sec)
        ftypes = typing.get_type_hints(type(section))
        for key in vals:
            if key not in ftypes:
                raise ConfigError(f"{sec}.{key}: unknown key in {source}; allowed: "
                                  f"{', '.join(sorted(ftypes))}")
        coerced = {k: _coerce(f"{sec}.{k}", ftypes[k], v) for k, v in vals.items()}
        new_sections[sec] = replace(section, **coerced)
    return replace(cfg, **new_sections)


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value in TOML syntax; bare words are strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected section.key=value")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if key.count(".") != 1:
        raise ConfigError(f"{key}: expected section.key (sections: {', '.join(SECTIONS)})")
    sec, name = key.split(".")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return sec, name, value


def load_config(preset: str = "paper", config_file: str | Path | None = None,
                overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Build a Config: preset, then the TOML file, then ``section.key=value`` overrides."""
    cfg = _apply(Config(preset=preset), preset_updates(preset), f"preset {preset!r}")
    if config_file is not None:
        path = Path(config_file)
        if path.exists() and not path.is_file() and not path.is_dir():  # /dev/zero, a FIFO
            raise ConfigError(f"--config {path}: not a regular file; expected a TOML file")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"--config {path}: file not found") from None
        except IsADirectoryError:
            raise ConfigError(f"--config {path}: is a directory; expected a TOML file") from None
        except UnicodeDecodeError:
            raise ConfigError(f"--config {path}: not UTF-8 text; expected a TOML file of "
                              "[section] key = value") from None
        except OSError as e:
            raise ConfigError(f"--config {path}: cannot be read ({e.strerror})") from None
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"--config {path}: not valid TOML ({e})") from None
        if "preset" in data and (not isinstance(data["preset"], str)
                                 or data["preset"] not in PRESETS):
            raise ConfigError(f"preset: must be one of {', '.join(PRESETS)}, got "
                              f"{data['preset']!r} in --config {path}")
        if "preset" in data and data["preset"] != preset:
            cfg = _apply(Config(preset=data["preset"]), preset_updates(str(data["preset"])),
                         f"preset {data['preset']!r}")
        cfg = _apply(cfg, data, str(path))
    if overrides:
        upd: dict[str, Any] = {}
        for text in overrides:
            sec, name, value = parse_override(text)
            upd.setdefault(sec, {})[name] = value
        cfg = _apply(cfg, upd, "--set")
    return cfg


def config_from_dict(data: dict[str, Any]) -> Config:
    """Rebuild a Config from :meth:`Config.to_dict` output (e.g. a run's saved config)."""
    return _apply(Config(preset=str(data.get("preset", "paper"))), data, "saved config")
