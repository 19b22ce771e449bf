"""A batch of lifetimes gives each the lifetime lived alone, bit for bit, whatever the batch
size and order; jobs of any size give the same run."""

import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.evolution.evaluate import InlineExecutor, Job, evaluate, make_jobs
from evoimrl.evolution.rundir import RunDir
from evoimrl.evolution.runner import evolve
from evoimrl.genomes import handcoded_genome, random_genome
from evoimrl.lifetime.run import run_lifetime, run_lifetimes

SHORT = ["lifetime.childhood_steps_per_expert=500", "lifetime.adulthood_steps_per_task=1500",
         "lifetime.fitness_window=800", "lifetime.curve_bin=100"]
FIELDS = ("successes", "curves", "stats", "actors", "evaluators", "selector")


def _same(a, b, fields=FIELDS):
    assert a.fitness == b.fitness
    for f in fields:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def _population(cfg, n, seed=42):
    rng = np.random.default_rng(seed)
    return [handcoded_genome(cfg)] + [random_genome(cfg, rng) for _ in range(n - 1)]


@pytest.mark.parametrize("variant", [
    [],  # paper preset: packed selector, pattern cache
    ["selector.critic_trace=0.0"],  # the plain adult path
    ["robot.motor_noise_turn_deg=2.0", "robot.sensor_noise=0.02"],  # no pattern cache
])
def test_a_batch_of_lifetimes_is_each_lifetime_alone(variant):
    cfg = load_config("paper", overrides=SHORT + variant)
    genomes = _population(cfg, 3)
    seeds = [11, 12, 13]
    alone = [run_lifetime(cfg, g, s) for g, s in zip(genomes, seeds, strict=True)]
    assert len({r.fitness for r in alone}) > 1  # the lives differ, so a mix-up would show
    order = np.random.default_rng(0).permutation(3)
    for size in (1, 2, 3):
        idx = [int(i) for i in order[:size]]
        together = run_lifetimes(cfg, [genomes[i] for i in idx], [seeds[i] for i in idx])
        for i, res in zip(idx, together, strict=True):
            _same(res, alone[i])
    rev = run_lifetimes(cfg, genomes[::-1], seeds[::-1])
    for i, res in enumerate(rev[::-1]):
        _same(res, alone[i])


def test_a_batch_keeps_each_lifetimes_trace():
    cfg = load_config("paper", overrides=SHORT)
    genomes = _population(cfg, 2)
    alone = [run_lifetime(cfg, g, s, trace_every=3) for g, s in zip(genomes, [4, 5], strict=True)]
    together = run_lifetimes(cfg, genomes, [4, 5], trace_every=3)
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a.trace, b.trace)
    assert not np.array_equal(alone[0].trace, alone[1].trace)


def test_run_lifetimes_rejects_mismatched_lengths():
    cfg = load_config("smoke")
    with pytest.raises(ValueError, match="2 genomes but 1 seeds"):
        run_lifetimes(cfg, _population(cfg, 2), [0])


def test_jobs_cover_the_generation_in_order():
    g = np.zeros((5, 3, 37))
    jobs = make_jobs(0, "", g, np.arange(5), batch=2)
    assert [j.indices for j in jobs] == [(0, 1), (2, 3), (4,)]
    assert [j.seeds for j in jobs] == [(0, 1), (2, 3), (4,)]
    # the ones left over after the full jobs: in two jobs, the larger first, last
    jobs = make_jobs(0, "", np.zeros((11, 3, 37)), np.arange(11) + 7, batch=4)
    assert [j.indices for j in jobs] == [(0, 1, 2, 3), (4, 5, 6, 7), (8, 9), (10,)]
    assert [j.seeds for j in jobs] == [(7, 8, 9, 10), (11, 12, 13, 14), (15, 16), (17,)]
    assert [j.genomes.shape[0] for j in jobs] == [4, 4, 2, 1]
    assert make_jobs(0, "", np.zeros((0, 3, 37)), np.arange(0)) == []

    def sizes(n, batch=4):
        return [len(j.indices) for j in make_jobs(0, "", np.zeros((n, 3, 37)), np.arange(n),
                                                  batch)]
    assert sizes(50) == [4] * 12 + [1, 1] and sizes(49) == [4] * 12 + [1]
    assert sizes(3) == [2, 1] and sizes(8) == [4, 4] and sizes(15, 8) == [8, 4, 3]
    with pytest.raises(ValueError, match="at least 1"):
        make_jobs(0, "", g, np.arange(5), batch=0)


def test_a_job_of_several_individuals_gives_each_ones_result():
    cfg = load_config("smoke")
    genomes = np.stack(_population(cfg, 3))
    seeds = (3, 1, 2)
    out = evaluate(Job(0, (5, 6, 7), cfg.to_toml(), genomes, seeds))
    assert [r["index"] for r in out] == [5, 6, 7]
    for r, g, s in zip(out, genomes, seeds, strict=True):
        assert r["fitness"] == run_lifetime(cfg, g, s).fitness


@pytest.mark.parametrize("batch", [1, 3])
def test_evolve_writes_the_same_run_whatever_the_batch(tmp_path, batch):
    from test_evolve import same_results  # noqa: PLC0415

    cfg = load_config("smoke")
    evolve(cfg, RunDir(tmp_path / "b2"), 7, InlineExecutor(), quiet=True)
    evolve(cfg, RunDir(tmp_path / "b"), 7, InlineExecutor(), quiet=True, batch=batch)
    same_results(tmp_path / "b2", tmp_path / "b")


def test_lifetimes_per_genome_averages_lives_with_their_own_seeds():
    """evolution.lifetimes_per_genome = k: an individual's fitness is the mean of k lives, the
    first with its recorded seed (so k = 1 is the paper's GA), the others with seeds derived
    from it; successes are summed."""
    from evoimrl.evolution.evaluate import repeat_seeds

    cfg1 = load_config("smoke")
    cfg3 = load_config("smoke", overrides=["evolution.lifetimes_per_genome=3"])
    g = np.stack([random_genome(cfg1, np.random.default_rng(i)) for i in range(2)])
    one = evaluate(make_jobs(0, cfg1.to_toml(), g, np.array([5, 6]))[0])[0]
    three = evaluate(make_jobs(0, cfg3.to_toml(), g, np.array([5, 6]))[0])[0]
    lives = [run_lifetime(cfg1, g[0], s) for s in repeat_seeds(5, 3)]
    assert one["fitness"] == lives[0].fitness
    assert three["fitness"] == pytest.approx(np.mean([r.fitness for r in lives]))
    assert three["successes"] == np.sum([r.successes for r in lives], axis=0).tolist()
    assert len({r.fitness for r in lives}) > 1  # the lives differ
