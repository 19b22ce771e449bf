"""Floors, tasks, retina and motion, checked on hand-computed poses."""

import math

import numpy as np
import pytest

from evoimrl.config import ConfigError, RobotConfig, WorldConfig, load_config
from evoimrl.lifetime import kernels as K
from evoimrl.world.floor import BLUE, FLOORS, GREEN, RED, build_floor
from evoimrl.world.robot import motor_command, move, read_retina, retina_points
from evoimrl.world.tasks import TASK_SETS, build_tasks, route_colours, validate_tasks
from evoimrl.world.world import build_world

ROBOT = RobotConfig()
HEX = build_floor(WorldConfig())


def _world_cfgs(cfg):
    return cfg.world, cfg.robot


def active(x):
    return sorted(np.flatnonzero(x).tolist())


def kernel_active(world, x, y, heading):
    pose = np.array([x, y, heading, math.cos(heading), math.sin(heading)])
    buf = np.zeros(40, dtype=np.int64)
    n = K.sense(pose, world.raster, 1.0 / world.floor.resolution, world.pad, world.ahead,
                world.lateral, buf, 0.0, np.random.default_rng(0))
    return sorted(buf[:n].tolist())


def test_hexagon_trail_colours_follow_orientation():
    # junction at the arena centre: red to the left, green up-right, blue down-right
    assert HEX.colour_at(100.0, 120.0) == RED
    assert HEX.colour_at(130.0, 120.0 + 10 * math.sqrt(3)) == GREEN
    assert HEX.colour_at(130.0, 120.0 - 10 * math.sqrt(3)) == BLUE
    assert HEX.colour_at(160.0, 120.0) == 0  # a hexagon's centre is bare floor
    assert HEX.colour_at(100.0, 122.9) == RED and HEX.colour_at(100.0, 123.1) == 0  # 6 cm wide
    assert HEX.colour_at(120.0, 120.0) == RED | GREEN | BLUE


def test_retina_on_a_red_trail_facing_along_it():
    # centre 70 cm: sampling rows at x = 87 and 91 on the red edge (80,120)-(120,120); only the
    # two middle columns (lateral +2, -2) lie on the 6 cm trail: points 2, 3 (near), 8, 9 (far)
    want = [3 * 2 + 0, 3 * 3 + 0, 3 * 8 + 0, 3 * 9 + 0]
    assert active(read_retina(HEX, ROBOT, 70.0, 120.0, 0.0)) == want
    world = build_world(*_world_cfgs(load_config("literal")))
    assert kernel_active(world, 70.0, 120.0, 0.0) == want


def test_retina_facing_the_other_way_sees_the_trail_mirrored():
    # heading 180 deg from x = 130 (rows at x = 113 and 109): still points 2, 3, 8, 9
    assert active(read_retina(HEX, ROBOT, 130.0, 120.0, math.pi)) == [6, 9, 24, 27]


def test_retina_offset_to_the_left_of_a_trail_sees_it_on_the_right():
    # robot 4 cm left of the red trail's line (y = 124), facing +x: lateral -2 and -6 hit
    # y = 122 (on) and y = 118 (on): points 3, 4 and 9, 10
    assert active(read_retina(HEX, ROBOT, 70.0, 124.0, 0.0)) == [9, 12, 27, 30]


def test_retina_on_a_green_trail_facing_along_it():
    # green edge from (120, 120) at 60 deg; centre 5 cm before the junction, heading 60 deg
    h = math.radians(60)
    x, y = 120.0 - 5 * math.cos(h), 120.0 - 5 * math.sin(h)
    got = active(read_retina(HEX, ROBOT, x + 0.0, y, h))
    assert got == [7, 10, 25, 28]  # green (index 1) at the two middle columns, both rows
    world = build_world(*_world_cfgs(load_config("literal")))
    assert kernel_active(world, x, y, h) == got


def test_retina_points_order_near_row_first_left_to_right():
    ahead, lateral = retina_points(ROBOT)
    assert ahead.tolist() == [17.0] * 6 + [21.0] * 6
    assert lateral.tolist() == [10.0, 6.0, 2.0, -2.0, -6.0, -10.0] * 2


def test_motor_mapping():
    assert motor_command(np.array([0.5, 1.0]), ROBOT) == (0.0, 2.0)
    turn, dist = motor_command(np.array([1.0, 0.25]), ROBOT)
    assert math.isclose(turn, math.radians(30)) and dist == 0.5
    turn, _ = motor_command(np.array([0.0, 0.0]), ROBOT)
    assert math.isclose(turn, -math.radians(30))


def test_rotation_then_translation():
    x, y, h, hit = move(100.0, 100.0, 0.0, math.radians(30), 2.0, 240.0, 15.0, 0.0)
    assert not hit
    assert math.isclose(x, 100 + 2 * math.cos(math.radians(30)))
    assert math.isclose(y, 100 + 2 * math.sin(math.radians(30)))
    assert math.isclose(h, math.radians(30))


def test_wall_rule_stays_put_and_turns_randomly():
    # 16 cm from the right wall, heading into it: 2 cm would leave 14 cm < 15 cm margin
    x, y, h, hit = move(224.0, 100.0, 0.0, 0.0, 2.0, 240.0, 15.0, 0.75)
    assert hit and (x, y) == (224.0, 100.0)
    assert math.isclose(h, math.pi / 2)  # u = 0.75 -> 2 pi u - pi = +90 deg
    pose = np.array([224.0, 100.0, 0.0, 1.0, 0.0])

    rng = np.random.default_rng(1)
    u = np.random.default_rng(1).random()
    assert K.move(pose, 0.0, 2.0, 240.0, 15.0, rng)
    assert pose[0] == 224.0 and math.isclose(pose[2], (2 * math.pi * u - math.pi) % (2 * math.pi))
    assert math.isclose(pose[3], math.cos(pose[2])) and math.isclose(pose[4], math.sin(pose[2]))


def test_kernel_move_matches_reference_move():
    pose = np.array([100.0, 50.0, 6.2, math.cos(6.2), math.sin(6.2)])
    K.move(pose, 0.3, 1.5, 240.0, 15.0, np.random.default_rng(0))
    x, y, h, _ = move(100.0, 50.0, 6.2, 0.3, 1.5, 240.0, 15.0, 0.0)
    np.testing.assert_allclose(pose[:3], [x, y, h], atol=1e-12)


COMPATIBLE = [("hexagon", "star6", 2), ("triangles", "star6", 2), ("squares", "squares4", 3),
              ("hexagon", "zigzag5", 2), ("triangles", "zigzag5", 2)]


@pytest.mark.parametrize("floor,tasks,n_colours", COMPATIBLE)
def test_every_bundled_task_set_fits_its_floors(floor, tasks, n_colours):
    world = WorldConfig(floor=floor, tasks=tasks)
    fl, ts = build_floor(world), build_tasks(world)
    validate_tasks(fl, ts, ROBOT)  # raises on a bad waypoint
    for t in ts:
        # star6 and zigzag5 zigzags alternate two colours; square staircases cross green and
        # blue columns
        assert len(set(route_colours(fl, t))) == n_colours
        _, d = fl.nearest_junction(*t.target)
        assert d < 1e-3


def test_the_configs_table_of_task_sets_per_floor_is_the_geometry():
    """world.tasks is refused for a floor it does not fit before any floor is drawn
    (TASK_FLOORS); every pair that table refuses also fails the check on the drawn floor."""
    from evoimrl.world.tasks import TASK_FLOORS

    assert {(f, t) for t, fs in TASK_FLOORS.items() for f in fs} == {
        (c[0], c[1]) for c in COMPATIBLE}
    for tasks, floors in TASK_FLOORS.items():
        ts = build_tasks(WorldConfig(floor=floors[0], tasks=tasks))
        for floor in set(FLOORS) - set(floors):
            fitting = next(t for t, fs in TASK_FLOORS.items() if floor in fs)
            with pytest.raises(ConfigError, match="not on a junction"):
                validate_tasks(build_floor(WorldConfig(floor=floor, tasks=fitting)), ts, ROBOT)
            with pytest.raises(ConfigError, match=f"with world.floor = {floor}"):
                WorldConfig(floor=floor, tasks=tasks).validate()


def test_every_floor_and_task_set_is_covered():
    assert {c[0] for c in COMPATIBLE} == set(FLOORS)
    assert {c[1] for c in COMPATIBLE} == set(TASK_SETS)


@pytest.mark.parametrize("floor", list(FLOORS))
def test_every_floor_has_three_colours_and_junctions(floor):
    fl = build_floor(WorldConfig(floor=floor, tasks="squares4" if floor == "squares" else "star6"))
    assert set(np.unique(fl.raster)) >= {0, RED, GREEN, BLUE}
    assert len(fl.junctions) > 10
    assert fl.raster.shape == (960, 960)


def test_paper_tasks_match_the_spec_table():
    tasks = build_tasks(WorldConfig())
    table = {"T0": ((60, 85.36), 60, (180, 154.64)), "T1": ((120, 50.72), 60, (120, 189.28)),
             "T2": ((180, 85.36), 180, (60, 154.64)), "T3": ((180, 154.64), 180, (60, 85.36)),
             "T4": ((120, 189.28), 300, (120, 50.72)), "T5": ((60, 154.64), 300, (180, 85.36))}
    for t in tasks:
        start, heading, target = table[t.name]
        np.testing.assert_allclose(t.start, start, atol=0.01)
        np.testing.assert_allclose(t.target, target, atol=0.01)
        assert t.heading == heading
        assert math.isclose(t.distance, 138.564, abs_tol=1e-3)
        assert t.path_length == 160.0
    fl = build_floor(WorldConfig())
    assert route_colours(fl, tasks[0]) == ["green", "red", "green", "red"]
    assert route_colours(fl, tasks[4]) == ["blue", "green", "blue", "green"]


def test_task_set_on_the_wrong_floor_is_rejected():
    with pytest.raises(ConfigError, match="world.tasks"):
        build_world(*_world_cfgs(load_config("literal", overrides=["world.floor=squares"])))


def test_noise_region_fills_a_rectangle_with_random_colours():
    world = WorldConfig(noise_region=(20.0, 20.0, 100.0, 60.0))
    fl = build_floor(world)
    block = fl.raster[80:240, 80:400]
    assert 0.15 < np.mean(block > 0) < 0.45
    np.testing.assert_array_equal(fl.raster[500:, 500:], HEX.raster[500:, 500:])
