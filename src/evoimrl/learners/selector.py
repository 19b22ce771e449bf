"""The selector: an actor-critic that gives control to one expert per step (Sec. III-C).

Plain, dense reference of :func:`evoimrl.lifetime.kernels.select` and
:func:`~evoimrl.lifetime.kernels.selector_learn`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from evoimrl.learners.expert import layer_gradients, sigmoid, with_bias


def choice_probabilities(U: np.ndarray, x: np.ndarray, policy: str) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """Returns (outputs, probabilities of choosing each expert).

    ``literal``: outputs p = sigmoid(U x~) are pseudo-probabilities, expert k is chosen with
    p_k / sum p. ``softmax``: outputs are the softmax pi of U x~, used as they are."""
    return policy_outputs(U @ with_bias(x), policy)


def choose(U: np.ndarray, x: np.ndarray, policy: str, u: float) -> tuple[int, np.ndarray]:
    """Pick an expert with the uniform draw u (inverse CDF); returns (k, outputs)."""
    return choose_from(U @ with_bias(x), policy, u)


def greedy_choice(U: np.ndarray, x: np.ndarray) -> int:
    """The expert of the largest logit U x~ (the first of equals), drawing nothing: a frozen
    sub-selector's choice (reference of :func:`evoimrl.lifetime.kernels.sub_best`)."""
    return int(np.argmax(U @ with_bias(x)))


def choose_from(z: np.ndarray, policy: str, u: float) -> tuple[int, np.ndarray]:
    """:func:`choose` on the logits z (of any selector network)."""
    out, _ = policy_outputs(z, policy)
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


@dataclass
class HiddenSelector:
    """The selector with one hidden layer of H tanh units (beyond the paper,
    ``selector.hidden`` = H > 0): actor logits z = Wa2 [tanh(Wa1 x~), 1], evaluation
    V = wv2 . [tanh(Wv1 x~), 1]; eligibility traces of every weight. Plain, dense reference
    of :func:`evoimrl.lifetime.kernels.selector_learn_hidden`."""

    Wa1: np.ndarray  # (H, D)
    Wa2: np.ndarray  # (N, H + 1)
    Wv1: np.ndarray  # (H, D)
    wv2: np.ndarray  # (H + 1,)
    traces: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.clear_traces()

    def clear_traces(self) -> None:
        self.traces = {name: np.zeros_like(getattr(self, name))
                       for name in ("Wa1", "Wa2", "Wv1", "wv2")}

    def logits(self, x: np.ndarray) -> np.ndarray:
        return self.Wa2 @ np.append(np.tanh(self.Wa1 @ with_bias(x)), 1.0)

    def value(self, x: np.ndarray) -> float:
        return float(self.wv2 @ np.append(np.tanh(self.Wv1 @ with_bias(x)), 1.0))


def policy_outputs(z: np.ndarray, policy: str) -> tuple[np.ndarray, np.ndarray]:
    """(outputs, probabilities) of the logits z (:func:`choice_probabilities`)."""
    if policy == "literal":
        p = np.array([sigmoid(float(v)) for v in z])
        return p, p / p.sum()
    e = np.array([math.exp(float(v - z.max())) for v in z])
    pi = e / e.sum()
    return pi, pi


def hidden_choose(net: HiddenSelector, x: np.ndarray, policy: str,
                  u: float) -> tuple[int, np.ndarray]:
    """:func:`choose` with the hidden-layer selector."""
    return choose_from(net.logits(x), policy, u)


def hidden_update(net: HiddenSelector, x_prev: np.ndarray, x: np.ndarray, out_prev: np.ndarray,
                  k: int, reward: float, terminal: bool, gamma: float, lr_critic: float,
                  lr_actor: float, lam_actor: float, lam_critic: float, policy: str,
                  entropy: float = 0.0) -> float:
    """:func:`selector_update` for the hidden-layer selector: the same TD error delta and
    actor factors g (:func:`actor_factor`), back-propagated through the hidden layer at
    x_prev with the current weights; with lambda > 0 every weight's trace
    e <- gamma lambda e + gradient and w += lr delta e, else w += lr delta gradient; then the
    entropy bonus along its own gradient (taken at the same weights). In place."""
    xt = with_bias(x_prev)
    v_next = 0.0 if terminal else net.value(x)
    delta = reward + gamma * v_next - net.value(x_prev)
    gv1, gv2 = layer_gradients(net.Wv1, net.wv2[None, :], xt, np.ones(1))
    fac = actor_factor(out_prev, k, policy)
    ga1, ga2 = layer_gradients(net.Wa1, net.Wa2, xt, fac)
    extra = None
    if policy == "softmax" and entropy > 0:
        extra = layer_gradients(net.Wa1, net.Wa2, xt,
                                 lr_actor * entropy * entropy_gradient(out_prev))
    for names, grads, lam, lr in ((("Wv1", "wv2"), (gv1, gv2[0]), lam_critic, lr_critic),
                                  (("Wa1", "Wa2"), (ga1, ga2), lam_actor, lr_actor)):
        for name, g in zip(names, grads, strict=True):
            w = getattr(net, name)
            if lam > 0:
                e = net.traces[name]
                e *= gamma * lam
                e += g
                w += lr * delta * e
            else:
                w += lr * delta * g
    if extra is not None:
        net.Wa1 += extra[0]
        net.Wa2 += extra[1]
    return delta
