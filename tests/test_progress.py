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
    the first job finished on, and shown once it has been watched for as long as the first
    job took (jobs run side by side finish together: 4 workers, 8 jobs of 10 s after 5 s of
    start-up, then 4 more of 10 s)."""
    from evoimrl.studies import run as study_run

    finish = [15.0, 15.1, 15.2, 15.3, 25.0, 25.1, 25.2, 25.3, 35.0, 35.1, 35.2, 35.3]
    clock = iter([0.0, *finish])
    monkeypatch.setattr(study_run.time, "perf_counter", lambda: next(clock))
    p = study_run.StudyProgress(12, 0, 12.0, 0.0, quiet=False, every=0.0)
    row = {"kind": "lifetimes", "condition": "c", "seed": 0, "fitness": 0.5}
    for _ in finish:
        p.job_done(row, 1.0)
    eta = [ln.rsplit(", ", 1)[1] for ln in capsys.readouterr().err.strip().splitlines()]
    assert eta[:4] == ["ETA pending"] * 4  # not "0 s" with 8 jobs (20 s) to go
    assert eta[4:8] == ["ETA pending"] * 4  # 10 s watched, less than the first job's 15 s
    # 20 s for 8 jobs since the first: 2.5 s a job, 3 jobs left: 8 s (they already run side
    # by side and end at 35.3 s: a pace per job overstates the last batch)
    assert eta[8] == "ETA 8 s" and eta[11] == "ETA 0 s", eta
