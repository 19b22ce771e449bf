"""The Gymnasium environment: API checks, vectorisation, and the same physics as the reference."""

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import evoimrl  # noqa: E402,F401  (registers the ids)
from evoimrl.envs import ENV_IDS  # noqa: E402
from evoimrl.envs.hexfloor import HexFloorEnv  # noqa: E402
from evoimrl.world.robot import hits_wall, motor_command, move, read_retina  # noqa: E402


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_check_env_passes(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=False)


def test_observation_and_action_spaces():
    env = gym.make("evoimrl/HexFloor-v0", render_mode="rgb_array")
    assert env.observation_space == gym.spaces.MultiBinary(36)
    assert env.action_space.shape == (2,) and env.action_space.low.min() == 0.0
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.int8 and obs.shape == (36,)
    assert info["pose"][:2] == pytest.approx(env.unwrapped.task.start)
    frame = env.render()
    assert frame.shape == (240, 240, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) >= 5  # floor, 3 trails, robot


def test_env_steps_like_the_reference_world():
    """Same actions -> the same poses and observations as the plain reference functions."""
    env = gym.make("evoimrl/HexFloor-v0", task="T2").unwrapped
    cfg, floor = env.cfg, env.world.floor
    obs, _ = env.reset(seed=3)
    ref_rng = np.random.default_rng(0)
    ref_rng.bit_generator.state = env.np_random.bit_generator.state  # the same wall draws
    x, y = env.task.start
    h = math.radians(env.task.heading)
    np.testing.assert_array_equal(obs, read_retina(floor, cfg.robot, x, y, h))
    rng = np.random.default_rng(1)
    successes = walls = 0
    for i in range(3000):
        if (i // 150) % 2 == 0:  # wander: random actions, often straight and fast (walls)
            a = rng.random(2)
            if i % 7 == 0:
                a[1] = 1.0
        else:  # home in on the target at full speed (successes)
            tx, ty = env.task.target
            bearing = math.degrees(math.atan2(ty - y, tx - x) - h)
            turn = max(-30.0, min(30.0, (bearing + 180.0) % 360.0 - 180.0))
            a = np.array([(turn / 30.0 + 1.0) / 2.0, 1.0])
        obs, reward, *_ , info = env.step(a)
        turn, dist = motor_command(a, cfg.robot)
        m = cfg.robot.wall_margin
        hit = hits_wall(x, y, h, turn, dist, floor.size, m)
        x, y, h, _ = move(x, y, h, turn, dist, floor.size, m, ref_rng.random() if hit else 0.0)
        walls += hit
        if math.dist((x, y), env.task.target) <= cfg.world.target_radius:
            x, y = env.task.start
            h = math.radians(env.task.heading)
            successes += 1
            assert reward == 1.0
        np.testing.assert_allclose(info["pose"][:2], (x, y), atol=1e-9)
        assert math.isclose(math.radians(info["pose"][2]), h, abs_tol=1e-9)
        np.testing.assert_array_equal(obs, read_retina(floor, cfg.robot, x, y, h))
    assert walls > 0 and successes >= 3
    assert info["successes"] == successes


def test_following_the_route_reaches_the_target():
    env = gym.make("evoimrl/HexFloor-v0", task=0, terminate_on_success=True).unwrapped
    env.reset(seed=0)
    task = env.task
    total, done = 0.0, False
    for k, heading in enumerate(task.route):  # turn to each edge, then drive 20 steps of 2 cm
        cur = math.degrees(env._pose[2])
        turn = (heading - cur + 180) % 360 - 180
        while abs(turn) > 1e-9 and not done:
            step = max(-30.0, min(30.0, turn))
            _, r, done, _, _ = env.step([(step / 30 + 1) / 2, 0.0])
            total += r
            turn -= step
        for _ in range(20):
            if done:
                break
            _, r, done, _, _ = env.step([0.5, 1.0])
            total += r
        del k
    assert done and total == 1.0


def test_truncation_is_configurable():
    env = gym.make("evoimrl/HexFloor-v0", max_steps=5)
    env.reset(seed=0)
    flags = [env.step(env.action_space.sample())[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_make_vec_runs():
    envs = gym.make_vec("evoimrl/HexFloor-v0", num_envs=3, vectorization_mode="sync")
    obs, _ = envs.reset(seed=[0, 1, 2])
    assert obs.shape == (3, 36)
    for _ in range(10):
        obs, rew, term, trunc, _ = envs.step(envs.action_space.sample())
    assert obs.shape == (3, 36) and rew.shape == (3,)
    envs.close()


def test_bad_arguments_are_clear():
    with pytest.raises(ValueError, match="task"):
        gym.make("evoimrl/HexFloor-v0", task="T9")
    with pytest.raises(ValueError, match="render_mode"):
        HexFloorEnv(render_mode="human")


@pytest.mark.parametrize("kwargs,error,name", [
    ({"task": None}, TypeError, "task"), ({"task": 1.5}, TypeError, "task"),
    ({"task": True}, TypeError, "task"), ({"max_steps": "10"}, TypeError, "max_steps"),
    ({"max_steps": 2.5}, TypeError, "max_steps"), ({"max_steps": True}, TypeError, "max_steps"),
    ({"max_steps": 0}, ValueError, "max_steps"), ({"config": 3}, TypeError, "config"),
    ({"config": None}, TypeError, "config"), ({"tasks": ""}, ValueError, "tasks"),
    ({"terminate_on_success": "no"}, TypeError, "terminate_on_success"),
    ({"floor": 1}, TypeError, "floor"), ({"floor": "squares", "tasks": "star6"}, ValueError,
                                         "world.tasks")])
def test_bad_argument_types_name_the_argument(kwargs, error, name):
    with pytest.raises(error, match=name):
        HexFloorEnv(**kwargs)


@pytest.mark.parametrize("action", [[np.nan, 0.5], [0.5, np.nan], [1.0], "fast"])
def test_a_nan_or_malformed_action_is_refused_naming_the_action(action):
    env = HexFloorEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    env.step([np.inf, -np.inf])  # clipped to the action space, as before
    assert env.observation_space.contains(env.step([0.5, 0.5])[0])


def test_seeding_is_through_reset_only():
    e1, e2 = gym.make("evoimrl/HexFloor-v0"), gym.make("evoimrl/HexFloor-v0")
    e1.reset(seed=4)
    e2.reset(seed=4)
    a = np.array([0.9, 1.0])
    for _ in range(400):  # reaches a wall: the random turn comes from np_random
        o1, *_, i1 = e1.step(a)
        o2, *_, i2 = e2.step(a)
    assert i1["pose"] == i2["pose"]


def test_a_config_keeps_its_fields_on_another_floor():
    from evoimrl.config import load_config

    cfg = load_config("paper", overrides=["robot.sensor_noise=0.05", "world.target_radius=12"])
    env = HexFloorEnv(floor="squares", config=cfg)
    assert env.cfg.world.floor == "squares" and env.cfg.world.tasks == "squares4"
    assert env.cfg.robot.sensor_noise == 0.05 and env.cfg.world.target_radius == 12.0
    assert env.cfg.selector == cfg.selector and env.cfg.experts == cfg.experts


def test_the_registered_envs_set_max_episode_steps():
    env = gym.make("evoimrl/HexFloor-v0")
    assert env.spec.max_episode_steps == 5000
