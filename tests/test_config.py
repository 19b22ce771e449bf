"""Configuration: paper defaults, derived values, presets, overrides and rejected input."""

from pathlib import Path

import pytest

from evoimrl.config import Config, ConfigError, config_from_dict, load_config

BAD = Path(__file__).parent / "bad_configs"


def test_defaults_are_the_papers_values(literal):
    assert literal.experts.n_experts == 3
    assert literal.experts.discount == 0.9 and literal.experts.lr_actor == 0.009
    assert literal.selector.discount == 0.99 and literal.selector.lr_actor == 0.05
    assert literal.experts.noise_start == 0.3 and literal.experts.noise_end == 0.0
    assert literal.lifetime.fitness_window == 50_000
    assert literal.evolution.population == 50 and literal.evolution.parents == 10
    assert literal.robot.max_turn_deg == 30.0 and literal.robot.max_speed == 2.0
    assert literal.robot.n_inputs == 36


def test_derived_values_are_computed(literal):
    assert literal.childhood_steps == 300_000  # 100,000 x 3 experts
    from evoimrl.genomes import genome_shape

    assert genome_shape(literal) == (3, 37)
    six = load_config("literal", overrides=["experts.n_experts=6"])
    assert six.childhood_steps == 600_000 and genome_shape(six) == (6, 37)
    assert literal.robot.wall_margin == 15.0


def test_literal_preset_changes_nothing():
    assert load_config("literal").to_dict() == {**Config().to_dict(), "preset": "literal"}


@pytest.mark.parametrize("preset", ["paper", "literal", "quick", "smoke"])
def test_presets_load_and_round_trip_through_toml(preset, tmp_path):
    cfg = load_config(preset)
    f = tmp_path / "c.toml"
    f.write_text(cfg.to_toml())
    assert load_config(preset, f).to_dict() == cfg.to_dict()
    assert config_from_dict(cfg.to_dict()).to_dict() == cfg.to_dict()


def test_overrides_apply_in_order_and_keep_types():
    cfg = load_config("paper", overrides=["experts.lr_actor=0.02", "world.floor=squares",
                                          "world.tasks=squares4", "selector.discount=0.95",
                                          "robot.retina_rows=[16, 20]"])
    assert cfg.experts.lr_actor == 0.02 and cfg.world.floor == "squares"
    assert cfg.robot.retina_rows == (16.0, 20.0)
    assert load_config("paper", overrides=["experts.lr_actor=1"]).experts.lr_actor == 1.0


@pytest.mark.parametrize("override,field", [
    ("experts.lr_actor=abc", "experts.lr_actor"),
    ("experts.n_experts=2.5", "experts.n_experts"),
    ("experts.n_experts=0", "experts.n_experts"),
    ("evolution.mutation_rate=1.5", "evolution.mutation_rate"),
    ("evolution.parents=60", "evolution.parents"),
    ("evolution.population=0", "evolution.population"),
    ("world.floor=moon", "world.floor"),
    ("selector.policy=greedy", "selector.policy"),
    ("lifetime.fitness_window=0", "lifetime.fitness_window"),
    ("lifetime.adult_requires_repeat=1", "lifetime.adult_requires_repeat"),
    ("experts.nope=1", "experts.nope"),
    ("nosection.x=1", "nosection"),
    ("lr_actor=1", "lr_actor"),
    ("experts.lr_actor", "experts.lr_actor"),
    ("selector.child_reward=novelty", "selector.child_reward"),
    ("selector.progress_slow=0.5", "selector.progress_slow"),  # must be below progress_fast
    ("selector.progress_fast=0", "selector.progress_fast"),
    ("selector.predictor_lr=-1", "selector.predictor_lr"),
    ("selector.childhood_traces=2", "selector.childhood_traces"),
    ("experts.useless_reinforcers=4", "experts.useless_reinforcers"),  # more than the experts
    ("experts.useless_kind=noisy", "experts.useless_kind"),
    ("world.noise_region_mode=sometimes", "world.noise_region_mode"),
])
def test_bad_overrides_name_the_field(override, field):
    with pytest.raises(ConfigError) as e:
        load_config("paper", overrides=[override])
    msg = str(e.value)
    assert field in msg and "\n" not in msg


def test_unknown_preset_lists_the_allowed_ones():
    with pytest.raises(ConfigError, match="paper, literal, quick, smoke"):
        load_config("fast")


@pytest.mark.parametrize("path", sorted(BAD.glob("*.toml")), ids=lambda p: p.stem)
def test_bad_config_files_are_rejected(path):
    expected = path.read_text().splitlines()[0].lstrip("# ").strip()
    with pytest.raises(ConfigError, match=expected):
        load_config("paper", path)


def test_missing_config_file():
    with pytest.raises(ConfigError, match="file not found"):
        load_config("paper", "/nonexistent/x.toml")


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[1] / "configs").glob("*.toml")))
def test_every_bundled_config_file_loads(path):
    cfg = load_config("paper", config_file=path)
    assert cfg != load_config("paper")  # it changes something


def test_more_offspring_per_parent_than_the_population_is_allowed():
    """The GA stops making children when the population is full: a small population with the
    paper's 5 offspring per parent stays valid (only 64-bit overflow is bounded)."""
    cfg = load_config("paper", overrides=["evolution.population=4", "evolution.parents=2"])
    assert cfg.evolution.offspring_per_parent == 5 > cfg.evolution.population
    with pytest.raises(ConfigError, match="evolution.offspring_per_parent"):
        load_config("paper", overrides=["evolution.offspring_per_parent=100000000000"])
