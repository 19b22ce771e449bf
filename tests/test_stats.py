"""Study statistics on hand-made samples."""

import math

import pytest

from evoimrl.studies.stats import cliffs_delta, compare, holm, summary


def test_summary_mean_sd_and_a_ci_around_the_mean():
    s = summary([1.0, 2.0, 3.0, 4.0])
    assert s["n"] == 4 and s["mean"] == 2.5
    assert s["sd"] == pytest.approx(math.sqrt(5 / 3))  # sum of squares 5, ddof 1
    assert 1.0 <= s["ci_low"] < 2.5 < s["ci_high"] <= 4.0
    assert summary([1.0, 2.0, 3.0, 4.0]) == s  # a fixed bootstrap seed


def test_summary_of_constant_and_empty_samples():
    assert summary([0.5, 0.5])["ci_low"] == 0.5
    assert math.isnan(summary([])["mean"])


def test_cliffs_delta_by_hand():
    assert cliffs_delta([3, 4], [1, 2]) == 1.0
    assert cliffs_delta([1, 2], [3, 4]) == -1.0
    assert cliffs_delta([1, 3], [2, 2]) == 0.0  # one pair up, one down, twice
    assert cliffs_delta([2, 3], [2, 1]) == pytest.approx(0.75)  # 3 of 4 above, 1 tie


def test_holm_by_hand():
    # sorted p: 0.01 x 3 = 0.03, 0.02 x 2 = 0.04, 0.04 x 1 = 0.04 (monotone)
    assert holm([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])


def test_compare_separated_samples():
    r = compare([10, 11, 12, 13, 14], [1, 2, 3, 4, 5])
    assert r["u"] == 25.0 and r["cliffs_delta"] == 1.0 and r["p"] < 0.02
