"""Experts: actor and evaluator learning from their reinforcer's surprise (Sec. III-C).

Plain, dense reference of the rules the compiled kernel implements
(:func:`evoimrl.lifetime.kernels.expert_learn`, :func:`~evoimrl.lifetime.kernels.expert_act`).
``x~ = [x, 1]``: every network has a bias weight, stored last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evoimrl.config import Config
from evoimrl.learners.reinforcer import reinforcer_output


def sigmoid(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def with_bias(x: np.ndarray) -> np.ndarray:
    return np.append(x, 1.0)


def actor_output(A_k: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y = sigmoid(A_k x~) in (0, 1)^2: first unit the turn, second the translation."""
    xt = with_bias(x)
    return np.array([sigmoid(float(A_k[o] @ xt)) for o in range(2)])


def evaluation(v_k: np.ndarray, x: np.ndarray) -> float:
    """V_k(x) = v_k . x~ (linear evaluator)."""
    return float(v_k @ with_bias(x))


def surprise(R_k: np.ndarray, v_k: np.ndarray, x_prev: np.ndarray, x: np.ndarray,
             gamma: float, r: float | None = None) -> float:
    """s = r_k(x_t) + gamma V_k(x_t) - V_k(x_{t-1}) (Sec. III-C, discount 0.9); ``r``, if
    given, replaces the reinforcer's output r_k(x_t)."""
    if r is None:
        r = reinforcer_output(R_k, x)
    return r + gamma * evaluation(v_k, x) - evaluation(v_k, x_prev)


def expert_update(R_k: np.ndarray, A_k: np.ndarray, v_k: np.ndarray, x_prev: np.ndarray,
                  x: np.ndarray, a_prev: np.ndarray, y_prev: np.ndarray, gamma: float,
                  lr_critic: float, lr_actor: float, actor_rule: str,
                  r: float | None = None) -> float:
    """Update evaluator and actor in place; return the surprise (``r``: see :func:`surprise`).

    Evaluator: v += lr * s * x~_{t-1}. Actor (delta rule toward the executed action when
    s > 0, away from it when s < 0): A_o += lr * s * (a_o - y_o) * f_o * x~_{t-1}, with
    f_o = y_o (1 - y_o) for the ``literal`` rule and 1 for ``gaussian``."""
    s = surprise(R_k, v_k, x_prev, x, gamma, r)
    xt = with_bias(x_prev)
    v_k += lr_critic * s * xt
    g = a_prev - y_prev
    if actor_rule == "literal":
        g = g * y_prev * (1.0 - y_prev)
    A_k += lr_actor * s * np.outer(g, xt)
    return s


def layer_gradients(W1: np.ndarray, W2: np.ndarray, xt: np.ndarray,
                    fac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gradients (of W1, of W2) of sum_j fac_j z_j, z = W2 [tanh(W1 x~), 1]: one hidden
    layer of tanh units, the bias' input last in both layers."""
    h = np.tanh(W1 @ xt)
    d_h = (1.0 - h * h) * (W2[:, :-1].T @ fac)
    return np.outer(d_h, xt), np.outer(fac, np.append(h, 1.0))


@dataclass
class HiddenExpert:
    """An expert with one hidden layer of H tanh units in its actor and in its evaluator
    (beyond the paper, ``experts.hidden`` = H > 0): y = sigmoid(Wa2 [tanh(Wa1 x~), 1]),
    V = wv2 . [tanh(Wv1 x~), 1]. Plain, dense reference of
    :func:`evoimrl.lifetime.kernels.expert_learn_hidden`."""

    Wa1: np.ndarray  # (H, D)
    Wa2: np.ndarray  # (2, H + 1): turn, translation
    Wv1: np.ndarray  # (H, D)
    wv2: np.ndarray  # (H + 1,)

    def actor_output(self, x: np.ndarray) -> np.ndarray:
        z = self.Wa2 @ np.append(np.tanh(self.Wa1 @ with_bias(x)), 1.0)
        return np.array([sigmoid(float(v)) for v in z])

    def value(self, x: np.ndarray) -> float:
        return float(self.wv2 @ np.append(np.tanh(self.Wv1 @ with_bias(x)), 1.0))


def hidden_expert_update(net: HiddenExpert, x_prev: np.ndarray, x: np.ndarray,
                         a_prev: np.ndarray, y_prev: np.ndarray, gamma: float, lr_critic: float,
                         lr_actor: float, actor_rule: str, r: float) -> float:
    """:func:`expert_update` for a :class:`HiddenExpert`: the same surprise s and the same
    factors (s for the evaluator, s g_o for the actor's outputs, g as in
    :func:`expert_update`), back-propagated through the hidden layer at x_prev with the
    weights before the update. In place; returns s."""
    s = r + gamma * net.value(x) - net.value(x_prev)
    xt = with_bias(x_prev)
    gv1, gv2 = layer_gradients(net.Wv1, net.wv2[None, :], xt, np.ones(1))
    g = a_prev - y_prev
    if actor_rule == "literal":
        g = g * y_prev * (1.0 - y_prev)
    ga1, ga2 = layer_gradients(net.Wa1, net.Wa2, xt, g)
    net.Wv1 += lr_critic * s * gv1
    net.wv2 += lr_critic * s * gv2[0]
    net.Wa1 += lr_actor * s * ga1
    net.Wa2 += lr_actor * s * ga2
    return s


def linear_follower(cfg: Config, colour: int, gain: float = 3.0, search: float = 0.0,
                    speed: float = 3.0) -> np.ndarray:
    """Hand-built linear follower of ``colour``, actor weights (2, D) (assumption: the "ideal
    experts" of model.md#what-the-literal-reading-does, used to test adulthood alone).

    Turn unit: each ``colour`` receptor weighs ``gain * lateral / max|lateral|`` (colour on
    the left turns left); ``search`` > 0 adds a bias that turns left when the colour is out of
    view, cancelled by -search / n on the n central receptors so that a robot centred on the
    trail goes straight. Speed unit: bias ``speed`` (sigmoid(3) * 2 cm = 1.9 cm per step)."""
    lateral = np.tile(np.asarray(cfg.robot.retina_columns, dtype=np.float64),
                      len(cfg.robot.retina_rows))
    W = np.zeros((2, cfg.robot.n_inputs + 1))
    central = np.isclose(np.abs(lateral), np.min(np.abs(lateral)))
    for j, lat in enumerate(lateral):
        W[0, 3 * j + colour] = gain * lat / np.max(np.abs(lateral))
        if central[j]:
            W[0, 3 * j + colour] -= search / int(central.sum())
    W[0, -1] = search
    W[1, -1] = speed
    return W
