"""Gymnasium environments of the robot's world (``pip install -e ".[gym]"`` in a clone).

Registered on ``import evoimrl`` when Gymnasium is installed::

    import gymnasium as gym
    import evoimrl  # noqa: F401  (registers the ids)
    env = gym.make("evoimrl/HexFloor-v0", task="T3")

or without the import: ``gym.make("evoimrl:evoimrl/HexFloor-v0")``.
"""

from __future__ import annotations

DEFAULT_MAX_STEPS = 5000  # the default max_steps of HexFloorEnv

ENV_IDS = {
    "evoimrl/HexFloor-v0": {"floor": "hexagon"},
    "evoimrl/TriangleFloor-v0": {"floor": "triangles"},
    "evoimrl/SquareFloor-v0": {"floor": "squares"},
}


def register_envs() -> None:
    """Register one id per bundled floor (idempotent)."""
    import gymnasium as gym

    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            # TimeLimit: env.spec.max_episode_steps is set; the environment's own max_steps
            # (same default) truncates too, for direct construction without gym.make
            gym.register(id=env_id, entry_point="evoimrl.envs.hexfloor:HexFloorEnv",
                         kwargs=kwargs, max_episode_steps=DEFAULT_MAX_STEPS)
