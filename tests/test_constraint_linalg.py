"""Closed-form inverses and singular values of the small block A2 against NumPy."""

import numpy as np
import pytest

from holoforce.constraints.linalg import condition, inverse_small, sigma_max, sigma_min_square


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_inverse_and_singular_values(m):
    rng = np.random.default_rng(m)
    for _ in range(20):
        A2 = rng.normal(size=(m, m))
        A = np.hstack([rng.normal(size=(m, 3)), A2])
        np.testing.assert_allclose(inverse_small(A2), np.linalg.inv(A2), rtol=1e-9, atol=1e-12)
        s = np.linalg.svd(A2, compute_uv=False)
        assert sigma_max(A2) == pytest.approx(s[0], rel=1e-12)
        assert sigma_min_square(A2) == pytest.approx(s[-1], rel=1e-9)
        assert condition(A, A2) == pytest.approx(np.linalg.norm(A, 2) / s[-1], rel=1e-9)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_singular_blocks(m):
    A2 = np.zeros((m, m))
    assert inverse_small(A2) is None
    assert condition(np.ones((m, m + 1)), A2) == np.inf
