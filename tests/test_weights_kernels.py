"""The fast paths inside core/weights.py give the same bits as the plain NumPy they replace (issue 14:
single fits no slower, results bit-identical), and the faster weight check refuses what the full one does."""

import numpy as np
import pytest

from elmap_cvx.core import weights as W


def arrays():
    rng = np.random.default_rng(7)
    for d in (1, 2, 3, 6):
        for T in (3, 5, 64, 999, 4097):
            X = rng.standard_normal((T, d)) * rng.uniform(0.1, 100.0) + rng.uniform(-1e6, 1e6)
            yield X
            yield np.asfortranarray(X)
            yield X[::2] if T >= 6 else X  # a strided view


def test_column_means_are_numpys_mean_bit_for_bit():
    n = 0
    for X in arrays():
        assert W._column_means(X).tobytes() == X.mean(axis=0).tobytes(), (X.shape, X.flags.c_contiguous)
        n += 1
    assert n > 50


def reference_stencil(X, coefficients):
    """The stencil as it was written before: zeros, then += c x for every non-zero coefficient."""
    n, T = len(coefficients), X.shape[0]
    acc = np.zeros((T - n + 1, X.shape[1]))
    for r, c in enumerate(coefficients):
        if c != 0.0:
            acc += c * X[r : T - n + 1 + r]
    return np.sqrt(np.einsum("ij,ij->i", acc, acc))


@pytest.mark.parametrize("key", ["curvature", "jerk", "jerk-published"])
def test_stencil_and_padding_bit_for_bit(key):
    coefficients, half = W._STENCILS[key]
    for X in arrays():
        if X.shape[0] < len(coefficients):
            continue
        Xc = X - X.mean(axis=0)
        ref = reference_stencil(Xc, coefficients)
        got = W._centred_stencil_norm(Xc, coefficients)
        assert got.tobytes() == ref.tobytes()
        padded = W._pad_ends(got, half)
        expect = np.concatenate([np.full(half, ref[0]), ref, np.full(half, ref[-1])])
        assert padded.tobytes() == expect.tobytes()


def test_check_weights_fast_path_refuses_what_the_full_check_does():
    ok = np.array([0.0, 1.0, 2.0])
    assert W._check_weights(ok, 1, None, "w") is ok
    for bad, message in (
        ([1.0, np.nan, 2.0], "finite"),
        ([1.0, np.inf, 2.0], "finite"),
        ([1.0, -np.inf, 2.0], "finite"),
        ([np.nan, np.nan], "finite"),
        ([1.0, -0.5, 2.0], "non-negative"),
        ([0.0, 0.0], "all weights are zero"),
    ):
        with pytest.raises(ValueError, match=message):
            W._check_weights(np.array(bad), 1, None, "w")
    with pytest.raises(ValueError, match="rounding noise"):
        W._check_weights(np.array([1e-14, 2e-14]), 1, None, "w", zero_level=1e-12)
    with pytest.raises(ValueError, match="all weights are zero"):
        W._check_weights(np.zeros(0), 1, None, "w")
