"""The selector's childhood reward: the paper's surprise and the field's other signals.

Plain, readable definitions (``selector.child_reward``; docs/model.md#childhood-rewards).
The compiled kernel (:mod:`evoimrl.lifetime.kernels`) implements the same formulas and is
tested against them. Each signal is computed at a childhood learning step (the same expert k
chosen at t - 1 and t), from the transition x_{t-1} -> x_t, and is multiplied by
``selector.child_reward_scale``. The *context* c of a step is the colour under the retina
(:func:`evoimrl.world.robot.colour_context`: red, green, blue, none or mixed).

- ``surprise`` (Sec. III-C): the chosen expert's TD error
  s = r_k(x_t) + gamma V_k(x_t) - V_k(x_{t-1});
- ``none``: no intrinsic reward; the selector does not learn in childhood, so its choices
  stay those of its random initial weights;
- ``prediction_error`` (knowledge-based, as in IMRL's curiosity): a linear predictor per
  expert learns to predict the expert's next reward from the current input,
  p_k = w_k . x~_{t-1}, by the delta rule w_k += predictor_lr e x~_{t-1}; the signal is the
  size of its error |e|, e = r_k(x_t) - p_k (before the update);
- ``competence_progress`` (competence-based): the expert's competence in a context is its
  expected discounted reward from that context, learned twice by context-level TD,
  C[k, c_{t-1}] += rate (r_k(x_t) + gamma C[k, c_t] - C[k, c_{t-1}]), once fast
  (``progress_fast``) and once slow (``progress_slow``); the signal is the recent improvement
  C_fast[k, c_{t-1}] - C_slow[k, c_{t-1}] (after both updates);
- ``surprise_positive``: max(s, 0), the part of the surprise that says "better than expected";
- ``surprise_corrected``: s - b[k, c_{t-1}], the surprise minus its running mean for that
  expert in that context (b += progress_slow (s - b) after the signal is taken): the paper's
  signal without the bias of a critic that has not yet learned its expert's values.
"""

from __future__ import annotations

import numpy as np

from evoimrl.world.robot import CONTEXTS

N_CONTEXTS = len(CONTEXTS)  # red, green, blue, none, mixed


def prediction_error(Wp_k: np.ndarray, x_prev: np.ndarray, r: float, lr: float) -> float:
    """|r - w_k . x~_{t-1}|, then the predictor's delta-rule update (in place)."""
    xt = np.append(x_prev, 1.0)
    e = r - float(Wp_k @ xt)
    Wp_k += lr * e * xt
    return abs(e)


def competence_progress(Cf: np.ndarray, Cs: np.ndarray, k: int, c_prev: int, c: int,
                        r: float, gamma: float, fast: float, slow: float) -> float:
    """Context-level TD updates of the fast and slow competence of expert k (in place);
    returns Cf[k, c_prev] - Cs[k, c_prev]."""
    Cf[k, c_prev] += fast * (r + gamma * Cf[k, c] - Cf[k, c_prev])
    Cs[k, c_prev] += slow * (r + gamma * Cs[k, c] - Cs[k, c_prev])
    return float(Cf[k, c_prev] - Cs[k, c_prev])


def surprise_corrected(B: np.ndarray, k: int, c_prev: int, s: float, rate: float) -> float:
    """s - B[k, c_prev], then B[k, c_prev] moves toward s (in place)."""
    out = s - float(B[k, c_prev])
    B[k, c_prev] += rate * (s - B[k, c_prev])
    return out
