"""Replaying a run: `evoimrl lifetime RUN_DIR`, `diagnose RUN_DIR` and `--genome RUN_DIR/best.npz`
give the fitness best.json records, with the run's config and seed, and say so; flags that used
to be ignored are honoured; the compile notice; Ctrl-C names the resume command."""

import json
import signal
import subprocess
import sys
import time

import pytest

from evoimrl import bench
from evoimrl.cli import main
from evoimrl.config import load_config
from evoimrl.evolution.evaluate import InlineExecutor
from evoimrl.evolution.rundir import RunDir
from evoimrl.evolution.runner import evolve

EVOIMRL = [sys.executable, "-m", "evoimrl"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    # not the smoke preset's defaults, so a replay with the paper preset or seed 0 would differ
    cfg = load_config("smoke", overrides=["experts.lr_actor=0.05"])
    evolve(cfg, RunDir(out), 5, InlineExecutor(), quiet=True)
    return out


@pytest.mark.parametrize("how", ["run_dir", "best.npz", "best.json"])
def test_lifetime_replays_the_best_individual_exactly(run_dir, how, capsys):
    best = json.loads((run_dir / "best.json").read_text())
    arg = [str(run_dir)] if how == "run_dir" else ["--genome", str(run_dir / how)]
    assert main(["lifetime", *arg, "--json"]) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["fitness"] == best["fitness"] and out["seed"] == best["seed"]
    assert "replaying the best individual" in cap.err and str(best["seed"]) in cap.err


def test_diagnose_replays_the_best_individual(run_dir, capsys):
    best = json.loads((run_dir / "best.json").read_text())
    assert main(["diagnose", str(run_dir), "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["fitness"] == best["fitness"]
    assert "replaying" in cap.err


def test_another_seed_is_said_to_differ_from_the_record(run_dir, capsys):
    assert main(["lifetime", str(run_dir), "--seed", "1", "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["seed"] == 1 and "recorded fitness is for seed" in cap.err


def test_a_genome_with_an_explicit_config_uses_that_config(run_dir, capsys):
    assert main(["lifetime", "--genome", str(run_dir / "best.npz"), "--preset", "smoke",
                 "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["seed"] == 0 and "drop them to replay it" in cap.err


def test_figures_of_a_best_genome_use_the_runs_config(run_dir, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from evoimrl.plots import make

    seen = {}

    def fake_draw_all(cfg, genome, seed, out, gens, formats, quiet):
        seen.update(cfg=cfg, seed=seed, gens=gens)
        return []

    monkeypatch.setattr(make, "draw_all", fake_draw_all)
    assert main(["figures", "--genome", str(run_dir / "best.npz"), "--out",
                 str(tmp_path / "f"), "--quiet"]) == 0
    best = json.loads((run_dir / "best.json").read_text())
    assert seen["cfg"] == RunDir(run_dir).read_config() and seen["seed"] == best["seed"]
    assert seen["gens"] is not None


def test_bench_honours_config(tmp_path, monkeypatch, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[world]\nfloor = 'triangles'\n")
    seen = []
    monkeypatch.setattr(bench, "time_kernel", lambda cfg, repeats, **kw: seen.append(cfg) or {
        "steps": 1.0, "ns_per_step": 1.0, "ns_per_step_median": 1.0, "steps_per_second": 1.0})
    assert main(["bench", "--config", str(f), "--no-compile", "--json"]) == 0
    assert seen[0].world.floor == "triangles"
    assert seen[0].lifetime.childhood_steps_per_expert == 20_000  # still the reduced lifetime


def test_compile_notice_fires_only_without_a_cached_kernel(tmp_path):
    code = ("from evoimrl.compile_notice import kernel_cached, notice_compile\n"
            "print(kernel_cached(3), notice_compile(3))\n")
    empty = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env={**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    assert empty.stdout.split() == ["False", "True"], empty.stderr
    assert "compiling the lifetime kernel" in empty.stderr
    assert len(empty.stderr.strip().splitlines()) == 1


def test_compile_notice_is_silent_once_the_kernel_is_cached():
    from evoimrl.compile_notice import kernel_cached
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import run_lifetime

    cfg = load_config("smoke")
    run_lifetime(cfg, handcoded_genome(cfg), 0)
    assert kernel_cached(3) is True


def _default_sigint():
    """In the child: SIGINT to its default, as in a terminal. A process started in the
    background by a non-interactive shell (``cmd &``) ignores SIGINT, its children inherit
    that, and Python then never raises KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_names_the_resume_command(tmp_path):
    out = tmp_path / "run"
    log = tmp_path / "stderr.txt"  # a file, not a pipe: the progress lines never block it
    with log.open("w") as f:
        proc = subprocess.Popen([*EVOIMRL, "evolve", "--preset", "smoke", "--out", str(out),
                                 "--workers", "1", "--set", "evolution.generations=100000"],
                                stderr=f, text=True, preexec_fn=_default_sigint)
        deadline = time.time() + 120
        while time.time() < deadline and not (out / "checkpoint.json").exists():
            time.sleep(0.05)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise AssertionError("no exit 60 s after SIGINT: " + log.read_text()[-600:]) from None
    err = log.read_text()
    assert proc.returncode == 130, err[-600:]
    assert f"evoimrl evolve --resume {out}" in err and "Traceback" not in err
