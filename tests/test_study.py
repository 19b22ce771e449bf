"""evoimrl study: files, determinism across executors, resume, bad study files."""

import csv
import json
from pathlib import Path

import pytest

from evoimrl.config import ConfigError
from evoimrl.evolution.evaluate import InlineExecutor
from evoimrl.studies.run import run_study
from evoimrl.studies.spec import load_study

ROOT = Path(__file__).parents[1]
SMOKE = ROOT / "studies" / "smoke.toml"


def rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "smoke"
    run_study(load_study(SMOKE), out, InlineExecutor(), quiet=True)
    return out


CONDITIONS = ("evolve", "evolve_k2", "evolve_persist", "evolution_only", "evolved_behaviours",
              "flat_ac", "handcoded", "random", "none")
HELDOUT = (1000001, 1000002)


def test_study_writes_plain_files(smoke_run):
    names = sorted(p.name for p in smoke_run.iterdir())
    assert names == ["generations.csv", "heldout.csv", "runs", "runs.csv", "study.json",
                     "summary.csv", "summary.md", "tests.csv"]
    runs = rows(smoke_run / "runs.csv")
    assert [(r["condition"], r["seed"]) for r in runs] == [
        (c, str(s)) for c in CONDITIONS for s in (HELDOUT if c == "handcoded" else (1, 2))]
    assert all(0.0 <= float(r["fitness"]) <= 1.0 for r in runs)
    meta = json.loads((smoke_run / "study.json").read_text())
    assert meta["seeds"] == [1, 2] and set(meta["conditions"]) == set(CONDITIONS)
    assert meta["version"] and len(meta["conditions"]["evolve"]["config_hash"]) == 16
    summ = {(r["condition"], r["metric"]): r for r in csv.DictReader(
        (smoke_run / "summary.csv").open())}
    fit = [float(r["fitness"]) for r in runs if r["condition"] == "handcoded"]
    assert float(summ[("handcoded", "fitness")]["mean"]) == pytest.approx(sum(fit) / 2)
    tests = list(csv.DictReader((smoke_run / "tests.csv").open()))
    assert [t["b"] for t in tests] == ["handcoded", "flat_ac"] and "p_holm" in tests[0]


def test_evolve_rows_are_the_final_genomes_on_heldout_seeds(smoke_run):
    """An evolve row's fitness is its final best genome's mean over the held-out seeds, which
    no GA lifetime used; the GA's own numbers are beside it."""
    import numpy as np

    from evoimrl.config import load_config
    from evoimrl.evolution.ga import select_parents
    from evoimrl.evolution.rundir import RunDir
    from evoimrl.lifetime.run import run_lifetime

    runs = {(r["condition"], r["seed"]): r for r in rows(smoke_run / "runs.csv")}
    held = rows(smoke_run / "heldout.csv")
    row = runs[("evolve", "1")]
    mine = [h for h in held if h["condition"] == "evolve" and h["seed"] == "1"]
    assert sorted({h["genome"] for h in mine}) == ["best", "random", "top2"]
    best = [float(h["fitness"]) for h in mine if h["genome"] == "best"]
    assert float(row["fitness"]) == pytest.approx(np.mean(best))
    assert {int(h["lifetime_seed"]) for h in mine} == set(HELDOUT)
    # replay: the final generation's best genome on the first held-out seed
    rd = RunDir(smoke_run / "runs" / "evolve-s1")
    cfg = load_config("smoke")
    last = rd.load_generation(cfg.evolution.generations - 1)
    g = last.genomes[select_parents(last.fitness, 1)[0]]
    assert run_lifetime(cfg, g, HELDOUT[0]).fitness == pytest.approx(best[0])
    assert float(row["ga_best"]) == pytest.approx(float(last.fitness.max()))
    assert row["verdicts"].count("/") == 2 and 0 <= float(row["one_colour"]) <= 1
    gens = [r for r in rows(smoke_run / "generations.csv") if r["condition"] == "evolve"]
    assert len(gens) == 2 * cfg.evolution.generations
    # the baselines evolve other genomes: no reinforcer verdicts, no random reinforcers
    assert runs[("evolution_only", "1")]["verdicts"] == ""
    assert not [h for h in held if h["condition"] == "evolution_only" and h["genome"] ==
                "random"]
    assert runs[("flat_ac", "1")]["kind"] == "flat_ac"
    # the genes beyond the paper: every expert lives; a choice every step, or options of
    # 1 / beta steps on average
    assert runs[("evolve", "1")]["n_experts"] == "3"
    assert runs[("evolve", "1")]["option_steps"] == ""
    persist = runs[("evolve_persist", "1")]
    assert float(persist["option_steps"]) > 1.0
    assert float(persist["decisions_per_trial"]) > 0
    per_trial = [float(h["decisions_per_trial"]) for h in held
                 if h["condition"] == "evolve_persist" and h["seed"] == "1"
                 and h["genome"] == "best"]
    assert float(persist["decisions_per_trial"]) == pytest.approx(np.mean(per_trial))


def test_junction_switching_of_the_ga_runs(smoke_run, tmp_path):
    """python -m evoimrl.studies.junctions: each evolve run's final best genome on the first
    held-out seed, traced at every step; bad input is one line and exit code 2."""
    import shutil
    import subprocess
    import sys

    from evoimrl.studies.claims import Results
    from evoimrl.studies.junctions import run_junctions

    study_dir = tmp_path / "smoke"
    shutil.copytree(smoke_run, study_dir)
    got = run_junctions(load_study(SMOKE), study_dir, progress=False)
    assert [(r["seed"], r["lifetime_seed"]) for r in got] == [(1, HELDOUT[0]), (2, HELDOUT[0])]
    for r in got:
        assert r["crossings"] >= 0 and r["chance"] == pytest.approx(1 / 3)
        assert r["switched"] == "" if r["crossings"] == 0 else 0 <= r["switched"] <= 1
        assert r["match_every_step"] == "" or 0 <= r["match_every_step"] <= 1
    cmd = [sys.executable, "-m", "evoimrl.studies.junctions", str(SMOKE), str(study_dir)]
    r = subprocess.run(cmd + ["--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert rows(study_dir / "junctions.csv") == [{k: str(v) for k, v in g.items()} for g in got]
    if any(g["crossings"] for g in got):
        assert Results(study_dir).junctions("evolve")["crossings"] == sum(
            g["crossings"] for g in got)
    for extra, needle in ((["--condition", "flat_ac"], "--condition"),
                          (["--condition", "nope"], "--condition")):
        r = subprocess.run(cmd + extra, capture_output=True, text=True)
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "evoimrl.studies.junctions",
                        str(ROOT / "studies" / "paper.toml"), str(study_dir)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "another study file" in r.stderr


def test_two_workers_give_the_same_rows(smoke_run, tmp_path):
    from evoimrl.evolution.executors import local_executor

    ex = local_executor(2)
    try:
        run_study(load_study(SMOKE), tmp_path / "s", ex, quiet=True)
    finally:
        ex.shutdown()
    for name in ("runs.csv", "heldout.csv", "generations.csv"):
        assert rows(tmp_path / "s" / name) == rows(smoke_run / name), name
    assert (tmp_path / "s" / "summary.csv").read_text() == (
        smoke_run / "summary.csv").read_text()


def test_resume_finishes_with_the_same_files(smoke_run, tmp_path):
    import shutil

    out = tmp_path / "s"
    shutil.copytree(smoke_run, out)
    lines = (out / "runs.csv").read_text().splitlines()
    (out / "runs.csv").write_text("\n".join(lines[:4]) + "\n")  # as if killed after 3 rows
    (out / "summary.csv").unlink()
    # ... in the middle of the second GA run of evolve_k2 (its first generation done)
    ck = out / "runs" / "evolve_k2-s2" / "checkpoint.json"
    meta = json.loads(ck.read_text())
    meta["completed_generations"] = 1
    ck.write_text(json.dumps(meta))
    run_study(load_study(SMOKE), out, InlineExecutor(), resume=True, quiet=True)
    for name in ("runs.csv", "heldout.csv", "generations.csv"):
        assert rows(out / name) == rows(smoke_run / name), name
    assert (out / "summary.csv").read_text() == (smoke_run / "summary.csv").read_text()


def test_a_second_run_into_the_same_directory_is_refused(smoke_run):
    with pytest.raises(ConfigError, match="--resume"):
        run_study(load_study(SMOKE), smoke_run, InlineExecutor(), quiet=True)


@pytest.mark.parametrize("text,needle", [
    ('seeds = [1]\n', "conditions"),
    ('[conditions.a]\n', "seeds"),
    ('seeds = [1, 1]\n[conditions.a]\n', "seeds"),
    ('seeds = "x"\n[conditions.a]\n', "seeds"),
    ('seeds = [1]\nbogus = 1\n[conditions.a]\n', "bogus"),
    ('seeds = [1]\n[conditions.a]\nkind = "fly"\n', "conditions.a.kind"),
    ('seeds = [1]\n[conditions.a]\ngenome = "nowhere.npz"\n', "conditions.a.genome"),
    ('seeds = [1]\n[conditions.a]\nset = ["experts.n_experts=0"]\n', "experts.n_experts"),
    ('seeds = [1]\n[conditions.a]\nset = "x"\n', "conditions.a.set"),
    ('seeds = [1]\n[conditions.a]\n[[compare]]\na = "a"\nb = "z"\n', "compare[0].b"),
    ('seeds = [1]\n[conditions.a]\n[[compare]]\na = "a"\nb = "a"\nmetric = "m"\n',
     "compare[0].metric"),
    ('seeds = [1\n', "not valid TOML"),
    ('seeds = [1]\n[conditions.a]\nkind = "evolve"\ngenome = "random"\n', "conditions.a.genome"),
    ('seeds = [1]\n[conditions.a]\nseeds = [-1]\n', "conditions.a.seeds"),
    ('seeds = [1]\nheldout_top = 0\n[conditions.a]\n', "heldout_top"),
    ('seeds = [1]\nheldout_top = 60\n[conditions.a]\nkind = "evolve"\n', "heldout_top"),
    ('seeds = [1]\nheldout_seeds = [2, 2]\n[conditions.a]\n', "heldout_seeds"),
    ('seeds = [1]\n[conditions.a]\ngenome = "followers"\n', "conditions.a.genome"),
    ('seeds = [1]\n[conditions.a]\npreset = "fast"\n', "conditions.a: preset"),
    ('seeds = [1]\n[conditions.a]\npreset = 3\n', "conditions.a.preset"),
    ('seeds = [1]\n[conditions.a]\nkind = "evolve"\nheldout_top = 0\n',
     "conditions.a.heldout_top"),
    ('seeds = [1]\n[conditions.a]\nkind = "evolve"\nheldout_top = 99\n',
     "conditions.a.heldout_top"),
    ('seeds = [1]\n[conditions.a]\nkind = "flat_ac"\nset = ["evolution.genome=actors"]\n',
     "evolution.genome"),
])
def test_bad_study_files_name_the_field(text, needle, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        load_study(p)


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "evoimrl.cli", *args], capture_output=True,
                          text=True)


def test_study_command_runs_and_resumes(tmp_path, smoke_run):
    out = tmp_path / "s"
    r = _cli("study", str(SMOKE), "--out", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "9 conditions, 18 runs (10 GA runs, 8 lifetimes)" in r.stderr and "ETA" in r.stderr
    assert rows(out / "runs.csv") == rows(smoke_run / "runs.csv")
    assert _cli("study", str(SMOKE), "--resume", str(out), "--quiet").returncode == 0
    assert rows(out / "runs.csv") == rows(smoke_run / "runs.csv")


@pytest.mark.parametrize("args,needle", [
    (["--out", "{tmp}/a", "--resume", "{tmp}/b"], "exactly one"),
    ([], "exactly one"),
    (["--out", "{tmp}/a", "--workers", "0"], "--workers"),
    (["--out", "{tmp}/a", "--scheduler", "foo"], "--scheduler"),
    (["--resume", "{tmp}/nowhere"], "study.json"),
])
def test_bad_study_arguments_exit_2_with_one_line(args, needle, tmp_path):
    r = _cli("study", str(SMOKE), *[a.format(tmp=tmp_path) for a in args])
    assert r.returncode == 2 and needle in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "a").exists()


def test_occupancy_maps_one_panel_per_condition(tmp_path):
    from evoimrl.plots.occupancy import draw_occupancy

    out = draw_occupancy(SMOKE, "", 1, tmp_path / "occ.png")
    assert out.stat().st_size > 20_000
    with pytest.raises(ConfigError, match="--prefix"):
        draw_occupancy(SMOKE, "nothing-", 1, tmp_path / "x.png")


def test_report_of_a_study(smoke_run, tmp_path):
    import shutil

    out = tmp_path / "s"
    shutil.copytree(smoke_run, out)
    r = _cli("report", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    page = (out / "report.html").read_text()
    assert page.count("<img") == 2 and "Reinforcer verdicts" in page and "evolve_k2" in page
    assert (out / "figures" / "fitness_per_generation.png").stat().st_size > 10_000
    r = _cli("report", str(out), "--format", "png,svg")  # a study's figures: png only
    assert r.returncode == 2 and "--format" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    (out / "summary.csv").unlink()  # a study that has not finished
    r = _cli("report", str(out))
    assert r.returncode == 2 and "summary.csv" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_ctrl_c_on_a_study_says_what_is_saved_without_tracebacks(tmp_path):
    import os
    import signal
    import subprocess
    import sys

    from test_replay import _default_sigint  # tests/test_replay.py

    out = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-m", "evoimrl.cli", "study", str(SMOKE),
                             "--workers", "2", "--out", str(out)], stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_default_sigint)
    line = "-"
    while line and not line.startswith("study: 1/"):
        line = proc.stderr.readline()
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does: the whole process group
    rest = proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 130, rest
    assert "Traceback" not in rest and "KeyboardInterrupt" not in rest, rest
    saved = len(rows(out / "runs.csv"))
    assert rest.strip().splitlines()[-1] == (
        f"evoimrl: interrupted with {saved} of 18 runs saved; continue with: evoimrl study "
        f"{SMOKE} --resume {out}"), rest
