"""Childhood measures on hand-made counts (definitions: evoimrl.lifetime.childhood)."""

import math

import numpy as np
import pytest

from evoimrl.lifetime.childhood import assignment, share, specialisation


def counts(rows):
    """(N, 5) counts from (N, 3) colour counts (none and mixed columns ignored by the
    measures: filled with noise to check that)."""
    c = np.zeros((len(rows), 5))
    c[:, :3] = rows
    c[:, 3:] = 7
    return c


def test_each_colour_its_expert_is_fully_specialised():
    c = counts(np.diag([30, 20, 10]))
    assert specialisation(c) == pytest.approx(1.0)
    np.testing.assert_allclose(assignment(c), np.eye(3))


def test_a_choice_that_ignores_the_colour_scores_zero():
    c = counts(np.outer([1, 2, 3], [4, 5, 6]))  # P(k, c) = P(k) P(c)
    assert specialisation(c) == pytest.approx(0.0, abs=1e-12)
    assert specialisation(counts([[5, 5, 5], [0, 0, 0], [0, 0, 0]])) == 0.0  # one expert


def test_specialisation_by_hand():
    # expert 0 on red only; expert 1 on green and blue half and half:
    # H(K) = ln 2, H(C) = H(1/2, 1/4, 1/4) = 1.5 ln 2, H(K, C) = 1.5 ln 2, so
    # I = ln 2 and NMI = ln 2 / ((ln 2 + 1.5 ln 2) / 2) = 0.8
    c = counts([[2, 0, 0], [0, 1, 1]])
    assert specialisation(c) == pytest.approx(0.8)
    a = assignment(c)
    np.testing.assert_allclose(a, [[1, 0, 0], [0, 1, 1]])


def test_a_colour_never_seen_has_no_assignment():
    a = assignment(counts([[1, 0, 0], [1, 0, 0]]))
    assert a[0, 0] == 0.5 and math.isnan(a[0, 1]) and math.isnan(a[1, 2])


def test_share_is_per_bin():
    s = share([[1, 0, 3], [3, 0, 1]])
    np.testing.assert_allclose(s[:, 0], [0.25, 0.75])
    assert np.isnan(s[:, 1]).all()


def test_the_kernel_counts_every_context():
    from evoimrl.lifetime import kernels as K
    from evoimrl.world.robot import CONTEXTS

    assert len(CONTEXTS) == K.N_CONTEXTS  # the kernel imports nothing: its own constant
