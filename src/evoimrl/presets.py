"""The deviations of the default ``paper`` preset from the ``literal`` reading.

Each entry changes one named config field; docs/model.md gives for each the paper's statement,
the choice made here, the reason and the measured effect. ``quick`` and ``smoke`` build on these.
"""

from __future__ import annotations

from typing import Any

PAPER_DEVIATIONS: dict[str, dict[str, Any]] = {}
