"""A literal transcription of Algorithm 1: dense E and S, full distance matrix, dense solve.

It is slow on purpose and kept for two uses: the brute-force reference the tests compare the fast
:func:`elmap_cvx.fit` against, and the baseline of the speed benchmark. It takes the already stacked
data G (M, d), weights w (M,) and initial nodes Y0 (N, d), and uses the published stopping rule
(assignment unchanged, checked before solving).
"""

from __future__ import annotations

import numpy as np


def dense_stretching(n_nodes: int, lam: float) -> np.ndarray:
    """E = lambda * path Laplacian: diagonal [1, 2, ..., 2, 1], off-diagonals -1 (eq. 2).

    Parameters
    ----------
    n_nodes : int
        N.
    lam : float
        lambda, one stiffness for every edge.

    Returns
    -------
    (N, N) ndarray
    """
    E = np.zeros((n_nodes, n_nodes))
    for i in range(n_nodes - 1):
        E[i, i] += lam
        E[i + 1, i + 1] += lam
        E[i, i + 1] -= lam
        E[i + 1, i] -= lam
    return E


def dense_bending(n_nodes: int, mu: float) -> np.ndarray:
    """S = mu * D2^T D2, D2 the (N-2) x N second-difference matrix (eq. 3).

    Parameters
    ----------
    n_nodes : int
        N.
    mu : float
        mu, one stiffness for every rib.

    Returns
    -------
    (N, N) ndarray
    """
    D2 = np.zeros((max(n_nodes - 2, 0), n_nodes))
    for r in range(n_nodes - 2):
        D2[r, r : r + 3] = (1.0, -2.0, 1.0)
    return mu * D2.T @ D2


def algorithm1(
    G: np.ndarray, w: np.ndarray, Y0: np.ndarray, lam: float, mu: float, max_iter: int = 10_000
) -> tuple[np.ndarray, np.ndarray, int]:
    """Run Algorithm 1 literally: E-step by the full distance matrix, M-step (V/b + E + S) Y = C/b by a dense solve.

    Parameters
    ----------
    G : (M, d) ndarray
        Stacked data [data units].
    w : (M,) ndarray
        Data weights.
    Y0 : (N, d) ndarray
        Initial nodes [data units].
    lam, mu : float
        Stretching and bending stiffness (eqs. 2, 3).
    max_iter : int
        Cap on the M-steps.

    Returns
    -------
    nodes : (N, d) ndarray
        [data units].
    assignment : (M,) ndarray of int
        The nearest node of every data point.
    iterations : int
        The number of M-steps (the assignment was unchanged after the last, or ``max_iter``).
    """
    N = Y0.shape[0]
    E, S = dense_stretching(N, lam), dense_bending(N, mu)
    b = np.sum(w)
    Y = Y0.copy()
    previous = None
    for iteration in range(max_iter + 1):
        dist = np.linalg.norm(G[:, None, :] - Y[None, :, :], axis=2)  # M x N
        assignment = np.argmin(dist, axis=1)
        if previous is not None and np.array_equal(assignment, previous):
            return Y, assignment, iteration
        if iteration == max_iter:
            break
        A = E + S
        C = np.zeros_like(Y)
        for i in range(N):
            members = assignment == i
            A[i, i] += np.sum(w[members]) / b
            C[i] = np.sum(w[members, None] * G[members], axis=0) / b
        Y = np.linalg.solve(A, C)
        previous = assignment
    return Y, assignment, max_iter
