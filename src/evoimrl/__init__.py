"""evoimrl: evolved internal reinforcers for an intrinsically motivated RL robot.

A fast, tested implementation of Schembri, Mirolli & Baldassarre, "Evolving Internal Reinforcers
for an Intrinsically Motivated Reinforcement-Learning Robot" (ICDL 2007).
"""

import importlib.util as _util

__version__ = "0.1.0"

if _util.find_spec("gymnasium") is not None:  # the optional [gym] extra
    from evoimrl.envs import register_envs as _register_envs

    _register_envs()
