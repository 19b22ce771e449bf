"""The progress display: a live bar on a terminal, plain lines elsewhere."""

import io

from evoimrl.progress import GenerationProgress


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_live_bar_on_a_terminal_shows_generation_individuals_eta_best_mean():
    out = Tty()
    p = GenerationProgress(generations=3, population=4, stream=out)
    p.start_generation(0)
    for f in (0.1, 0.4, 0.2, 0.3):
        p.individual_done(f)
    bar = out.getvalue().split("\r")[-1]
    assert bar.startswith("gen 1/3 [") and "4/4" in bar and "ETA" in bar
    assert "best 0.400" in bar and "mean 0.250" in bar
    p.end_generation(0.4, 0.25, 1.0)
    assert out.getvalue().endswith("\n") and "gen 1/3: best 0.4000 mean 0.2500" in out.getvalue()


def test_plain_lines_off_a_terminal_and_nothing_when_quiet():
    out = io.StringIO()
    p = GenerationProgress(generations=2, population=2, stream=out)
    p.start_generation(0)
    p.individual_done(0.5)
    assert out.getvalue() == ""  # no bar off a terminal
    p.end_generation(0.5, 0.5, 0.1)
    assert out.getvalue().count("\n") == 1 and "\r" not in out.getvalue()
    q = io.StringIO()
    p = GenerationProgress(generations=2, population=2, stream=q, quiet=True)
    p.start_generation(0)
    p.individual_done(0.5)
    p.end_generation(0.5, 0.5, 0.1)
    assert q.getvalue() == ""
