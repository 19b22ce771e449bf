"""The error type of bad input, in a module that imports nothing of evoimrl.

Every layer (world, config, learners, lifetime, evolution, CLI) raises :class:`ConfigError`
for a bad value, key or file; the CLI turns it into one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
from typing import Any, NoReturn


class ConfigError(ValueError):
    """A configuration value, key or file is invalid. The message names the field."""


def require(cond: bool, name: str, msg: str, value: Any) -> None:
    """Raise ``ConfigError("name: msg, got value")`` unless ``cond``."""
    if not cond:
        raise ConfigError(f"{name}: {msg}, got {value!r}")


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose refusal of a command line is one line on stderr
    (``LABEL: error: ...``, the label its program's name unless a subclass sets one) and exit
    code 2, not a usage block."""

    label: str | None = None

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.label or self.prog}: error: {message}\n")
