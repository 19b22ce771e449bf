"""The command line: outputs, JSON, and one-line errors with exit code 2."""

import json
import subprocess
import sys

import pytest

EVOIMRL = [sys.executable, "-m", "evoimrl.cli"]


def run(*args):
    return subprocess.run([*EVOIMRL, *args], capture_output=True, text=True)


def test_lifetime_json_has_fitness_and_successes():
    r = run("lifetime", "--reinforcers", "handcoded", "--preset", "smoke", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert 0 <= out["fitness"] <= 1 and len(out["successes"]) == 6


def test_lifetime_trace_csv(tmp_path):
    f = tmp_path / "t.csv"
    r = run("lifetime", "--reinforcers", "random", "--seed", "3", "--preset", "smoke",
            "--trace-every", "10", "--trace-out", str(f))
    assert r.returncode == 0, r.stderr
    lines = f.read_text().splitlines()
    assert lines[0].startswith("phase,step,x,y,heading_deg") and len(lines) > 100


def test_diagnose_reports_skills_and_curves():
    r = run("diagnose", "--reinforcers", "handcoded", "--preset", "smoke", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["skills"]) == 3 and set(out["skills"][0]) == {"red", "green", "blue"}
    assert set(out["curves"]) == {f"T{i}" for i in range(6)}
    r = run("diagnose", "--reinforcers", "handcoded", "--preset", "smoke")
    assert "follows:" in r.stdout and "Adulthood" in r.stdout


def test_version_and_help():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("evoimrl ")
    for cmd in ("lifetime", "evolve", "bench", "diagnose", "figures", "report", "animate"):
        assert run(cmd, "--help").returncode == 0


@pytest.mark.parametrize("args,needle", [
    (["lifetime"], "--reinforcers"),
    (["lifetime", "--reinforcers", "magic"], "--reinforcers"),
    (["lifetime", "--reinforcers", "handcoded", "--seed", "-1"], "--seed"),
    (["lifetime", "--reinforcers", "handcoded", "--preset", "fast"], "--preset"),
    (["lifetime", "--reinforcers", "handcoded", "--set", "experts.lr_actor=x"],
     "experts.lr_actor"),
    (["lifetime", "--genome", "/nonexistent.npz"], "file not found"),
    (["lifetime", "--reinforcers", "handcoded", "--config", "/nonexistent.toml"],
     "file not found"),
    (["nosuchcommand"], "invalid choice"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle):
    r = run(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_genome_files_are_checked(tmp_path):
    import numpy as np

    bad = tmp_path / "bad.npz"
    np.savez(bad, genome=np.zeros((2, 5)))
    r = run("lifetime", "--genome", str(bad), "--preset", "smoke")
    assert r.returncode == 2 and "shape" in r.stderr
    pick = tmp_path / "obj.npz"
    np.savez(pick, genome=np.array([{"a": 1}], dtype=object))
    r = run("lifetime", "--genome", str(pick), "--preset", "smoke")
    assert r.returncode == 2 and "unreadable" in r.stderr  # no pickle
    js = tmp_path / "g.json"
    js.write_text(json.dumps({"genome": np.zeros((3, 37)).tolist()}))
    assert run("lifetime", "--genome", str(js), "--preset", "smoke").returncode == 0


def test_every_option_of_every_command_has_help_text():
    import argparse

    from evoimrl.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    missing = [(name, a.option_strings or a.dest) for name, p in sub.choices.items()
               for a in p._actions if not a.help and not isinstance(a, argparse._HelpAction)]
    assert not missing


def test_python_m_evoimrl_is_the_command():
    r = subprocess.run([sys.executable, "-m", "evoimrl", "--version"], capture_output=True,
                       text=True)
    assert r.returncode == 0 and r.stdout.startswith("evoimrl ")
