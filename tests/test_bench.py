"""`evoimrl bench`: the figures it reports exist and are consistent with each other."""

import sys

import pytest

from evoimrl.bench import format_bench, run_bench
from evoimrl.evolution.evaluate import DEFAULT_BATCH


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
