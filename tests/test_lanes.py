"""Four lives stepped together in the lanes of vector instructions (kernels.lifetime_lanes)
are their lives alone, bit for bit; run_lifetimes uses the lanes for every 4 lives the lanes
cover and lives the others alone."""

import json

import numba
import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome, random_genome
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime import run as R
from evoimrl.world.robot import read_retina
from evoimrl.world.world import build_world
from test_kernel_reference import _arrays  # tests/test_kernel_reference.py

SHORT = ["lifetime.childhood_steps_per_expert=700", "lifetime.adulthood_steps_per_task=3000",
         "lifetime.fitness_window=1000", "lifetime.curve_bin=500"]
# (scratch: the choice's probabilities and logits, rewritten before every read)
SCRATCH = {"lane.work.probs"}

VARIANTS = {
    "paper": [],
    "no-entropy": ["selector.entropy=0"],
    "short-timeout": ["lifetime.adult_timeout=40"],
    "squares": ["world.floor=squares", "world.tasks=squares4"],
    # the selector's values stop being finite in the first task
    "diverging": ["selector.child_reward=none", "selector.lr_critic=1e6",
                  "selector.lr_actor=1e6"],
    # the childhood's other options, before the adulthood in lanes: its rewards, a useless
    # reinforcer drawn at random, the selector's traces, a fixed noise region, experts with
    # a hidden layer, the other actor rule
    "prediction-error": ["selector.child_reward=prediction_error",
                         "experts.useless_reinforcers=1", "experts.useless_kind=random"],
    "competence-progress": ["selector.child_reward=competence_progress",
                            "selector.childhood_traces=true", "experts.actor_rule=gaussian"],
    "surprise-corrected": ["selector.child_reward=surprise_corrected",
                           "world.noise_region=[0, 0, 140, 140]"],
    "hidden-experts": ["experts.hidden=3"],
}
MEASURED = "measured"  # the paper preset with the childhood measures' actor snapshots


def _lives(cfg, in_lanes, slots=None, measures=False, in_line=True):
    """Four lives of ``cfg`` (the hand-coded genome and three random ones), in lanes or
    alone: their trace rows, every array of each lane and each generator's state. Without
    ``in_line``, no generator's draws are made in line (kernels.uniform, kernels.normal)."""
    world = build_world(cfg.world, cfg.robot)
    setting = R._setting(cfg, world, 0, measures)
    assert setting.I[K.I_PCG64] == K.pcg64_address()
    if not in_line:
        setting.I[K.I_PCG64] = 0
    rng = np.random.default_rng(9)
    genomes = [handcoded_genome(cfg)] + [random_genome(cfg, rng) for _ in range(3)]
    lanes = [R._prepare(cfg, world, g, 11 + j, 0, None, measures)
             for j, g in enumerate(genomes)]
    if slots:  # a small pattern cache, full after 3/4 of its slots
        lanes = [L._replace(work=L.work._replace(
            ckeys=np.full(slots, -1, dtype=np.int64), cvals=np.zeros((slots, 12))))
            for L in lanes]
    tag = K.experts_tag(3)
    if in_lanes:
        rows = K.lifetime_lanes(setting, tuple(lanes), tag, *K.lanes_scratch(), 0b1111)
    else:
        rows = tuple(K.lifetime_kernel(setting, L, tag) for L in lanes)
    return rows, [(dict(_arrays(L)), L.rng.bit_generator.state) for L in lanes]


@pytest.mark.parametrize("variant", [*VARIANTS, "small-cache", MEASURED])
def test_four_lives_in_lanes_are_their_lives_alone_bit_for_bit(variant):
    """Every weight, count, curve, divergence record and generator state of each of the
    four lives, in lanes and alone: the same bits."""
    measures = variant == MEASURED  # (a childhood long enough for three snapshots)
    longer = ["lifetime.childhood_steps_per_expert=4000"] if measures else []
    cfg = load_config("paper", overrides=SHORT + VARIANTS.get(variant, []) + longer)
    world = build_world(cfg.world, cfg.robot)
    assert R.lanes_cover(cfg, R._setting(cfg, world, 0))
    slots = 64 if variant == "small-cache" else None
    if measures:
        assert 2 * R.snap_every(cfg, True) < cfg.childhood_steps
    rows_a, alone = _lives(cfg, False, slots, measures)
    rows_b, lanes = _lives(cfg, True, slots, measures)
    assert tuple(rows_a) == tuple(rows_b)
    for (a, state_a), (b, state_b) in zip(alone, lanes, strict=True):
        assert a.keys() == b.keys()
        for path in a.keys() - SCRATCH:
            assert np.array_equal(a[path], b[path], equal_nan=True), (variant, path)
        assert state_a == state_b
    lived = alone[0][0]
    if variant == "diverging":
        assert all(life["lane.child.diverged"][0] == 0 for life, _ in alone)  # task T0
    else:
        assert lived["lane.decisions"][:, 1].sum() > 0  # returns to the start
    if variant == "paper":
        assert sum(life["lane.curves"].sum() for life, _ in alone) > 0  # targets reached
    if slots:  # the table filled: later patterns' commands were computed
        assert (lived["lane.work.ckeys"] != -1).sum() == 48


@pytest.mark.parametrize("preset, overrides, in_lanes", [
    ("paper", [], False), ("paper", [], True), ("literal", [], False),
    ("paper", ["selector.control=persist"], False)])
def test_draws_in_line_are_the_draws_through_numpy(preset, overrides, in_lanes):
    """The choices' uniforms and the childhood's normals of PCG64 generators drawn in line
    (the kernels' settings carry pcg64_address) and through numpy's bit generator (the
    address 0): the same lives, in lanes and alone, with the literal selector and with
    prolonged control too."""
    if K.pcg64_address() == 0:
        pytest.skip("this numpy's PCG64 is not the one the kernel draws in line")
    cfg = load_config(preset, overrides=SHORT + overrides)
    rows_a, fast = _lives(cfg, in_lanes)
    rows_b, slow = _lives(cfg, in_lanes, in_line=False)
    assert tuple(rows_a) == tuple(rows_b)
    for (a, state_a), (b, state_b) in zip(fast, slow, strict=True):
        for path in a.keys() - SCRATCH:
            assert np.array_equal(a[path], b[path], equal_nan=True), path
        assert state_a == state_b


def test_generators_of_other_bit_generators_draw_through_them():
    """A numpy Generator of another bit generator as a seed: its draws go through its own
    bit generator, in lanes as alone (the same life)."""
    cfg = load_config("paper", overrides=SHORT)
    genomes = [handcoded_genome(cfg)] * 4

    def gens():
        return [np.random.Generator(np.random.Philox(5)), np.random.Generator(
            np.random.MT19937(6)), np.random.Generator(np.random.PCG64DXSM(7)),
            np.random.Generator(np.random.PCG64(8))]
    batch = R.run_lifetimes(cfg, genomes, gens())
    for res, g, rng in zip(batch, genomes, gens(), strict=True):
        assert json.dumps(res.to_dict(), sort_keys=True) == json.dumps(
            R.run_lifetime(cfg, g, rng).to_dict(), sort_keys=True)
    assert len({json.dumps(r.to_dict(), sort_keys=True) for r in batch}) == 4


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_run_lifetimes_gives_each_life_its_life_alone(n):
    """A batch of n: groups of 4 in lanes, the 1 to 3 left over in lanes with idle places;
    each result is run_lifetime's for its genome and seed, in the batch's order."""
    cfg = load_config("paper", overrides=SHORT)
    rng = np.random.default_rng(3)
    genomes = [random_genome(cfg, rng) for _ in range(n)]
    seeds = [20 + i for i in range(n)]
    batch = R.run_lifetimes(cfg, genomes, seeds)
    for g, s, res in zip(genomes, seeds, batch, strict=True):
        alone = R.run_lifetime(cfg, g, s)
        assert res.fitness == alone.fitness
        np.testing.assert_array_equal(res.successes, alone.successes)
        np.testing.assert_array_equal(res.curves, alone.curves)
        np.testing.assert_array_equal(res.selector, alone.selector)
        np.testing.assert_array_equal(res.actors, alone.actors)
        assert json.dumps(res.to_dict(), sort_keys=True) == json.dumps(alone.to_dict(),
                                                                        sort_keys=True)
    flipped = R.run_lifetimes(cfg, genomes[::-1], seeds[::-1])
    assert [r.fitness for r in flipped] == [r.fitness for r in batch][::-1]


@pytest.mark.parametrize("preset, overrides, covered", [
    ("paper", [], True),
    ("literal", [], False),
    ("paper", ["robot.sensor_noise=0.05"], False),
    ("paper", ["robot.motor_noise_turn_deg=3.0"], False),
    ("paper", ["experts.n_experts=4"], False),
    ("paper", ["selector.control=persist"], False),
    ("paper", ["lifetime.adult_requires_repeat=true"], False),
    ("paper", ["selector.hidden=4"], False),
    ("paper", ["world.noise_region=[0, 0, 140, 140]", "world.noise_region_mode=dynamic"],
     False),
])
def test_lanes_cover_only_the_packed_adult_path(preset, overrides, covered):
    cfg = load_config(preset, overrides=SHORT + overrides)
    world = build_world(cfg.world, cfg.robot)
    assert R.lanes_cover(cfg, R._setting(cfg, world, 0)) is covered
    assert not R.lanes_cover(cfg, R._setting(cfg, world, 1))  # a trace: alone


def test_an_uncovered_batch_lives_alone():
    cfg = load_config("literal", overrides=SHORT)
    genomes = [handcoded_genome(cfg)] * 4
    batch = R.run_lifetimes(cfg, genomes, [1, 2, 3, 4])
    assert [r.fitness for r in batch] == [R.run_lifetime(cfg, g, s).fitness
                                          for g, s in zip(genomes, [1, 2, 3, 4], strict=True)]


def test_a_heading_that_wraps_to_exactly_two_pi_stays_there_in_lanes():
    """Heading 0 turned by a tiny negative angle: alone, kernels._wrap adds 2 pi once and may
    give exactly 2 pi, which it keeps; the lanes must keep it too (they once wrapped it on to
    0, the same cosine and sine but another heading)."""
    cfg = load_config("paper", overrides=[
        "lifetime.childhood_steps_per_expert=0", "lifetime.adulthood_steps_per_task=2000",
        "lifetime.fitness_window=1000", "lifetime.curve_bin=500", "world.floor=squares",
        "world.tasks=squares4"])
    world = build_world(cfg.world, cfg.robot)
    setting = R._setting(cfg, world, 0)
    setting = setting._replace(tasks=np.ascontiguousarray(setting.tasks[:1]))
    assert setting.tasks[0, 2] == 0.0  # the task starts at heading 0
    d = cfg.robot.n_inputs + 1
    actors = np.zeros((3, 2, d))
    actors[:, 0, -1] = -5e-16  # the turn's bias: a turn of a few 1e-16 radians
    actors[:, 1, -1] = 1.8
    genome = handcoded_genome(cfg)
    tag = K.experts_tag(3)
    alone = [R._prepare(cfg, world, genome, 30 + j, 0, actors) for j in range(4)]
    lanes = [R._prepare(cfg, world, genome, 30 + j, 0, actors) for j in range(4)]
    for L in alone:
        K.lifetime_kernel(setting, L, tag)
    K.lifetime_lanes(setting, tuple(lanes), tag, *K.lanes_scratch(), 0b1111)
    assert any(L.work.pose[2] == 2 * np.pi for L in alone)  # the case arises
    for a, b in zip(alone, lanes, strict=True):
        a_arrays, b_arrays = dict(_arrays(a)), dict(_arrays(b))
        for path in a_arrays.keys() - SCRATCH:
            assert np.array_equal(a_arrays[path], b_arrays[path], equal_nan=True), path


@numba.njit(_nrt=False)
def _patterns(D, raster, ahead, lateral, scale, active, out, ncols):
    """kernels.v_retina's 4 patterns (out[0]), kernels.retina_pattern's for each live lane
    (out[1]) and kernels.v_retina_grid's of ncols columns (out[2])."""
    keys = K.v_retina(D, raster, ahead, lateral, scale, active)
    grid = K.v_retina_grid(D, raster, ahead, lateral, scale, active, ncols)
    for li in range(4):
        out[0, li] = keys[li]
        out[2, li] = grid[li]
        if active >> li & 1:
            out[1, li] = K.retina_pattern(raster, ahead, lateral,
                                          (D[K.LN_X + li], D[K.LN_Y + li]),
                                          (D[K.LN_C + li], D[K.LN_S + li]), scale)


@pytest.mark.parametrize("floor", [["world.floor=hexagon"], ["world.floor=triangles"],
                                   ["world.floor=squares", "world.tasks=squares4"]])
def test_the_retina_in_lanes_reads_each_live_lanes_pattern(floor):
    """v_retina and v_retina_grid give each live lane the pattern of its retina alone
    (retina_pattern, and the plain reading of world.robot.read_retina), and an idle lane 0,
    whatever its pose, including poses beside the walls and a lane whose pose is not a
    number; v_retina_grid for the paper's retina and for one of 3 rows of 4 columns."""
    cfg = load_config("paper", overrides=floor + (
        ["robot.retina_rows=[16.0, 19.0, 22.0]", "robot.retina_columns=[9.0, 3.0, -3.0, -9.0]"]
        if "squares" in floor[0] else []))
    world = build_world(cfg.world, cfg.robot)
    P = R._setting(cfg, world, 0).P
    scale = (P[K.P_INV_RES], P[K.P_PAD])
    size, margin = cfg.world.arena_size, cfg.robot.wall_margin
    rng = np.random.default_rng(4)
    D = np.zeros(K.STACK_SCRATCH)
    out = np.zeros((3, 4), dtype=np.int64)
    ncols = len(cfg.robot.retina_columns)
    seen = set()
    for trial in range(400):
        active = trial % 16
        for li in range(4):
            x, y = rng.uniform(margin, size - margin, size=2)
            if trial % 5 == 0:  # against a wall
                x = margin if li % 2 else size - margin
            h = rng.uniform(0, 2 * np.pi)
            D[K.LN_X + li], D[K.LN_Y + li], D[K.LN_H + li] = x, y, h
            D[K.LN_C + li], D[K.LN_S + li] = np.cos(h), np.sin(h)
            if not active >> li & 1 and trial % 3 == 0:  # an idle lane's pose: anything
                D[K.LN_X + li] = np.nan
        _patterns(D, world.raster, world.ahead, world.lateral, scale, active, out, ncols)
        for li in range(4):
            if active >> li & 1:
                assert out[0, li] == out[1, li] == out[2, li]
                if trial < 40:  # the plain reading
                    bits = read_retina(world.floor, cfg.robot, D[K.LN_X + li],
                                       D[K.LN_Y + li], D[K.LN_H + li])
                    assert out[0, li] == sum(1 << int(i) for i in np.flatnonzero(bits))
                seen.add(int(out[0, li]))
            else:
                assert out[0, li] == out[2, li] == 0
    assert len(seen) > 20  # the poses met many patterns


def test_only_a_retina_of_rows_and_columns_lives_in_lanes():
    """v_retina_grid reads the retina as rows x columns: a setting whose points are not
    that grid, or a number of columns that does not make it, lives its lives alone."""
    cfg = load_config("paper", overrides=SHORT)
    world = build_world(cfg.world, cfg.robot)
    setting = R._setting(cfg, world, 0)
    assert setting.I[K.I_RETINA_COLUMNS] == 6 and R.lanes_cover(cfg, setting)
    swapped = setting.lateral.copy()
    swapped[[6, 7]] = swapped[[7, 6]]  # the far row's first two columns swapped
    assert not R.lanes_cover(cfg, setting._replace(lateral=swapped))
    for i, v in ((3, 18.0), (0, np.nan)):  # a row not at one distance; a point not a number
        ahead = setting.ahead.copy()
        ahead[i] = v
        assert not R.lanes_cover(cfg, setting._replace(ahead=ahead)), (i, v)
    for ncols in (0, 4, 5, 12, K.GRID_COLUMNS + 1, -6):
        I = setting.I.copy()  # noqa: E741
        I[K.I_RETINA_COLUMNS] = ncols
        assert not R.lanes_cover(cfg, setting._replace(I=I)), ncols
        # the kernel's own check: a number of columns it can keep that divides the points
        assert bool(K.lanes_cover(setting.P, I, 36, 3, 3)) is (ncols in (4, 12)), ncols
