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


def test_study_eta_leaves_out_the_start_up(monkeypatch, capsys):
    """The first job's time includes the workers' start-up: the ETA's pace is measured from
    the first job finished on, so a study of short runs is not predicted to take minutes."""
    from evoimrl.studies import run as study_run

    clock = iter([0.0, 100.0, 101.0, 102.0])
    monkeypatch.setattr(study_run.time, "perf_counter", lambda: next(clock))
    p = study_run.StudyProgress(3, 0, 3.0, 0.0, quiet=False, every=0.0)
    row = {"kind": "lifetimes", "condition": "c", "seed": 0, "fitness": 0.5}
    for _ in range(3):
        p.job_done(row, 1.0)
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0].endswith("100 s elapsed, ETA after the next run"), lines
    assert lines[1].endswith("101 s elapsed, ETA 1 s"), lines  # 1 s a run since the first
    assert lines[2].startswith("study: 3/3 runs") and lines[2].endswith("ETA 0 s"), lines
