"""Banded linear algebra shared by the exact backends (closed-form, kkt, active-set).

All matrices are symmetric pentadiagonal in LAPACK's upper banded storage ``ab`` (3, N):
``ab[2 + i - j, j] = A[i, j]`` for ``i <= j``. Removing rows and columns of such a matrix leaves a
matrix of bandwidth at most 2 again (entries only move closer to the diagonal), which is what lets
pinned or bound nodes be eliminated without leaving banded storage.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg import LinAlgError
from scipy.linalg.lapack import dpbsv

from ..numerics.bands import band_matvec, band_to_dense


def banded_solve(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve A X = rhs for symmetric positive-definite pentadiagonal A (Cholesky, LAPACK pbsv).

    Calls LAPACK's dpbsv directly (what ``scipy.linalg.solveh_banded`` wraps, minus its per-call
    overhead, which is most of the cost at N = 100); raises LinAlgError if A is not positive definite."""
    return _pbsv(ab, rhs)


@lru_cache(maxsize=256)
def _gather(keep_bytes: bytes) -> tuple[np.ndarray, tuple[tuple[int, np.ndarray, np.ndarray, np.ndarray], ...]]:
    """Indices that copy ``A[keep][:, keep]`` out of upper banded storage (cached: masks repeat in EM)."""
    idx = np.flatnonzero(np.frombuffer(keep_bytes, dtype=bool))
    moves = []
    for off in (1, 2):
        j = np.arange(off, idx.size)
        gap = idx[j] - idx[j - off]
        ok = gap <= 2
        moves.append((2 - off, j[ok], 2 - gap[ok], idx[j[ok]]))
    return idx, tuple(moves)


def submatrix_band(ab: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Upper banded storage of ``A[keep][:, keep]`` for a boolean mask ``keep`` (N,)."""
    idx, moves = _gather(np.ascontiguousarray(keep, dtype=bool).tobytes())
    out = np.zeros((3, idx.size))
    out[2] = ab[2, idx]
    for row, cols, src_rows, src_cols in moves:
        out[row, cols] = ab[src_rows, src_cols]
    return out


def _pbsv(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """LAPACK dpbsv without scipy's wrapper overhead; raises LinAlgError if not positive definite."""
    _, x, info = dpbsv(ab, rhs, lower=0)
    if info != 0:
        raise LinAlgError(f"matrix not positive definite (dpbsv info {info})")
    return x


def solve_with_fixed(
    ab: np.ndarray,
    rhs: np.ndarray,
    fixed: np.ndarray,
    values: np.ndarray,
    empty: np.ndarray | None = None,
    previous: np.ndarray | None = None,
) -> np.ndarray:
    """Minimise y^T A y - 2 rhs^T y with the rows in mask ``fixed`` held at ``values``.

    The free rows F solve A_FF y_F = rhs_F - A_F,fixed y_fixed (banded). rhs and values are (N,) or
    (N, d); values matter only on fixed rows. If A_FF is singular (lambda = 0 and clusters without data
    leave directions the energy does not see), the minimisers form an affine set and the one nearest
    to ``previous`` (default: the origin) is returned: y_F = p_F + A_FF^+ (r_F - A_FF p_F), the
    minimum-norm least-squares step (dense, only in this case). ``empty`` is accepted for backward
    compatibility and not needed: the minimum-norm step is a true minimiser whatever the clusters."""
    y = np.where(fixed if rhs.ndim == 1 else fixed[:, None], values, 0.0).astype(float)
    free = ~fixed
    if not free.any():
        return y
    reduced_rhs = (rhs - band_matvec(ab, y.reshape(len(y), -1)).reshape(rhs.shape))[free]
    sub = submatrix_band(ab, free)
    try:
        y[free] = banded_solve(sub, reduced_rhs)
    except LinAlgError:
        y[free] = minimum_norm_step(sub, reduced_rhs, None if previous is None else np.asarray(previous)[free])
    return y


def minimum_norm_step(ab: np.ndarray, rhs: np.ndarray, start: np.ndarray | None = None) -> np.ndarray:
    """The minimiser of y^T A y - 2 rhs^T y nearest to ``start`` for a singular PSD banded A:
    start + A^+ (rhs - A start). (rhs lies in the range of A for an M-step: its entries vanish where
    a cluster is empty, and A's null space only moves nodes of empty clusters.)"""
    A = band_to_dense(ab)
    p = np.zeros_like(rhs, dtype=float) if start is None else np.asarray(start, dtype=float).reshape(rhs.shape)
    residual = rhs - (A @ p.reshape(len(p), -1)).reshape(rhs.shape)
    return p + np.linalg.lstsq(A, residual, rcond=None)[0]
