"""evoimrl: evolved internal reinforcers for an intrinsically motivated RL robot.

A fast, tested implementation of Schembri, Mirolli & Baldassarre, "Evolving Internal Reinforcers
for an Intrinsically Motivated Reinforcement-Learning Robot" (ICDL 2007).
"""

__version__ = "0.1.0"
