"""The first call of a kernel says on stderr that it compiles when it takes long, and only then."""

import time

import pytest

from evoimrl.lifetime import warm


def test_a_slow_first_call_says_it_is_compiling_and_a_later_one_is_silent(monkeypatch, capsys):
    monkeypatch.setattr(warm, "NOTICE_AFTER_S", 0.05)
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


def test_a_fast_first_call_is_silent(monkeypatch, capsys):
    monkeypatch.setattr(warm, "NOTICE_AFTER_S", 0.3)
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
