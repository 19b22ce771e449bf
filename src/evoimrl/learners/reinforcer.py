"""Reinforcers: the evolved part of each expert (Sec. III-C (a)).

A reinforcer is a 2-layer network from the retina to one unit in (-1, 1):
``r_k(x) = 2 sigmoid(w_k . [x, 1]) - 1``. Its weights w_k are row k of the robot's genome
(:mod:`evoimrl.genomes`), never learned.
"""

from __future__ import annotations

import math

import numpy as np


def reinforcer_output(w: np.ndarray, x: np.ndarray) -> float:
    """r = 2 sigmoid(w . [x, 1]) - 1 for a dense binary input x."""
    z = float(np.dot(w[:-1], x) + w[-1])
    return 2.0 / (1.0 + math.exp(-z)) - 1.0
