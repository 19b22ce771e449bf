"""The first call of a kernel says on stderr that it compiles when it takes long, and only then."""

import time

import pytest

from evoimrl.lifetime import warm


def test_a_slow_first_call_says_it_is_compiling_and_a_later_one_is_silent(monkeypatch, capsys):
    monkeypatch.setattr(warm, "NOTICE_AFTER_S", 0.05)
    monkeypatch.setattr(warm, "kernel_cached", lambda n: False)  # (whatever this cache holds)
    monkeypatch.setattr(warm, "_loaded", set())
    monkeypatch.setattr(warm, "_announced", set())
    monkeypatch.delenv(warm.SPECIALISE_ENV, raising=False)
    with warm.compile_notice("test kernel", 7):
        time.sleep(0.5)
    err = capsys.readouterr().err
    assert "compiling the test kernel for any number of experts but 3" in err
    assert warm.EXPECTED in err
    with warm.compile_notice("test kernel", 7):
        time.sleep(0.3)
    assert capsys.readouterr().err == ""
    with warm.compile_notice("test kernel", 5):  # the same any-N kernel: loaded
        time.sleep(0.3)
    assert capsys.readouterr().err == ""
    with warm.compile_notice("test kernel", 3):  # 3 has a kernel of its own
        time.sleep(0.5)
    assert "compiling the test kernel for 3 experts" in capsys.readouterr().err


@pytest.mark.parametrize("cached, cached_after, notice", [
    (True, 2.0, False),  # a slow load of a kernel the index lists: no notice
    (True, 0.1, True),   # ... still running after the longer wait: numba is compiling
    (None, 2.0, True),   # the index cannot tell: the short wait
])
def test_a_slow_load_of_a_cached_kernel_is_not_taken_for_a_compile(cached, cached_after, notice,
                                                                  monkeypatch, capsys):
    """A kernel the cache's index lists gets the longer wait; one it cannot tell, the short."""
    monkeypatch.setattr(warm, "NOTICE_AFTER_S", 0.05)
    monkeypatch.setattr(warm, "NOTICE_CACHED_AFTER_S", cached_after)
    monkeypatch.setattr(warm, "_loaded", set())
    monkeypatch.setattr(warm, "_announced", set())
    monkeypatch.setattr(warm, "kernel_cached", lambda n: cached)
    with warm.compile_notice("test kernel", 9):
        time.sleep(0.5)
    assert ("compiling the test kernel" in capsys.readouterr().err) == notice


def test_a_fast_first_call_is_silent(monkeypatch, capsys):
    monkeypatch.setattr(warm, "NOTICE_AFTER_S", 0.3)
    monkeypatch.setattr(warm, "kernel_cached", lambda n: False)  # (the short wait)
    monkeypatch.setattr(warm, "_loaded", set())
    with warm.compile_notice("test kernel", 8):
        pass
    time.sleep(0.5)
    assert capsys.readouterr().err == ""


def test_ensure_compiled_loads_the_kernel_before_the_call(monkeypatch):
    """Only loading or compiling is timed, not the (possibly long) call that follows."""
    calls = []

    class Kernel:
        def typeof_pyval(self, a):
            return type(a).__name__

        def compile(self, sig):
            calls.append(sig)

    monkeypatch.setattr(warm, "_loaded", set())
    warm.ensure_compiled(Kernel(), (1, 2.0), "k", 3)
    warm.ensure_compiled(Kernel(), (1, 2.0), "k", 3)  # loaded: not again
    assert calls == [("int", "float")]


def test_the_numbers_with_a_kernel_of_their_own_come_from_the_environment(monkeypatch):
    from evoimrl.errors import ConfigError
    from evoimrl.lifetime import kernels as K

    monkeypatch.delenv(warm.SPECIALISE_ENV, raising=False)
    assert warm.specialised() == (3,)
    monkeypatch.setenv(warm.SPECIALISE_ENV, " 6,3 ")
    assert warm.specialised() == (3, 6)
    assert K.experts_tag(6, warm.specialised()) == (0,) * 6  # a kernel of its own
    assert K.experts_tag(5, warm.specialised()).shape == (5,)  # the any-N kernel
    assert K.kernel_name(5, (3, 6)) == "any number of experts but 3 or 6"
    assert warm._served(6) == 6 and warm._served(5) == 0
    for bad in ("0", "3,x", "41", ","):
        monkeypatch.setenv(warm.SPECIALISE_ENV, bad)
        with pytest.raises(ConfigError, match="EVOIMRL_SPECIALISE"):
            warm.specialised()


def test_a_bad_specialise_variable_is_refused_in_one_line_before_any_work(tmp_path):
    import os
    import subprocess
    import sys

    env = {**os.environ, warm.SPECIALISE_ENV: "three"}
    out = tmp_path / "run"
    for cmd in (["-m", "evoimrl", "evolve", "--preset", "smoke", "--out", str(out)],
                ["-m", "evoimrl.lifetime.warm"]):
        res = subprocess.run([sys.executable, *cmd], capture_output=True, text=True, env=env,
                             cwd=tmp_path)
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "EVOIMRL_SPECIALISE" in lines[0] and "3,6" in lines[0]
        assert res.stdout == ""
    assert not out.exists()  # refused before the run directory is made


def test_a_run_warms_one_number_for_each_kernel_it_can_use(monkeypatch):
    from evoimrl.config import load_config
    from evoimrl.lifetime.run import kernel_numbers

    monkeypatch.delenv(warm.SPECIALISE_ENV, raising=False)
    smoke = load_config("smoke")
    assert kernel_numbers(smoke) == [3]
    assert kernel_numbers(load_config("smoke", overrides=["experts.n_experts=6"])) == [6]
    evolved = load_config("smoke", overrides=["experts.max_experts=6"])  # lives with 1 to 6
    assert kernel_numbers(evolved) == [1, 3]  # the any-N kernel (for 1), and 3's own
    subs = load_config("smoke", overrides=["selector.sub_selectors=3"])  # 3 + 3 children
    assert kernel_numbers(smoke, subs) == [3, 6]
    monkeypatch.setenv(warm.SPECIALISE_ENV, "3,6")
    assert kernel_numbers(evolved) == [1, 3, 6]


def test_warm_refuses_a_number_of_experts_outside_the_configs_range(tmp_path):
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", "evoimrl.lifetime.warm", "3", "40"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "n_experts" in lines[0] and "[1, 32]" in lines[0]
    assert res.stdout == ""


PROBE = """
import os, sys, time
from numba.core import caching
from evoimrl.lifetime.warm import install_cache_lock
path, who, n, lock = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"
if lock:
    install_cache_lock()
f = caching.IndexDataCacheFile(path, "probe", ("stamp", 1))
open(os.path.join(path, "ready." + who), "w").close()
while not os.path.exists(os.path.join(path, "go")):  # both start saving together
    time.sleep(0.001)
for i in range(n):
    f.save((who, i), (who, i))
"""


def race(path, n, lock):
    """Two processes saving n entries each into one numba cache index at the same moment;
    returns (entries kept, entries whose data file holds another entry's data)."""
    import subprocess
    import sys
    import time

    from numba.core import caching

    procs = [subprocess.Popen([sys.executable, "-c", PROBE, str(path), who, str(n),
                               "1" if lock else "0"]) for who in ("a", "b")]
    while not all((path / f"ready.{who}").exists() for who in ("a", "b")):
        time.sleep(0.01)
    (path / "go").touch()
    assert [p.wait() for p in procs] == [0, 0]
    f = caching.IndexDataCacheFile(str(path), "probe", ("stamp", 1))
    index = f._load_index()
    return len(index), sum(1 for key in index if f.load(key) != key)


def test_two_processes_saving_into_one_cache_index_keep_every_entry(tmp_path):
    """numba reads, changes and rewrites a function's cache index on every save; with the
    saves locked, two processes saving different signatures at the same moment lose none,
    and each entry's data file holds its own data. (Without the lock they lose entries:
    results/compile_time/cache_race_2026-12-17.json, `python tests/test_warm.py`.)"""
    assert race(tmp_path, 150, lock=True) == (300, 0)


def test_a_save_holds_the_lock_and_the_lock_is_installed_once(tmp_path):
    import fcntl

    from numba.core import caching

    import evoimrl.lifetime.run  # noqa: F401 - installs the lock

    seen = []

    def probe(self, key, data):
        with open(tmp_path / warm.SAVE_LOCK, "a") as other:  # another open file: conflicts
            try:
                fcntl.flock(other.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                seen.append("free")
            except BlockingIOError:
                seen.append("held")

    f = caching.IndexDataCacheFile(str(tmp_path), "probe", ("stamp", 1))
    warm._locked(probe)(f, "k", "v")
    probe(f, "k", "v")
    assert seen == ["held", "free"]
    save, load = caching.IndexDataCacheFile.save, caching.IndexDataCacheFile.load
    assert save.evoimrl_locked and load.evoimrl_locked  # loads take the lock shared
    warm.install_cache_lock()
    assert caching.IndexDataCacheFile.save is save  # not wrapped twice
    assert caching.IndexDataCacheFile.load is load


def test_kernels_that_must_compile_compile_apart_and_are_then_loaded(monkeypatch, capsys):
    monkeypatch.delenv(warm.SPECIALISE_ENV, raising=False)
    monkeypatch.setattr(warm, "_announced", set())
    cached = {3: False, 4: False, 5: False}
    monkeypatch.setattr(warm, "kernel_cached", lambda n: cached[n])
    apart, loaded = [], []
    monkeypatch.setattr(warm, "_compile_apart", lambda ns, jobs: apart.append((ns, jobs)))
    monkeypatch.setattr(warm, "warm_up", loaded.append)
    warm.warm_all([4, 3, 5], jobs=2)  # 4 and 5 run one kernel
    assert apart == [([4, 3], 2)] and loaded == [4, 3]
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "3 experts" in err[1] and "any number of experts but 3" in err[0]
    apart.clear(), loaded.clear()
    warm.warm_all([3, 4], jobs=1)  # one core: here, one after the other
    cached[3] = True
    warm.warm_all([3, 4], jobs=2, announce=False)  # one to compile: here; 3 not loaded
    assert apart == [] and loaded == [3, 4, 4]
    cached[4] = True
    warm.warm_all([3, 4], jobs=2, announce=False)  # all in the cache: nothing loaded
    assert apart == [] and loaded == [3, 4, 4]
    assert capsys.readouterr().err.count("compiling") == 2  # jobs=1 announces; False: silent

    def fails(ns, jobs):
        raise RuntimeError("compiling the lifetime kernel failed for 4 children: boom")

    cached[3] = cached[4] = False
    monkeypatch.setattr(warm, "_compile_apart", fails)
    loaded.clear()
    warm.warm_all([3, 4], jobs=2, announce=False)
    assert loaded == [3, 4]  # compiled here instead
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "boom" in err[0] and "compiling here" in err[0]


def test_a_failing_compile_process_names_its_number():
    with pytest.raises(RuntimeError, match=r"99 children: .*n_experts: 99 is not in \[1, 32\]"):
        warm._compile_apart([99], 1)


def test_the_default_warms_one_number_per_kernel(monkeypatch):
    monkeypatch.delenv(warm.SPECIALISE_ENV, raising=False)
    assert warm.default_numbers(cores=2) == [1, 3]
    assert warm.default_numbers(cores=1) == [3]  # the any-N kernel: at its first use
    monkeypatch.setenv(warm.SPECIALISE_ENV, "1,2,3,36")
    assert warm.default_numbers(cores=2) == [1, 2, 3, 4]
    monkeypatch.setenv(warm.SPECIALISE_ENV, ",".join(map(str, range(1, 33))))
    assert warm.default_numbers(cores=2) == list(range(1, 33))  # no other kernel left


def test_warm_builds_the_kernels_ahead_of_time_after_compiling_unless_told_not_to(monkeypatch):
    from evoimrl.lifetime import aot

    calls = []
    monkeypatch.setattr(warm, "warm_all", lambda numbers, jobs: calls.append(("warm", numbers)))
    monkeypatch.setattr(aot, "build", lambda: calls.append(("build",)))
    monkeypatch.delenv(aot.AOT_ENV, raising=False)
    assert warm.main(["3"]) == 0
    assert calls == [("warm", [3]), ("build",)]
    calls.clear()
    assert warm.main(["3", "--no-aot"]) == 0
    assert calls == [("warm", [3])]
    calls.clear()
    monkeypatch.setenv(aot.AOT_ENV, "0")
    assert warm.main(["3"]) == 0
    assert calls == [("warm", [3])]


@pytest.mark.parametrize("module, args, field", [
    ("warm", ["--jobs", "0"], "--jobs"), ("warm", ["--apart", "0"], "n_experts"),
    ("warm", ["--bogus"], "--bogus"), ("aot", ["--bogus"], "--bogus")])
def test_warm_refuses_bad_arguments(tmp_path, module, args, field):
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", f"evoimrl.lifetime.{module}", *args],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0]


if __name__ == "__main__":  # the race without and with the lock, 5 times each
    import json
    import tempfile
    from pathlib import Path

    out = {}
    for lock in (False, True):
        runs = []
        for _ in range(5):
            with tempfile.TemporaryDirectory() as d:
                runs.append(race(Path(d), 150, lock))
        out["locked" if lock else "unlocked"] = [{"kept": k, "wrong_data": w} for k, w in runs]
    print(json.dumps(out, indent=1))
