"""Every sub-command against a corpus of bad input: bad files of each kind (truncated, empty,
wrong format, non-UTF-8, directory, unwritable destination), bad numbers, bad addresses, flags
that cannot work together. Each case must exit 2 with one line on stderr that names the
argument, print no traceback, and change no file."""

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evoimrl.cli import main
from evoimrl.config import load_config
from evoimrl.evolution.evaluate import InlineExecutor
from evoimrl.evolution.rundir import RunDir
from evoimrl.evolution.runner import evolve
from evoimrl.genomes import handcoded_genome


def _files(root: Path) -> dict[str, str]:
    """Every file under ``root`` with a hash of its content (directories as markers)."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """A folder of bad (and a few good) files, and a finished smoke run with broken copies."""
    d = tmp_path_factory.mktemp("corpus")
    cfg = load_config("smoke")
    run = d / "run"
    evolve(cfg, RunDir(run), 3, InlineExecutor(), quiet=True)
    good = d / "good.npz"
    np.savez(good, genome=handcoded_genome(cfg))
    raw = good.read_bytes()
    (d / "truncated.npz").write_bytes(raw[: len(raw) // 2])
    (d / "empty.npz").write_bytes(b"")
    (d / "empty.json").write_bytes(b"")
    (d / "text.npz").write_text("genome = [1, 2, 3]\n")
    (d / "latin1.json").write_bytes('{"genome": "\xe9"}'.encode("latin-1"))
    (d / "list.json").write_text("[1, 2, 3]")
    (d / "strings.json").write_text(json.dumps({"genome": [["a", "b"]]}))
    (d / "ragged.json").write_text(json.dumps({"genome": [[1, 2], [3]]}))
    (d / "shape.json").write_text(json.dumps({"genome": np.zeros((2, 5)).tolist()}))
    np.savez(d / "nogenome.npz", weights=np.zeros((3, 37)))
    np.savez(d / "object.npz", genome=np.array([{"a": 1}], dtype=object))
    np.savez(d / "nan.npz", genome=np.full((3, 37), np.nan))
    np.save(d / "plain.npy", np.zeros((3, 37)))
    (d / "folder.npz").mkdir()
    (d / "bad.toml").write_text("[experts\nn_experts = 3\n")
    (d / "latin1.toml").write_bytes("[world]\nfloor = '\xe9'\n".encode("latin-1"))
    (d / "unknown.toml").write_text("[nonsense]\nx = 1\n")
    (d / "badkey.toml").write_text("[experts]\nbogus = 1\n")
    (d / "badvalue.toml").write_text("[experts]\nn_experts = 'three'\n")
    (d / "badpreset.toml").write_text("preset = 'fast'\n")
    (d / "folder.toml").mkdir()
    (d / "badregion.toml").write_text("[world]\nnoise_region = [10, 10, 5, 5]\n")
    (d / "afile").write_text("not a folder\n")
    for name, breakage in [("run_badtoml", ("config.toml", b"[lifetime\nx = ")),
                           ("run_latin1", ("config.toml", "preset = '\xe9'".encode("latin-1"))),
                           ("run_badbest", ("best.json", b"{\"fitness\": 0.5")),
                           ("run_badrun", ("run.json", b"[]")),
                           ("run_badgens", ("generations.csv", b"generation,best\n0,x\n"))]:
        shutil.copytree(run, d / name)
        (d / name / breakage[0]).write_bytes(breakage[1])
    shutil.copytree(run, d / "run_badgen")  # a generation file cut short, resumed after it
    gen1 = d / "run_badgen" / "genomes" / "gen_0001.npz"
    gen1.write_bytes(gen1.read_bytes()[:300])
    ck = json.loads((d / "run_badgen" / "checkpoint.json").read_text())
    (d / "run_badgen" / "checkpoint.json").write_text(
        json.dumps({**ck, "completed_generations": 2}))
    shutil.copytree(run, d / "run_nobest")
    (d / "run_nobest" / "best.json").unlink()
    return d


S = ["--preset", "smoke"]
H = ["--reinforcers", "handcoded", *S]

# (argv with {d} for the corpus folder, a word the one-line message must contain)
CASES = [
    # genome files
    (["lifetime", "--genome", "{d}/truncated.npz", *S], "truncated"),
    (["lifetime", "--genome", "{d}/empty.npz", *S], "empty"),
    (["lifetime", "--genome", "{d}/empty.json", *S], "empty"),
    (["lifetime", "--genome", "{d}/text.npz", *S], "not an .npz"),
    (["lifetime", "--genome", "{d}/latin1.json", *S], "UTF-8"),
    (["lifetime", "--genome", "{d}/list.json", *S], "'genome'"),
    (["lifetime", "--genome", "{d}/strings.json", *S], "numbers"),
    (["lifetime", "--genome", "{d}/ragged.json", *S], "rectangular"),
    (["lifetime", "--genome", "{d}/shape.json", *S], "shape"),
    (["lifetime", "--genome", "{d}/nogenome.npz", *S], "no array 'genome'"),
    (["lifetime", "--genome", "{d}/object.npz", *S], "unreadable"),
    (["lifetime", "--genome", "{d}/nan.npz", *S], "finite"),
    (["lifetime", "--genome", "{d}/plain.npy", *S], "not an .npz"),
    (["lifetime", "--genome", "{d}/folder.npz", *S], "is a directory"),
    (["lifetime", "--genome", "{d}/missing.npz", *S], "file not found"),
    (["diagnose", "--genome", "{d}/truncated.npz", *S], "--genome"),
    (["figures", "--genome", "{d}/text.npz", *S, "--out", "{d}/figs"], "--genome"),
    (["animate", "--genome", "{d}/empty.npz", *S, "--out", "{d}/a.gif"], "--genome"),
    # configuration files
    (["lifetime", *H, "--config", "{d}/bad.toml"], "not valid TOML"),
    (["lifetime", *H, "--config", "{d}/latin1.toml"], "UTF-8"),
    (["lifetime", *H, "--config", "{d}/good.npz"], "UTF-8"),
    (["lifetime", *H, "--config", "{d}/folder.toml"], "is a directory"),
    (["lifetime", *H, "--config", "{d}/missing.toml"], "file not found"),
    (["lifetime", *H, "--config", "/dev/zero"], "not a regular file"),  # would never end
    (["lifetime", "--genome", "/dev/zero", *S], "not a regular file"),
    (["lifetime", *H, "--config", "{d}/unknown.toml"], "unknown section"),
    (["diagnose", *H, "--config", "{d}/badkey.toml"], "experts.bogus"),
    (["bench", "--config", "{d}/badvalue.toml", "--no-compile"], "experts.n_experts"),
    (["evolve", "--config", "{d}/badpreset.toml", "--out", "{d}/never"], "preset"),
    (["bench", "--config", "{d}/latin1.toml"], "UTF-8"),
    # run directories
    (["evolve", "--resume", "{d}/run_badtoml"], "config.toml"),
    (["evolve", "--resume", "{d}/run_latin1"], "config.toml"),
    (["evolve", "--resume", "{d}/run_badrun"], "run.json"),
    (["evolve", "--resume", "{d}/afile"], "--resume"),
    (["evolve", "--resume", "{d}/run_badgen", "--quiet"], "gen_0001.npz"),
    (["lifetime", "{d}/run_badtoml"], "config.toml"),
    (["lifetime", "{d}/run_badbest"], "best.json"),
    (["lifetime", "{d}/run_nobest"], "best.json"),
    (["lifetime", "{d}/missing_run"], "RUN_DIR"),
    (["diagnose", "{d}/afile"], "RUN_DIR"),
    (["figures", "{d}/run_badgens"], "generations.csv"),
    (["figures", "{d}/run_nobest"], "best.json"),
    (["figures", "{d}/afile"], "RUN_DIR"),
    (["report", "{d}/run_badbest"], "best.json"),
    (["report", "{d}/run_badgens"], "generations.csv"),
    (["report", "{d}/missing_run"], "RUN_DIR"),
    (["animate", "{d}/run_latin1", "--out", "{d}/a.gif"], "config.toml"),
    # output destinations
    (["lifetime", *H, "--trace-every", "5", "--trace-out", "/nonexistent/x.csv"],
     "does not exist"),
    (["lifetime", *H, "--trace-every", "5", "--trace-out", "{d}/folder.toml"], "must end"),
    (["lifetime", *H, "--trace-every", "5", "--trace-out", "{d}/afile/x.csv"], "not a folder"),
    (["lifetime", *H, "--trace-every", "5", "--trace-out", "/proc/evoimrl.csv"],
     "not writable"),
    (["report", "{d}/run", "--out", "/nonexistent/r.html"], "does not exist"),
    (["report", "{d}/run", "--out", "{d}/r.txt"], "must end in .html"),
    (["report", "{d}/run", "--out", "/sys/r.html"], "not writable"),
    (["animate", *H, "--out", "/nonexistent/a.gif"], "does not exist"),
    (["animate", *H, "--out", "{d}/a.avi"], ".gif or .mp4"),
    (["figures", "{d}/run", "--out", "{d}/afile"], "not a folder"),
    (["figures", "{d}/run", "--out", "/proc/figs"], "not writable"),
    (["evolve", *S, "--out", "{d}/afile"], "--out"),
    (["evolve", *S, "--out", "{d}/run"], "--resume"),
    # numbers
    (["lifetime", *H, "--seed", "-1"], "--seed"),
    (["lifetime", *H, "--seed", "1.5"], "--seed"),
    (["lifetime", *H, "--trace-every", "-3", "--trace-out", "{d}/t.csv"], "--trace-every"),
    (["lifetime", *H, "--set", "experts.n_experts=0"], "experts.n_experts"),
    (["lifetime", *H, "--set", "experts.lr_actor=fast"], "experts.lr_actor"),
    (["lifetime", *H, "--set", "nodot=1"], "section.key"),
    (["lifetime", *H, "--set", "world.arena_size=1e9"], "world.arena_size"),  # not 4e18 cells
    (["lifetime", *H, "--set", "robot.retina_rows=[0, 1e9]"], "robot.retina_rows"),
    # 32-bit cell indices: a fine raster with the border of a far-reaching retina
    (["lifetime", *H, "--set", "world.arena_size=200", "--set", "world.raster_resolution=0.04",
      "--set", "robot.retina_rows=[1000, 900]"], "world.raster_resolution"),
    (["lifetime", *H, "--set", "selector.control=options"], "selector.control"),
    (["lifetime", *H, "--set", "experts.max_experts=2"], "experts.max_experts"),
    (["lifetime", *H, "--set", "selector.hidden=-1"], "selector.hidden"),
    (["lifetime", *H, "--set", "experts.hidden=300"], "experts.hidden"),
    (["lifetime", *H, "--set", "experts.hidden=4", "--set", "lifetime.controller=flat",
      "--set", "lifetime.childhood_steps_per_expert=0"], "experts.hidden"),
    (["lifetime", *H, "--set", "selector.sub_selectors=9"], "selector.sub_selectors"),
    (["lifetime", *H, "--set", "selector.sub_selectors=2", "--set", "selector.hidden=3"],
     "selector.sub_selectors"),
    (["lifetime", *H, "--set", "world.tasks=zigzag9"], "world.tasks"),
    # too large for memory or for 64-bit counts: refused before any array or run directory
    (["lifetime", *H, "--set", "lifetime.childhood_steps_per_expert=99999999999999999999"],
     "lifetime.childhood_steps_per_expert: must be in [0, 100,000,000]"),
    (["lifetime", *H, "--set", "lifetime.adulthood_steps_per_task=9223372036854775807"],
     "lifetime.adulthood_steps_per_task"),
    (["lifetime", *H, "--set", "lifetime.adult_timeout=9223372036854775808"],
     "lifetime.adult_timeout"),
    (["lifetime", *H, "--set", "lifetime.curve_bin=1", "--set",
      "lifetime.childhood_steps_per_expert=1000000"], "lifetime.curve_bin"),
    (["evolve", *S, "--set", "lifetime.childhood_steps_per_expert=99999999999999999999",
      "--out", "{d}/never"], "lifetime.childhood_steps_per_expert"),
    (["evolve", *S, "--set", "evolution.population=1000000000000", "--out", "{d}/never"],
     "evolution.population"),
    (["evolve", *S, "--set", "evolution.generations=10000000", "--out", "{d}/never"],
     "evolution.generations: must be in [1, 1,000,000]"),
    (["evolve", *S, "--set", "evolution.offspring_per_parent=100000000000", "--out",
      "{d}/never"], "evolution.offspring_per_parent"),
    # the floor's and the tasks' geometry, checked before the floor is drawn
    (["lifetime", *H, "--set", "world.cell_side=0.1", "--set", "world.trail_width=0.05"],
     "world.cell_side: must be >= world.arena_size / 100"),
    (["lifetime", *H, "--set", "world.cell_side=2.5", "--set", "world.trail_width=1"],
     "world.target_radius: must be < T"),
    (["lifetime", *H, "--set", "world.floor=squares"],
     "world.tasks: must be one of ['squares4'] with world.floor = squares"),
    (["lifetime", *H, "--set", "world.tasks=squares4"], "with world.floor = hexagon"),
    (["evolve", *S, "--set", "selector.control=persist", "--set",
      "lifetime.adult_requires_repeat=true", "--out", "{d}/never"], "selector.control"),
    # a persist genome needs its termination gene: the stored 3 x 37 genome has none
    (["lifetime", "--genome", "{d}/good.npz", *S, "--set", "selector.control=persist"],
     "termination"),
    (["bench", "--repeats", "0"], "--repeats"),
    (["bench", "--repeats", "-2"], "--repeats"),
    # valid for the preset, not for the bench's shortened lifetime: refused before the notice
    (["bench", "--no-compile", "--set", "lifetime.fitness_window=200000"],
     "the bench lifetime sets"),
    (["evolve", *S, "--workers", "0", "--out", "{d}/never"], "must be an integer >= 1"),
    (["evolve", *S, "--workers", "-1", "--out", "{d}/never"], "must be an integer >= 1"),
    (["animate", *H, "--steps", "0", "--out", "{d}/a.gif"], "--steps"),
    (["animate", *H, "--every", "0", "--out", "{d}/a.gif"], "--every"),
    (["animate", *H, "--fps", "0", "--out", "{d}/a.gif"], "--fps"),
    (["animate", *H, "--phase", "T9", "--out", "{d}/a.gif"], "--phase"),
    (["animate", *H, "--steps", "2", "--every", "3", "--out", "{d}/a.gif"], "--steps"),
    (["lifetime", *H, "--config", "{d}/badregion.toml"], "world.noise_region"),
    (["figures", "{d}/run", "--format", "gif"], "--format"),
    # addresses
    (["evolve", *S, "--scheduler", "foo", "--out", "{d}/never"], "--scheduler"),
    (["evolve", *S, "--scheduler", "tcp://host", "--out", "{d}/never"], "--scheduler"),
    (["evolve", *S, "--scheduler", "http://host:8786", "--out", "{d}/never"], "protocol"),
    (["evolve", *S, "--scheduler", "tcp://host:99999", "--out", "{d}/never"], "port"),
    (["evolve", *S, "--scheduler", ":8786", "--out", "{d}/never"], "--scheduler"),
    (["evolve", *S, "--scheduler", "", "--out", "{d}/never"], "--scheduler ''"),
    # flags that would otherwise be ignored
    (["figures", "{d}/run", *S], "--preset/--config/--set"),
    (["lifetime", "{d}/run", "--config", "{d}/unknown.toml"], "--preset/--config/--set"),
    (["lifetime", "{d}/run", "--genome", "{d}/good.npz"], "one of"),
    (["lifetime", *H, "--trace-out", "{d}/t.csv"], "--trace-every"),
    (["lifetime", *H, "--trace-every", "0", "--trace-out", "{d}/t.csv"], "K >= 1"),
    (["lifetime", "{d}/nowhere"], "RUN_DIR"),
    (["lifetime", *H, "--trace-every", "10"], "--trace-out"),
    (["lifetime", *S], "RUN_DIR"),
    (["evolve", *S, "--scheduler", "tcp://h:8786", "--workers", "2", "--out", "{d}/never"],
     "--workers"),
    (["evolve", "--resume", "{d}/run", "--out", "{d}/never"], "--resume"),
]


def _argv(args, d):
    return [a.replace("{d}", str(d)) for a in args]


@pytest.mark.parametrize("args,needle", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_input_exits_2_with_one_line_and_changes_nothing(args, needle, corpus, capsys):
    argv = _argv(args, corpus)
    if any(a.startswith(("/proc/", "/sys/")) for a in argv) and not Path("/proc").is_dir():
        pytest.skip("needs a read-only /proc and /sys")
    before = _files(corpus)
    try:
        code = main(argv)
    except SystemExit as e:  # argparse errors
        code = e.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("evoimrl: error: ") and needle in lines[0], lines[0]
    assert "Traceback" not in err and "allow_pickle" not in err
    assert _files(corpus) == before


def test_a_missing_run_directory_is_named_once(corpus, capsys):
    assert main(["lifetime", str(corpus / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.count("RUN_DIR") == 1 and "not a directory" in err, err


def test_the_corpus_has_at_least_40_cases():
    assert len(CASES) >= 40


def test_animate_mp4_without_imageio_is_refused_before_any_frame(corpus, capsys):
    pytest.importorskip("PIL")
    try:
        import imageio_ffmpeg  # noqa: F401
        pytest.skip("imageio-ffmpeg is installed")
    except ImportError:
        pass
    before = _files(corpus)
    assert main(["animate", *H, "--out", str(corpus / "a.mp4")]) == 2
    err = capsys.readouterr().err
    assert "imageio" in err and len(err.strip().splitlines()) == 1
    assert _files(corpus) == before


def test_bad_input_through_the_console_script_has_no_traceback(corpus):
    r = subprocess.run([sys.executable, "-m", "evoimrl", "lifetime", "--genome",
                        str(corpus / "truncated.npz"), *S], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
