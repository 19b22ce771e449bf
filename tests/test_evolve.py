"""evoimrl evolve: run directory, determinism across executors, crash and resume, bad input."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from evoimrl.config import ConfigError, load_config
from evoimrl.evolution.evaluate import InlineExecutor
from evoimrl.evolution.executors import local_executor
from evoimrl.evolution.rundir import RunDir
from evoimrl.evolution.runner import evolve
from test_replay import _default_sigint  # tests/test_replay.py

EVOIMRL = [sys.executable, "-m", "evoimrl.cli"]
RESULT_FILES = ["config.toml", "run.json", "individuals.csv", "best.json", "checkpoint.json"]


def table(path):
    """generations.csv without the wall-time column (the only thing that may differ)."""
    with open(path) as f:
        return [row[:-1] for row in csv.reader(f)]


def same_results(a: Path, b: Path) -> None:
    for name in RESULT_FILES:
        assert (a / name).read_text() == (b / name).read_text(), name
    assert table(a / "generations.csv") == table(b / "generations.csv")
    assert sorted(p.name for p in (a / "genomes").iterdir()) == sorted(
        p.name for p in (b / "genomes").iterdir())
    for f in (a / "genomes").iterdir():
        with np.load(f) as x, np.load(b / "genomes" / f.name) as y:
            for k in ("genomes", "fitness", "successes", "parent", "seed"):
                np.testing.assert_array_equal(x[k], y[k])


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    evolve(load_config("smoke"), RunDir(out), 7, InlineExecutor(), quiet=True)
    return out


def test_run_directory_is_complete_and_plain(reference_run):
    cfg = load_config("smoke")
    names = sorted(p.name for p in reference_run.iterdir())
    assert names == sorted(RESULT_FILES + ["generations.csv", "genomes", "best.npz"])
    rows = list(csv.DictReader((reference_run / "generations.csv").open()))
    assert len(rows) == cfg.evolution.generations
    assert {"generation", "best", "mean", "median", "std", "wall_s"} == set(rows[0])
    ind = list(csv.DictReader((reference_run / "individuals.csv").open()))
    assert len(ind) == cfg.evolution.generations * cfg.evolution.population
    best = json.loads((reference_run / "best.json").read_text())
    assert best["fitness"] == max(float(r["fitness"]) for r in ind)
    with np.load(reference_run / "best.npz", allow_pickle=False) as z:
        assert z["genome"].shape == (3, 37)
    ck = json.loads((reference_run / "checkpoint.json").read_text())
    assert ck["completed_generations"] == cfg.evolution.generations


def test_tables_cost_one_read_per_generation_and_match_a_rebuild(reference_run, tmp_path,
                                                                   monkeypatch):
    """A run's tables equal those rebuilt from its generation files alone, and a run's own
    RunDir reads no earlier generation again (a long run's tables do not grow in cost)."""
    import shutil

    names = json.loads((reference_run / "run.json").read_text())["tasks"]
    copy = tmp_path / "copy"
    shutil.copytree(reference_run, copy)
    for f in ("generations.csv", "individuals.csv", "best.json", "best.npz"):
        (copy / f).unlink()
    loads = []
    real = RunDir.load_generation
    monkeypatch.setattr(RunDir, "load_generation",
                        lambda self, g: loads.append(g) or real(self, g))
    rebuilt = RunDir(copy)
    n = load_config("smoke").evolution.generations
    rebuilt.write_tables(n, names)
    for f in ("generations.csv", "individuals.csv", "best.json", "best.npz"):
        assert (copy / f).read_bytes() == (reference_run / f).read_bytes(), f
    first = len(loads)
    rebuilt.write_tables(n, names)  # again: only the best generation's genomes are read
    assert first == n + 1 and len(loads) == first + 1
    run = RunDir(tmp_path / "saved")
    run.path.mkdir()
    (run.path / "genomes").mkdir()
    loads.clear()
    for g in range(n):
        run.save_generation(g, real(rebuilt, g))
        run.write_tables(g + 1, names)
    assert len(loads) == n  # the best generation once per call, nothing else
    assert (run.path / "individuals.csv").read_bytes() == (
        reference_run / "individuals.csv").read_bytes()


def test_best_genome_replays_with_its_seed(reference_run):
    best = json.loads((reference_run / "best.json").read_text())
    out = subprocess.run([*EVOIMRL, "lifetime", "--genome", str(reference_run / "best.npz"),
                          "--preset", "smoke", "--seed", str(best["seed"]), "--json"],
                         capture_output=True, text=True, check=True)
    assert json.loads(out.stdout)["fitness"] == best["fitness"]


def test_two_worker_processes_give_the_same_run(reference_run, tmp_path):
    ex = local_executor(2)
    try:
        evolve(load_config("smoke"), RunDir(tmp_path / "run"), 7, ex, quiet=True)
    finally:
        ex.shutdown()
    same_results(reference_run, tmp_path / "run")


def _jobs(cfg):
    """Jobs per generation (evaluate.make_jobs with its default batch)."""
    from evoimrl.evolution.evaluate import make_jobs

    n = cfg.evolution.population
    return len(make_jobs(0, "", np.zeros((n, 1, 1)), np.arange(n)))


class CrashAfter(InlineExecutor):
    """Raises after n jobs, like a run interrupted in the middle of a generation."""

    def __init__(self, n):
        self.n = n

    def submit(self, fn, /, *args, **kwargs):
        self.n -= 1
        if self.n < 0:
            raise KeyboardInterrupt
        return super().submit(fn, *args, **kwargs)


def test_resume_after_an_interruption_gives_the_uninterrupted_run(reference_run, tmp_path):
    cfg, run = load_config("smoke"), RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        evolve(cfg, run, 7, CrashAfter(_jobs(cfg) + 1), quiet=True)
    assert run.read_checkpoint()["completed_generations"] == 1  # the 2nd generation was lost
    evolve(cfg, run, 7, InlineExecutor(), resume=True, quiet=True)
    same_results(reference_run, tmp_path / "run")


def test_a_run_begun_before_a_new_config_field_resumes(reference_run, tmp_path):
    """A run whose config.toml lacks a field added since (here experts.hidden, as written
    before the field existed) resumes and gives the uninterrupted run; its config.toml is
    rewritten with the field. A field that truly differs is still refused."""
    from evoimrl.evolution.rundir import config_digest

    cfg, run = load_config("smoke"), RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        evolve(cfg, run, 7, CrashAfter(_jobs(cfg) + 1), quiet=True)
    text = (run.path / "config.toml").read_text()
    older = text.replace("hidden = 0\n", "", 1)  # the [experts] section comes first
    assert older != text and "hidden = 0" in older  # selector.hidden is still there
    (run.path / "config.toml").write_text(older)
    run.write_checkpoint(1, older, 7)
    evolve(cfg, run, 7, InlineExecutor(), resume=True, quiet=True)
    same_results(reference_run, tmp_path / "run")
    other = older.replace("mutation_rate = ", "mutation_rate = 0.25 # ", 1)
    (run.path / "config.toml").write_text(other)
    run.write_checkpoint(1, other, 7)
    with pytest.raises(ConfigError, match="differs"):
        evolve(cfg, run, 7, InlineExecutor(), resume=True, quiet=True)
    assert run.read_checkpoint()["config_sha256"] == config_digest(other, 7)


def test_ctrl_c_prints_one_line_and_no_worker_traceback(tmp_path):
    """Ctrl-C reaches the whole process group: the parent says how to resume, and the pool's
    workers leave without a traceback each."""
    out = tmp_path / "run"
    proc = subprocess.Popen([*EVOIMRL, "evolve", "--preset", "smoke", "--workers", "2",
                             "--out", str(out), "--set", "evolution.generations=100000"],
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_default_sigint)
    seen = []
    while not seen or not (seen[-1].startswith("gen 2/") or not seen[-1]):
        seen.append(proc.stderr.readline())  # workers up, generations finishing
    os.killpg(proc.pid, signal.SIGINT)
    rest = proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 130, rest
    assert "Traceback" not in rest and "KeyboardInterrupt" not in rest, rest
    assert rest.strip().splitlines()[-1] == (
        f"evoimrl: interrupted; continue with: evoimrl evolve --resume {out}"), rest


def test_sigkill_loses_at_most_the_generation_in_flight(tmp_path):
    out = tmp_path / "run"
    generations = 40  # long enough that the kill lands mid-run (checked below)
    args = ["--preset", "smoke", "--seed", "7", "--workers", "1", "--quiet",
            "--set", f"evolution.generations={generations}"]
    proc = subprocess.Popen([*EVOIMRL, "evolve", "--out", str(out), *args])
    deadline = time.time() + 120
    while time.time() < deadline:
        ck = out / "checkpoint.json"
        if ck.exists() and json.loads(ck.read_text())["completed_generations"] >= 1:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL  # killed, not finished
    done = json.loads((out / "checkpoint.json").read_text())["completed_generations"]
    assert 1 <= done < generations
    subprocess.run([*EVOIMRL, "evolve", "--resume", str(out), "--quiet"], check=True)
    cfg = load_config("smoke", overrides=[f"evolution.generations={generations}"])
    evolve(cfg, RunDir(tmp_path / "uninterrupted"), 7, InlineExecutor(), quiet=True)
    same_results(tmp_path / "uninterrupted", out)


def run_cli(*args):
    return subprocess.run([*EVOIMRL, *args], capture_output=True, text=True)


def test_out_directory_that_exists_is_not_overwritten(reference_run):
    before = (reference_run / "individuals.csv").read_text()
    r = run_cli("evolve", "--preset", "smoke", "--out", str(reference_run), "--quiet")
    assert r.returncode == 2 and "--resume" in r.stderr and len(r.stderr.splitlines()) == 1
    assert (reference_run / "individuals.csv").read_text() == before


def test_resume_with_a_conflicting_config_is_refused(reference_run):
    before = (reference_run / "checkpoint.json").read_text()
    r = run_cli("evolve", "--resume", str(reference_run), "--preset", "smoke",
                "--set", "evolution.mutation_rate=0.2")
    assert r.returncode == 2 and "differs" in r.stderr and len(r.stderr.splitlines()) == 1
    r = run_cli("evolve", "--resume", str(reference_run), "--seed", "8")
    assert r.returncode == 2 and "differs" in r.stderr
    assert (reference_run / "checkpoint.json").read_text() == before


def test_resume_of_a_finished_run_changes_nothing(reference_run, tmp_path):
    import shutil
    copy = tmp_path / "copy"
    shutil.copytree(reference_run, copy)
    assert run_cli("evolve", "--resume", str(copy), "--quiet").returncode == 0
    same_results(reference_run, copy)


def test_missing_or_corrupt_checkpoint_is_a_clear_error(tmp_path):
    r = run_cli("evolve", "--resume", str(tmp_path / "nowhere"))
    assert r.returncode == 2 and ("config.toml" in r.stderr or "checkpoint" in r.stderr)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "config.toml").write_text(load_config("smoke").to_toml())
    (bad / "run.json").write_text('{"seed": 0}')
    (bad / "checkpoint.json").write_text("{not json")
    r = run_cli("evolve", "--resume", str(bad))
    assert r.returncode == 2 and "corrupt" in r.stderr and len(r.stderr.splitlines()) == 1


@pytest.mark.parametrize("args,needle", [
    (["--set", "evolution.population=0"], "evolution.population"),
    (["--set", "evolution.mutation_rate=1.5"], "evolution.mutation_rate"),
    (["--set", "evolution.parents=60"], "evolution.parents"),
    (["--set", "evolution.bogus=1"], "evolution.bogus"),
    (["--workers", "0"], "--workers"),
    (["--scheduler", "tcp://127.0.0.1:9"], "cannot reach"),
])
def test_bad_evolve_input_exits_2_with_one_line(args, needle, tmp_path):
    out = tmp_path / "never"
    r = run_cli("evolve", "--preset", "smoke", "--out", str(out), "--quiet", *args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())


def test_progress_prints_plain_lines_off_a_terminal(tmp_path):
    r = run_cli("evolve", "--preset", "smoke", "--out", str(tmp_path / "r"), "--workers", "1")
    assert r.returncode == 0
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("gen ")]
    assert len(lines) == load_config("smoke").evolution.generations
    assert "best" in lines[0] and "ETA" in lines[0] and "\r" not in r.stderr


def test_a_broken_local_pool_is_restarted(reference_run, tmp_path):
    """A worker process killed mid-generation: its jobs are re-run on a new pool."""
    from concurrent.futures.process import BrokenProcessPool

    class BreaksOnce(InlineExecutor):
        broke = False

        def submit(self, fn, /, *args, **kwargs):
            if not BreaksOnce.broke and args[0].generation == 1 and 3 in args[0].indices:
                BreaksOnce.broke = True
                f = Future()
                f.set_exception(BrokenProcessPool("worker died"))
                return f
            return super().submit(fn, *args, **kwargs)

    evolve(load_config("smoke"), RunDir(tmp_path / "run"), 7, BreaksOnce(),
           restart=InlineExecutor, quiet=True)
    assert BreaksOnce.broke
    same_results(reference_run, tmp_path / "run")


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")
def test_pool_workers_exit_when_their_parent_is_killed():
    code = ("import os, sys\n"
            "from evoimrl.evolution.executors import local_executor\n"
            "ex = local_executor(2)\n"
            "pids = {ex.submit(os.getpid).result() for _ in range(8)}\n"
            "print(' '.join(map(str, pids)), flush=True)\n"
            "os.kill(os.getpid(), 9)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    pids = [int(p) for p in out.stdout.split()]
    assert pids, out.stderr
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids)


def test_run_files_get_the_permissions_of_ordinary_files(tmp_path):
    import os

    from evoimrl.evolution.rundir import atomic_write

    old = os.umask(0o022)
    try:
        atomic_write(tmp_path / "a.json", "{}")
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "a.json").read_text() == "{}"
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]  # no temporary file left


def test_warm_up_loads_the_kernel_for_the_runs_number_of_experts(monkeypatch):
    """The number of experts is part of the 3-expert kernel's compiled type: warming up with
    another number would leave every pool worker to compile in its first job."""
    from evoimrl.evolution import evaluate
    from evoimrl.lifetime import run

    seen = []
    monkeypatch.setattr(run, "run_lifetime", lambda cfg, genome, seed: seen.append(
        (cfg.experts.n_experts, genome.shape[0])))
    monkeypatch.setattr(run, "run_lifetimes", lambda cfg, genomes, seeds: seen.append(
        (cfg.experts.n_experts, [g.shape[0] for g in genomes])))
    evaluate.warm_up(5)
    assert seen == [(5, 5)]
    evaluate.warm_up(3)  # the 3-expert kernel, and the lives in lanes
    assert seen[1:] == [(3, 3), (3, [3])]


def test_diverging_lifetimes_score_zero_and_are_counted_per_generation(tmp_path, capsys):
    cfg = load_config("smoke", overrides=["experts.lr_critic=1e6",
                                          "evolution.generations=2"])
    evolve(cfg, RunDir(tmp_path / "run"), 7, InlineExecutor(), quiet=True)
    err = capsys.readouterr().err
    warnings = [ln for ln in err.splitlines() if "diverged" in ln]
    assert len(warnings) == 2  # one line per generation
    assert "6 of 6 lifetimes diverged" in warnings[0] and "in childhood at step" in warnings[0]
    ind = list(csv.DictReader((tmp_path / "run" / "individuals.csv").open()))
    assert all(float(r["fitness"]) == 0.0 for r in ind)
