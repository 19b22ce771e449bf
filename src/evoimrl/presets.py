"""The deviations of the default ``paper`` preset from the ``literal`` reading.

Each entry changes one named config field; docs/model.md gives for each the paper's statement,
the choice made here, the reason and the measured effect (ablation:
experiments/e08_ablation.py). ``quick`` and ``smoke`` build on these.
"""

from __future__ import annotations

from typing import Any

PAPER_DEVIATIONS: dict[str, dict[str, Any]] = {
    "selector": {
        # Sec. III-C says "pseudo-probabilities" trained by a delta rule; the literal reading
        # (p_k / sum p, update (1 - p) p (1 - p)) cannot make one choice dominant: softmax with
        # its policy gradient can.
        "policy": "softmax",
        # the only extrinsic reward is at the target, ~80 choices after the start, and the
        # linear critic on the aliased retina cannot carry it back: eligibility traces do.
        "actor_trace": 0.99,
        "critic_trace": 0.99,
        # the traced critic's updates are ~1 / (1 - 0.99^2) ~ 50 times larger and touch ~10
        # active inputs + bias each step: a smaller rate (the actor keeps the paper's 0.05)
        "lr_critic": 0.005,
        # a little entropy keeps the softmax from freezing on a wrong choice before the target
        # has been found
        "entropy": 0.005,
        # the surprise of an untrained critic is about its reinforcer's (mostly negative)
        # reward, that of a trained one about 0: at full scale the selector gives childhood to
        # one expert; a small scale keeps surprise as the reward without that collapse
        "child_reward_scale": 0.01,
    },
    "experts": {
        # a reinforcer rewarding "colour in view" pays as much for standing on it as for moving
        # along it: start fast (sigmoid(5) * 2 = 1.99 cm/step) where the literal sigmoid
        # derivative makes the speed unit learn slowly
        "init_speed_bias": 5.0,
        "lr_actor": 0.03,  # steering is learned through the sigmoid derivative: faster rate
        "noise_start": 0.15,  # less action noise: 0.3 on [0, 1] hides the steering signal
    },
    "lifetime": {
        # a robot that wandered far from its task rarely comes back: return to the start after
        # 300 steps without success (~3.5 x the 80-step route)
        "adult_timeout": 300,
    },
}
