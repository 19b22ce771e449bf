"""The lifetime kernels compiled ahead of time (evoimrl.lifetime.aot): the same lives as
numba's kernels, bit for bit; used only when built from these sources for this machine; a
process that uses them never sets up numba's compiler."""

import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from evoimrl.config import load_config
from evoimrl.genomes import handcoded_genome
from evoimrl.lifetime import aot, warm
from evoimrl.lifetime.run import run_lifetime, run_lifetimes
from test_batch import SHORT, _population, _same  # tests/test_batch.py

FIELDS = ("successes", "curves", "stats", "actors", "evaluators", "selector", "decisions")

BUILD_AGAIN = textwrap.dedent("""
    import sys
    from pathlib import Path
    from evoimrl.lifetime import aot
    assert aot.status().startswith("used"), aot.status()  # the first build serves this process
    assert aot.build(Path(sys.argv[1]), quiet=True) is not None
""")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The root of a module built here, then built again by a fresh process whose lives the
    first one serves (a build must load numba's kernels all the same)."""
    first = tmp_path_factory.mktemp("aot_first")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(aot.DIR_ENV, str(first))
        if aot.build(quiet=True) is None:
            pytest.fail("the ahead-of-time module was not built (its reason is on stderr)")
        where = aot.directory().name
    out = tmp_path_factory.mktemp("aot")
    env = dict(os.environ, **{aot.DIR_ENV: str(first), aot.AOT_ENV: "1"})
    res = subprocess.run([sys.executable, "-c", BUILD_AGAIN, str(out / where)], env=env,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    exports = [json.loads((d / where / aot.STAMP).read_text())["exports"] for d in (first, out)]
    assert exports[0] == exports[1] and len(exports[0]) >= 2
    return out


@pytest.fixture
def use(monkeypatch):
    """Point the package at a root of modules (None: the module off) and count the calls
    served by the module."""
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


@pytest.mark.parametrize("variant", [
    [],  # the paper preset: 4 lives in lanes, then 2 with idle places
    ["selector.critic_trace=0.0"],  # not in lanes: the kernel of 3 experts, one at a time
    ["experts.n_experts=4"],  # the kernel for every number but 3
])
def test_lives_ahead_of_time_are_numbas_bit_for_bit(built, use, variant):
    cfg = load_config("paper", overrides=SHORT + variant)
    n = cfg.experts.n_experts
    if warm.kernel_cached(n) is not True:
        pytest.skip(f"numba's cache has no kernel for {n} experts (warm compiles it on 2 cores)")
    genomes, seeds = _population(cfg, 6, seed=7), list(range(20, 26))
    use(None)
    jit = run_lifetimes(cfg, genomes, seeds)
    jit_one = run_lifetime(cfg, genomes[1], 99)
    served = use(built)
    ahead = run_lifetimes(cfg, genomes, seeds)
    ahead_one = run_lifetime(cfg, genomes[1], 99)
    assert served, "the module served no call"
    assert len({r.fitness for r in jit}) > 1  # the lives differ, so a mix-up would show
    for a, b in zip(ahead + [ahead_one], jit + [jit_one], strict=True):
        _same(a, b, FIELDS)


def test_the_module_is_used_only_when_its_stamp_matches(built, tmp_path, use, monkeypatch):
    cfg = load_config("paper", overrides=SHORT)
    lives = (cfg, [handcoded_genome(cfg)], [0])
    use(built)
    assert aot.status().startswith("used: ")
    use(tmp_path)
    assert aot.status().startswith("not used: not built")

    def copy(name, **changes):
        """A copy of the built root, its stamp changed; pointed at, its folder returned."""
        shutil.copytree(built, tmp_path / name)
        use(tmp_path / name)
        d = aot.directory()
        record = json.loads((d / aot.STAMP).read_text())
        record.update(changes)
        (d / aot.STAMP).write_text(json.dumps(record))
        return d

    copy("stale", sources={**aot.SOURCES, "kernels.py": "0" * 64})  # an older kernels.py
    assert "built for another sources" in aot.status()
    served = use(tmp_path / "stale")
    run_lifetimes(*lives)
    assert served == []

    d = copy("swapped")
    so = d / json.loads((d / aot.STAMP).read_text())["module"]
    so.write_bytes(so.read_bytes() + b"\0")
    assert "is not the module its stamp names" in aot.status()

    d = copy("garbage")
    so = d / json.loads((d / aot.STAMP).read_text())["module"]
    so.write_bytes(b"not a shared library")
    record = json.loads((d / aot.STAMP).read_text())
    record["module_sha256"] = aot._sha256(so)
    (d / aot.STAMP).write_text(json.dumps(record))
    assert aot.status().startswith("not used: cannot be loaded (ImportError")
    served = use(tmp_path / "garbage")
    run_lifetimes(*lives)  # numba's kernel, no traceback
    assert served == []

    use(built)
    held = aot.target()
    monkeypatch.setattr(aot, "target", lambda: (held[0], "another-cpu", held[2]))
    assert aot.status().startswith("not used: not built")  # another machine's folder
    monkeypatch.setattr(aot, "target", lambda: held)

    served = use(built)
    run_lifetimes(*lives)
    assert served == ["lifetime_lanes"]
    served = use(None)
    assert aot.status() == "not used: EVOIMRL_AOT=0"
    run_lifetimes(*lives)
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


def test_a_source_edited_since_import_is_neither_built_nor_used(monkeypatch, tmp_path):
    """A process whose kernels.py on disk is not the one it imported (an edit since): its
    build is refused (the stamp would name code it never ran) and no module is used."""
    monkeypatch.setattr(aot, "SOURCES", {**aot.SOURCES, "kernels.py": "0" * 64})
    assert aot._changed_sources() == ["kernels.py"]
    with pytest.raises(RuntimeError, match="kernels.py changed since this process imported"):
        aot._build(tmp_path / "x")
    monkeypatch.setattr(aot, "stamp", lambda: {"format": aot.FORMAT})  # a stamp that matches
    d = tmp_path / "y"
    d.mkdir()
    (d / aot.STAMP).write_text(json.dumps({"format": aot.FORMAT}))
    assert aot._check(d) == "kernels.py changed since this process imported it"


WORKER = textwrap.dedent("""
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import run_lifetimes
    from numba.core.runtime.nrt import rtsys  # set up with numba's compiler's registries
    assert not rtsys._init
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


def test_an_install_that_cannot_be_written_keeps_its_module_in_the_users_cache(
        tmp_path, monkeypatch):
    monkeypatch.delenv(aot.DIR_ENV, raising=False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(aot.K, "__file__", str(tmp_path / "install" / "kernels.py"))
    tree, user = aot.roots()
    assert tree == tmp_path / "install" / "__pycache__" / "evoimrl_aot"
    assert user == tmp_path / "cache" / "evoimrl" / "aot"
    name = aot.directory().name
    install = str(tmp_path / "install")
    monkeypatch.setattr(aot, "_writable", lambda p: not str(p).startswith(install))
    assert aot.root() == user  # nothing built yet: where it can be written
    monkeypatch.setattr(aot, "_writable", lambda p: True)
    assert aot.root() == tree  # a writable install keeps it beside numba's cache
    (user / name).mkdir(parents=True)
    (user / name / aot.STAMP).write_text("{}")
    assert aot.root() == user  # the first that holds this machine's module
    (tree / name).mkdir(parents=True)
    (tree / name / aot.STAMP).write_text("{}")
    assert aot.root() == tree
    monkeypatch.setenv(aot.DIR_ENV, str(tmp_path / "own"))
    assert aot.roots() == [tmp_path / "own"] and aot.root() == tmp_path / "own"
