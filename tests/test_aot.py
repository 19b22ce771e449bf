"""The lifetime kernels compiled ahead of time (evoimrl.lifetime.aot): the same lives as
numba's kernels, bit for bit; used only when built from these sources for this machine; a
process that uses them never sets up numba's compiler."""

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome, random_genome
from evoimrl.lifetime import aot
from evoimrl.lifetime.run import run_lifetime, run_lifetimes

SHORT = ["lifetime.childhood_steps_per_expert=500", "lifetime.adulthood_steps_per_task=1500",
         "lifetime.fitness_window=800", "lifetime.curve_bin=100"]
FIELDS = ("successes", "curves", "stats", "actors", "evaluators", "selector", "decisions")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A module built, then built again while the first one serves this process's lives
    (the build must load numba's kernels all the same)."""
    first = tmp_path_factory.mktemp("aot_first")
    if aot.build(first, quiet=True) is None:
        pytest.fail("the ahead-of-time module was not built (see stderr)")
    out = tmp_path_factory.mktemp("aot")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(aot.DIR_ENV, str(first))
        mp.setenv(aot.AOT_ENV, "1")
        assert aot.status().startswith("used")
        if aot.build(out, quiet=True) is None:
            pytest.fail("the module was not built again (see stderr)")
    exports = [json.loads((d / aot.STAMP).read_text())["exports"] for d in (first, out)]
    assert exports[0] == exports[1] and len(exports[0]) >= 2
    return out


@pytest.fixture
def use(monkeypatch):
    """Point the package at a directory (None: the module off) and count the calls served
    by the module."""
    served = []
    kernel = aot.kernel

    def counted(name, args):
        fn = kernel(name, args)
        if fn is not None:
            served.append(name)
        return fn

    monkeypatch.setattr(aot, "kernel", counted)

    def point(where):
        if where is None:
            monkeypatch.setenv(aot.AOT_ENV, "0")
        else:
            monkeypatch.setenv(aot.AOT_ENV, "1")
            monkeypatch.setenv(aot.DIR_ENV, str(where))
        served.clear()
        return served
    return point


def _same(a, b):
    assert a.fitness == b.fitness
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def _population(cfg, n):
    rng = np.random.default_rng(7)
    return [handcoded_genome(cfg)] + [random_genome(cfg, rng) for _ in range(n - 1)]


@pytest.mark.parametrize("variant", [
    [],  # the paper preset: 4 lives in lanes, then 2 with idle places
    ["selector.critic_trace=0.0"],  # not in lanes: the kernel of 3 experts, one at a time
    ["experts.n_experts=4"],  # the kernel for every number but 3
])
def test_lives_ahead_of_time_are_numbas_bit_for_bit(built, use, variant):
    cfg = load_config("paper", overrides=SHORT + variant)
    genomes, seeds = _population(cfg, 6), list(range(20, 26))
    use(None)
    jit = run_lifetimes(cfg, genomes, seeds)
    jit_one = run_lifetime(cfg, genomes[1], 99)
    served = use(built)
    ahead = run_lifetimes(cfg, genomes, seeds)
    ahead_one = run_lifetime(cfg, genomes[1], 99)
    assert served, "the module served no call"
    assert len({r.fitness for r in jit}) > 1  # the lives differ, so a mix-up would show
    for a, b in zip(ahead + [ahead_one], jit + [jit_one], strict=True):
        _same(a, b)


def test_the_module_is_used_only_when_its_stamp_matches(built, tmp_path, use):
    cfg = load_config("paper", overrides=SHORT)
    args_cfg = (cfg, [handcoded_genome(cfg)], [0])
    use(built)
    assert aot.status(built).startswith("used: ")
    assert aot.status(tmp_path).startswith("not used: not built")

    def copy(name):
        d = tmp_path / name
        shutil.copytree(built, d)
        return d

    stale = copy("stale")
    record = json.loads((stale / aot.STAMP).read_text())
    record["kernels_sha256"] = "0" * 64  # as after an edit of kernels.py
    (stale / aot.STAMP).write_text(json.dumps(record))
    assert "built for another kernels_sha256" in aot.status(stale)
    served = use(stale)
    run_lifetimes(*args_cfg)
    assert served == []

    other = copy("other_cpu")
    record = json.loads((other / aot.STAMP).read_text())
    record["cpu"] = "another-cpu"
    (other / aot.STAMP).write_text(json.dumps(record))
    assert "built for another cpu" in aot.status(other)

    swapped = copy("swapped")
    so = swapped / json.loads((swapped / aot.STAMP).read_text())["module"]
    so.write_bytes(so.read_bytes() + b"\0")
    assert "is not the module its stamp names" in aot.status(swapped)

    served = use(built)
    run_lifetimes(*args_cfg)
    assert served == ["lifetime_lanes"]
    served = use(None)
    assert aot.status(built) == "not used: EVOIMRL_AOT=0"
    run_lifetimes(*args_cfg)
    assert served == []


def test_a_build_that_cannot_be_made_says_why_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    assert aot.build(tmp_path / "a") is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler: '/nonexistent/cc' not found" in err[0]
    assert not (tmp_path / "a").exists()
    monkeypatch.delenv("CC")
    (tmp_path / "file").write_text("")
    assert aot.build(tmp_path / "file" / "b") is None
    assert "were not built" in capsys.readouterr().err


WORKER = textwrap.dedent("""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import run_lifetimes
    from numba.core.runtime.nrt import rtsys  # set up with numba's compiler's registries
    cfg = load_config("paper", overrides=%r)
    run_lifetimes(cfg, [handcoded_genome(cfg)] * 4, [0, 1, 2, 3])
    print(rtsys._init)
""")


@pytest.mark.parametrize("on", [True, False])
def test_a_process_living_lives_ahead_of_time_never_sets_up_numbas_compiler(built, on):
    env = dict(os.environ, **{aot.DIR_ENV: str(built), aot.AOT_ENV: "1" if on else "0"})
    out = subprocess.run([sys.executable, "-c", WORKER % (SHORT,)], env=env,
                         capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split()[-1] == ("False" if on else "True")
