"""Norms of many small vectors: the fast row norms and the underflow-free scaled norms."""

import numpy as np
import pytest

from elmap_cvx.numerics.geometry import row_norms, scaled_norms


def test_row_norms_equal_numpy():
    A = np.random.default_rng(0).normal(size=(500, 3))
    np.testing.assert_array_equal(row_norms(A[:, :2]), np.linalg.norm(A[:, :2], axis=1))
    np.testing.assert_allclose(row_norms(A), np.linalg.norm(A, axis=1), rtol=1e-15)


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e-160, 1.0, 1e150])
def test_scaled_norms_move_with_the_scale(scale):
    A = np.random.default_rng(1).normal(size=(50, 4))
    ref = np.linalg.norm(A, axis=1)
    np.testing.assert_allclose(scaled_norms(scale * A) / scale, ref, rtol=1e-14)
    np.testing.assert_allclose(scaled_norms(scale * A.T, axis=0) / scale, ref, rtol=1e-14)


def test_scaled_norms_of_zero_vectors_are_zero():
    out = scaled_norms(np.array([[0.0, 0.0], [3e-170, 4e-170]]))
    assert out[0] == 0.0 and out[1] == pytest.approx(5e-170, rel=1e-15)
