"""The chunked prefixes of probabilistic/recurrences.py give the sequential recurrences' values,
for lengths that do and do not fill their last chunk."""

import numpy as np
import pytest

from uavuq_bayes.probabilistic import recurrences


@pytest.mark.parametrize("n", [1, 7, 36, 871])
def test_affine_prefix_is_the_sequential_recurrence(n):
    rng = np.random.default_rng(n)
    a, b = rng.uniform(0.0, 1.0, n), rng.normal(size=n)
    x, expected = 0.0, []
    for a_k, b_k in zip(a, b, strict=True):
        x = a_k * x + b_k
        expected.append(x)
    np.testing.assert_allclose(recurrences.affine(a, b), expected, rtol=1e-12, atol=1e-12)


def test_affine_system_prefix_is_the_sequential_matrix_recurrence():
    rng = np.random.default_rng(0)
    n = 100
    m = rng.uniform(-0.5, 0.5, (n, 3, 3))
    b = rng.normal(size=(n, 3))
    x, expected = np.zeros(3), []
    for m_k, b_k in zip(m, b, strict=True):
        x = m_k @ x + b_k
        expected.append(x)
    rows = tuple(tuple(m[:, i, j] for j in range(3)) for i in range(3))
    got = np.stack(recurrences.affine_system(rows, tuple(b.T)), axis=-1)
    np.testing.assert_allclose(got, np.array(expected), rtol=1e-12, atol=1e-12)


def test_filtered_variance_is_the_kalman_filters_riccati_recursion():
    rng = np.random.default_rng(1)
    n = 500
    a, q, r = rng.uniform(0.1, 1.0, n), rng.uniform(1e-6, 1e-4, n), rng.uniform(1e-6, 1e-4, n)
    p, expected = 2e-4, []
    for a_k, q_k, r_k in zip(a, q, r, strict=True):
        s = a_k * a_k * p + q_k
        p = s * r_k / (s + r_k)
        expected.append(p)
    got = recurrences.filtered_variance(a, q, r, 2e-4)
    np.testing.assert_allclose(got, expected, rtol=1e-10)
