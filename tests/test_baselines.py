"""The ECAL 2007 baselines as lifetimes: the flat actor-critic (``lifetime.controller =
flat``) and evolved actors / selectors (``evolution.genome``), kernel against reference."""

import numpy as np
import pytest

from evoimrl.config import ConfigError, load_config
from evoimrl.genomes import genome_parts, genome_shape, handcoded_genome, random_genome
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.reference import reference_lifetime
from evoimrl.lifetime.run import run_lifetime

SHORT = ["lifetime.childhood_steps_per_expert=0", "lifetime.adulthood_steps_per_task=900",
         "lifetime.fitness_window=300", "lifetime.curve_bin=100"]


def _same_trajectory(fast, ref):
    ft, rt = fast.trace, ref["trace"]
    assert ft.shape == rt.shape
    np.testing.assert_array_equal(ft[:, K.T_EXPERT], rt[:, K.T_EXPERT])
    np.testing.assert_allclose(ft[:, [K.T_X, K.T_Y, K.T_HEADING]],
                               rt[:, [K.T_X, K.T_Y, K.T_HEADING]], atol=1e-9)
    np.testing.assert_array_equal(ft[:, K.T_SUCCESS], rt[:, K.T_SUCCESS])
    np.testing.assert_array_equal(fast.successes, ref["successes"])


@pytest.mark.parametrize("preset,extra", [("paper", []), ("literal", []),
                                          ("paper", ["lifetime.adult_timeout=40",
                                                     "robot.sensor_noise=0.05"])])
def test_flat_actor_critic_matches_reference(preset, extra):
    cfg = load_config(preset, overrides=[*SHORT, "lifetime.controller=flat", *extra])
    genome = handcoded_genome(cfg)  # unused: the flat controller has no reinforcers
    fast = run_lifetime(cfg, genome, seed=5, trace_every=1)
    ref = reference_lifetime(cfg, genome, seed=5)
    _same_trajectory(fast, ref)
    np.testing.assert_allclose(fast.actors, ref["final_actors"], atol=1e-9)
    np.testing.assert_allclose(fast.evaluators, ref["final_evaluators"], atol=1e-9)
    # only expert 0 acts, and it learned: the same life without learning ends elsewhere
    assert set(np.unique(fast.trace[:, K.T_EXPERT])) == {0.0}
    frozen = run_lifetime(load_config(preset, overrides=[
        *SHORT, "lifetime.controller=flat", *extra, "experts.lr_actor=0",
        "experts.lr_critic=0"]), genome, seed=5)
    assert np.abs(fast.evaluators[0] - frozen.evaluators[0]).max() > 1e-4
    assert np.ptp(fast.trace[:, K.T_X]) > 5.0


def test_evolved_actors_are_the_lifes_experts():
    """evolution.genome = actors: the genome's rows are the experts' actors; the life equals
    the same life with those actors given and no childhood."""
    cfg = load_config("paper", overrides=[*SHORT, "evolution.genome=actors"])
    assert genome_shape(cfg) == (6, 37)
    g = random_genome(cfg, np.random.default_rng(3))
    _, actors, selectors = genome_parts(cfg, g)
    assert selectors is None
    np.testing.assert_array_equal(actors[1, 0], g[2])
    np.testing.assert_array_equal(actors[1, 1], g[3])
    fast = run_lifetime(cfg, g, seed=9, trace_every=1)
    plain = load_config("paper", overrides=SHORT)
    given = run_lifetime(plain, handcoded_genome(plain), seed=9, trace_every=1, actors=actors)
    np.testing.assert_array_equal(fast.trace, given.trace)
    np.testing.assert_array_equal(fast.successes, given.successes)
    _same_trajectory(fast, reference_lifetime(cfg, g, seed=9))


@pytest.mark.parametrize("learn", [False, True])
def test_evolved_selectors_start_each_task(learn):
    over = [*SHORT, "evolution.genome=actors_and_selectors"]
    if not learn:
        over += ["selector.lr_actor=0", "selector.lr_critic=0"]
    cfg = load_config("paper", overrides=over)
    n_tasks = 6
    assert genome_shape(cfg) == ((2 + n_tasks) * 3, 37)
    g = random_genome(cfg, np.random.default_rng(4)) * 3.0
    _, _, selectors = genome_parts(cfg, g)
    np.testing.assert_array_equal(selectors[2, 1], g[6 + 2 * 3 + 1])
    fast = run_lifetime(cfg, g, seed=2, trace_every=1)
    ref = reference_lifetime(cfg, g, seed=2)
    _same_trajectory(fast, ref)
    np.testing.assert_allclose(fast.selector, ref["selector"], atol=1e-9)
    if learn:
        assert np.abs(fast.selector - selectors[-1]).max() > 1e-6
    else:  # no learning: the last task's selector is the genome's
        np.testing.assert_array_equal(fast.selector, selectors[-1])


@pytest.mark.parametrize("overrides,field", [
    (["lifetime.controller=flat"], "lifetime.childhood_steps_per_expert"),
    (["evolution.genome=actors"], "lifetime.childhood_steps_per_expert"),
    (["evolution.genome=actors_and_selectors"], "lifetime.childhood_steps_per_expert"),
    (["lifetime.controller=flat", "lifetime.childhood_steps_per_expert=0",
      "evolution.genome=actors"], "evolution.genome"),
    (["lifetime.controller=tree"], "lifetime.controller"),
    (["evolution.genome=brains"], "evolution.genome"),
    (["evolution.lifetimes_per_genome=0"], "evolution.lifetimes_per_genome"),
])
def test_bad_baseline_settings_name_the_field(overrides, field):
    with pytest.raises(ConfigError, match=f"^{field}"):
        load_config("paper", overrides=overrides)


def test_a_genome_of_the_wrong_kind_is_refused():
    cfg = load_config("paper", overrides=[*SHORT, "evolution.genome=actors"])
    with pytest.raises(ConfigError, match="evolution.genome = actors"):
        run_lifetime(cfg, np.zeros((3, 37)), seed=1)
    with pytest.raises(ConfigError, match="hand-coded"):
        handcoded_genome(cfg)
