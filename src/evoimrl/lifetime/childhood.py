"""Measures of childhood: whom the selector trains, where, and when each expert becomes skilled.

Definitions (assumptions; the paper shows them as pictures, Fig. 3a-b):

- **colour under the retina**: the floor's colour at the centre of the retina's sampling patch
  (the mean of the sampling points: 19 cm ahead on the robot's axis for the paper's retina),
  read from the floor raster at the step's pose, before the move. One of ``red``, ``green``,
  ``blue``; ``none`` on bare floor, ``mixed`` where trails meet (a junction shows the union of
  their colours). It is the floor's colour, not the (possibly noisy) reading;
- **window**: the last 10 % of childhood (``WINDOW``);
- ``assignment``: N x 3 matrix, column c = P(chosen expert k | colour c under the retina) over
  the window (``nan`` for a colour never under the retina there);
- ``specialisation``: normalised mutual information between the colour under the retina
  (steps on one of the three colours) and the chosen expert over the window:
  I(C; K) / ((H(C) + H(K)) / 2), in [0, 1] (the arithmetic normalisation, scikit-learn's
  default): 0 when the choice ignores the colour, 1 when each colour has its own expert and
  every expert its colour;
- ``share``: each expert's fraction of the childhood choices per ``lifetime.curve_bin`` steps;
- ``time_to_skill``: per expert, the first childhood step at which, checked every
  ``SKILL_EVERY`` steps and at the end of childhood, it follows some colour specifically: it
  meets the follower targets there and its on-colour fraction exceeds its mean on the other
  colours by 0.15 (:func:`diagnostics.follows_specifically`: without that margin an untrained
  expert at full speed passes the targets on one colour by chance); ``None`` if never;
- ``noise_share``: the fraction of childhood steps with the retina's centre inside
  ``world.noise_region`` (``None`` when no region is set).

The kernel counts (chosen expert x colour) over the window and the choices per bin, and keeps
the actors every ``SKILL_EVERY`` steps; this module turns those into the measures.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from evoimrl.world.robot import CONTEXTS  # the columns of the kernel's counts

WINDOW = 0.10  # the last 10 % of childhood
SKILL_EVERY = 5_000  # childhood steps between two checks of the experts' skill


def assignment(counts: np.ndarray) -> np.ndarray:
    """(N, 3): P(expert k | colour c) from the (N, 5) counts of (expert, context)."""
    c = np.asarray(counts, dtype=np.float64)[:, :3]
    total = c.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, c / total, np.nan)


def _entropy(p: np.ndarray) -> float:
    p = p[p > 0]
    return float(-(p * np.log(p)).sum())


def specialisation(counts: np.ndarray) -> float:
    """Normalised mutual information I(C; K) / ((H(C) + H(K)) / 2) between the colour (red,
    green, blue) under the retina and the chosen expert; 0 when either is constant."""
    joint = np.asarray(counts, dtype=np.float64)[:, :3]
    n = joint.sum()
    if n == 0:
        return 0.0
    pkc = joint / n
    hk, hc = _entropy(pkc.sum(axis=1)), _entropy(pkc.sum(axis=0))
    if hk == 0 or hc == 0:
        return 0.0
    mi = hk + hc - _entropy(pkc.ravel())
    return float(min(1.0, max(0.0, mi / ((hk + hc) / 2))))


def share(choices_per_bin: np.ndarray) -> np.ndarray:
    """(N, bins) fractions of each bin's choices."""
    c = np.asarray(choices_per_bin, dtype=np.float64)
    total = c.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, c / total, np.nan)


def measures(counts: np.ndarray, choices_per_bin: np.ndarray, noise_steps: int,
             child_steps: int, has_noise_region: bool) -> dict[str, Any]:
    """The ``childhood`` object of ``evoimrl lifetime --json`` (definitions above; the time to
    skill is added by :func:`evoimrl.lifetime.run.run_lifetime` with ``measures=True``)."""
    a = assignment(counts)
    out: dict[str, Any] = {
        "window_steps": int(np.asarray(counts).sum()),
        "assignment": [[None if math.isnan(v) else float(v) for v in row] for row in a],
        "specialisation": specialisation(counts),
        "contexts": {name: int(np.asarray(counts)[:, i].sum())
                     for i, name in enumerate(CONTEXTS)},
        "share": [[None if math.isnan(v) else float(v) for v in row]
                  for row in share(choices_per_bin)],
        "noise_share": (noise_steps / child_steps if child_steps else 0.0)
        if has_noise_region else None,
    }
    return out
