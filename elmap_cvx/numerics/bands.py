"""Symmetric pentadiagonal matrices in LAPACK's upper banded storage.

``ab`` of shape (3, N) holds A with ``ab[2 + i - j, j] = A[i, j]`` for ``i <= j`` (what
``scipy.linalg.solveh_banded`` takes). The M-step matrix V/b + E + S of
:mod:`elmap_cvx.core.model` and every banded M-step backend use this storage.
"""

from __future__ import annotations

import numpy as np

__all__ = ["band_matvec", "band_to_dense"]


def band_to_dense(ab: np.ndarray) -> np.ndarray:
    """The full symmetric matrix of an upper banded array (for tests and references).

    Parameters
    ----------
    ab : (3, N) ndarray

    Returns
    -------
    (N, N) ndarray
    """
    n = ab.shape[1]
    A = np.diag(ab[2])
    for off in (1, 2):
        if n > off:
            A += np.diag(ab[2 - off, off:], off) + np.diag(ab[2 - off, off:], -off)
    return A


def band_matvec(ab: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """A @ Y for the symmetric pentadiagonal A stored as ``ab``.

    Parameters
    ----------
    ab : (3, N) ndarray
        A in upper banded storage.
    Y : (N, d) ndarray

    Returns
    -------
    (N, d) ndarray
    """
    out = ab[2][:, None] * Y
    for off in (1, 2):
        a = ab[2 - off, off:][:, None]
        out[:-off] += a * Y[off:]
        out[off:] += a * Y[:-off]
    return out
