"""One-pass kernels for the set-up of a fit, compiled with Numba where it is installed.

At the paper's sizes (T = 1000, d = 2) a NumPy call on a (T, 2) array costs 5-10 us whatever it
computes (the inner loop runs over 2 coordinates, T times), so the set-up of a fit spent ~80 us in the
dozen calls of the stencil weights and ~25 us in the unordered-rows check (issue 14: single fits no
slower than at 1ed54ab). Here each is one compiled pass (a few microseconds):

* :func:`stencil_weights`: the centred stencil weights of :mod:`elmap_cvx.core.weights` with the two
  extents its zero test needs, **bit for bit** what the NumPy code gives for C-ordered float samples
  with d = 2 (the same operations in the same order: column sums row after row, as NumPy sums axis 0
  of a C-ordered array, then ``x - mean``, the stencil term by term, then ``sqrt(a0^2 + a1^2)``;
  tests/test_fit_overhead.py holds them equal). Only d = 2: for d = 3 this NumPy's
  ``einsum("ij,ij->i")`` adds the squares as (a0^2 + a2^2) + a1^2, an order that depends on its SIMD
  build; other layouts and dimensions return None and the caller runs NumPy.
* :func:`unordered_statistics`: the extent and the mean step of the rows sampled by
  :func:`elmap_cvx.core.demonstration.rows_look_unordered` (a heuristic; equal to the NumPy values
  to rounding).
* :func:`arc_length`: the cumulative arc length of the distance initialisation, bit for bit
  ``cumsum(sqrt(einsum(diff, diff)))`` for C-ordered float data with d = 2 (None otherwise).
* :func:`any_finite`: whether an array has a finite entry (``ConstraintSet.has_bounds``, asked
  three times per fit), one pass that stops at the first.

Without Numba, :func:`stencil_weights` returns None (the caller runs its NumPy code) and the others
run NumPy (same values).
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is not installed
    numba = None  # type: ignore[assignment]

__all__ = ["stencil_weights", "unordered_statistics", "arc_length", "any_finite", "COMPILED"]


def _stencil_weights(X, coefficients, half, out):
    """Fill ``out`` (T,) with the padded stencil norms of X - mean(X) (d = 2); return (max |X - mean|,
    max |X|). Loops over whole columns and rows, as NumPy's calls do, so that LLVM vectorises them."""
    T, d = X.shape
    n = coefficients.shape[0]
    mean = np.empty(d)
    for k in range(d):  # column sums row after row, as NumPy sums axis 0 of a C-ordered array
        s = X[0, k]
        for i in range(1, T):
            s += X[i, k]
        mean[k] = s / T
    xf = X.reshape(-1)
    centred = np.empty(T * d)
    offset = 0.0
    extent = 0.0
    for q in range(T * d):
        x = xf[q]
        c = x - mean[q % d]
        centred[q] = c
        offset = max(offset, abs(x))
        extent = max(extent, abs(c))
    rows = T - n + 1
    size = rows * d
    acc = np.empty(size)
    first = True
    for r in range(n):  # the stencil term by term, as weights._centred_stencil_norm adds them
        c = coefficients[r]
        if c == 0.0:
            continue
        base = r * d
        if first:
            for q in range(size):
                acc[q] = centred[base + q] * c
            first = False
        elif c == 1.0:
            for q in range(size):
                acc[q] += centred[base + q]
        elif c == -1.0:
            for q in range(size):
                acc[q] -= centred[base + q]
        else:
            for q in range(size):
                acc[q] += c * centred[base + q]
    for j in range(rows):  # einsum("ij,ij->i") with d = 2: a0^2 + a1^2
        a0 = acc[2 * j]
        a1 = acc[2 * j + 1]
        out[half + j] = np.sqrt(a0 * a0 + a1 * a1)
    for j in range(half):
        out[j] = out[half]
        out[T - 1 - j] = out[T - 1 - half]
    return extent, offset


def _unordered_statistics(X, s):
    """(extent of the rows X[::s], mean ||X[i+1] - X[i]|| over i = 0, s, 2s, ... < T - 1)."""
    T, d = X.shape
    extent_sq = 0.0
    for k in range(d):
        lo = X[0, k]
        hi = X[0, k]
        for i in range(s, T, s):
            lo = min(lo, X[i, k])
            hi = max(hi, X[i, k])
        extent_sq += (hi - lo) * (hi - lo)
    total = 0.0
    count = 0
    for i in range(0, T - 1, s):
        sq = 0.0
        for k in range(d):
            diff = X[i + 1, k] - X[i, k]
            sq += diff * diff
        total += np.sqrt(sq)
        count += 1
    return np.sqrt(extent_sq), total / count


def _arc_length(G, s):
    """s_0 = 0, s_j = s_{j-1} + ||g_j - g_{j-1}|| for the rows of G (M, 2), as NumPy's cumsum adds them."""
    s[0] = 0.0
    for j in range(1, G.shape[0]):
        a0 = G[j, 0] - G[j - 1, 0]
        a1 = G[j, 1] - G[j - 1, 1]
        s[j] = s[j - 1] + np.sqrt(a0 * a0 + a1 * a1)


def _any_finite(A):
    """Whether some entry of A is finite."""
    for x in A.flat:
        if np.isfinite(x):
            return True
    return False


if numba is not None:
    _stencil_kernel = numba.njit(cache=True, nogil=True)(_stencil_weights)
    _unordered_kernel = numba.njit(cache=True, nogil=True)(_unordered_statistics)
    _any_finite_kernel = numba.njit(cache=True, nogil=True)(_any_finite)
    _arc_length_kernel = numba.njit(cache=True, nogil=True)(_arc_length)
COMPILED = numba is not None


def stencil_weights(
    X: np.ndarray, coefficients: tuple[float, ...], half: int
) -> tuple[np.ndarray, float, float] | None:
    """The stencil weights of :mod:`elmap_cvx.core.weights` for one demonstration, compiled.

    Parameters
    ----------
    X : (T, d) ndarray
        Finite float samples [data units], T >= len(coefficients).
    coefficients : tuple of float
        The stencil (its coefficients sum to zero).
    half : int
        How many end values copy the nearest interior one (len(coefficients) // 2).

    Returns
    -------
    (w, extent, offset) or None
        w (T,): ``||sum_r c_r (x_{j-h+r} - mean)||`` padded at the ends; extent: max |X - mean|;
        offset: max |X|. None when the compiled pass does not apply (no Numba, not C-ordered float64,
        d != 2): use the NumPy code, whose bits it would not reproduce.
    """
    if (
        not COMPILED
        or X.ndim != 2
        or X.dtype != np.float64
        or not X.flags.c_contiguous
        or X.shape[1] != 2
        or X.shape[0] < len(coefficients)
    ):
        return None
    out = np.empty(X.shape[0])
    extent, offset = _stencil_kernel(X, np.asarray(coefficients, dtype=float), half, out)
    return out, extent, offset


def unordered_statistics(X: np.ndarray, s: int) -> tuple[float, float]:
    """The extent of the rows ``X[::s]`` and the mean length of the steps ``X[i+1] - X[i]``,
    i = 0, s, 2s, ... < T - 1 (compiled where it applies, else NumPy).

    Parameters
    ----------
    X : (T, d) ndarray
        Finite samples [data units], T >= 2.
    s : int
        The stride, >= 1.

    Returns
    -------
    extent, step : float
        [data units].
    """
    if COMPILED and X.ndim == 2 and X.dtype == np.float64 and X.shape[0] >= 2:
        return _unordered_kernel(X, s)
    rows = X[::s]
    extent = float(np.sqrt(np.sum((rows.max(axis=0) - rows.min(axis=0)) ** 2)))
    diff = X[1::s] - X[:-1:s]
    return extent, float(np.sqrt(np.einsum("ij,ij->i", diff, diff)).mean())


def any_finite(A: np.ndarray) -> bool:
    """``bool(np.isfinite(A).any())``, in one compiled pass that stops at the first finite entry.

    Parameters
    ----------
    A : ndarray
        Any shape; float64 runs compiled, anything else through NumPy.

    Returns
    -------
    bool
    """
    if COMPILED and isinstance(A, np.ndarray) and A.dtype == np.float64:
        return bool(_any_finite_kernel(A))
    return bool(np.isfinite(A).any())


def arc_length(G: np.ndarray) -> np.ndarray | None:
    """The cumulative arc length s (M,) along the rows of G, s_0 = 0, compiled.

    Parameters
    ----------
    G : (M, d) ndarray
        Finite float data [data units], M >= 1.

    Returns
    -------
    (M,) ndarray or None
        [data units]; None when the compiled pass would not give NumPy's bits (no Numba, not C-ordered
        float64, d != 2): use ``cumsum(row_norms(diff))``.
    """
    if not COMPILED or G.ndim != 2 or G.dtype != np.float64 or not G.flags.c_contiguous or G.shape[1] != 2:
        return None
    if G.shape[0] == 0:
        return None
    s = np.empty(G.shape[0])
    _arc_length_kernel(G, s)
    return s
