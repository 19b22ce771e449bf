"""The benchmark scripts' output: one JSON object on stdout, and in ``--out`` if given."""

from __future__ import annotations

import json
from pathlib import Path


def emit(result: dict, out: str | None) -> int:
    """Print ``result`` as indented JSON and, with ``out``, write it there too (its folder
    made if needed). Returns 0, the script's exit code."""
    text = json.dumps(result, indent=1)
    print(text)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text + "\n")
    return 0
