"""The inner loop of EM compiled with Numba: the E-step (exact nearest nodes), the cluster sums, the
internal energy; and the discrete Fréchet recurrence of the metrics.

Why a second implementation: at the paper's sizes (M = 1000, N = 100) the vectorised E-step of
:mod:`elmap_cvx.core.estep` spends most of its 35-55 us per EM iteration in the fixed cost of some forty
NumPy calls, not in arithmetic; one compiled pass over the points does the same work in 12-20 us, the
cluster sums of :func:`elmap_cvx.core.model.cluster_sums` take 2 us instead of 17 and the internal energy,
evaluated after every M-step, 1 us instead of 7: a fit takes 0.9 ms instead of 1.6
(``benchmarks/bench_fit.py``). The discrete Fréchet distance of :mod:`elmap_cvx.metrics` runs its
recurrence here too (1000 x 100: 0.26 ms instead of 2.9). The NumPy versions stay the reference (the
tests hold both to brute force) and the fallback where Numba is missing; they also run inside
``with disabled():``.

Bounds (Hamerly, SDM 2010, made local along the polyline, as in :mod:`elmap_cvx.core.estep`). Every data
point g_j keeps its nearest node p_j, the exact distance u_j = ||g_j - y_{p_j}|| and two lower bounds,
on the distance to

* ``near`` l_j: the other nodes of the index window p_j - W .. p_j + W,
* ``far``  f_j: every node outside that window.

After the nodes move by delta_i, l_j -= max_{|i - p_j| <= W} delta_i and f_j -= max_i delta_i
(triangle inequality) and u_j is recomputed. If u_j < min(l_j, f_j) the nearest node provably stays.
Otherwise the window is searched exactly; its best node is certified if it is nearer than f_j, and
the window moves to it (nodes leaving it join ``far`` with their exact distances); failing that, all
N nodes are searched. Bounds are deflated by a relative 1e-9 and movements inflated by 1e-9, so
rounding can only cause a re-search, never a wrong node. Searches compare squared distances.

First call: the rows of every 12th time step (:func:`elmap_cvx.core.estep.representatives`: interleaved
demonstrations are detected) are searched in full; every other row searches the window of its
representative r and is certified by f_r - ||g_j - g_r||, else searched in full.

Range: coordinates must stay below 1e100 in magnitude (squares of differences must not overflow):
:func:`elmap_cvx.core.estep.nearest_nodes` and :func:`elmap_cvx.metrics.frechet` hand data beyond that to
the NumPy versions, and an E-step call with nodes beyond it is answered by a fresh NumPy search.

The kernels are compiled on first use (about 4 s, once per install) and cached next to this file
(``__pycache__``, or ``NUMBA_CACHE_DIR``), so a new process loads them in ~0.2 s; :func:`warm_up` does
that ahead of timed work, and :func:`elmap_cvx.paper.parallel.parallel_map` before it starts workers.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Callable, Iterator, TypeVar, overload

import numpy as np

from ._estep_numpy import NearestNodes, representatives

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is not installed
    numba = None  # type: ignore[assignment]

AVAILABLE = numba is not None
#: use the compiled kernels where they apply; False (or ``with disabled():``) runs the NumPy versions
ENABLED = AVAILABLE
# the same rounding margins as elmap_cvx.core._estep_numpy (copied, not imported: Numba freezes globals into its
# cache, which is keyed on this file only; tests/test_estep.py checks that the two agree)
_SLACK = 1e-9
_DEFLATE = 1.0 - _SLACK
_INFLATE = 1.0 + _SLACK
_SAFE = 1e100  # largest coordinate magnitude handled here
# squared distances below this may have lost precision to underflow: a square below 2.2e-308 is
# subnormal (spacing 4.9e-324), so a sum of d squares >= 1e-290 is still exact to 1e-16 relative for
# any practical d, while a smaller one may not be; such rows compare scaled distances instead
_TINY = 1e-290
_SQRT_TINY = 1e-145
_REFRESH = 1_000_000  # start afresh after this many calls, as the NumPy version


_F = TypeVar("_F", bound=Callable[..., Any])


@overload
def _njit(fn: _F, **options: Any) -> _F: ...
@overload
def _njit(fn: None = None, **options: Any) -> Callable[[_F], _F]: ...


def _njit(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
    """numba.njit(cache=True, nogil=True, error_model="numpy", **options) where Numba is installed, else fn."""
    if fn is None:
        return lambda f: _njit(f, **options)
    return numba.njit(cache=True, nogil=True, error_model="numpy", **options)(fn) if AVAILABLE else fn


@_njit(inline="always")  # numba would otherwise call it, passing both arrays, per candidate
def _sqdist(G: np.ndarray, j: int, Y: np.ndarray, i: int) -> float:
    """squared distance ||g_j - y_i||^2 (searches compare these: no square root per candidate)."""
    d = G.shape[1]
    if d == 2:  # the common cases, unrolled (a loop of unknown length costs 3x)
        a, b = G[j, 0] - Y[i, 0], G[j, 1] - Y[i, 1]
        return a * a + b * b
    if d == 3:
        a, b, c = G[j, 0] - Y[i, 0], G[j, 1] - Y[i, 1], G[j, 2] - Y[i, 2]
        return a * a + b * b + c * c
    s = 0.0
    for k in range(d):
        t = G[j, k] - Y[i, k]
        s += t * t
    return s


@_njit(inline="always")
def _scaled_dist(G: np.ndarray, j: int, Y: np.ndarray, i: int) -> float:
    """||g_j - y_i|| as m sqrt(sum (t_k / m)^2), m = max |t_k|: no underflow of the squares."""
    m = 0.0
    for k in range(G.shape[1]):
        m = max(m, abs(G[j, k] - Y[i, k]))
    if m == 0.0:
        return 0.0
    s = 0.0
    for k in range(G.shape[1]):
        t = (G[j, k] - Y[i, k]) / m
        s += t * t
    return m * np.sqrt(s)


@_njit(inline="always")
def _inexact(G: np.ndarray, j: int, Y: np.ndarray, i: int, sq: float) -> bool:
    """whether the squared distance sq = ||g_j - y_i||^2 may be wrong: below _TINY and not an exact
    0 of coinciding points (those are common: nodes start on data points)."""
    if sq >= _TINY:
        return False
    if sq > 0.0:
        return True
    for k in range(G.shape[1]):
        if G[j, k] != Y[i, k]:
            return True
    return False


@_njit
def _scaled_dist_call(G: np.ndarray, j: int, Y: np.ndarray, i: int) -> float:
    """_scaled_dist as a called function: the rare path stays out of the hot loops."""
    return _scaled_dist(G, j, Y, i)


@_njit(inline="always")
def _nearest_and_bounds(buf: np.ndarray, N: int, W: int) -> tuple[int, float, float, float]:
    """argmin of buf[:N] (first of ties), and the minima over its window (without it) and outside."""
    best, arg = np.inf, 0
    for i in range(N):
        if buf[i] < best:
            best, arg = buf[i], i
    near, far = np.inf, np.inf
    for i in range(max(0, arg - W), min(N - 1, arg + W) + 1):
        if i != arg:
            near = min(near, buf[i])
    for i in range(0, arg - W):
        far = min(far, buf[i])
    for i in range(arg + W + 1, N):
        far = min(far, buf[i])
    return arg, best, near, far


@_njit(inline="always")
def _full(
    G: np.ndarray,
    j: int,
    Y: np.ndarray,
    W: int,
    p: np.ndarray,
    u: np.ndarray,
    ln: np.ndarray,
    lf: np.ndarray,
    buf: np.ndarray,
) -> None:
    """all N nodes for row j: nearest node, and both bounds around it."""
    N = Y.shape[0]
    for i in range(N):
        buf[i] = _sqdist(G, j, Y, i)
    arg, best, near, far = _nearest_and_bounds(buf, N, W)
    inexact = False
    if min(best, near, far) < _TINY:  # rare: some node within 1e-145, or on the point itself
        for i in range(N):
            inexact |= _inexact(G, j, Y, i, buf[i])
    if inexact:
        # squares this small have lost precision (or vanished): compare the distances themselves
        for i in range(N):
            buf[i] = _scaled_dist(G, j, Y, i)
        arg, best, near, far = _nearest_and_bounds(buf, N, W)
        p[j], u[j], ln[j], lf[j] = arg, best, near * _DEFLATE, far * _DEFLATE
        return
    p[j], u[j], ln[j], lf[j] = arg, np.sqrt(best), np.sqrt(near) * _DEFLATE, np.sqrt(far) * _DEFLATE


@_njit(inline="always")
def _window(
    G: np.ndarray,
    j: int,
    Y: np.ndarray,
    W: int,
    anchor: int,
    far: float,
    p: np.ndarray,
    u: np.ndarray,
    ln: np.ndarray,
    lf: np.ndarray,
    buf: np.ndarray,
) -> bool:
    """search the window of ``anchor`` for row j, ``far`` bounding every node outside it; moves the
    window to the best node. Returns False (nothing written) if the best cannot be certified."""
    N = Y.shape[0]
    lo, hi = max(0, anchor - W), min(N - 1, anchor + W)
    best, arg = np.inf, lo
    for i in range(lo, hi + 1):
        dd = _sqdist(G, j, Y, i)
        buf[i - lo] = dd
        if dd < best:
            best, arg = dd, i
        if dd < _TINY and _inexact(G, j, Y, i, dd):
            return False  # too small for squares: the full search compares scaled distances
    best = np.sqrt(best)
    if not best < far:
        return False
    lo2, hi2 = max(0, arg - W), min(N - 1, arg + W)
    near, leave = np.inf, np.inf
    for i in range(lo, hi + 1):
        if i != arg:
            if i < lo2 or i > hi2:
                leave = min(leave, buf[i - lo])  # leaves the window: joins far
            else:
                near = min(near, buf[i - lo])
    for i in range(lo2, hi2 + 1):  # enters the window: bounded by far until now
        if i < lo or i > hi:
            dd = _sqdist(G, j, Y, i)
            if dd < _TINY and _inexact(G, j, Y, i, dd):
                return False
            near = min(near, dd)
    p[j], u[j], ln[j] = arg, best, np.sqrt(near) * _DEFLATE
    lf[j] = min(far, np.sqrt(leave) * _DEFLATE)
    return True


@_njit
def _start(
    G: np.ndarray,
    Y: np.ndarray,
    W: int,
    rep_row: np.ndarray,
    rep_e: np.ndarray,
    is_rep: np.ndarray,
    p: np.ndarray,
    u: np.ndarray,
    ln: np.ndarray,
    lf: np.ndarray,
    buf: np.ndarray,
) -> int:
    """first search; returns the number of rows searched in full."""
    M = G.shape[0]
    full = 0
    for j in range(M):
        if is_rep[j]:
            _full(G, j, Y, W, p, u, ln, lf, buf)
            full += 1
    for j in range(M):
        if not is_rep[j]:
            r = rep_row[j]
            # the representative's window is centred on its nearest node p_r; lf_r bounds the rest
            if not _window(G, j, Y, W, p[r], lf[r] - rep_e[j], p, u, ln, lf, buf):
                _full(G, j, Y, W, p, u, ln, lf, buf)
                full += 1
    return full


@_njit
def _update(
    G: np.ndarray,
    Y: np.ndarray,
    Y_old: np.ndarray,
    W: int,
    p: np.ndarray,
    u: np.ndarray,
    ln: np.ndarray,
    lf: np.ndarray,
    buf: np.ndarray,
    delta: np.ndarray,
    dwin: np.ndarray,
) -> int:
    """one call after the nodes moved from Y_old to Y. Returns the number of full searches, or -1 if
    a movement is not finite (the caller starts afresh)."""
    M, d = G.shape
    N = Y.shape[0]
    top = 0.0
    for i in range(N):
        s, m = 0.0, 0.0
        for k in range(d):
            t = Y[i, k] - Y_old[i, k]
            s += t * t
            m = max(m, abs(t))
        if s < _TINY:  # the squares may have underflowed: sqrt(d) max |t| bounds the norm
            s = np.sqrt(d) * m
        else:
            s = np.sqrt(s)
        if not s <= 1e300:
            return -1
        delta[i] = s * _INFLATE
        top = max(top, delta[i])
    if top == 0.0:
        return 0
    for i in range(N):  # the largest movement in the window of each node
        m = 0.0
        for k in range(max(0, i - W), min(N - 1, i + W) + 1):
            m = max(m, delta[k])
        dwin[i] = m
    full = 0
    for j in range(M):
        pj = p[j]
        ln[j] -= dwin[pj]
        lf[j] -= top
        sq = _sqdist(G, j, Y, pj)
        if sq < _TINY and _inexact(G, j, Y, pj, sq):  # search again with scaled distances
            _full(G, j, Y, W, p, u, ln, lf, buf)
            full += 1
            continue
        uj = np.sqrt(sq)
        u[j] = uj
        if uj < ln[j] and uj < lf[j]:
            continue
        if not _window(G, j, Y, W, pj, lf[j], p, u, ln, lf, buf):
            _full(G, j, Y, W, p, u, ln, lf, buf)
            full += 1
    return full


@_njit
def _cluster_sums(G: np.ndarray, w: np.ndarray, assignment: np.ndarray, V: np.ndarray, C: np.ndarray) -> bool:
    """V_i = sum_{j in K_i} w_j, C_i = sum_{j in K_i} w_j g_j; False if an index is out of range."""
    N, d = C.shape
    for j in range(G.shape[0]):
        i = assignment[j]
        if i < 0 or i >= N:
            return False
        V[i] += w[j]
        for k in range(d):
            C[i, k] += w[j] * G[j, k]
    return True


def cluster_sums(G: np.ndarray, w: np.ndarray, assignment: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """The compiled :func:`elmap_cvx.core.model.cluster_sums`: V (N,) and C (N, d), sums in data order."""
    G = np.ascontiguousarray(G, dtype=float)
    w = np.ascontiguousarray(w, dtype=float)
    if np.asarray(assignment).dtype.kind not in "iu":
        raise ValueError(
            f"cluster_sums: the assignment must hold integer node indices, got dtype {np.asarray(assignment).dtype}"
        )
    a = np.ascontiguousarray(assignment, dtype=np.intp)
    if G.ndim != 2 or w.shape != (G.shape[0],) or a.shape != w.shape:
        raise ValueError(
            f"cluster_sums: G (M, d), w (M,) and assignment (M,) must match, got shapes {G.shape}, {w.shape}, {a.shape}"
        )
    V, C = np.zeros(n_nodes), np.zeros((n_nodes, G.shape[1]))
    if not _cluster_sums(G, w, a, V, C):
        raise ValueError(f"cluster_sums: assignment outside 0..{n_nodes - 1}")
    return V, C


@_njit
def _internal_energy(Y: np.ndarray, lam: np.ndarray, mu: np.ndarray) -> float:
    """sum_i lam_i ||y_{i+1} - y_i||^2 + sum_i mu_i ||y_{i+2} - 2 y_{i+1} + y_i||^2."""
    N, d = Y.shape
    energy = 0.0
    for i in range(N - 1):
        s = 0.0
        for k in range(d):
            t = Y[i + 1, k] - Y[i, k]
            s += t * t
        energy += lam[i] * s
    for i in range(N - 2):
        s = 0.0
        for k in range(d):
            t = Y[i + 2, k] - 2.0 * Y[i + 1, k] + Y[i, k]
            s += t * t
        energy += mu[i] * s
    return energy


def internal_energy(Y: np.ndarray, lam: np.ndarray, mu: np.ndarray) -> float:
    """The compiled :meth:`elmap_cvx.core.model.ElasticMap.internal_energy` (U_E + U_R) [data units^2]."""
    Y = np.ascontiguousarray(Y, dtype=float)
    lam, mu = np.ascontiguousarray(lam, dtype=float), np.ascontiguousarray(mu, dtype=float)
    if Y.ndim != 2 or lam.shape != (max(Y.shape[0] - 1, 0),) or mu.shape != (max(Y.shape[0] - 2, 0),):
        raise ValueError(f"internal_energy: nodes {Y.shape} do not match lam {lam.shape} and mu {mu.shape}")
    return float(_internal_energy(Y, lam, mu))


@_njit
def _frechet_points(P: np.ndarray, Q: np.ndarray) -> float:
    """discrete Fréchet distance of P (n, d) and Q (m, d): ca[i,j] = max(D[i,j], min(ca[i-1,j],
    ca[i-1,j-1], ca[i,j-1])) row by row, D[i, j] = ||P_i - Q_j|| computed a row at a time (no n x m
    matrix). Only min and max act on the distances, so the result is one of them."""
    n, m = P.shape[0], Q.shape[0]
    ca, row = np.empty(m), np.empty(m)
    for i in range(n):
        for j in range(m):  # a loop of its own: it vectorises, the recurrence cannot
            row[j] = np.sqrt(_sqdist(P, i, Q, j))
        for j in range(m):
            if row[j] < _SQRT_TINY:  # rare: squares that may have underflowed
                row[j] = _scaled_dist_call(P, i, Q, j)
        if i == 0:
            ca[0] = row[0]
            for j in range(1, m):
                ca[j] = max(row[j], ca[j - 1])
            continue
        diag = ca[0]
        ca[0] = max(row[0], ca[0])
        for j in range(1, m):
            up = ca[j]
            ca[j] = max(row[j], min(up, diag, ca[j - 1]))
            diag = up
    return ca[m - 1]


def frechet(P: np.ndarray, Q: np.ndarray) -> float:
    """The compiled :func:`elmap_cvx.metrics.frechet` for non-empty (n, d) and (m, d) curves."""
    P, Q = np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(Q, dtype=float)
    if P.ndim != 2 or Q.ndim != 2 or P.shape[0] < 1 or Q.shape[0] < 1 or P.shape[1] != Q.shape[1] or P.shape[1] < 1:
        raise ValueError(
            f"frechet: P and Q must be non-empty (n, d) and (m, d) arrays of the same d >= 1, "
            f"got shapes {P.shape} and {Q.shape}"
        )
    return float(_frechet_points(P, Q))


@contextmanager
def disabled() -> Iterator[None]:
    """Run the NumPy versions inside the block (for comparisons and benchmarks)."""
    global ENABLED
    saved, ENABLED = ENABLED, False
    try:
        yield
    finally:
        ENABLED = saved


_WARM = False


def warm_up() -> None:
    """Compile (or load from Numba's cache, ~0.2 s) every kernel now, once per process, so that no
    timed fit pays for it; a no-op after the first call or without Numba."""
    global _WARM
    if _WARM or not AVAILABLE:
        return
    _WARM = True
    G = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]] * 20)
    e = CompiledNearestNodes(G)
    Y = G[[0, 20, 40, 59]]
    a, _ = e(Y)
    e(Y + 0.01)
    cluster_sums(G, np.ones(len(G)), a, len(Y))
    internal_energy(Y, np.ones(3), np.ones(2))
    frechet(G[:3], Y)
    from ..numerics.residual import bound_terms, stationarity_terms  # the M-step certificates

    stationarity_terms(np.ones((3, 4)), np.ones(4), Y, Y)
    bound_terms(np.ones((3, 4)), np.ones(4), Y, Y, Y - 1, Y + 1, Y, np.array([True, False, False, False]), 1e-9)
    from ..numerics import onepass  # the one-pass set-up kernels of fit (weights, the unordered-rows check)

    frozen = G.copy()  # fits pass read-only positions: to Numba another signature than a writable array
    frozen.setflags(write=False)
    for X in (G, frozen):
        onepass.stencil_weights(np.ascontiguousarray(X[:5]), (1.0, -2.0, 1.0), 1)
        onepass.unordered_statistics(X, 2)
        onepass.any_finite(X)
        onepass.arc_length(X)
    from ..solvers import active_set  # the compiled active-set M-step

    if active_set.COMPILED:
        band = np.array([[0.0, 0.0, 0.1, 0.1], [0.0, -0.2, -0.2, -0.2], [1.1, 1.3, 1.3, 1.1]])
        held = np.zeros((4, 2), dtype=bool)
        active_set._active_set_kernel(
            band, Y, Y - 0.5, Y + 0.5, held, held.copy(), held.copy(), 5, np.empty((4, 2)), np.zeros(2, dtype=np.int64)
        )


@_njit
def _range_code(A: np.ndarray) -> int:
    """0 if every entry of the 2-D array A is finite and below 1e100 in magnitude, 1 if one is not
    finite, 2 if one is finite but too large."""
    code = 0
    for x in A.ravel():
        if not np.isfinite(x):
            return 1
        if abs(x) >= _SAFE:
            code = 2
    return code


def _safe(A: np.ndarray) -> bool:
    """every entry finite and below 1e100 in magnitude."""
    return _range_code(np.ascontiguousarray(A, dtype=float).reshape(-1, 1)) == 0


class CompiledNearestNodes:
    """Stateful exact nearest-node assignment of the fixed data ``G`` (M, d), compiled with Numba.

    Same interface and guarantees as :class:`elmap_cvx.core.estep.NearestNodes`: called once per EM
    iteration with the nodes Y (N, d), returns the nearest-node index (M,) and exact distance (M,)."""

    def __init__(self, G: np.ndarray, window: int = 3) -> None:
        if not AVAILABLE:
            raise ImportError("the compiled E-step needs numba (pip install numba)")
        G = np.array(G, dtype=float, order="C")  # a private copy
        if G.ndim != 2 or G.shape[1] < 1:
            raise ValueError(f"data must be an (M, d) array with d >= 1, got shape {G.shape}")
        code = _range_code(G)
        if code == 1:
            raise ValueError("data must be finite")
        if code == 2:
            raise ValueError(f"data beyond {_SAFE:g} in magnitude: use elmap_cvx.core.estep.NearestNodes")
        self.G = G
        self.M, self.d = G.shape
        self.W = int(window)
        if self.W < 1:
            raise ValueError("window must be at least 1")
        self.queried = 0
        self._Y: np.ndarray | None = None  # the nodes of the last call (None: start afresh)
        self._calls = 0
        self._p = np.zeros(self.M, dtype=np.intp)
        self._u = np.zeros(self.M)
        self._ln = np.zeros(self.M)
        self._lf = np.zeros(self.M)
        self._is_rep = np.ones(self.M, dtype=np.bool_)
        self._rep_row = np.zeros(self.M, dtype=np.intp)
        self._rep_e = np.zeros(self.M)
        if self.M >= 48:
            reps, rep_of, rep_e = representatives(G)
            self._is_rep[:] = False
            self._is_rep[reps] = True
            self._rep_row, self._rep_e = reps[rep_of], rep_e

    def __call__(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Assignment (M,) and exact distance (M,) of each data point to its nearest node of Y (N, d)."""
        Y = np.array(Y, dtype=float, order="C")  # kept for the next call's movements
        if Y.ndim != 2 or Y.shape[1] != self.d or Y.shape[0] < 1:
            raise ValueError(f"nodes must be an (N, {self.d}) array with N >= 1, got shape {Y.shape}")
        code = _range_code(Y)
        if code == 1:
            self._Y = None
            raise ValueError("nodes must be finite")
        if code == 2:
            # squares would overflow here: one exact search by the NumPy version, then start afresh
            self._Y = None
            return NearestNodes(self.G, self.W)(Y)
        N = Y.shape[0]
        old = self._Y
        if old is None or old.shape != Y.shape or self._calls >= _REFRESH:
            self._buf = np.empty(N)  # a full search fills N entries, a window at most min(N, 2W + 1)
            self._delta = np.empty(N)
            self._dwin = np.empty(N)
            if self.M:
                # N small against the window: every row searches all nodes anyway
                is_rep = self._is_rep if N > 2 * self.W + 1 else np.ones(self.M, dtype=np.bool_)
                self.queried += _start(
                    self.G,
                    Y,
                    self.W,
                    self._rep_row,
                    self._rep_e,
                    is_rep,
                    self._p,
                    self._u,
                    self._ln,
                    self._lf,
                    self._buf,
                )
            self._calls = 0
        else:
            full = (
                _update(
                    self.G, Y, old, self.W, self._p, self._u, self._ln, self._lf, self._buf, self._delta, self._dwin
                )
                if self.M
                else 0
            )
            if full < 0:
                self._Y = None
                return self(Y)
            self.queried += full
            self._calls += 1
        self._Y = Y
        return self._p.copy(), self._u.copy()
