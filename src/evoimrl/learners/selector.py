"""The selector: an actor-critic that gives control to one expert per step (Sec. III-C).

Plain, dense reference of :func:`evoimrl.lifetime.kernels.select` and
:func:`~evoimrl.lifetime.kernels.selector_learn`.
"""

from __future__ import annotations

import math

import numpy as np

from evoimrl.learners.expert import sigmoid, with_bias


def choice_probabilities(U: np.ndarray, x: np.ndarray, policy: str) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """Returns (outputs, probabilities of choosing each expert).

    ``literal``: outputs p = sigmoid(U x~) are pseudo-probabilities, expert k is chosen with
    p_k / sum p. ``softmax``: outputs are the softmax pi of U x~, used as they are."""
    z = U @ with_bias(x)
    if policy == "literal":
        p = np.array([sigmoid(float(v)) for v in z])
        return p, p / p.sum()
    e = np.array([math.exp(float(v - z.max())) for v in z])
    pi = e / e.sum()
    return pi, pi


def choose(U: np.ndarray, x: np.ndarray, policy: str, u: float) -> tuple[int, np.ndarray]:
    """Pick an expert with the uniform draw u (inverse CDF); returns (k, outputs)."""
    out, _ = choice_probabilities(U, x, policy)
    total = float(out.sum()) if policy == "literal" else 1.0
    k = int(np.searchsorted(np.cumsum(out), u * total, side="right"))
    return min(k, len(out) - 1), out


def actor_factor(out: np.ndarray, k: int, policy: str) -> np.ndarray:
    """g with U_j += lr * delta * g_j * x~. literal: g_k = (1 - p_k) p_k (1 - p_k) (delta rule
    toward 1 for the chosen unit), others 0. softmax: g_j = [j == k] - pi_j."""
    if policy == "literal":
        g = np.zeros_like(out)
        g[k] = (1.0 - out[k]) * out[k] * (1.0 - out[k])
        return g
    g = -out.copy()
    g[k] += 1.0
    return g


def entropy_gradient(pi: np.ndarray) -> np.ndarray:
    """dH/dz_j = -pi_j (log pi_j + H) of the softmax entropy H = -sum pi log pi (assumption:
    exploration bonus, ``selector.entropy``)."""
    logp = np.log(np.maximum(pi, 1e-300))
    h = -float(np.sum(pi * logp))
    return -pi * (logp + h)


def selector_update(U: np.ndarray, u_w: np.ndarray, EU: np.ndarray, eu: np.ndarray,
                    x_prev: np.ndarray, x: np.ndarray, out_prev: np.ndarray, k: int,
                    reward: float, terminal: bool, gamma: float, lr_critic: float,
                    lr_actor: float, lam_actor: float, lam_critic: float, policy: str,
                    entropy: float = 0.0) -> float:
    """TD error delta = reward + gamma V_s(x) - V_s(x_prev) (V_s(x) = 0 after a success);
    evaluator u += lr delta x~_prev and actor U_j += lr delta g_j x~_prev, or with
    accumulating eligibility traces (decay gamma * lambda) when lambda > 0; then, for the
    softmax policy with ``entropy`` > 0, U_j += lr_actor entropy dH/dz_j x~_prev. In place."""
    xt = with_bias(x_prev)
    v_next = 0.0 if terminal else float(u_w @ with_bias(x))
    delta = reward + gamma * v_next - float(u_w @ xt)
    g = actor_factor(out_prev, k, policy)
    if lam_critic > 0:
        eu *= gamma * lam_critic
        eu += xt
        u_w += lr_critic * delta * eu
    else:
        u_w += lr_critic * delta * xt
    if lam_actor > 0:
        EU *= gamma * lam_actor
        EU += np.outer(g, xt)
        U += lr_actor * delta * EU
    else:
        U += lr_actor * delta * np.outer(g, xt)
    if policy == "softmax" and entropy > 0:
        U += lr_actor * entropy * np.outer(entropy_gradient(out_prev), xt)
    return delta
