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


class ConfigError(ValueError):
    """A configuration value, key or file is invalid. The message names the field."""


def _require(cond: bool, name: str, msg: str, value: Any) -> None:
    if not cond:
        raise ConfigError(f"{name}: {msg}, got {value!r}")


MAX_RASTER_SIDE = 10_000  # cells: a 100 MB floor raster (the paper preset's is 960)
MAX_RETINA_REACH = 1_000.0  # cm from the robot's centre (the paper's retina: 21 cm)


@dataclass(frozen=True)
class WorldConfig:
    """Arena, floor texture and tasks (Sec. III-B, Fig. 1)."""

    floor: str = "hexagon"  # Sec. III-B: hexagon texture; other floors: see world/floor.py
    tasks: str = "star6"  # Fig. 1: six tasks; assumption: zigzags through the centre (SPEC §1)
    arena_size: float = 240.0  # assumption: square arena side, cm
    cell_side: float = 40.0  # assumption: hexagon (or square/triangle) side, cm
    trail_width: float = 6.0  # assumption: cm; at 6 cm no retina point sits on a trail edge
    raster_resolution: float = 0.25  # assumption: cm per floor raster cell
    target_radius: float = 10.0  # assumption: success when the centre is this close, cm
    noise_region: tuple[float, ...] = ()
    # assumption (SPEC §10): optional (x0, y0, x1, y1) rectangle of random colours; empty = none
    noise_region_seed: int = 0  # assumption: seed of the random colours (part of the world)
    noise_region_density: float = 0.3  # assumption: fraction of random cells lit in that region
    noise_region_cell: float = 4.0  # assumption: side of one random-colour cell, cm

    def validate(self) -> None:
        from evoimrl.world.floor import FLOORS
        from evoimrl.world.tasks import TASK_SETS

        _require(self.floor in FLOORS, "world.floor", f"must be one of {sorted(FLOORS)}",
                 self.floor)
        _require(self.tasks in TASK_SETS, "world.tasks", f"must be one of {sorted(TASK_SETS)}",
                 self.tasks)
        _require(self.arena_size >= 60, "world.arena_size", "must be >= 60 (cm)", self.arena_size)
        _require(self.cell_side > 0, "world.cell_side", "must be > 0 (cm)", self.cell_side)
        _require(0 < self.trail_width < self.cell_side, "world.trail_width",
                 "must be in (0, world.cell_side)", self.trail_width)
        _require(0 < self.raster_resolution <= 1, "world.raster_resolution",
                 "must be in (0, 1] (cm)", self.raster_resolution)
        _require(self.target_radius > 0, "world.target_radius", "must be > 0 (cm)",
                 self.target_radius)
        # the floor raster has (arena_size / raster_resolution)^2 cells, one byte each
        _require(self.arena_size / self.raster_resolution <= MAX_RASTER_SIDE,
                 "world.arena_size / world.raster_resolution",
                 f"must be <= {MAX_RASTER_SIDE:,} (cells a side of the floor raster)",
                 (self.arena_size, self.raster_resolution))
        _require(len(self.noise_region) in (0, 4), "world.noise_region",
                 "must be [] or [x0, y0, x1, y1]", self.noise_region)
        if self.noise_region:
            x0, y0, x1, y1 = self.noise_region
            _require(0 <= x0 < x1 <= self.arena_size and 0 <= y0 < y1 <= self.arena_size,
                     "world.noise_region", "must be [x0, y0, x1, y1] with 0 <= x0 < x1 <= "
                     "world.arena_size and 0 <= y0 < y1 <= world.arena_size (cm)",
                     self.noise_region)
        _require(0 <= self.noise_region_density <= 1, "world.noise_region_density",
                 "must be in [0, 1]", self.noise_region_density)
        _require(self.noise_region_cell > 0, "world.noise_region_cell", "must be > 0",
                 self.noise_region_cell)


@dataclass(frozen=True)
class RobotConfig:
    """Body, retina and motor of the wheelchair robot (Sec. III-A)."""

    diameter: float = 30.0  # Sec. III-A: 30 cm
    max_turn_deg: float = 30.0  # Sec. III-A: orientation change in [-30, +30] degrees
    max_speed: float = 2.0  # Sec. III-A: translation in [0, 2] cm per step
    retina_rows: tuple[float, ...] = (17.0, 21.0)  # assumption: cm ahead of the centre, near first
    retina_columns: tuple[float, ...] = (10.0, 6.0, 2.0, -2.0, -6.0, -10.0)
    # assumption: lateral offsets, cm, positive = left; Sec. III-A: 6 x 2 points, 24 x 8 cm patch
    sensor_noise: float = 0.0  # assumption: probability that a receptor reads flipped (off)
    motor_noise_turn_deg: float = 0.0  # assumption: std of Gaussian noise on the turn (off)
    motor_noise_speed: float = 0.0  # assumption: std of Gaussian noise on translation, cm (off)

    @property
    def wall_margin(self) -> float:
        """A step that would bring the centre closer than this to a wall does not translate."""
        return self.diameter / 2.0

    @property
    def n_points(self) -> int:
        return len(self.retina_rows) * len(self.retina_columns)

    @property
    def n_inputs(self) -> int:
        """Binary inputs: R, G, B receptors per sampling point (36 for the paper)."""
        return 3 * self.n_points

    def validate(self) -> None:
        _require(self.diameter > 0, "robot.diameter", "must be > 0 (cm)", self.diameter)
        _require(0 < self.max_turn_deg <= 180, "robot.max_turn_deg", "must be in (0, 180]",
                 self.max_turn_deg)
        _require(self.max_speed > 0, "robot.max_speed", "must be > 0 (cm/step)", self.max_speed)
        _require(len(self.retina_rows) >= 1, "robot.retina_rows", "must list >= 1 distance",
                 self.retina_rows)
        _require(len(self.retina_columns) >= 1, "robot.retina_columns",
                 "must list >= 1 offset", self.retina_columns)
        # the floor raster is padded by the retina's reach: keep it within an arena's size
        _require(all(abs(v) <= MAX_RETINA_REACH for v in self.retina_rows), "robot.retina_rows",
                 f"must be distances within +-{MAX_RETINA_REACH:g} cm", self.retina_rows)
        _require(all(abs(v) <= MAX_RETINA_REACH for v in self.retina_columns),
                 "robot.retina_columns", f"must be offsets within +-{MAX_RETINA_REACH:g} cm",
                 self.retina_columns)
        _require(0 <= self.sensor_noise <= 0.5, "robot.sensor_noise", "must be in [0, 0.5]",
                 self.sensor_noise)
        _require(self.motor_noise_turn_deg >= 0, "robot.motor_noise_turn_deg", "must be >= 0",
                 self.motor_noise_turn_deg)
        _require(self.motor_noise_speed >= 0, "robot.motor_noise_speed", "must be >= 0",
                 self.motor_noise_speed)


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


ACTOR_RULES = {"literal": 0, "gaussian": 1}
SELECTOR_POLICIES = {"literal": 0, "softmax": 1}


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
    child_reward_scale: float = 1.0  # multiplier on the expert surprise used as reward
    entropy: float = 0.0  # assumption (exploration): entropy-bonus weight of the softmax actor,
    # U_j += lr_actor * entropy * dH/dz_j * x~ each learning step; 0 = none (literal)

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
        _require(self.child_reward_scale >= 0, "selector.child_reward_scale", "must be >= 0",
                 self.child_reward_scale)
        _require(self.entropy >= 0, "selector.entropy", "must be >= 0", self.entropy)
        _require(self.entropy == 0 or self.policy == "softmax", "selector.entropy",
                 "needs selector.policy = softmax", self.entropy)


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

    def validate(self) -> None:
        _require(self.childhood_steps_per_expert >= 0, "lifetime.childhood_steps_per_expert",
                 "must be >= 0", self.childhood_steps_per_expert)
        _require(self.adulthood_steps_per_task >= 1, "lifetime.adulthood_steps_per_task",
                 "must be >= 1", self.adulthood_steps_per_task)
        _require(1 <= self.fitness_window <= self.adulthood_steps_per_task,
                 "lifetime.fitness_window", "must be in [1, lifetime.adulthood_steps_per_task]",
                 self.fitness_window)
        _require(self.curve_bin >= 1, "lifetime.curve_bin", "must be >= 1", self.curve_bin)
        _require(self.adult_timeout >= 0, "lifetime.adult_timeout", "must be >= 0",
                 self.adult_timeout)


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

    def validate(self) -> None:
        _require(self.population >= 1, "evolution.population", "must be >= 1", self.population)
        _require(self.generations >= 1, "evolution.generations", "must be >= 1",
                 self.generations)
        _require(1 <= self.parents <= self.population, "evolution.parents",
                 "must be in [1, evolution.population]", self.parents)
        _require(self.offspring_per_parent >= 1, "evolution.offspring_per_parent",
                 "must be >= 1", self.offspring_per_parent)
        _require(0 <= self.mutation_rate <= 1, "evolution.mutation_rate", "must be in [0, 1]",
                 self.mutation_rate)
        _require(self.mutation_scale >= 0, "evolution.mutation_scale", "must be >= 0",
                 self.mutation_scale)
        _require(self.genome_init >= 0, "evolution.genome_init", "must be >= 0",
                 self.genome_init)
        _require(0 <= self.elitism <= self.parents, "evolution.elitism",
                 "must be in [0, evolution.parents]", self.elitism)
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

    @property
    def childhood_steps(self) -> int:
        """Sec. III-D: 100,000 steps times the number of experts."""
        return self.lifetime.childhood_steps_per_expert * self.experts.n_experts

    @property
    def genome_size(self) -> int:
        """Reinforcer weights: one (inputs + bias) vector per expert."""
        return self.experts.n_experts * (self.robot.n_inputs + 1)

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


PRESETS: dict[str, dict[str, Any]] = {}


def _register_presets() -> None:
    # paper: the default; the literal reading plus the documented deviations of
    # evoimrl.presets.PAPER_DEVIATIONS (docs/model.md gives each one's reason and effect)
    PRESETS["paper"] = {}
    # literal: the paper's reading, rule for rule (SPEC sections 1-7)
    PRESETS["literal"] = {}
    PRESETS["quick"] = {
        "lifetime": {"childhood_steps_per_expert": 20_000, "adulthood_steps_per_task": 100_000,
                     "fitness_window": 10_000},
        "evolution": {"population": 20, "generations": 10, "parents": 4},
    }
    PRESETS["smoke"] = {
        "lifetime": {"childhood_steps_per_expert": 1_000, "adulthood_steps_per_task": 2_000,
                     "fitness_window": 1_000, "curve_bin": 500},
        "evolution": {"population": 6, "generations": 3, "parents": 2, "offspring_per_parent": 3},
    }


_register_presets()


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for k, v in extra.items():
        if isinstance(v, dict):
            out.setdefault(k, {}).update(v)
        else:
            out[k] = v
    return out


def preset_updates(name: str) -> dict[str, Any]:
    """The updates a preset applies to the default fields. ``quick`` and ``smoke`` build on
    ``paper``."""
    from evoimrl.presets import PAPER_DEVIATIONS

    if name not in PRESETS:
        raise ConfigError(f"preset: must be one of {', '.join(PRESETS)}, got {name!r}")
    if name == "literal":
        return {}
    return _merge(PAPER_DEVIATIONS, PRESETS[name])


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
