"""The verdict rules of evoimrl.studies.claims on hand-built results."""

import csv

import pytest

from evoimrl.studies.claims import Results, _grade


def _write(path, rows):
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


@pytest.fixture
def results(tmp_path):
    _write(tmp_path / "runs.csv", [{"condition": "a", "seed": 1, "fitness": 0.9},
                                   {"condition": "b", "seed": 1, "fitness": 0.5}])
    _write(tmp_path / "summary.csv", [
        {"condition": "a", "metric": "fitness", "n": 5, "mean": 0.9, "sd": 0.01,
         "ci_low": 0.88, "ci_high": 0.92}])
    _write(tmp_path / "tests.csv", [
        {"a": "a", "b": "b", "metric": "fitness", "n_a": 5, "n_b": 5, "mean_a": 0.9,
         "mean_b": 0.5, "cliffs_delta": 1.0, "p": 0.008, "p_holm": 0.016},
        {"a": "b", "b": "a", "metric": "fitness", "n_a": 5, "n_b": 5, "mean_a": 0.5,
         "mean_b": 0.9, "cliffs_delta": -1.0, "p": 0.008, "p_holm": 0.016},
        {"a": "a", "b": "c", "metric": "fitness", "n_a": 5, "n_b": 5, "mean_a": 0.9,
         "mean_b": 0.85, "cliffs_delta": 0.3, "p": 0.3, "p_holm": 0.6}])
    return Results(tmp_path)


def test_beats_needs_a_significant_difference_in_the_right_direction(results):
    assert results.beats("a", "b")[0] == "reproduced"
    assert results.beats("b", "a")[0] == "not reproduced"
    verdict, words = results.beats("a", "c")
    assert verdict == "not reproduced" and "no difference detected" in words
    with pytest.raises(KeyError, match="no comparison"):
        results.beats("c", "a")


def test_cells_and_grades(results):
    assert results.cell("a", "fitness") == "0.900 [0.880, 0.920] (n = 5)"
    assert results.cell("a", "ga_best") == "-"
    assert [_grade(x, 0.9, 0.5) for x in (0.95, 0.6, 0.2)] == [
        "reproduced", "partly", "not reproduced"]


def test_junction_switching_is_read_per_condition(results, tmp_path):
    assert results.junctions("a") is None  # no junctions.csv
    _write(tmp_path / "junctions.csv", [
        {"condition": "a", "seed": 1, "crossings": 40, "switched": 0.5},
        {"condition": "a", "seed": 2, "crossings": 10, "switched": 0.7},
        {"condition": "a", "seed": 3, "crossings": 0, "switched": ""},
        {"condition": "b", "seed": 1, "crossings": 5, "switched": 1.0}])
    j = results.junctions("a")
    assert j["mean"] == pytest.approx(0.6) and j["crossings"] == 50
    assert j["cell"].endswith("(n = 2)") and 0.5 <= j["ci_low"] <= 0.6
    assert results.junctions("c") is None
