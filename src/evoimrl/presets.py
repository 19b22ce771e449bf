"""Every preset in one place: what it changes, and the preset it builds on.

A preset is a set of field updates over a base preset. ``literal`` is the config's defaults,
the paper read rule for rule; ``paper`` (the default) is ``literal`` plus the deviations of
:data:`PAPER_DEVIATIONS`, each documented in docs/model.md with the paper's statement, the
choice made here, the reason and its measured effect; ``quick`` and ``smoke`` are ``paper`` at a
smaller scale. This module imports nothing of evoimrl but the error type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from evoimrl.errors import ConfigError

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
        # the traces are for the adult reward, ~80 choices after the start; childhood's
        # reward (the chosen expert's surprise, at full strength) comes every learning step,
        # and with traces each update is ~50 times larger and spread over ~100 steps: the
        # selector then gives childhood to one expert (results/childhood_rewards)
        "childhood_traces": False,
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


@dataclass(frozen=True)
class Preset:
    """Field updates (``{section: {key: value}}``) applied over the ``base`` preset."""

    about: str
    updates: dict[str, dict[str, Any]] = field(default_factory=dict)
    base: str | None = None


PRESETS: dict[str, Preset] = {
    "paper": Preset("the paper's model with the documented deviations that make it learn "
                    "(docs/model.md)", PAPER_DEVIATIONS, base="literal"),
    "literal": Preset("the paper's text read rule for rule (docs/model.md); measured not to "
                      "learn"),
    "quick": Preset("paper at 1/5 of the lifetime and a 20 x 10 GA", {
        "lifetime": {"childhood_steps_per_expert": 20_000, "adulthood_steps_per_task": 100_000,
                     "fitness_window": 10_000},
        "evolution": {"population": 20, "generations": 10, "parents": 4},
    }, base="paper"),
    "smoke": Preset("paper at a tiny scale, for tests", {
        "lifetime": {"childhood_steps_per_expert": 1_000, "adulthood_steps_per_task": 2_000,
                     "fitness_window": 1_000, "curve_bin": 500},
        "evolution": {"population": 6, "generations": 3, "parents": 2, "offspring_per_parent": 3},
    }, base="paper"),
}


def preset_updates(name: str) -> dict[str, dict[str, Any]]:
    """All updates a preset applies to the default fields: its base's, then its own."""
    if name not in PRESETS:
        raise ConfigError(f"preset: must be one of {', '.join(PRESETS)}, got {name!r}")
    preset = PRESETS[name]
    out = preset_updates(preset.base) if preset.base is not None else {}
    for sec, vals in preset.updates.items():
        out[sec] = {**out.get(sec, {}), **vals}
    return out
