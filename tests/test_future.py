"""Beyond the paper (docs/model.md#beyond-the-paper): prolonged control (``selector.control =
persist``), an evolved number of experts (``experts.max_experts``), a selector with a hidden
layer (``selector.hidden``) and experts with one (``experts.hidden``), kernel against the
readable reference, and each reduced to the paper's rule where it should be."""

import numpy as np
import pytest

from evoimrl.config import ConfigError, load_config
from evoimrl.genomes import (
    existing_experts,
    expert_genes,
    gene,
    genome_shape,
    handcoded_genome,
    random_genome,
    realise,
    termination,
)
from evoimrl.learners.expert import linear_follower
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.reference import reference_lifetime
from evoimrl.lifetime.run import run_lifetime, run_lifetimes

SHORT = ["lifetime.childhood_steps_per_expert=700", "lifetime.adulthood_steps_per_task=600",
         "lifetime.fitness_window=300", "lifetime.curve_bin=100"]
PERSIST = ["selector.control=persist"]

VARIANTS = {  # (preset, overrides, termination gene or None for the random genome's)
    "paper": ("paper", [], None),
    "literal": ("literal", [], None),
    "paper-long-options": ("paper", [], -3.0),
    "paper-childhood-traces": ("paper", ["selector.childhood_traces=true"], -1.0),
    "literal-traces-softmax": ("literal", ["selector.policy=softmax", "selector.actor_trace=0.9",
                                           "selector.critic_trace=0.5"], -2.0),
    "paper-competence-progress": ("paper", ["selector.child_reward=competence_progress",
                                            "selector.progress_fast=0.2",
                                            "selector.progress_slow=0.02"], -1.5),
    "paper-no-child-reward": ("paper", ["selector.child_reward=none"], -2.0),
}


def _persist_genome(cfg, gene_value, seed=7):
    g = random_genome(cfg, np.random.default_rng(seed))
    if gene_value is not None:
        g[:, -1] = gene_value
    return g


def _assert_same_life(fast, ref):
    ft, rt = fast.trace, ref["trace"]
    assert ft.shape == rt.shape
    np.testing.assert_array_equal(ft[:, K.T_EXPERT], rt[:, K.T_EXPERT])
    np.testing.assert_allclose(ft[:, [K.T_X, K.T_Y, K.T_HEADING]],
                               rt[:, [K.T_X, K.T_Y, K.T_HEADING]], atol=1e-9)
    np.testing.assert_allclose(ft[:, K.T_SURPRISE], rt[:, K.T_SURPRISE], atol=1e-9,
                               equal_nan=True)
    np.testing.assert_array_equal(ft[:, K.T_SUCCESS], rt[:, K.T_SUCCESS])
    np.testing.assert_allclose(fast.actors, ref["actors"], atol=1e-9)
    np.testing.assert_allclose(fast.evaluators, ref["evaluators"], atol=1e-9)
    np.testing.assert_allclose(fast.selector, ref["selector"], atol=1e-9)
    np.testing.assert_array_equal(fast.successes, ref["successes"])
    np.testing.assert_array_equal(fast.decisions, ref["decisions"])


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_persist_kernel_matches_reference_step_by_step(variant):
    preset, overrides, value = VARIANTS[variant]
    cfg = load_config(preset, overrides=SHORT + PERSIST + overrides)
    genome = _persist_genome(cfg, value)
    fast = run_lifetime(cfg, genome, seed=11, trace_every=1)
    _assert_same_life(fast, reference_lifetime(cfg, genome, seed=11))
    # not vacuous: options last more than one step, and the selector learned
    child = fast.decisions[-1, 0]
    assert 0 < child < cfg.childhood_steps
    assert fast.decisions[:-1, 0].sum() < 6 * cfg.lifetime.adulthood_steps_per_task
    runs = np.diff(fast.trace[:, K.T_EXPERT]) == 0
    assert runs.mean() > 0.4


@pytest.mark.parametrize("preset", ["paper", "literal"])
def test_persist_reaching_targets_matches_reference(preset):
    """Followers reach targets: the option's return ends at a success (terminal value)."""
    cfg = load_config(preset, overrides=[
        "lifetime.childhood_steps_per_expert=300", "lifetime.adulthood_steps_per_task=1500",
        "lifetime.fitness_window=750", "lifetime.curve_bin=100", *PERSIST])
    followers = np.stack([linear_follower(cfg, k % 3) for k in range(3)])
    genome = handcoded_genome(cfg)
    genome[:, -1] = -2.0
    fast = run_lifetime(cfg, genome, seed=11, trace_every=1, actors=followers)
    ref = reference_lifetime(cfg, genome, seed=11, actors=followers)
    _assert_same_life(fast, ref)
    assert fast.decisions[:-1, 1].sum() >= 5  # returns to the start (successes, timeouts)


@pytest.mark.parametrize("preset", ["paper", "literal"])
def test_persist_with_certain_termination_is_the_papers_step_rule(preset):
    """beta = 1 draws nothing and learns at every step: the life is the step rule's, bit for
    bit (the same kernel paths would otherwise differ)."""
    cfg_step = load_config(preset, overrides=SHORT)
    cfg = load_config(preset, overrides=SHORT + PERSIST)
    genome = _persist_genome(cfg, 1e3)
    assert np.all(termination(cfg, genome) == 1.0)
    a = run_lifetime(cfg, genome, seed=5, trace_every=1)
    b = run_lifetime(cfg_step, genome[:, :-1], seed=5, trace_every=1)
    np.testing.assert_array_equal(a.trace, b.trace)
    np.testing.assert_array_equal(a.selector, b.selector)
    np.testing.assert_array_equal(a.actors, b.actors)
    np.testing.assert_array_equal(a.decisions, b.decisions)


def test_decisions_per_trial():
    cfg = load_config("paper", overrides=SHORT + PERSIST)
    step = load_config("paper", overrides=SHORT)
    g = _persist_genome(cfg, -3.0)
    long = run_lifetime(cfg, g, seed=3)
    every = run_lifetime(step, g[:, :-1], seed=3)
    # a choice every step: the choices are the steps
    assert every.decisions[:-1, 0].tolist() == [600.0] * 6
    assert every.decisions[-1, 0] == step.childhood_steps
    assert every.decisions_per_trial() == pytest.approx(
        3600 / (every.decisions[:-1, 1] + 1).sum())
    # beta = sigmoid(-3) = 0.047: about 21 steps per choice
    per_choice = 3600 / long.decisions[:-1, 0].sum()
    assert 12 < per_choice < 35
    assert long.to_dict()["decisions_per_trial"] == long.decisions_per_trial()


def test_genome_genes_and_shapes():
    cfg = load_config("smoke", overrides=PERSIST + ["experts.max_experts=5"])
    assert expert_genes(cfg) == ("exists", "termination")
    assert genome_shape(cfg) == (5, cfg.robot.n_inputs + 3)
    h = handcoded_genome(cfg)
    np.testing.assert_array_equal(gene(cfg, h, "exists"), [1, 1, 1, -1, -1])
    np.testing.assert_array_equal(gene(cfg, h, "termination"), [-3.0] * 5)
    assert existing_experts(cfg, h).tolist() == [0, 1, 2]
    sub_cfg, sub = realise(cfg, h)
    assert sub_cfg.experts.n_experts == 3 and sub_cfg.experts.max_experts == 0
    assert sub.shape == (3, cfg.robot.n_inputs + 2)
    assert expert_genes(sub_cfg) == ("termination",)
    # no exists gene > 0: the expert with the largest one lives
    h[:, cfg.robot.n_inputs + 1] = [-0.5, -0.1, -2, -3, -0.2]
    assert existing_experts(cfg, h).tolist() == [1]
    assert expert_genes(load_config("smoke")) == ()


def test_an_evolved_number_of_experts_lives_the_experts_that_exist():
    """A genome of 6 experts of which 0, 2, 3 exist lives exactly as the 3-expert genome of
    those rows, bit for bit, alone or in a batch; the result names them. (3 and 6 experts:
    numbers the other tests compile for too.)"""
    cfg = load_config("paper", overrides=SHORT + ["experts.max_experts=6"])
    g = random_genome(cfg, np.random.default_rng(2))
    g[:, -1] = [0.5, -0.5, 0.1, 0.9, -1.0, -0.2]
    three = load_config("paper", overrides=SHORT)
    a = run_lifetime(cfg, g, seed=9, trace_every=1)
    b = run_lifetime(three, g[[0, 2, 3], :-1], seed=9, trace_every=1)
    assert a.experts == (0, 2, 3) and b.experts == (0, 1, 2)
    np.testing.assert_array_equal(a.trace, b.trace)
    np.testing.assert_array_equal(a.actors, b.actors)
    assert a.fitness == b.fitness
    ref = reference_lifetime(cfg, g, seed=9)
    np.testing.assert_array_equal(ref["trace"][:, K.T_EXPERT], a.trace[:, K.T_EXPERT])
    g6 = g.copy()
    g6[:, -1] = 1.0  # all six exist
    batch = run_lifetimes(cfg, [g6, g, g6], [1, 9, 1])
    assert batch[1].fitness == a.fitness and batch[1].experts == (0, 2, 3)
    assert batch[0].experts == (0, 1, 2, 3, 4, 5)
    assert batch[0].actors.shape[0] == 6 and batch[1].actors.shape[0] == 3
    np.testing.assert_array_equal(batch[0].actors, batch[2].actors)


@pytest.mark.parametrize("overrides, field", [
    (["selector.control=options"], "selector.control"),
    (["experts.max_experts=2"], "experts.max_experts"),
    (["experts.max_experts=33"], "experts.max_experts"),
    (["experts.max_experts=6", "experts.n_experts=6", "experts.useless_reinforcers=2"],
     "experts.max_experts"),
    (["selector.control=persist", "lifetime.adult_requires_repeat=true"], "selector.control"),
    (["selector.control=persist", "lifetime.controller=flat",
      "lifetime.childhood_steps_per_expert=0"], "selector.control"),
    (["experts.max_experts=4", "evolution.genome=actors",
      "lifetime.childhood_steps_per_expert=0"], "experts.max_experts"),
    (["selector.hidden=300"], "selector.hidden"),
    (["selector.hidden=4", "lifetime.controller=flat", "lifetime.childhood_steps_per_expert=0"],
     "selector.hidden"),
    (["selector.hidden=4", "evolution.genome=actors_and_selectors",
      "lifetime.childhood_steps_per_expert=0"], "selector.hidden"),
    (["experts.hidden=300"], "experts.hidden"),
    (["experts.hidden=-1"], "experts.hidden"),
    (["experts.hidden=4", "lifetime.controller=flat", "lifetime.childhood_steps_per_expert=0"],
     "experts.hidden"),
    (["experts.hidden=4", "evolution.genome=actors", "lifetime.childhood_steps_per_expert=0"],
     "experts.hidden"),
])
def test_bad_values_name_the_field(overrides, field):
    with pytest.raises(ConfigError, match=field):
        load_config("smoke", overrides=overrides)


def test_a_genome_without_its_genes_is_refused():
    cfg = load_config("smoke", overrides=PERSIST)
    with pytest.raises(ConfigError, match="termination"):
        run_lifetime(cfg, np.zeros((3, cfg.robot.n_inputs + 1)))


def test_gene_columns_of_a_final_population():
    """The study's columns for the genes: living experts of the best and on average, and the
    best genome's mean steps per choice 1 / beta over its living experts."""
    from evoimrl.studies.run import gene_columns

    cfg = load_config("smoke", overrides=["experts.max_experts=4", *PERSIST])
    gs = np.stack([handcoded_genome(cfg)] * 3)
    gs[1, :, cfg.robot.n_inputs + 1] = [1, -1, -1, -1]  # one expert lives
    gs[2, :, -1] = 0.0  # beta = 1/2
    gs[2, 3, -1] = 50.0  # (a dead expert: not counted)
    out = gene_columns(cfg, gs, 2)
    assert out == {"n_experts": 3, "n_experts_mean": pytest.approx(7 / 3),
                   "option_steps": pytest.approx(2.0)}
    assert "option_steps" not in gene_columns(load_config("smoke"), gs[:, :3, :-2], 0)


HIDDEN = {  # overrides with selector.hidden = 5
    "paper": ("paper", []),
    "literal": ("literal", []),
    "paper-childhood-traces": ("paper", ["selector.childhood_traces=true"]),
    "literal-traces": ("literal", ["selector.actor_trace=0.9", "selector.critic_trace=0.5"]),
    "paper-persist": ("paper", PERSIST),
}


def _both_lives(preset, overrides):
    """The configuration, and the kernel's and the reference's life in it of a random genome
    (generator 7), lifetime seed 11, every step traced."""
    cfg = load_config(preset, overrides=SHORT + overrides)
    genome = random_genome(cfg, np.random.default_rng(7))
    return (cfg, run_lifetime(cfg, genome, seed=11, trace_every=1),
            reference_lifetime(cfg, genome, seed=11))


def _assert_same_hidden_life(fast, ref):
    """The same trace, post-childhood actors, successes and (if any) selector layers."""
    ft, rt = fast.trace, ref["trace"]
    np.testing.assert_array_equal(ft[:, K.T_EXPERT], rt[:, K.T_EXPERT])
    np.testing.assert_allclose(ft[:, [K.T_X, K.T_Y, K.T_HEADING]],
                               rt[:, [K.T_X, K.T_Y, K.T_HEADING]], atol=1e-9)
    np.testing.assert_allclose(ft[:, K.T_SURPRISE], rt[:, K.T_SURPRISE], atol=1e-9,
                               equal_nan=True)
    np.testing.assert_allclose(fast.actors, ref["actors"], atol=1e-9)
    np.testing.assert_array_equal(fast.successes, ref["successes"])
    for name, w in (ref["selector_layers"] or {}).items():
        np.testing.assert_allclose(fast.selector_layers[name], w, atol=1e-9, err_msg=name)


@pytest.mark.parametrize("variant", list(HIDDEN))
def test_hidden_selector_kernel_matches_reference_step_by_step(variant):
    preset, overrides = HIDDEN[variant]
    cfg, fast, ref = _both_lives(preset, ["selector.hidden=5"] + overrides)
    _assert_same_hidden_life(fast, ref)
    layers = fast.selector_layers
    assert layers["Wa1"].shape == (5, cfg.robot.n_inputs + 1)
    assert layers["Wa2"].shape == (3, 6) and layers["wv2"].shape == (6,)
    # not vacuous: the choice is not fixed, and the plain selector's weights are unused
    assert len(set(fast.trace[:, K.T_EXPERT].tolist())) == 3
    assert not fast.selector.any()


def _follower_lives(preset, overrides):
    """(followers, the kernel's and the reference's life, seed 11, every step traced) of
    hand-coded reinforcers with hand-built followers as the initial actors, long enough
    adult tasks for them to reach targets."""
    cfg = load_config(preset, overrides=[
        "lifetime.childhood_steps_per_expert=300", "lifetime.adulthood_steps_per_task=1500",
        "lifetime.fitness_window=750", "lifetime.curve_bin=100", *overrides])
    followers = np.stack([linear_follower(cfg, k % 3) for k in range(3)])
    genome = handcoded_genome(cfg)
    return (followers, run_lifetime(cfg, genome, seed=11, trace_every=1, actors=followers),
            reference_lifetime(cfg, genome, seed=11, actors=followers))


@pytest.mark.parametrize("preset", ["paper", "literal"])
def test_hidden_selector_reaching_targets_matches_reference(preset):
    """Followers reach targets: the terminal update and the traces' reset at a success."""
    _, fast, ref = _follower_lives(preset, ["selector.hidden=4"])
    _assert_same_hidden_life(fast, ref)
    assert fast.trace[:, K.T_SUCCESS].max() >= 2


def test_the_hidden_layer_back_propagates_and_learns_what_two_layers_cannot():
    """The readable twin's update follows the gradient (central differences), and its
    evaluator learns the values of an exclusive-or of two inputs, which the 2-layer
    evaluator cannot (its best fit is 0.5 everywhere)."""
    from evoimrl.learners.selector import HiddenSelector, hidden_update, selector_update

    rng = np.random.default_rng(0)
    W1, W2 = rng.normal(size=(4, 3)), rng.normal(size=(2, 5))
    xt, fac = np.array([1.0, 0.0, 1.0]), np.array([0.3, -0.7])

    def f(a, b):
        return fac @ (b @ np.append(np.tanh(a @ xt), 1.0))

    net = HiddenSelector(W1.copy(), W2.copy(), np.zeros((4, 3)), np.zeros(5))
    out = np.array([0.5, 0.5])  # softmax: factors [1, 0] - pi = [0.5, -0.5] for k = 0
    hidden_update(net, xt[:2], xt[:2], out, 0, 1.0, True, 0.9, 0.0, 1.0, 0, 0, "softmax")
    fac = np.array([0.5, -0.5])  # delta = 1 (V = 0): the step is the gradient
    eps = 1e-6
    for w, moved, which in ((W1, net.Wa1, 0), (W2, net.Wa2, 1)):
        num = np.zeros_like(w)
        for idx in np.ndindex(w.shape):
            d = np.zeros_like(w)
            d[idx] = eps
            up, down = ((W1 + d, W2), (W1 - d, W2)) if which == 0 else ((W1, W2 + d),
                                                                         (W1, W2 - d))
            num[idx] = (f(*up) - f(*down)) / (2 * eps)
        np.testing.assert_allclose(moved - w, num, atol=1e-8)
    xs = [np.array(v, float) for v in ((0, 0), (0, 1), (1, 0), (1, 1))]
    target = [0.0, 1.0, 1.0, 0.0]
    net = HiddenSelector(rng.uniform(-1, 1, (8, 3)), rng.uniform(-1, 1, (2, 9)),
                         rng.uniform(-1, 1, (8, 3)), rng.uniform(-1, 1, 9))
    SU, su = np.zeros((2, 3)), np.zeros(3)
    EU, eu = np.zeros_like(SU), np.zeros_like(su)
    for _ in range(20000):
        i = int(rng.integers(4))
        x = xs[i]
        hidden_update(net, x, x, out, 0, target[i], True, 0.9, 0.1, 0.0, 0, 0, "softmax")
        selector_update(SU, su, EU, eu, x, x, out, 0, target[i], True, 0.9, 0.1, 0.0, 0, 0,
                        "softmax")
    hidden = [net.value(x) for x in xs]
    plain = [float(su @ np.append(x, 1.0)) for x in xs]
    assert max(abs(v - t) for v, t in zip(hidden, target, strict=True)) < 0.1
    assert max(abs(v - t) for v, t in zip(plain, target, strict=True)) > 0.4


def test_the_measures_of_a_life_read_the_experts_that_lived():
    """selector_match, the skill table and the junction measure of a life of an evolved
    number of experts use the experts that lived (here 3 of max 5)."""
    from evoimrl.lifetime.diagnostics import selector_match, skill_table
    from evoimrl.lifetime.junctions import junction_switching

    cfg = load_config("paper", overrides=SHORT + ["experts.max_experts=5"])
    g = handcoded_genome(cfg)
    g[:, -1] = [1, -1, -1, 1, 1]
    res = run_lifetime(cfg, g, seed=4, trace_every=1)
    assert res.experts == (0, 3, 4)
    assert skill_table(cfg, res).shape == (3, 3, 2)
    assert selector_match(cfg, res)["chance"] == pytest.approx(1 / 3)  # 1 / 5: all of them
    assert junction_switching(cfg, res)["chance"] == pytest.approx(1 / 3)


EXPERTS_HIDDEN = {  # overrides with experts.hidden = 4
    "paper": ("paper", []),
    "literal": ("literal", []),
    "paper-persist": ("paper", PERSIST),
    "paper-hidden-selector": ("paper", ["selector.hidden=3"]),
}


@pytest.mark.parametrize("variant", list(EXPERTS_HIDDEN))
def test_hidden_experts_kernel_matches_reference_step_by_step(variant):
    from evoimrl.lifetime.run import as_generator, initial_state

    preset, overrides = EXPERTS_HIDDEN[variant]
    cfg, fast, ref = _both_lives(preset, ["experts.hidden=4"] + overrides)
    _assert_same_hidden_life(fast, ref)
    d = cfg.robot.n_inputs + 1
    start = initial_state(cfg, as_generator(11)).expert_layers
    shapes = {"Wa1": (3, 4, d), "Wa2": (3, 2, 5), "Wv1": (3, 4, d), "wv2": (3, 5)}
    for name, w in ref["expert_layers"].items():
        assert fast.expert_layers[name].shape == shapes[name]
        np.testing.assert_allclose(fast.expert_layers[name], w, atol=1e-9, err_msg=name)
        assert not np.allclose(w, start[name]), name  # not vacuous: every layer learned
    assert not fast.actors.any()  # the 2-layer actors are unused
    assert np.isfinite(fast.trace[:, K.T_SURPRISE]).sum() > 100


def test_the_hidden_experts_update_follows_the_gradient():
    """hidden_expert_update: the paper's surprise with the weights before the update, the
    evaluator moved by lr_critic s grad V(x_prev), the actor by lr_actor s grad sum_o g_o z_o
    (z the pre-sigmoid outputs, g_o = a_o - y_o for the gaussian rule), central differences."""
    from evoimrl.learners.expert import HiddenExpert, hidden_expert_update

    rng = np.random.default_rng(0)
    old = HiddenExpert(rng.normal(size=(4, 3)), rng.normal(size=(2, 5)), rng.normal(size=(4, 3)),
                       rng.normal(size=5))
    net = HiddenExpert(*(w.copy() for w in (old.Wa1, old.Wa2, old.Wv1, old.wv2)))
    x_prev, x = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    y, a = old.actor_output(x_prev), np.array([0.9, 0.2])
    s = hidden_expert_update(net, x_prev, x, a, y, 0.9, 0.1, 0.2, "gaussian", 0.5)
    assert s == pytest.approx(0.5 + 0.9 * old.value(x) - old.value(x_prev))
    xt = np.append(x_prev, 1.0)

    def value(w1, w2):
        return w2 @ np.append(np.tanh(w1 @ xt), 1.0)

    def push(w1, w2):
        return (a - y) @ (w2 @ np.append(np.tanh(w1 @ xt), 1.0))

    eps = 1e-6
    for f, (w1, w2), (m1, m2), lr in ((value, (old.Wv1, old.wv2), (net.Wv1, net.wv2), 0.1),
                                      (push, (old.Wa1, old.Wa2), (net.Wa1, net.Wa2), 0.2)):
        for which, w, moved in ((0, w1, m1), (1, w2, m2)):
            num = np.zeros_like(w)
            for idx in np.ndindex(w.shape):
                dw = np.zeros_like(w)
                dw[idx] = eps
                up = (w1 + dw, w2) if which == 0 else (w1, w2 + dw)
                down = (w1 - dw, w2) if which == 0 else (w1, w2 - dw)
                num[idx] = (f(*up) - f(*down)) / (2 * eps)
            np.testing.assert_allclose(moved - w, lr * s * num, atol=1e-8)


def test_hidden_experts_skills_need_their_layers():
    """The skill measures drive a hidden-layer expert from a life's result; a bare actor
    array (2-layer actors) or given actors are refused, naming the argument."""
    from evoimrl.lifetime.diagnostics import skill_table

    cfg = load_config("smoke", overrides=["experts.hidden=3"])
    result = run_lifetime(cfg, handcoded_genome(cfg), seed=1)
    table = skill_table(cfg, result, steps=40)
    assert table.shape == (3, 3, 2) and np.isfinite(table).all()
    with pytest.raises(ValueError, match="actors"):
        skill_table(cfg, result.actors, steps=40)
    with pytest.raises(ValueError, match="actors"):
        run_lifetime(cfg, handcoded_genome(cfg), seed=1, actors=result.actors)
    measured = run_lifetime(cfg, handcoded_genome(cfg), seed=1, measures=True)
    assert "time_to_skill" not in measured.childhood
    assert measured.fitness == result.fitness
    from evoimrl.studies.run import childhood_row

    assert childhood_row(measured)["skilled"] == ""  # a study's column: not measured, not 0
    plain = load_config("smoke")
    assert isinstance(childhood_row(run_lifetime(plain, handcoded_genome(plain), seed=1,
                                                 measures=True))["skilled"], int)


def test_diagnose_and_figures_of_hidden_layers(tmp_path):
    """The diagnosis (whose time to skill is not measured) and every figure (the selector's
    probabilities from its layers) of a life with hidden layers in experts and selector."""
    import subprocess
    import sys

    cli = [sys.executable, "-m", "evoimrl.cli"]
    sets = ["--reinforcers", "handcoded", "--preset", "smoke", "--set", "experts.hidden=3",
            "--set", "selector.hidden=3"]
    r = subprocess.run([*cli, "diagnose", *sets], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "expert 2" in r.stdout
    r = subprocess.run([*cli, "figures", *sets, "--out", str(tmp_path), "--format", "png",
                        "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(list(tmp_path.glob("*.png"))) == 6


SUB = ["selector.sub_selectors=3"]
SUB_VARIANTS = {  # overrides with three sub-selectors over the three experts
    "paper": ("paper", []),
    "literal": ("literal", []),
    "paper-persist": ("paper", PERSIST),
    "paper-competence-progress": ("paper", ["selector.child_reward=competence_progress"]),
    "literal-noisy-repeat": ("literal", ["robot.sensor_noise=0.02",
                                         "lifetime.adult_requires_repeat=true",
                                         "selector.child_reward=prediction_error"]),
}


def _assert_same_sub_life(fast, ref):
    _assert_same_hidden_life(fast, ref)
    np.testing.assert_allclose(fast.selector, ref["selector"], atol=1e-9)
    np.testing.assert_allclose(fast.evaluators, ref["evaluators"], atol=1e-9)
    np.testing.assert_array_equal(fast.decisions, ref["decisions"])
    for name in ("W", "v"):
        np.testing.assert_allclose(fast.sub_selectors[name], ref["sub_selectors"][name],
                                   atol=1e-9, err_msg=name)


@pytest.mark.parametrize("variant", list(SUB_VARIANTS))
def test_sub_selectors_kernel_matches_reference_step_by_step(variant):
    preset, overrides = SUB_VARIANTS[variant]
    cfg, fast, ref = _both_lives(preset, SUB + overrides)
    _assert_same_sub_life(fast, ref)
    assert fast.selector.shape == (6, cfg.robot.n_inputs + 1)  # a row per child
    assert fast.sub_selectors["W"].shape == (3, 3, cfg.robot.n_inputs + 1)
    assert fast.stats.shape == (6, 3) and cfg.childhood_steps == 6 * 700
    # not vacuous: the sub-selectors were chosen, learned, and their surprise rewarded
    child = fast.trace[fast.trace[:, K.T_PHASE] == -1]
    assert (child[:, K.T_EXPERT] >= 3).mean() > 0.2
    assert np.abs(fast.sub_selectors["W"]).max() > 0.01
    subs = child[:, K.T_EXPERT] >= 3
    assert np.isfinite(child[subs, K.T_SURPRISE]).sum() > 100


def test_sub_selectors_reaching_targets_matches_reference():
    """Followers reach targets through the sub-selectors' choices in adulthood, where the
    sub-selectors are frozen."""
    followers, fast, ref = _follower_lives("paper", SUB)
    _assert_same_sub_life(fast, ref)
    assert fast.trace[:, K.T_SUCCESS].max() >= 2
    adult = fast.trace[fast.trace[:, K.T_PHASE] >= 0]
    assert (adult[:, K.T_EXPERT] >= 3).any()
    # frozen in adulthood: the same sub-selectors as after a life with one adult step
    short = load_config("paper", overrides=[
        "lifetime.childhood_steps_per_expert=300", "lifetime.adulthood_steps_per_task=1",
        "lifetime.fitness_window=1", "lifetime.curve_bin=1", *SUB])
    before = run_lifetime(short, handcoded_genome(short), seed=11, actors=followers)
    np.testing.assert_array_equal(before.sub_selectors["W"], fast.sub_selectors["W"])


def test_sub_selector_genomes():
    """A genome row per child; a hand-coded sub-selector rewards a pair of colours, so on a
    trail of either colour of its pair its reinforcement is positive, on the third negative."""
    from evoimrl.learners.reinforcer import reinforcer_output

    cfg = load_config("smoke", overrides=SUB)
    d = cfg.robot.n_inputs + 1
    assert genome_shape(cfg) == (6, d)
    g = handcoded_genome(cfg)
    assert list(existing_experts(cfg, g)) == [0, 1, 2]
    for j, pair in enumerate(((0, 1), (1, 2), (2, 0))):
        for c in range(3):
            x = np.zeros(d - 1)
            x[c::3] = 1.0
            assert (reinforcer_output(g[3 + j], x) > 0) == (c in pair)
    with pytest.raises(ConfigError, match="sub_selectors"):
        run_lifetime(cfg, g[:3])
    persist = load_config("smoke", overrides=SUB + PERSIST)
    assert termination(persist, handcoded_genome(persist)).shape == (6,)


@pytest.mark.parametrize("overrides", [
    ["selector.sub_selectors=9"], ["selector.sub_selectors=-1"],
    ["selector.sub_selectors=2", "experts.max_experts=4"],
    ["selector.sub_selectors=2", "experts.hidden=4"],
    ["selector.sub_selectors=2", "selector.hidden=4"],
    ["selector.sub_selectors=2", "experts.useless_reinforcers=1"],
    ["selector.sub_selectors=2", "lifetime.controller=flat",
     "lifetime.childhood_steps_per_expert=0"],
    ["selector.sub_selectors=2", "evolution.genome=actors",
     "lifetime.childhood_steps_per_expert=0"],
    ["selector.sub_selectors=2", "lifetime.childhood_steps_per_expert=0"],
])
def test_bad_sub_selectors_name_the_field(overrides):
    with pytest.raises(ConfigError, match="selector.sub_selectors"):
        load_config("smoke", overrides=overrides)


def test_the_zigzag5_tasks_repeat_a_pair_of_colours():
    from evoimrl.world.tasks import route_colours
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=["world.tasks=zigzag5"])
    world = build_world(cfg.world, cfg.robot)
    assert len(world.tasks) == 6
    for t in world.tasks:
        names = route_colours(world.floor, t)
        assert len(names) == 5 and names[0::2] == [names[0]] * 3
        assert names[1::2] == [names[1]] * 2 and names[0] != names[1]


def test_diagnose_and_figures_of_sub_selectors(tmp_path):
    import json
    import subprocess
    import sys

    cli = [sys.executable, "-m", "evoimrl.cli"]
    sets = ["--reinforcers", "handcoded", "--preset", "smoke", "--set",
            "selector.sub_selectors=3"]
    r = subprocess.run([*cli, "diagnose", *sets], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "expert 2" in r.stdout and "sub-selector 2" in r.stdout
    r = subprocess.run([*cli, "diagnose", *sets, "--json"], capture_output=True, text=True)
    ch = json.loads(r.stdout)["childhood"]
    assert len(ch["experts"]) == 3 and len(ch["sub_selectors"]) == 3
    r = subprocess.run([*cli, "figures", *sets, "--out", str(tmp_path), "--format", "png",
                        "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(list(tmp_path.glob("*.png"))) == 6


def test_routes_alone_drives_each_child_of_the_selector():
    """A sub-selector that always chooses expert j drives every route as expert j does, and
    hand-built followers drive some routes alone and not others."""
    from dataclasses import replace

    from evoimrl.lifetime.diagnostics import routes_alone

    cfg = load_config("paper", overrides=["world.tasks=zigzag5", *SUB,
                                          "lifetime.childhood_steps_per_expert=10",
                                          "lifetime.adulthood_steps_per_task=10",
                                          "lifetime.fitness_window=10", "lifetime.curve_bin=10"])
    followers = np.stack([linear_follower(cfg, k % 3) for k in range(3)])
    res = run_lifetime(cfg, handcoded_genome(cfg), seed=1, actors=followers, trace_every=1)
    W = np.zeros_like(res.sub_selectors["W"])
    for g, j in enumerate((2, 0, 1)):
        W[g, j, -1] = 5.0  # its bias: expert j, whatever it sees
    res = replace(res, sub_selectors={"W": W, "v": res.sub_selectors["v"]})
    table = routes_alone(cfg, res)
    assert table.shape == (6, 6)
    for g, j in enumerate((2, 0, 1)):
        np.testing.assert_array_equal(table[3 + g], table[j])
    assert 0 < (table[:3] > 0).sum() < 18
    assert ((table == 0) | (table > 40)).all()  # 174 cm at most 2 cm per step
    # the measures read a sub-selector's adult choice as the expert it chose
    from evoimrl.lifetime.diagnostics import acting_experts

    adult = res.trace[res.trace[:, K.T_PHASE] >= 0]
    acted = acting_experts(cfg, res, adult)
    k = adult[:, K.T_EXPERT].astype(int)
    assert (k >= 3).any() and (k < 3).any()
    np.testing.assert_array_equal(acted, np.where(k >= 3, np.array([2, 0, 1])[k % 3], k))


def test_hierarchy_csv_of_a_study(tmp_path):
    """python -m evoimrl.studies.hierarchy replays a study's lives: the same fitness as its
    runs.csv, the sub-selectors' share of adult choices, the routes driven alone."""
    import csv

    from evoimrl.evolution.evaluate import InlineExecutor
    from evoimrl.studies.hierarchy import main as hierarchy_main
    from evoimrl.studies.run import run_study
    from evoimrl.studies.spec import load_study

    spec = tmp_path / "h.toml"
    spec.write_text('name = "h"\npreset = "smoke"\nseeds = [1, 2]\n'
                    'heldout_seeds = {first = 1000001, count = 1}\n'
                    '[conditions.handcoded]\ngenome = "handcoded"\n'
                    '[conditions.handcoded_sub]\ngenome = "handcoded"\n'
                    'set = ["selector.sub_selectors=3"]\n')
    out = tmp_path / "out"
    run_study(load_study(spec), out, InlineExecutor(), quiet=True)
    assert hierarchy_main([str(spec), str(out), "--quiet"]) == 0
    with open(out / "hierarchy.csv") as f:
        h = list(csv.DictReader(f))
    with open(out / "runs.csv") as f:
        study = {(r["condition"], r["seed"]): float(r["fitness"]) for r in csv.DictReader(f)}
    assert len(h) == 4
    for r in h:
        assert float(r["fitness"]) == pytest.approx(study[(r["condition"], r["seed"])])
        if r["condition"] == "handcoded_sub":
            assert 0 <= float(r["sub_share"]) <= 1 and 0 <= int(r["routes_sub"]) <= 6
        else:
            assert r["sub_share"] == "" and r["routes_sub"] == ""
    assert hierarchy_main([str(spec), str(out), "--condition", "nope", "--quiet"]) == 2
    assert hierarchy_main([str(spec), str(tmp_path), "--quiet"]) == 2  # not a study dir


def test_the_experts_of_a_genome_are_not_its_rows():
    """Evolved actors have two rows per expert and sub-selectors rows of their own: the
    experts that live are still the N experts."""
    for over in (["evolution.genome=actors", "lifetime.childhood_steps_per_expert=0"],
                 ["evolution.genome=actors_and_selectors",
                  "lifetime.childhood_steps_per_expert=0"], SUB):
        cfg = load_config("smoke", overrides=over)
        g = random_genome(cfg, np.random.default_rng(0))
        assert g.shape[0] > 3
        assert list(existing_experts(cfg, g)) == [0, 1, 2]
