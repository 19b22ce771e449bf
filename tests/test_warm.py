"""The first call of a kernel says on stderr that it compiles when it takes long, and only then."""

import time

from evoimrl.lifetime import warm


def test_a_slow_first_call_says_it_is_compiling_and_a_later_one_is_silent(monkeypatch, capsys):
    monkeypatch.setattr(warm, "NOTICE_AFTER_S", 0.05)
    monkeypatch.setattr(warm, "_loaded", set())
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
