"""`evoimrl bench`: the figures it reports exist and are consistent with each other; the
benchmark scripts refuse bad arguments before any work."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from evoimrl import clock
from evoimrl.bench import format_bench, run_bench
from evoimrl.evolution.evaluate import DEFAULT_BATCH

ROOT = Path(__file__).resolve().parent.parent


def test_bench_reports_speed_and_memory_of_a_full_lifetime():
    r = run_bench(repeats=2, child_per_expert=200, adult_per_task=2_000, compile=False)
    steps = 3 * 200 + 6 * 2_000
    assert r["steps"] == steps
    assert 0 < r["ns_per_step"] <= r["ns_per_step_median"]
    assert 0 < r["ns_per_step_single"] <= r["ns_per_step_single_median"]
    assert r["batch"] == DEFAULT_BATCH
    assert r["steps_per_second"] == pytest.approx(1e9 / r["ns_per_step"])
    assert r["full_lifetime_max_rss_mb"] > 20
    if sys.platform == "linux":
        assert 0 < r["full_lifetime_anonymous_mb"] < r["full_lifetime_max_rss_mb"]
    text = format_bench(r)
    assert "ns per step" in text and "ns per step alone" in text and "full lifetime RSS" in text
    assert "start-up" not in text
    if clock.available():  # a clock no processor has means the chain was not timed as written
        assert 0.2 < r["clock_ghz"] < 8.0
        # the fewest cycles of a run: between the best ns at 0.2 and at 8 GHz
        assert 0.2 * r["ns_per_step"] <= r["cycles_per_step"] <= 8.0 * r["ns_per_step"]
        # reproducible from the runs it reports: each run's ns at the clock measured before it
        assert len(r["clock_ghz_runs"]) == len(r["ns_per_step_runs"]) == 2
        assert min(r["ns_per_step_runs"]) == r["ns_per_step"]
        runs = zip(r["ns_per_step_runs"], r["clock_ghz_runs"], strict=True)
        assert r["cycles_per_step"] == min(t * g for t, g in runs)
        assert "cycles per step" in text
    else:
        assert "cycles_per_step" not in r


@pytest.mark.parametrize("args, field", [
    (["HEAD", "HEAD", "--rounds", "0"], "--rounds"),
    (["HEAD", "HEAD", "--rounds", "x"], "--rounds"),
    (["no-such-revision", "HEAD"], "before"),
    (["HEAD", "tests"], "after"),
    (["HEAD"], "after"),
    (["HEAD", "HEAD", "--preset", "nope"], "'nope'"),  # the bench's configuration, up front
    (["HEAD", "HEAD", "--set", "lifetime.fitness_window=200000"], "lifetime.fitness_window"),
    (["HEAD", "HEAD", "--env-after", "NUMBA_OPT"], "--env-after"),
    (["HEAD", "HEAD", "--env-before", "=3"], "--env-before"),
    (["HEAD", "HEAD", "--env-after", "1X=3"], "--env-after"),
    (["HEAD", "HEAD", "--env-after", "\u00c9=1"], "--env-after"),
    (["HEAD", "HEAD", "--env-before", "PYTHONPATH=/x"], "PYTHONPATH"),
    ([str(ROOT), str(ROOT), "--env-after", "NUMBA_OPT=max"], "NUMBA_CACHE_DIR"),
    (["HEAD", "HEAD", "--in-process", "--env-after", "NUMBA_OPT=3"], "--in-process"),
])
def test_kernel_ab_refuses_bad_arguments_in_one_line(args, field, tmp_path):
    """Before any checkout or compile: exit 2, one line naming the argument, no file."""
    _refused("kernel_ab.py", args, field, tmp_path)


@pytest.mark.parametrize("args, field", [
    (["--rounds", "0"], "--rounds"),
    (["--rounds", "x"], "--rounds"),
    (["--preset", "nope"], "'nope'"),
    (["--set", "lifetime.fitness_window=200000"], "lifetime.fitness_window"),
])
def test_aot_vs_numba_refuses_bad_arguments_in_one_line(args, field, tmp_path):
    _refused("aot_vs_numba.py", args, field, tmp_path)


def test_aot_vs_numba_refuses_an_out_it_could_not_write_before_any_job():
    _refused("aot_vs_numba.py", ["--out", "/proc/x/y.json"], "--out")


def test_aot_vs_numba_refuses_without_a_module_in_use(tmp_path, monkeypatch):
    monkeypatch.setenv("EVOIMRL_AOT_DIR", str(tmp_path / "none"))
    _refused("aot_vs_numba.py", ["--rounds", "1"], "are not used: not built", tmp_path)


def test_kernel_ab_in_process_refuses_kernels_that_take_other_arguments(tmp_path):
    """--in-process needs the two kernels' named-tuple arguments to have the same fields."""
    other = tmp_path / "other" / "src" / "evoimrl" / "lifetime"
    other.mkdir(parents=True)
    (other / "kernels.py").write_text("from collections import namedtuple\n"
                                      "Lane = namedtuple('Lane', 'a b')\n")
    _refused("kernel_ab.py", [str(ROOT), str(tmp_path / "other"), "--in-process",
                              "--rounds", "1"], "differs between the two kernels", tmp_path)


@pytest.mark.parametrize("script, args, field", [
    ("interleave.py", ["--modes", "single,both"], "--modes"),
    ("interleave.py", ["--repeats", "0"], "--repeats"),
    ("interleave.py", ["--repeats", "x"], "--repeats"),
    ("interleave.py", ["--rounds", "0"], "--rounds"),
    ("primitives.py", ["--repeats", "0"], "--repeats"),
    ("primitives.py", ["--n", "-5"], "--n"),
    ("ga_scaling.py", ["--workers", "0"], "--workers"),
    ("ga_scaling.py", ["--preset", "nope"], "preset"),
    ("compile_time.py", ["x"], "n_experts"),
    ("pattern_repeats.py", ["--seed", "x"], "--seed"),
    ("lanes.py", ["--repeats", "0"], "--repeats"),
    ("lanes_floor.py", ["--repeats", "0"], "--repeats"),
    ("lanes_floor.py", ["--seed", "x"], "--seed"),
    ("lanes.py", ["--genomes", "evolved"], "--genomes"),
    ("lanes_two_groups.py", ["--repeats", "0"], "--repeats"),
    ("make_run_parts.py", ["/nonexistent/run"], "RUN_DIR"),
    ("make_run_parts.py", [".", "--repeats", "0"], "--repeats"),
    ("lanes.py", ["--childhood", "--ablate"], "--childhood"),
    ("lanes.py", ["--childhood", "--count"], "--childhood"),
    ("cache_slots.py", ["--slots", "8192,8192"], "--slots"),
    ("cache_slots.py", ["--slots", "8192,3000"], "--slots"),
    ("cache_slots.py", ["--slots", "131072,8192"], "--slots"),
    ("cache_slots.py", ["--slots", "8192"], "--slots"),
    ("cache_slots.py", ["--set", "world.floor=moon"], "world.floor"),
    ("cache_slots.py", ["--repeats", "0"], "--repeats"),
    ("worker_memory.py", ["--preset", "nope"], "--preset"),
    ("pool_memory.py", [], "command"),
    ("pool_memory.py", ["--every", "0", "--", "true"], "--every"),
    ("pool_memory.py", ["--every", "x", "--", "true"], "--every"),
    ("pool_memory.py", ["--every", "inf", "--", "true"], "--every"),
    ("pool_memory.py", ["--every", "0.001", "--", "true"], "--every"),
    ("pool_memory.py", ["--out", "/", "--", "true"], "--out"),
    ("pool_memory.py", ["make", "-j2"], "after --"),
    ("pool_memory.py", ["--", "/no/such/program"], "command"),
])
def test_scripts_refuse_bad_arguments_in_one_line(script, args, field):
    """Before any compile: exit 2, one line naming the argument."""
    _refused(script, args, field)


def _worker_memory(tmp_path, *extra):
    out = tmp_path / f"memory{len(extra)}.json"
    short = [a for k in ("childhood_steps_per_expert", "adulthood_steps_per_task",
                         "fitness_window", "curve_bin") for a in ("--set", f"lifetime.{k}=10")]
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "worker_memory.py"), *short,
                          *extra, "--out", str(out)], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    import json
    return json.loads(out.read_text())


@pytest.mark.skipif(not Path("/proc/self/smaps").exists(), reason="needs Linux's /proc")
def test_worker_memory_reports_each_stage_and_what_the_loaded_kernel_keeps(tmp_path):
    """Short lives with numba's kernels: every stage read, the lanes kernel's kept module
    sized, and dropping it gives memory back."""
    r = _worker_memory(tmp_path, "--numba")
    st = r["stages"]
    assert r["kernels_ahead_of_time"] == "not used: EVOIMRL_AOT=0"
    assert list(st)[:6] == ["python_numpy", "numba", "evoimrl_cli", "kernels_module",
                            "numba_target", "one_job_of_4"]
    assert "shared_modules_released" in st and r["by_mapping"]
    assert st["numba_target"]["anonymous"] > st["kernels_module"]["anonymous"]
    assert st["one_job_of_4"]["anonymous"] > st["numba_target"]["anonymous"]
    kept = [k for k in r["loaded_kernels"] if k["kernel"] == "lifetime_lanes"]
    assert kept and kept[0]["shared_module_bitcode_bytes"] > 100_000
    if "malloc_trim" in st:  # glibc
        assert st["shared_modules_released"]["anonymous"] < st["malloc_trim"]["anonymous"] - 2


@pytest.mark.skipif(not Path("/proc/self/smaps").exists(), reason="needs Linux's /proc")
def test_worker_memory_with_the_kernels_built_ahead_of_time_sets_up_no_numba_target(tmp_path):
    from evoimrl.lifetime import aot

    if not aot.status().startswith("used"):
        pytest.skip(f"this install's kernels built ahead of time are {aot.status()}")
    st = _worker_memory(tmp_path, "--numba")["stages"]
    a = _worker_memory(tmp_path)
    assert a["kernels_ahead_of_time"].startswith("used")
    assert list(a["stages"])[:5] == ["python_numpy", "numba", "evoimrl_cli", "kernels_module",
                                     "one_job_of_4"]
    assert a["loaded_kernels"] == [] and "shared_modules_released" not in a["stages"]
    assert a["stages"]["one_job_of_4"]["anonymous"] < st["one_job_of_4"]["anonymous"] - 20


@pytest.mark.skipif(not Path("/proc/self/smaps_rollup").exists(), reason="needs Linux's /proc")
def test_pool_memory_reads_the_command_and_the_processes_under_it(tmp_path):
    """A parent holding 40 MiB of its own and a child holding 80: each one's peak, by role."""
    out = tmp_path / "memory.json"
    hold = "import time; b = b'x' * ({} << 20); time.sleep(1.5)"  # (pages written: resident)
    code = ("import subprocess, sys; "
            f"p = subprocess.Popen([sys.executable, '-c', {hold.format(80)!r}]); "
            f"{hold.format(40)}; p.wait(); sys.exit(3)")
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "pool_memory.py"),
                          "--every", "0.2", "--out", str(out), "--", sys.executable, "-c", code],
                         capture_output=True, text=True)
    assert res.returncode == 1, res.stderr  # the command's exit code was not 0
    import json
    r = json.loads(out.read_text())
    assert r["exit_code"] == 3 and r["unit"] == "MiB" and r["workers_vmhwm"] == []
    procs = sorted(r["processes"], key=lambda q: q["RssAnon"])
    assert len(procs) == 2
    parent, child = procs
    assert 40 <= parent["RssAnon"] < 80 <= child["RssAnon"] < 120
    for q in procs:
        assert q["role"].startswith("python")
        assert q["VmHWM"] >= q["RssAnon"] + q["RssFile"] - 1
        assert 0 < q["Pss"] <= q["VmHWM"]


def _kernel_ab(monkeypatch):
    """benchmarks/kernel_ab.py as a module (its helpers on the path)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("kernel_ab", ROOT / "benchmarks" /
                                                  "kernel_ab.py")
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    kab = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(kab)
    return kab



def test_kernel_ab_refuses_only_numba_options_in_one_cache(monkeypatch):
    for name in ("NUMBA_OPT", "NUMBA_CACHE_DIR", "EVOIMRL_AOT_DIR", "EVOIMRL_AOT"):
        monkeypatch.delenv(name, raising=False)
    share = _kernel_ab(monkeypatch)._numba_options_share_a_cache
    assert share({}, {"NUMBA_OPT": "max"})
    assert not share({}, {"NUMBA_OPT": "max", "NUMBA_CACHE_DIR": "/tmp/x"})
    assert not share({}, {"EVOIMRL_AOT": "0"})  # the same machine code either way
    assert not share({"NUMBA_OPT": "3"}, {"NUMBA_OPT": "3", "EVOIMRL_AOT": "0"})
    monkeypatch.setenv("EVOIMRL_AOT_DIR", "/tmp/aot")  # one module for both sides
    assert share({}, {"NUMBA_OPT": "max", "NUMBA_CACHE_DIR": "/tmp/x"})
    assert not share({}, {"NUMBA_OPT": "max", "NUMBA_CACHE_DIR": "/tmp/x",
                          "EVOIMRL_AOT_DIR": "/tmp/aot2"})

def test_kernel_ab_gives_each_side_its_own_environment(monkeypatch, tmp_path):
    """--env-before/--env-after reach that side's bench processes only, beside its PYTHONPATH."""
    kab = _kernel_ab(monkeypatch)
    seen = []

    class Done:
        returncode, stdout, stderr = 0, '{"ns_per_step": 1.0}', ""

    def run(cmd, env, **kw):
        seen.append(env)
        return Done()

    monkeypatch.setattr(kab.subprocess, "run", run)
    monkeypatch.delenv("NUMBA_OPT", raising=False)
    env = kab._environment(["NUMBA_OPT=max", "NUMBA_CACHE_DIR=/tmp/x", "EMPTY="], "--env-after")
    assert env == {"NUMBA_OPT": "max", "NUMBA_CACHE_DIR": "/tmp/x", "EMPTY": ""}
    kab._bench(tmp_path / "a", "a", [], env)
    kab._bench(tmp_path / "b", "b", [], {})
    assert seen[0]["NUMBA_OPT"] == "max" and seen[0]["PYTHONPATH"] == str(tmp_path / "a")
    assert "NUMBA_OPT" not in seen[1] and seen[1]["PYTHONPATH"] == str(tmp_path / "b")


def test_kernel_ab_in_process_loads_a_copy_outside_the_checkout(tmp_path, monkeypatch):
    """The renamed kernel module is a copy in the user's cache directory, so numba never
    writes its entries into the checkout's own cache index (which the package loads)."""
    kab = _kernel_ab(monkeypatch)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    copy = kab.private_copy(ROOT / "src")
    assert copy.is_relative_to(tmp_path / "cache") and copy.name == "evoimrl_after_kernels.py"
    assert copy.read_bytes() == (ROOT / "src" / "evoimrl" / "lifetime" / "kernels.py").read_bytes()
    assert kab.private_copy(ROOT / "src") == copy  # the same kernel: the same copy (and cache)


def test_kernel_ab_in_process_widens_an_older_settings_parameters(monkeypatch):
    """An older package's P and I, shorter than the kernel's, get the new fields as 0 (a
    kernel reads them without bounds checks), but for this process's PCG64 address and
    the retina's columns; arrays as long are passed as they are."""
    import ctypes

    import numpy as np

    from evoimrl.lifetime import kernels as K

    kab = _kernel_ab(monkeypatch)
    ahead = np.repeat([17.0, 21.0], 6)
    assert K.N_I == K.I_RETINA_COLUMNS + 1 == K.I_PCG64 + 2  # (the two newest fields)
    old = K.Setting(np.ones(K.N_P - 2), np.ones(K.I_CHILD_PLAIN, dtype=np.int64), 0, ahead,
                    0, 0)
    wide = kab._widened(old, K)
    assert wide.P.tolist() == [1.0] * (K.N_P - 2) + [0.0, 0.0]
    assert wide.I.tolist() == [1] * K.I_CHILD_PLAIN + [
        0, ctypes.c_int64(K.pcg64_address()).value, 6] and wide.I.dtype == np.int64
    newer = K.Setting(np.ones(K.N_P), np.ones(K.N_I - 1, dtype=np.int64), 0, ahead, 0, 0)
    assert kab._widened(newer, K).I.tolist() == [1] * (K.N_I - 1) + [6]
    same = K.Setting(np.ones(K.N_P), np.ones(K.N_I, dtype=np.int64), 0, ahead, 0, 0)
    assert kab._widened(same, K).I is same.I


def _refused(script, args, field, tmp_path=None):
    """The benchmark script refuses ``args``: exit 2, one line naming ``field``; with
    ``tmp_path`` (a script that takes ``--out``), no file written."""
    out = tmp_path / "out.json" if tmp_path else None
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args,
                          *(["--out", str(out)] if out else [])], capture_output=True, text=True,
                         timeout=120)  # (a refusal that regressed would start real work)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], res.stderr
    assert out is None or not out.exists()


def _says_it_needs(script, tool, tmp_path):
    """Without ``tool`` on PATH the script stops first: exit 2, one line naming it."""
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script)],
                         capture_output=True, text=True, env={**os.environ, "PATH": str(tmp_path)})
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and tool in lines[0]


def test_instruction_count_says_it_needs_valgrind(tmp_path):
    _says_it_needs("instruction_count.py", "valgrind", tmp_path)


@pytest.mark.parametrize("args, field", [
    (["--set", "experts.n_experts=0"], "experts.n_experts"),
    (["--set", "world.floor=moon"], "world.floor"),
    (["--phase", "teen"], "--phase"),
])
def test_instruction_count_refuses_a_bad_configuration_first(tmp_path, args, field):
    _refused("instruction_count.py", args, field, tmp_path)


def test_instruction_count_reads_both_kinds_of_cachegrind_tables(tmp_path, monkeypatch):
    """The parser takes its columns from the table's header: branch counts or cache misses."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import instruction_count as ic

    tables = {
        "branches": "Ir Bc Bcm Bi Bim  file:function\n"
                    "1,000 (50.0%) 100 (1%) 5 (1%) 7 (1%) 1 (1%)  ???:???\n"
                    "300 (10.0%) 0 (0%) 0 (0%) 0 (0%) 0 (0%)  ./math/../e_exp.c:__exp\n",
        "caches": "Ir I1mr ILmr Dr D1mr DLmr Dw D1mw DLmw  file:function\n"
                  "1,000 (50%) 1 (0%) 1 (0%) 400 (9%) 9 (9%) 2 (9%) 50 (9%) 0 (0%) 0 (0%)"
                  "  ???:???\n",
    }
    for kind, table in tables.items():
        monkeypatch.setattr(ic.subprocess, "run", lambda *a, t=table, **k: type(
            "R", (), {"stdout": "summary line\n" + t})())
        got = ic._counts(tmp_path / "unused")
        if kind == "branches":
            assert got == {"kernel": 1000, "exp": 300, "kernel_branches": 107}
        else:
            assert got == {"kernel": 1000, "exp": 0, "kernel_reads": 400,
                           "kernel_l1_read_misses": 9, "kernel_l2_read_misses": 2}


def test_instruction_count_refuses_a_bad_specialise_variable_first(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "instruction_count.py")],
                         capture_output=True, text=True,
                         env={**os.environ, "EVOIMRL_SPECIALISE": "three"})
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "EVOIMRL_SPECIALISE" in lines[0]


def test_instruction_count_refuses_to_be_told_the_lengths_it_sets(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "instruction_count.py"),
                          "--set", "lifetime.adulthood_steps_per_task=5"],
                         capture_output=True, text=True)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "lifetime.adulthood_steps_per_task" in lines[0]


@pytest.mark.parametrize("args, field", [
    (["--set", "experts.n_experts=0"], "experts.n_experts"),
    (["--set", "lifetime.fitness_window=5"], "lifetime.fitness_window"),
    (["--min", "-1"], "--min"),
    (["--phase", "teen"], "--phase"),
])
def test_hot_spots_refuses_bad_arguments_first(tmp_path, args, field):
    _refused("hot_spots.py", args, field, tmp_path)


def test_compile_parts_refuses_a_bad_part_in_one_line(tmp_path):
    _refused("compile_parts.py", ["--part", "half"], "--part", tmp_path)


def test_hot_spots_reads_callgrinds_instruction_counts(tmp_path):
    """Cost lines 'ADDRESS LINE COUNT' add up per address; the line after a call is the
    callee's inclusive cost and is skipped."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import hot_spots

    f = tmp_path / "cg.out"
    f.write_text("positions: instr line\nevents: Ir\nfn=0x10\n0x10 0 5\n0x14 0 2\n"
                 "calls=1 0x99 0\n0x14 0 1000\n0x10 0 3\n")
    assert dict(hot_spots._counts(f)) == {0x10: 8, 0x14: 2}


def test_exp_values_refuses_a_bad_count_in_one_line():
    _refused("exp_values.py", ["--values", "0"], "--values")


@pytest.mark.skipif(not clock.available(), reason="the clock's chain is x86-64 assembly")
def test_clock_chain_computes_its_additions():
    """The chain the clock is timed on really performs ADDS dependent additions per call:
    1 doubled 4 x 3 times is 2^12, and 64 doublings wrap to 0."""
    assert clock.add_chain(3) == 1 << (clock.ADDS * 3)
    assert clock.add_chain(0) == 1
    assert clock.add_chain(64 // clock.ADDS) == 0


def test_clock_refuses_meaningless_arguments_and_gives_none_without_the_jit(monkeypatch):
    """Too few additions would time the call, not the chain; no repeat, no time. With numba's
    JIT disabled the chain cannot run, and the clock is then absent, not an error."""
    with pytest.raises(ValueError, match="repeats must be >= 1, got 0"):
        clock.clock_ghz(repeats=0)
    with pytest.raises(ValueError, match="additions must be >= 1,000,000, got 1"):
        clock.clock_ghz(additions=1)
    import numba

    monkeypatch.setattr(numba.config, "DISABLE_JIT", True)
    assert clock.clock_ghz() is None


def test_the_clock_is_measured_on_x86_64():
    """On x86-64 with an llvmlite that can parse assembly the clock must be there: a change
    that loses it (the parser no longer initialised, say) would otherwise only drop
    ``clock_ghz`` and ``cycles_per_step`` from the bench, and the tests above would take
    their other branch."""
    import platform

    from llvmlite import binding

    if platform.machine().lower() not in ("x86_64", "amd64") or not hasattr(
            binding, "initialize_native_asmparser"):
        pytest.skip("not an x86-64 machine with LLVM's assembly parser")
    assert clock.available()
    assert 0.2 < clock.clock_ghz() < 8.0


def test_instruction_kinds_sorts_a_listing_by_kind(tmp_path):
    """Each counted instruction lands in one kind, by its mnemonic and operands."""
    listing = tmp_path / "asm.txt"
    listing.write_text(
        "# instructions per adult step of the compiled adult task (9.0 in all), executed\n"
        " 10  adulthood_task  1.00  mov    QWORD PTR [rsp+0x10],rdx\n"  # spill
        " 14  adulthood_task  2.00  mov    rax,QWORD PTR [rsp+0x18]\n"  # reload
        " 18  adulthood_task  1.00  cmp    rdx,QWORD PTR [rsp+0x20]\n"  # folded reload
        " 1c  adulthood_task  1.00  mov    r10,QWORD PTR [rbp+0x6b8]\n"  # argument field
        " 20  adulthood_task  1.00  jne    2b180 <+0x48a0>\n"
        " 24  adulthood_task  1.00  vaddpd ymm6,ymm6,ymm7\n"
        " 28  adulthood_task  1.00  vmulsd xmm0,xmm1,xmm2\n"
        " 2c  adulthood_task  1.00  shlx   rsi,rsi,rax\n")
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "instruction_kinds.py"),
                          str(listing)], capture_output=True, text=True, check=True)
    import json

    r = json.loads(res.stdout)
    assert r["listed_per_adult_step"] == 9.0
    k = r["by_kind"]
    assert k["spills (stores to the stack)"] == 1.0
    assert k["reloads (loads from the stack)"] == 2.0
    assert k["reloads folded into other instructions (a stack operand)"] == 1.0
    assert k["arguments' fields read from the caller's frame (rbp)"] == 1.0
    assert k["jumps and branches"] == 1.0 and k["other scalar instructions"] == 1.0
    assert k["floating-point and vector instructions"] == 2.0
    assert r["floating_point_and_vector_split"] == {"256-bit (ymm)": 1.0,
                                                    "scalar doubles (...sd)": 1.0}
    lanes = r["lanes_bound"]  # 4 lanes: 3/4 of each shared scalar saved, 1/4 of each ymm
    assert lanes["instructions_per_adult_step"] == 9.0
    assert lanes["saved_scalar_doubles_shared"] == 0.8  # 0.75, rounded
    assert lanes["saved_also_other_scalar_shared"] == 1.5
    # at most: 3/4 of all 9 but the ymm one, and 1/4 of that one
    assert lanes["saved_at_most_all_but_full_vectors"] == round(0.75 * 8 + 0.25, 1)
    assert lanes["fraction_at_most_all_but_full_vectors"] == round(6.25 / 9.0, 3)
    other = tmp_path / "other.txt"
    other.write_text("not a listing\n")
    _refused("instruction_kinds.py", [str(other)], "asm", tmp_path)
    child = tmp_path / "child.txt"  # hot_spots.py --phase childhood's listing: per childhood step
    child.write_text("# instructions per childhood step of the compiled lifetime kernel (3.0 in"
                     " all), executed\n"
                     " 10  childhood  2.00  vaddsd xmm0,xmm0,QWORD PTR [rbp+rdx*8]\n"
                     " 14  childhood  1.00  jne    2b180 <+0x48a0>\n")
    r = json.loads(subprocess.run([sys.executable, str(ROOT / "benchmarks" /
                                                           "instruction_kinds.py"), str(child)],
                                  capture_output=True, text=True, check=True).stdout)
    assert r["listed_per_childhood_step"] == 3.0 and "listed_per_adult_step" not in r
    assert r["lanes_bound"]["instructions_per_childhood_step"] == 3.0


def test_run_tables_times_both_revisions_and_refuses_a_bad_one(tmp_path):
    """run_tables.py writes the same tables with this checkout's RunDir and a revision's
    (here HEAD's), and refuses a revision without rundir.py in one line."""
    head = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e",
                           "HEAD:src/evoimrl/evolution/rundir.py"], capture_output=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    out = tmp_path / "t.json"
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run_tables.py"),
                    "--generations", "3", "--population", "4", "--before", "HEAD",
                    "--out", str(out)], capture_output=True, text=True, check=True)
    import json

    r = json.loads(out.read_text())
    assert r["same_tables"] is True and r["generations"] == 3
    _refused("run_tables.py", ["--before", "no-such-revision"], "--before", tmp_path)
    _refused("run_tables.py", ["--population", "0"], "--population", tmp_path)


@pytest.mark.parametrize("args, field", [
    (["--jobs", "0"], "--jobs"),
    (["--min", "-1"], "--min"),
    (["--min", "nan"], "--min"),
    (["--set", "world.floor=moon"], "world.floor"),
    (["--set", "robot.sensor_noise=0.1"], "lanes"),
])
def test_sampled_refuses_bad_arguments_first(tmp_path, args, field):
    if shutil.which("perf") is None or shutil.which("objdump") is None:
        pytest.skip("needs perf and objdump (their absence is refused first)")
    _refused("sampled.py", args, field, tmp_path)


def test_sampled_says_it_needs_perf(tmp_path):
    _says_it_needs("sampled.py", "perf", tmp_path)


def test_sampled_counts_the_samples_of_the_jobs_by_object_and_kernel_offset():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import sampled

    where = {"start": 10.0, "end": 20.0, "base": 0x7F0000001000, "size": 0x100}
    script = "\n".join([
        "     9.500000:     7f0000001010 ([JIT] tid 7)",  # before the jobs: not counted
        "    10.500000:     7f0000001010 ([JIT] tid 7)",
        "    11.000000:     7f0000001010 ([unknown])",
        "    12.000000:     7f00000010ff ([JIT] tid 7)",
        "    12.500000:     7f0000001100 ([JIT] tid 7)",  # past the kernel's code
        "    13.000000:     7f1234567890 (/usr/lib/x86_64-linux-gnu/libm.so.6)",
        "    14.000000:     7f1234567890 (/x/_pcg64.cpython-311-x86_64-linux-gnu.so)",
        "    15.000000:     ffffffff822f9de6 ([kernel.kallsyms])",
        "    21.000000:     7f0000001010 ([JIT] tid 7)",  # after
        "a line perf might print that is not a sample",
    ])
    by_object, at = sampled._tally(script, where)
    assert dict(at) == {0x10: 2, 0xFF: 1}
    assert by_object == {"lanes kernel": 3, "other compiled code": 1, "libm": 1,
                         "numpy generator": 1, "operating system": 1}
