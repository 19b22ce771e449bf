"""Junction switching (evoimrl.lifetime.junctions) on hand-built traces."""

import math

import numpy as np
import pytest

from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.junctions import GAP, crossings
from evoimrl.world.robot import colour_context, colour_contexts, retina_centre
from evoimrl.world.world import build_world

# on the hexagon floor, the red trail (80, 120)-(120, 120) meets the green trail
# (120, 120)-(140, 154.6) at the junction (120, 120)
RED = ((80.0, 120.0), (120.0, 120.0))
GREEN = ((120.0, 120.0), (140.0, 120.0 + 20.0 * math.sqrt(3.0)))


def centres_along(seg, start_cm, stop_cm):
    """Points 1 cm apart along ``seg`` from its first end."""
    (x0, y0), (x1, y1) = seg
    h = math.atan2(y1 - y0, x1 - x0)
    return [(x0 + d * math.cos(h), y0 + d * math.sin(h)) for d in np.arange(start_cm, stop_cm)]


def robot_path(cfg, centres):
    """Poses of a robot whose retina centre (straight ahead of it) passes through ``centres``:
    each step the robot moves towards the new centre until it is the retina's distance away
    (so it moves at most about 1 cm a step, as a robot would), heading at it."""
    a, lateral = retina_centre(cfg.robot)
    assert lateral == 0.0
    cx, cy = centres[0]
    x, y = cx - a, cy  # heading along +x first
    out = []
    for cx, cy in centres:
        h = math.atan2(cy - y, cx - x)
        x, y = cx - a * math.cos(h), cy - a * math.sin(h)
        out.append((x, y, h % (2 * math.pi)))
    return out


def trace_of(cfg, poses, experts):
    start = cfg.lifetime.adulthood_steps_per_task - cfg.lifetime.fitness_window
    tr = np.zeros((len(poses), K.N_T))
    for i, ((x, y, h), k) in enumerate(zip(poses, experts, strict=True)):
        tr[i, K.T_PHASE] = 0
        tr[i, K.T_STEP] = start + i
        tr[i, K.T_X], tr[i, K.T_Y], tr[i, K.T_HEADING] = x, y, h
        tr[i, K.T_EXPERT] = k
    return tr


def test_colour_contexts_match_colour_context(smoke):
    floor = build_world(smoke.world, smoke.robot).floor
    rng = np.random.default_rng(0)
    x, y = rng.uniform(20, 220, 2000), rng.uniform(20, 220, 2000)
    h = rng.uniform(0, 2 * math.pi, 2000)
    want = [colour_context(floor, smoke.robot, *p) for p in zip(x, y, h, strict=True)]
    got = colour_contexts(floor, smoke.robot, x, y, h)
    assert got.tolist() == want
    assert set(want) >= {0, 1, 2, 3}  # the test covers colours and bare floor


def red_then_green(cfg):
    """The robot's poses while its retina centre runs along the last 20 cm of the red trail,
    then the first 20 cm of the green one: (red part, green part)."""
    centres = centres_along(RED, 20.0, 40.0) + centres_along(GREEN, 0.0, 20.0)
    poses = robot_path(cfg, centres)
    return poses[:20], poses[20:]


def test_a_switch_at_the_junction_is_counted(smoke):
    red, green = red_then_green(smoke)
    floor = build_world(smoke.world, smoke.robot).floor
    ctx = colour_contexts(floor, smoke.robot, *np.array(red + green).T)
    assert ctx[0] == 0 and ctx[-1] == 1  # red, then green under the retina's centre
    best = [0, 1, 2]
    xs = crossings(smoke, trace_of(smoke, red + green, [0] * len(red) + [1] * len(green)), best)
    assert [(x["from"], x["to"], x["before"], x["switched"]) for x in xs] == [(0, 1, 1, 1)]
    # the selector that keeps the red follower on the green trail did not switch
    xs = crossings(smoke, trace_of(smoke, red + green, [0] * (len(red) + len(green))), best)
    assert [(x["before"], x["switched"]) for x in xs] == [(1, 0)]
    # ... and one that had the wrong expert before it
    xs = crossings(smoke, trace_of(smoke, red + green, [2] * len(red) + [1] * len(green)), best)
    assert [(x["before"], x["switched"]) for x in xs] == [(0, 1)]


def test_no_crossing_without_a_needed_switch_a_short_gap_or_one_episode(smoke):
    red, green = red_then_green(smoke)
    ks = [0] * len(red) + [1] * len(green)
    # one expert follows both colours: nothing to switch
    assert crossings(smoke, trace_of(smoke, red + green, ks), [0, 0, 2]) == []
    # no follower of green
    assert crossings(smoke, trace_of(smoke, red + green, ks), [0, None, 2]) == []
    # the junction's mixed colours last longer than a gap of 0 steps
    assert len(crossings(smoke, trace_of(smoke, red + green, ks), [0, 1, 2], gap=1)) == 0
    assert len(crossings(smoke, trace_of(smoke, red + green, ks), [0, 1, 2], gap=GAP)) == 1
    # a return to the start between them (a jump of the robot) ends the episode
    jump = [(30.0, 30.0, 0.0)]
    assert crossings(smoke, trace_of(smoke, red + jump + green, [0] + ks), [0, 1, 2]) == []


def test_crossings_need_every_step(smoke):
    red, green = red_then_green(smoke)
    tr = trace_of(smoke, red + green, [0] * (len(red) + len(green)))
    tr[:, K.T_STEP] = tr[0, K.T_STEP] + 25 * np.arange(len(tr))
    with pytest.raises(ValueError, match="trace_every=1"):
        crossings(smoke, tr, [0, 1, 2])
