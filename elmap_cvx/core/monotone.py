"""Order-preserving assignment: each demonstration's points go to nodes in order (issue 17, item 3).

The nearest-node E-step of Algorithm 1 lets points of different demonstrations that pass close to each
other pull on the same nodes out of order, and a map fitted to several spread-out demonstrations then
winds between them. The order-preserving E-steps restrict the assignment a of each demonstration
X^k = (x_1, ..., x_T) (weights w_t) to a set A of non-decreasing node sequences and take the one of least
weighted squared distance over A,

    min  sum_t w_t ||x_t - y_{a_t}||^2   over  a in A,

exactly, by dynamic programming (O(T N) time, T N int32 of back-pointers). Three sets A (``kind``):

* ``"monotone"``: a_1 <= a_2 <= ... <= a_T, a_t in {0, ..., N-1} (nodes may be skipped). With running
  minima, F[t, i] = w_t ||x_t - y_i||^2 + min_{j <= i} F[t-1, j], F[0, i] = w_0 ||x_0 - y_i||^2.
* ``"monotone-onto"``: also a_1 = 0, a_T = N-1 and a_{t+1} - a_t in {0, 1}, i.e. every node gets points
  of every demonstration (needs T >= N): F[t, i] = w_t ||x_t - y_i||^2 + min(F[t-1, i], F[t-1, i-1]).
* ``"monotone-shared"``: one non-decreasing sequence for all m demonstrations (sample t of every
  demonstration to the same node a_t, a phase-consistent assignment). Its cost is
  sum_t sum_k w_tk ||x^k_t - y_{a_t}||^2 = sum_t W_t ||xbar_t - y_{a_t}||^2 + const, with
  W_t = sum_k w_tk and xbar_t = sum_k w_tk x^k_t / W_t, so it is the "monotone" recursion on the
  weighted sample-wise mean (xbar, W): the map follows the demonstrations at equal phase (after
  :func:`~elmap_cvx.core.demonstration.common_length`) instead of any one of them.

Ties go to the smallest node index. Since the M-step is unchanged (the same convex problem for the
assignment it is given) and each E-step minimises the data term over the same set A, EM's energy with
such an assignment never increases. The demonstrations are the interleaved rows of G
(G[t m + k] = X^k[t], :func:`elmap_cvx.core.demonstration.interleave`); soft constraint points appended
after them keep their nearest node.

Measured (``python experiments/monotone.py``, ``paper_figures/monotone.md``): on the four RAIL scenarios of
Fig. 9 at the paper's settings the free map is 2.15 / 1.14 / 1.60 / 2.12 times as long as the mean
demonstration with the nearest-node E-step, 2.12 / 1.13 / 1.48 / 1.88 with "monotone", 1.82 / 1.05 /
1.32 / 1.57 with "monotone-onto" and 1.10 / 0.98 / 1.03 / 1.02 with "monotone-shared".
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is not installed
    numba = None  # type: ignore[assignment]

__all__ = ["KINDS", "monotone_assignment", "shared_monotone_assignment", "MonotoneAssignment", "warm_up"]

#: The order-preserving E-steps (``fit(assignment=...)``; "nearest" is the paper's).
KINDS = ("monotone", "monotone-onto", "monotone-shared")


def _dp(X: np.ndarray, w: np.ndarray, Yt: np.ndarray, back: np.ndarray, onto: bool) -> np.ndarray:
    """Fill the back-pointers (T, N) for one demonstration X (T, d) and the transposed nodes Yt (d, N);
    return its assignment (T,). Per sample, the squared distances to all nodes first (one pass per
    coordinate, in coordinate order), then the recursion over the nodes."""
    T, d = X.shape
    N = Yt.shape[1]
    prev = np.empty(N)
    cur = np.empty(N)
    s = np.empty(N)
    for t in range(T):
        for i in range(N):
            s[i] = 0.0
        for k in range(d):
            xk = X[t, k]
            for i in range(N):
                diff = xk - Yt[k, i]
                s[i] += diff * diff
        wt = w[t]
        if t == 0:
            for i in range(N):
                prev[i] = wt * s[i] if (i == 0 or not onto) else np.inf
                back[0, i] = i
            continue
        best = np.inf
        arg = 0
        for i in range(N):
            if onto:  # a step of 0 or 1 node: F[t-1, i] or F[t-1, i-1] (ties: i-1)
                best = prev[i]
                arg = i
                if i > 0 and prev[i - 1] <= best:
                    best = prev[i - 1]
                    arg = i - 1
            elif prev[i] < best:  # running minimum of F[t-1, j] over j <= i (ties: smallest j)
                best = prev[i]
                arg = i
            cur[i] = wt * s[i] + best
            back[t, i] = arg
        prev, cur = cur, prev
    a = np.empty(T, dtype=np.int64)
    if onto:
        arg = N - 1
    else:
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


def _row_distances(G: np.ndarray, Y: np.ndarray, a: np.ndarray, out: np.ndarray) -> np.ndarray:
    """out[j] = ||G[j] - Y[a[j]]|| (the coordinates summed in order, as NumPy's row sum does)."""
    for j in range(G.shape[0]):
        s = 0.0
        for k in range(G.shape[1]):
            diff = G[j, k] - Y[a[j], k]
            s += diff * diff
        out[j] = np.sqrt(s)
    return out


_dp_compiled = numba.njit(cache=True, nogil=True)(_dp) if numba is not None else None
_row_distances_compiled = numba.njit(cache=True, nogil=True)(_row_distances) if numba is not None else None


def warm_up() -> None:
    """Compile the dynamic programme (both step rules) now, so that timed fits do not include Numba's
    compilation (about 1-3 s on first use; cached on disk afterwards)."""
    X = np.zeros((2, 2))
    monotone_assignment(X, X)
    monotone_assignment(X, X, onto=True)
    MonotoneAssignment(X, np.ones(2), 1)(X)  # the distances' kernel


def _checked(X: np.ndarray, Y: np.ndarray, w: np.ndarray | None, name: str) -> tuple:
    X = np.ascontiguousarray(X, dtype=float)
    Y = np.ascontiguousarray(Y, dtype=float)
    if X.ndim != 2 or Y.ndim != 2 or X.shape[1] != Y.shape[1] or len(X) == 0 or len(Y) == 0:
        raise ValueError(f"{name}: X (T, d) and Y (N, d) with the same d, got {X.shape} and {Y.shape}")
    w = np.ones(len(X)) if w is None else np.ascontiguousarray(w, dtype=float)
    if w.shape != (len(X),):
        raise ValueError(f"{name}: weights must have shape ({len(X)},), got {w.shape}")
    if not (np.isfinite(X).all() and np.isfinite(Y).all() and np.isfinite(w).all()) or (w < 0).any():
        raise ValueError(f"{name}: X, Y must be finite and the weights finite and >= 0")
    return X, Y, w


def monotone_assignment(X: np.ndarray, Y: np.ndarray, w: np.ndarray | None = None, onto: bool = False) -> np.ndarray:
    """The order-preserving assignment (T,) of one demonstration X (T, d) to the nodes Y (N, d).

    Node indices non-decreasing along X with the least sum_t w_t ||x_t - y_{a_t}||^2 [data units^2]
    (``w`` (T,) >= 0, default ones); ``onto``: steps of 0 or 1 node from node 0 to node N-1 (every node
    used; needs T >= N). See the module docstring for the recursions.
    """
    X, Y, w = _checked(X, Y, w, "monotone_assignment")
    if onto and len(X) < len(Y):
        raise ValueError(f"monotone_assignment: onto needs at least as many points (T={len(X)}) as nodes (N={len(Y)})")
    back = np.empty((len(X), len(Y)), dtype=np.int32)
    fn = _dp_compiled if _dp_compiled is not None else _dp
    return fn(X, w, np.ascontiguousarray(Y.T), back, bool(onto))


def shared_monotone_assignment(demos: np.ndarray, Y: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """One non-decreasing assignment (T,) shared by the m demonstrations ``demos`` (T, m, d).

    Least sum_t sum_k w_tk ||x^k_t - y_{a_t}||^2 [data units^2] (``w`` (T, m) >= 0, default ones), by the
    "monotone" recursion on the weighted sample-wise mean xbar_t with weights W_t = sum_k w_tk
    (module docstring); a sample with W_t = 0 costs nothing wherever it goes.
    """
    X = np.asarray(demos, dtype=float)
    if X.ndim != 3 or X.shape[0] == 0 or X.shape[1] == 0:
        raise ValueError(f"shared_monotone_assignment: demos must be (T, m, d), got shape {X.shape}")
    W = np.ones(X.shape[:2]) if w is None else np.asarray(w, dtype=float)
    if W.shape != X.shape[:2]:
        raise ValueError(f"shared_monotone_assignment: weights must have shape {X.shape[:2]}, got {W.shape}")
    if not np.isfinite(W).all() or (W < 0).any():
        raise ValueError("shared_monotone_assignment: the weights must be finite and >= 0")
    Wt = W.sum(axis=1)
    safe = np.where(Wt > 0, Wt, 1.0)
    xbar = np.einsum("tk,tkd->td", W, X) / safe[:, None]
    return monotone_assignment(xbar, Y, Wt)


class MonotoneAssignment:
    """An order-preserving E-step (``kind`` one of :data:`KINDS`) for the interleaved data G (M, d) of
    ``n_demos`` equal-length demonstrations, plus ``n_extra`` rows appended after them (soft constraint
    points, assigned to their nearest node): called with the nodes Y (N, d), returns the assignment (M,)
    and the distances (M,) [data units], like :func:`elmap_cvx.core.estep.nearest_nodes`."""

    def __init__(self, G: np.ndarray, w: np.ndarray, n_demos: int, n_extra: int = 0, kind: str = "monotone") -> None:
        if kind not in KINDS:
            raise ValueError(f"assignment must be one of {('nearest',) + KINDS}, got {kind!r}")
        self.kind = kind
        self.G = np.ascontiguousarray(G, dtype=float)
        self.w = np.asarray(w, dtype=float)
        self.m = int(n_demos)
        self.n_extra = int(n_extra)
        n_demo_rows = len(self.G) - self.n_extra
        if self.m < 1 or self.n_extra < 0 or n_demo_rows <= 0 or n_demo_rows % self.m:
            raise ValueError(f"MonotoneAssignment: {n_demo_rows} rows are not {self.m} interleaved demonstrations")
        if self.w.shape != (len(self.G),):
            raise ValueError(f"MonotoneAssignment: weights must have shape ({len(self.G)},), got {self.w.shape}")
        if not (np.isfinite(self.G).all() and np.isfinite(self.w).all()) or (self.w < 0).any():
            raise ValueError("MonotoneAssignment: G must be finite and the weights finite and >= 0")
        self.T = n_demo_rows // self.m
        # what every call needs, once: each demonstration's rows (or the weighted mean) as contiguous arrays
        if kind == "monotone-shared":
            X = self.G[:n_demo_rows].reshape(self.T, self.m, -1)
            W = self.w[:n_demo_rows].reshape(self.T, self.m)
            self._W = W.sum(axis=1)
            self._xbar = np.einsum("tk,tkd->td", W, X) / np.where(self._W > 0, self._W, 1.0)[:, None]
            self._parts = [(np.ascontiguousarray(self._xbar), np.ascontiguousarray(self._W))]
        else:
            self._parts = [
                (
                    np.ascontiguousarray(self.G[k : n_demo_rows : self.m]),
                    np.ascontiguousarray(self.w[k : n_demo_rows : self.m]),
                )
                for k in range(self.m)
            ]
        self._back = np.empty((self.T, 0), dtype=np.int32)

    def __call__(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Y = np.asarray(Y, dtype=float)
        M = len(self.G)
        n_rows = self.T * self.m
        a = np.empty(M, dtype=np.intp)
        if Y.ndim != 2 or Y.shape[1] != self.G.shape[1] or len(Y) == 0 or not np.isfinite(Y).all():
            raise ValueError(f"MonotoneAssignment: nodes must be finite, (N, {self.G.shape[1]}), got shape {Y.shape}")
        onto = self.kind == "monotone-onto"
        if onto and self.T < len(Y):
            raise ValueError(
                f"assignment='monotone-onto' needs at least as many samples per demonstration "
                f"(T={self.T}) as nodes (N={len(Y)})"
            )
        if self._back.shape[1] != len(Y):
            self._back = np.empty((self.T, len(Y)), dtype=np.int32)
        Yt = np.ascontiguousarray(Y.T)
        fn = _dp_compiled if _dp_compiled is not None else _dp
        if self.kind == "monotone-shared":
            X, w = self._parts[0]
            a[:n_rows] = np.repeat(fn(X, w, Yt, self._back, False), self.m)
        else:
            for k, (X, w) in enumerate(self._parts):
                a[k : n_rows : self.m] = fn(X, w, Yt, self._back, onto)
        if self.n_extra:
            extra = self.G[M - self.n_extra :]
            a[M - self.n_extra :] = np.argmin(((extra[:, None, :] - Y[None]) ** 2).sum(-1), axis=1)
        if _row_distances_compiled is not None:
            dist = _row_distances_compiled(self.G, np.ascontiguousarray(Y), a, np.empty(M))
        else:
            dist = np.sqrt(((self.G - Y[a]) ** 2).sum(axis=1))
        return a, dist
