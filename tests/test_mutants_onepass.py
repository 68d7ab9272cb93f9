"""Mutation-testing companions for elmap_cvx.numerics.onepass (issue 18; tests/MUTANTS.md).

Each kernel against a reference written here with plain Python loops over floats (math.fsum for the
sums), independent of the kernels and of the NumPy code they replace; under `make mutants` the kernels
run as Python (NUMBA_DISABLE_JIT=1), in the ordinary suite compiled.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elmap_cvx.numerics import onepass

STENCILS = {
    "curvature": ((1.0, -2.0, 1.0), 1),
    "jerk": ((-1.0, 2.0, 0.0, -2.0, 1.0), 2),
    "jerk-published": ((1.0, 2.0, 0.0, -2.0, -1.0), 2),
    # odd, summing to zero, with a leading zero and coefficients other than 0 and +-1 (the kernel's last branch)
    "seven": ((0.0, 0.5, -1.5, 2.0, -1.5, 0.5, 0.0), 3),
}


def _reference_stencil(X: np.ndarray, coefficients: tuple[float, ...], half: int) -> tuple[list, float, float]:
    """Padded ||sum_r c_r (x_{j+r} - mean)|| by loops, with max |x - mean| and max |x|."""
    rows = [[float(v) for v in row] for row in X]
    T, d = len(rows), len(rows[0])
    mean = [math.fsum(r[k] for r in rows) / T for k in range(d)]
    centred = [[r[k] - mean[k] for k in range(d)] for r in rows]
    n = len(coefficients)
    inner = []
    for j in range(T - n + 1):
        vec = [math.fsum(coefficients[r] * centred[j + r][k] for r in range(n)) for k in range(d)]
        inner.append(math.sqrt(math.fsum(v * v for v in vec)))
    w = [inner[0]] * half + inner + [inner[-1]] * (T - half - len(inner))
    extent = max(abs(c) for row in centred for c in row)
    offset = max(abs(v) for row in rows for v in row)
    return w, extent, offset


def _skip_without_numba() -> None:
    if not onepass.COMPILED:
        pytest.skip("numba is not installed: stencil_weights declines every input")


@pytest.mark.parametrize("key", sorted(STENCILS))
@pytest.mark.parametrize("T", [7, 8, 23])
def test_stencil_weights_match_loops_far_from_the_origin(key: str, T: int) -> None:
    _skip_without_numba()
    coefficients, half = STENCILS[key]
    rng = np.random.default_rng(T)
    for shift in ([0.0, 0.0], [40.0, -7.0], [-3.0, 900.0]):
        X = rng.normal(size=(T, 2)) * [2.0, 0.5] + shift
        got = onepass.stencil_weights(X, coefficients, half)
        assert got is not None
        w, extent, offset = got
        ref_w, ref_extent, ref_offset = _reference_stencil(X, coefficients, half)
        assert w.shape == (T,)
        np.testing.assert_allclose(w, ref_w, rtol=1e-9, atol=1e-12 * (1.0 + ref_offset))
        assert extent == pytest.approx(ref_extent, rel=1e-12)
        assert offset == ref_offset  # a max of absolute values: exact


def test_stencil_weights_with_one_interior_row_and_negative_samples() -> None:
    _skip_without_numba()
    X = np.array([[-1.0, 2.0], [-4.0, -3.0], [0.5, -8.0]])  # T = n: one stencil value, copied to both ends
    w, extent, offset = onepass.stencil_weights(X, (1.0, -2.0, 1.0), 1)
    ref_w, ref_extent, ref_offset = _reference_stencil(X, (1.0, -2.0, 1.0), 1)
    np.testing.assert_allclose(w, ref_w, rtol=1e-13)
    assert (extent, offset) == (pytest.approx(ref_extent, rel=1e-13), 8.0)


def test_stencil_weights_decline_too_few_samples_and_other_shapes() -> None:
    _skip_without_numba()
    X = np.arange(8.0).reshape(4, 2)
    assert onepass.stencil_weights(X, (-1.0, 2.0, 0.0, -2.0, 1.0), 2) is None  # T = 4 < 5
    assert onepass.stencil_weights(X[None], (1.0, -2.0, 1.0), 1) is None  # 3-D
    assert onepass.stencil_weights(np.ones((5, 2, 2)), (1.0, -2.0, 1.0), 1) is None  # 3-D with shape[1] = 2
    assert onepass.stencil_weights(X.astype(np.int64), (1.0, -2.0, 1.0), 1) is None
    assert onepass.stencil_weights(np.arange(5.0).reshape(5, 1) ** 2, (1.0, -2.0, 1.0), 1) is None


def _reference_unordered(X: np.ndarray, s: int) -> tuple[float, float]:
    """Extent of rows 0, s, 2s, ... and the mean of ||x_{i+1} - x_i|| for i = 0, s, ... < T - 1, by loops."""
    rows = [[float(v) for v in row] for row in X]
    T, d = len(rows), len(rows[0])
    picked = [rows[i] for i in range(0, T, s)]
    extent = math.sqrt(math.fsum((max(r[k] for r in picked) - min(r[k] for r in picked)) ** 2 for k in range(d)))
    steps = [math.dist(rows[i + 1], rows[i]) for i in range(0, T - 1, s)]
    return extent, math.fsum(steps) / len(steps)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_unordered_statistics_match_loops(d: int) -> None:
    rng = np.random.default_rng(d)
    for T in (2, 3, 7, 10, 31):
        X = rng.normal(size=(T, d)) * 3.0 - 5.0
        X[T // 2] += 10.0  # the extremes not at row 0
        for s in (1, 2, 3, 5, T - 1, T):
            if s < 1:
                continue
            ref = _reference_unordered(X, s)
            for arr in (X, np.asfortranarray(X), np.rint(X * 4).astype(np.int64)):  # compiled and NumPy paths
                want = ref if arr.dtype == np.float64 else _reference_unordered(arr, s)
                got = onepass.unordered_statistics(arr, s)
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_unordered_statistics_of_two_rows() -> None:
    X = np.array([[1.0, -2.0], [4.0, 2.0]])
    assert onepass.unordered_statistics(X, 1) == pytest.approx((5.0, 5.0), rel=1e-15)
    assert onepass.unordered_statistics(X, 2) == pytest.approx((0.0, 5.0), abs=1e-15)


def test_arc_length_matches_loops() -> None:
    _skip_without_numba()
    rng = np.random.default_rng(5)
    for M in (1, 2, 3, 40):
        G = rng.normal(size=(M, 2)) * [1.0, 4.0] - [2.0, 9.0]
        s = onepass.arc_length(G)
        assert s is not None and s.shape == (M,)
        ref = [0.0]
        for j in range(1, M):
            ref.append(ref[-1] + math.dist(G[j], G[j - 1]))
        np.testing.assert_allclose(s, ref, rtol=1e-13, atol=0.0)
        assert s[0] == 0.0


def test_arc_length_declines_empty_and_non_float_data() -> None:
    _skip_without_numba()
    assert onepass.arc_length(np.empty((0, 2))) is None
    assert onepass.arc_length(np.ones((3, 2), dtype=np.int64)) is None
    assert onepass.arc_length(np.ones((3, 2))[None]) is None
    assert onepass.arc_length(np.ones((2, 2, 2))) is None  # 3-D with shape[1] = 2


def test_any_finite_finds_the_one_finite_entry_anywhere() -> None:
    for shape in [(1,), (7,), (3, 4), (2, 3, 2)]:
        size = int(np.prod(shape))
        for where in range(size):
            for fill in (np.nan, np.inf, -np.inf):
                A = np.full(size, fill)
                A[where] = -0.0 if where % 2 else 3.5
                for arr in (A.reshape(shape), A.reshape(shape).T, A.astype(np.float32).reshape(shape)):
                    assert onepass.any_finite(arr) is True
        for arr in (np.full(shape, np.nan), np.full(shape, np.inf), np.full(shape, -np.inf).astype(np.float32)):
            assert onepass.any_finite(arr) is False
    assert onepass.any_finite(np.empty((0, 2))) is False
    assert onepass.any_finite([np.nan, 1.0]) is True  # not an ndarray: NumPy's path
    assert onepass.any_finite([np.nan, np.inf]) is False
