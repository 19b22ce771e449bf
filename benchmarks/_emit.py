"""The benchmark scripts' output: one JSON object on stdout, and in ``--out`` if given; a
refused argument as one line on stderr."""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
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


def refuse(message: str) -> None:
    """Stop before any work: ``script: message`` on one line of stderr, exit code 2."""
    print(f"{Path(sys.argv[0]).name}: {message}", file=sys.stderr)
    raise SystemExit(2)


def cpu() -> str:
    """The processor's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def proc_kb(text: str) -> dict[str, int]:
    """The ``Name:  123 kB`` lines of a /proc file (``status``, ``smaps_rollup``) as
    {name: kB}."""
    out = {}
    for line in text.splitlines():
        name, sep, value = line.partition(":")
        parts = value.split()
        if sep and len(parts) == 2 and parts[1] == "kB" and parts[0].isdigit():
            out[name] = int(parts[0])
    return out


def writable_out(out: str) -> None:
    """Refuse an ``--out`` that could not be written, before any work (so that none is lost
    at the end)."""
    path = Path(out)
    if not out or path.is_dir():
        refuse(f"--out: must be a file's path, got {out!r}")
    try:  # (its folder made now, as emit would; a file tried there, then removed)
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent):
            pass
    except OSError as e:
        refuse(f"--out: {out}: cannot write there ({e.strerror})")


def summary(doc: str) -> str:
    """A script's ``--help`` description: the first paragraph of its docstring, one line."""
    return " ".join(doc.strip().split("\n\n")[0].split())


class Parser(argparse.ArgumentParser):
    """An argument parser whose refusals are one line (:func:`refuse`), not a usage block."""

    def error(self, message: str) -> None:  # type: ignore[override]
        refuse(message)


def positive(text: str) -> int:
    """An argument's ``type``: an integer >= 1 (the scripts import no evoimrl for it)."""
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return int(text)


def spread(values: list[float], digits: int = 1) -> dict:
    """Repeated timings as ``{"best", "median", "per_repeat"}``, rounded to ``digits``."""
    return {"best": round(min(values), digits), "median": round(statistics.median(values), digits),
            "per_repeat": [round(v, digits) for v in values]}


def ratios(num: list[float], den: list[float]) -> dict:
    """Repeat-by-repeat ratios num / den as ``{"median", "per_repeat"}`` (3 digits)."""
    rs = [a / b for a, b in zip(num, den, strict=True)]
    return {"median": round(statistics.median(rs), 3), "per_repeat": [round(v, 3) for v in rs]}
