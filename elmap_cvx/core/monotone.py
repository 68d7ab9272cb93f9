"""Order-preserving assignment: each demonstration's points go to nodes in order (issue 17, item 3).

The nearest-node E-step of Algorithm 1 lets points of different demonstrations that pass close to each
other pull on the same nodes out of order, and a map fitted to several spread-out demonstrations then
winds between them. The order-preserving E-step restricts the assignment of each demonstration
X^k = (x_1, ..., x_T) to non-decreasing node indices, a_1 <= a_2 <= ... <= a_T, and takes the one of
least weighted squared distance

    min  sum_t w_t ||x_t - y_{a_t}||^2   over  a_1 <= ... <= a_T,  a_t in {0, ..., N-1},

exactly, by dynamic programming with running minima (O(T N) time, T N int32 of back-pointers):

    F[t, i] = w_t ||x_t - y_i||^2 + min_{j <= i} F[t-1, j],   F[0, i] = w_0 ||x_0 - y_i||^2.

Ties go to the smallest node index. Since the M-step is unchanged (the same convex problem for the
assignment it is given) and each E-step minimises the data term over the same restricted set, EM's
energy with this assignment never increases. The demonstrations are the interleaved rows of G
(G[t m + k] = X^k[t], :func:`elmap_cvx.core.demonstration.interleave`); soft constraint points appended
after them keep their nearest node.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is not installed
    numba = None  # type: ignore[assignment]

__all__ = ["monotone_assignment", "MonotoneAssignment"]


def _dp(X: np.ndarray, w: np.ndarray, Y: np.ndarray, back: np.ndarray) -> np.ndarray:
    """Fill the back-pointers (T, N) for one demonstration and return its assignment (T,)."""
    T, d = X.shape
    N = Y.shape[0]
    prev = np.empty(N)
    cur = np.empty(N)
    for i in range(N):
        s = 0.0
        for k in range(d):
            diff = X[0, k] - Y[i, k]
            s += diff * diff
        prev[i] = w[0] * s
        back[0, i] = i
    for t in range(1, T):
        best = np.inf
        arg = 0
        for i in range(N):
            if prev[i] < best:  # running minimum of F[t-1, j] over j <= i (ties: smallest j)
                best = prev[i]
                arg = i
            s = 0.0
            for k in range(d):
                diff = X[t, k] - Y[i, k]
                s += diff * diff
            cur[i] = w[t] * s + best
            back[t, i] = arg
        for i in range(N):
            prev[i] = cur[i]
    a = np.empty(T, dtype=np.int64)
    best = np.inf
    arg = 0
    for i in range(N):
        if prev[i] < best:
            best = prev[i]
            arg = i
    a[T - 1] = arg
    for t in range(T - 1, 0, -1):
        a[t - 1] = back[t, a[t]]
    return a


_dp_compiled = numba.njit(cache=True, nogil=True)(_dp) if numba is not None else None


def monotone_assignment(X: np.ndarray, Y: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """The order-preserving assignment (T,) of one demonstration X (T, d) to the nodes Y (N, d): node
    indices non-decreasing along X, least sum of w_t ||x_t - y_{a_t}||^2 (module docstring)."""
    X = np.ascontiguousarray(X, dtype=float)
    Y = np.ascontiguousarray(Y, dtype=float)
    if X.ndim != 2 or Y.ndim != 2 or X.shape[1] != Y.shape[1] or len(X) == 0 or len(Y) == 0:
        raise ValueError(f"monotone_assignment: X (T, d) and Y (N, d) with the same d, got {X.shape} and {Y.shape}")
    w = np.ones(len(X)) if w is None else np.ascontiguousarray(w, dtype=float)
    if w.shape != (len(X),):
        raise ValueError(f"monotone_assignment: weights must have shape ({len(X)},), got {w.shape}")
    back = np.empty((len(X), len(Y)), dtype=np.int32)
    fn = _dp_compiled if _dp_compiled is not None else _dp
    return fn(X, w, Y, back)


class MonotoneAssignment:
    """An E-step for the interleaved data G (M, d) of ``n_demos`` equal-length demonstrations, plus
    ``n_extra`` rows appended after them (soft constraint points, assigned to their nearest node):
    called with the nodes Y (N, d), returns the assignment (M,) and the distances (M,), like
    :func:`elmap_cvx.core.estep.nearest_nodes`."""

    def __init__(self, G: np.ndarray, w: np.ndarray, n_demos: int, n_extra: int = 0) -> None:
        self.G = np.asarray(G, dtype=float)
        self.w = np.asarray(w, dtype=float)
        self.m = int(n_demos)
        self.n_extra = int(n_extra)
        n_demo_rows = len(self.G) - self.n_extra
        if self.m < 1 or n_demo_rows % self.m:
            raise ValueError(f"MonotoneAssignment: {n_demo_rows} rows are not {self.m} interleaved demonstrations")
        self.T = n_demo_rows // self.m

    def __call__(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Y = np.asarray(Y, dtype=float)
        M = len(self.G)
        a = np.empty(M, dtype=np.intp)
        for k in range(self.m):
            rows = np.arange(k, self.T * self.m, self.m)
            a[rows] = monotone_assignment(self.G[rows], Y, self.w[rows])
        if self.n_extra:
            extra = self.G[M - self.n_extra :]
            a[M - self.n_extra :] = np.argmin(((extra[:, None, :] - Y[None]) ** 2).sum(-1), axis=1)
        dist = np.sqrt(((self.G - Y[a]) ** 2).sum(axis=1))
        return a, dist
