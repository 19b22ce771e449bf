"""Progress of long work: a live one-line bar on a terminal, plain log lines elsewhere."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _clock(seconds: float) -> str:
    s = int(max(0.0, seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class GenerationProgress:
    """Generation, individuals done, elapsed, ETA, best and mean fitness so far."""

    def __init__(self, generations: int, population: int, first: int = 0,
                 stream: TextIO | None = None, quiet: bool = False, label: str = "") -> None:
        self.generations, self.population, self.first = generations, population, first
        self.label = label  # printed before every line (a study names its GA run)
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self.done_total = 0
        self.gen = first
        self.done = 0
        self.best = float("-inf")
        self.fit_sum = 0.0

    def start_generation(self, g: int) -> None:
        self.gen, self.done, self.fit_sum = g, 0, 0.0
        self.best = float("-inf")

    def individual_done(self, fitness: float) -> None:
        self.done += 1
        self.done_total += 1
        self.best = max(self.best, fitness)
        self.fit_sum += fitness
        if self.tty and not self.quiet:
            self._draw()

    def _eta(self) -> float:
        elapsed = time.perf_counter() - self.t0
        remaining = (self.generations - self.first) * self.population - self.done_total
        return elapsed / max(1, self.done_total) * remaining

    def _draw(self) -> None:
        width = 20
        filled = int(width * self.done / self.population)
        bar = "#" * filled + "-" * (width - filled)
        mean = self.fit_sum / max(1, self.done)
        line = (f"\r{self.label}gen {self.gen + 1}/{self.generations} [{bar}] "
                f"{self.done}/{self.population}"
                f"  {_clock(time.perf_counter() - self.t0)} elapsed, ETA {_clock(self._eta())}"
                f"  best {self.best:.3f} mean {mean:.3f}")
        self.stream.write(line)
        self.stream.flush()

    def end_generation(self, best: float, mean: float, wall_s: float) -> None:
        if self.quiet:
            return
        if self.tty:
            self.stream.write("\r\x1b[2K")
        self.stream.write(f"{self.label}gen {self.gen + 1}/{self.generations}: best {best:.4f} "
                          f"mean {mean:.4f} ({wall_s:.1f} s; elapsed "
                          f"{_clock(time.perf_counter() - self.t0)}, ETA {_clock(self._eta())})\n")
        self.stream.flush()
