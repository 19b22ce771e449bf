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


VERDICT_MARGIN = 0.5  # assumption: a response difference that counts (outputs lie in (-1, 1))


def colour_patterns(retina_rows: tuple[float, ...], retina_columns: tuple[float, ...],
                    trail_width: float) -> dict[str, np.ndarray]:
    """Single-colour retina patterns: ``none`` (bare floor), and for each colour c
    ``trail_c`` (the robot centred on a straight trail of colour c, facing along it: colour c
    at every sampling point within half a trail width of the axis) and ``full_c`` (colour c at
    every point). Input 3 j + c is colour c at point j (near row first, left to right)."""
    n_points = len(retina_rows) * len(retina_columns)
    lateral = np.tile(np.asarray(retina_columns, dtype=np.float64), len(retina_rows))
    on_trail = np.abs(lateral) < trail_width / 2
    out = {"none": np.zeros(3 * n_points)}
    for c, name in enumerate(("red", "green", "blue")):
        trail = np.zeros(3 * n_points)
        trail[3 * np.flatnonzero(on_trail) + c] = 1.0
        full = np.zeros(3 * n_points)
        full[c::3] = 1.0
        out[f"trail_{name}"], out[f"full_{name}"] = trail, full
    return out


def colour_responses(w: np.ndarray, patterns: dict[str, np.ndarray]) -> dict[str, float]:
    """The reinforcer's output on each pattern of :func:`colour_patterns`."""
    return {name: reinforcer_output(w, x) for name, x in patterns.items()}


def reinforcer_verdict(w: np.ndarray, patterns: dict[str, np.ndarray],
                       margin: float = VERDICT_MARGIN) -> str:
    """What a reinforcer rewards, from its responses to a trail of each colour
    (model.md#reinforcer-verdicts): the colour c whose trail it rewards at least ``margin``
    more than bare floor and than the trail of any other colour; ``mixed`` when two or more
    colours' trails are rewarded ``margin`` above bare floor with no such winner; ``none``
    when no trail is."""
    r = colour_responses(w, patterns)
    trails = np.array([r[f"trail_{c}"] for c in ("red", "green", "blue")])
    above = trails - r["none"] >= margin
    if not above.any():
        return "none"
    best = int(np.argmax(trails))
    others = np.delete(trails, best)
    if above[best] and trails[best] - others.max() >= margin:
        return ("red", "green", "blue")[best]
    return "mixed"
