"""Gymnasium environments of the robot's world (``pip install "evoimrl[gym]"``).

Registered on ``import evoimrl`` when Gymnasium is installed::

    import gymnasium as gym
    import evoimrl  # noqa: F401  (registers the ids)
    env = gym.make("evoimrl/HexFloor-v0", task="T3")

or without the import: ``gym.make("evoimrl:evoimrl/HexFloor-v0")``.
"""

from __future__ import annotations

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
            gym.register(id=env_id, entry_point="evoimrl.envs.hexfloor:HexFloorEnv",
                         kwargs=kwargs)
