"""The numeric base-parameter reduction on matrices with known column dependencies."""
from __future__ import annotations

import numpy as np
import pytest

from elgen.model.base_params import reduce, theta_text


def _samples(rng, columns):
    """(N, p, n) samples whose columns are the given linear maps of 3 random independent columns."""
    N, p = 30, 2
    base = rng.standard_normal((N * p, 3))
    A = np.column_stack([base @ c for c in columns])
    return A.reshape(N, p, len(columns))


def test_dependent_and_zero_columns_fold_into_kept_ones():
    rng = np.random.default_rng(0)
    a, b, c = np.eye(3)
    S = _samples(rng, [a, b, 2 * a - b, 0 * a, c, -c])
    bp = reduce(S)
    assert bp.kept == (0, 1, 4)
    np.testing.assert_allclose(bp.K, [[1, 0, 2, 0, 0, 0], [0, 1, -1, 0, 0, 0], [0, 0, 0, 0, 1, -1]], atol=1e-12)
    A = S.reshape(-1, 6)
    np.testing.assert_allclose(A[:, bp.kept] @ bp.K, A, atol=1e-12)
    assert theta_text(bp.K, ["m1", "mx1", "m2", "z", "Izz1", "Izz2"]) == ["m1 + 2*m2", "mx1 - m2", "Izz1 - Izz2"]


def test_preferred_order_decides_which_columns_stay():
    rng = np.random.default_rng(1)
    a, b, _ = np.eye(3)
    S = _samples(rng, [a, b, a + 0.5 * b])
    bp = reduce(S, order=[2, 1, 0])
    assert bp.kept == (2, 1)
    # column a = col2 - 0.5 col1, so Θ_2 = π_2 + π_0 and Θ_1 = π_1 - 0.5 π_0
    np.testing.assert_allclose(bp.K, [[1.0, 0.0, 1.0], [-0.5, 1.0, 0.0]], atol=1e-12)


def test_all_zero_gives_no_parameters():
    bp = reduce(np.zeros((5, 2, 4)))
    assert bp.kept == () and bp.K.shape == (0, 4)


def test_order_must_be_a_permutation():
    with pytest.raises(ValueError, match="permutation"):
        reduce(np.ones((3, 1, 2)), order=[0, 0])
