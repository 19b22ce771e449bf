"""Train a Stable-Baselines3 PPO agent on the robot's world (no evoimrl learners involved).

    pip install "evoimrl[gym]" stable-baselines3 torch
    python examples/train_ppo.py --steps 200000 --task T0

Prints the successes per 5,000 steps of the trained policy next to a random policy's.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import evoimrl  # noqa: F401  (registers evoimrl/HexFloor-v0)


def successes(env: gym.Env, policy, steps: int, seed: int) -> int:
    obs, _ = env.reset(seed=seed)
    total = 0
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(policy(obs))
        total += int(r)
        if term or trunc:
            obs, _ = env.reset()
    return total


def main() -> None:
    from stable_baselines3 import PPO

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000, help="training steps")
    ap.add_argument("--task", default="T0")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    env = gym.make("evoimrl/HexFloor-v0", task=a.task, max_steps=2000)
    model = PPO("MlpPolicy", env, seed=a.seed, n_steps=1024, batch_size=256, verbose=0)
    model.learn(total_timesteps=a.steps)
    trained = successes(env, lambda o: model.predict(o, deterministic=True)[0], 5000, a.seed)
    rng = np.random.default_rng(a.seed)
    random = successes(env, lambda o: rng.random(2), 5000, a.seed)
    from evoimrl.world.tasks import max_successes

    w = env.unwrapped
    best = max_successes(w.task, 5000, w.cfg.world.target_radius, w.cfg.robot.max_speed)
    print(f"task {a.task}, {a.steps:,} PPO steps: {trained} successes per 5,000 steps "
          f"(random policy: {random}; straight-line maximum: {best})")


if __name__ == "__main__":
    main()
