"""The NumPy E-step, the reference the compiled kernels are held to: assign every data point to its
nearest node, exactly, and cheaply across iterations.

``NearestNodes(G)`` is called once per EM iteration with the current nodes Y (N, d) and returns the
exact nearest-node index and the exact Euclidean distance of every data row.

Bounds (Hamerly's idea, G. Hamerly, "Making k-means even faster", SDM 2010, made local along the
polyline). Each data point j keeps its nearest node p_j, the exact distance u_j, an anchor node c_j
with p_j in the index window c_j - W .. c_j + W, and two lower bounds, on the distance to

* ``near``: the other nodes of that window,
* ``far``: every node outside it.

When the nodes move by delta_i, ``near`` shrinks by the largest movement inside the window and
``far`` by the largest movement of any node (triangle inequality); u_j is recomputed exactly. Where
u_j is below both bounds the assignment provably stays. EM moves the nodes of an ordered polyline a
little and mostly locally, so the few points whose bound fails are re-examined on their window
alone (2W + 1 exact distances, certified by ``far``; the window is re-centred when the nearest node
reaches its edge). Only where that fails too is a full exact search made (dense for a few points,
else a k-d tree).

The first call searches a k-d tree only for the rows of every _STRIDE-th time step and certifies
every other row from its representative r, ||g - y|| >= ||g_r - y|| - ||g - g_r||: cheap for time
series (interleaved demonstrations are detected); the rows it cannot certify get the full search.

Rounding: bounds are created deflated by a relative 1e-9 and shrunk by movements inflated by 1e-9,
so rounding can only make a point be re-examined, never keep a wrong node. The assignment equals a
brute-force argmin of the exact distances up to exact ties.
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np
from scipy.spatial import cKDTree

from ..numerics.geometry import scaled_norms

# relative safety margin of every bound, far above the rounding error of the bound updates
_SLACK = 1e-9
_DEFLATE = 1.0 - _SLACK
_INFLATE = 1.0 + _SLACK
_INF = np.inf
# squared distances below this may have lost precision to underflow (d >= 3; for d <= 2 |complex| is
# exact): those distances are recomputed scaled by the largest coordinate difference
_TINY = 1e-290
_WINDOW = 3  # half-width W of the index window of exact candidates
_STRIDE = 12  # first search: one time step in this many represents the others
_DENSE = 20_000  # full searches of f points with f * N up to this are dense, larger ones a k-d tree
_REFRESH = 1_000_000  # start afresh after this many calls (keeps the bounds' rounding errors bounded)


class NearestNodes:
    """Stateful exact nearest-node assignment of the fixed data ``G`` (M, d)."""

    def __init__(self, G: np.ndarray, window: int = _WINDOW) -> None:
        G = np.array(G, dtype=float, order="C")  # a private copy
        if G.ndim != 2 or G.shape[1] < 1:
            raise ValueError(f"data must be an (M, d) array with d >= 1, got shape {G.shape}")
        if not np.isfinite(G).all():
            raise ValueError("data must be finite")
        self.G = G
        self.M, self.d = G.shape
        self.W = int(window)
        if self.W < 1:
            raise ValueError("window must be at least 1")
        self.K = 2 * self.W + 1
        self._offs = np.arange(self.K)[:, None]
        self._rel = self._offs - self.W  # window offsets -W .. W
        self._rel3 = np.arange(-1, 2)[:, None]
        self._g: np.ndarray | None
        if self.d == 2:
            self._g = G.view(complex)[:, 0]
        elif self.d == 1:
            self._g = G[:, 0]
        else:
            self._g = None
            self._cols = [np.ascontiguousarray(G[:, k]) for k in range(self.d)]
        self._rows = np.arange(self.M)
        self.queried = 0  # points searched in full over the lifetime (for diagnostics)
        self._shape: tuple[int, ...] | None = None  # shape of the nodes of the last call (None: start afresh)
        self._calls = 0
        self._reps: np.ndarray | None = None
        self._tree_cache: cKDTree | None = None

    # -- geometry ----------------------------------------------------------------------------------
    def _buffers(self, N: int) -> None:
        """per node count: two node buffers padded with W rows of inf on each side (used
        alternately), their views and the work arrays of the bound updates."""
        W, d = self.W, self.d
        shape = (N + 2 * W, d) if d <= 2 else (d, N + 2 * W)
        bufs = (np.full(shape, _INF), np.full(shape, _INF))
        if d == 2:
            views = tuple(b.view(complex)[:, 0] for b in bufs)  # padded nodes as used by _dist
        elif d == 1:
            views = tuple(b[:, 0] for b in bufs)
        else:
            views = bufs
        self._views = views
        # the (N, d) nodes, and the unpadded part of the views (for the node movements)
        self._inners = tuple(b[W : W + N] if d <= 2 else b[:, W : W + N].T for b in bufs)
        self._moving = tuple(v[W : W + N] if d <= 2 else v[:, W : W + N] for v in views)
        self._cur = 0
        self._dp = np.zeros(N + 4 * W)  # padded node movements
        self._DR = np.empty((2, N + 2 * W))  # bound decrements by padded anchor index

    def _dist(self, Yp: np.ndarray, idx: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """exact distances of the data rows (all, or ``rows``, along the last axis of idx) to the
        padded nodes idx (inf for the padding)."""
        # in-place arithmetic throughout: numpy's elision of large temporaries is slow here
        if self._g is not None:
            t = Yp.take(idx)
            t -= self._g if rows is None else self._g.take(rows)
            return np.abs(t)
        acc: np.ndarray | None = None
        for gk, yk in zip(self._cols, Yp):
            t = yk.take(idx)
            t -= gk if rows is None else gk.take(rows)
            t *= t
            if acc is None:
                acc = t
            else:
                acc += t
        assert acc is not None, "d >= 3 here (d <= 2 goes through _g)"
        small = acc < _TINY
        if small.any():
            # squares this small have lost precision (or vanished)
            at = idx[small]
            r = np.broadcast_to(self._rows if rows is None else rows, idx.shape)[small]
            diffs = np.stack([yk.take(at) - gk.take(r) for gk, yk in zip(self._cols, Yp)])
            out = np.sqrt(acc, out=acc)
            out[small] = scaled_norms(diffs, axis=0)
            return out
        return np.sqrt(acc, out=acc)

    # -- full searches -----------------------------------------------------------------------------
    def _tree(self, Y: np.ndarray) -> cKDTree:
        if self._tree_cache is None:
            self._tree_cache = cKDTree(Y)
        return self._tree_cache

    @overload
    def _kd(
        self, Y: np.ndarray, rows: np.ndarray, pts: np.ndarray | None = None, mid: Literal[False] = False
    ) -> tuple[np.ndarray, np.ndarray, None]: ...

    @overload
    def _kd(
        self, Y: np.ndarray, rows: np.ndarray, pts: np.ndarray | None, mid: Literal[True]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def _kd(
        self, Y: np.ndarray, rows: np.ndarray, pts: np.ndarray | None = None, mid: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """k-d tree: nearest node of the rows and a (deflated) lower bound on the distance to the nodes
        outside its window (with ``mid``, also one on the nodes at offsets 2 .. W from it)."""
        N, W = Y.shape[0], self.W
        k = min(self.K + 1, N)
        self.queried += rows.size
        if k == 1:
            return np.zeros(rows.size, dtype=np.intp), np.full(rows.size, _INF), np.full(rows.size, _INF)
        dd, ii = self._tree(Y).query(self.G[rows] if pts is None else pts, k=k)
        dd, ii = np.ascontiguousarray(dd.T), np.ascontiguousarray(ii.T)
        a = ii[0]
        off = np.abs(ii - a)
        # the k nearest hold at least one node outside the window (or all N nodes): the nearest of
        # those bounds every node outside the window
        far = np.where(off > W, dd, _INF).min(0)
        far *= _DEFLATE
        if not mid:
            return a, far, None
        # a node not returned is at least as far as the k-th
        near = np.where((off > 1) & (off <= W), dd, dd[-1]).min(0)
        near *= _DEFLATE
        return a, far, near

    def _full(self, Y: np.ndarray, Yp: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """exact search of the rows: nearest node a, (K, f) exact window distances around a and the
        (deflated) bound on the nodes outside the window."""
        N, W, f = Y.shape[0], self.W, rows.size
        if f * N <= _DENSE:
            self.queried += f
            every = np.broadcast_to(np.arange(N + 2 * W)[:, None], (N + 2 * W, f))
            D = self._dist(Yp, every, rows)  # (N + 2W, f)
            a = D[W : W + N].argmin(0)
            idx = a + self._offs
            cols = np.arange(f)
            Dw = D[idx, cols]
            D[idx, cols] = _INF
            far = D.min(0)
            far *= _DEFLATE
            return a, Dw, far
        a, far, _ = self._kd(Y, rows)
        return a, self._dist(Yp, a + self._offs, rows), far

    def _bounds_full(self, Dw: np.ndarray, far: np.ndarray) -> np.ndarray:
        """(2, f) bounds from the exact window distances around the nearest node (row W)."""
        W = self.W
        B = np.empty((2, Dw.shape[1]))
        np.minimum(Dw[:W].min(0), Dw[W + 1 :].min(0), out=B[0])
        B[0] *= _DEFLATE
        B[1] = far
        return B

    def _recentre(self, D: np.ndarray, am: np.ndarray, far: np.ndarray) -> np.ndarray:
        """(2, f) bounds after moving the window centre to row am of the exact window distances D
        (K, f); far bounds the nodes outside the old window. D is overwritten."""
        W = self.W
        f = am.size
        B = np.empty((2, f))
        B[1] = far
        sh = (am != W).nonzero()[0]
        if sh.size:
            # nodes leaving the window join the far set
            leave = np.where(np.abs(self._offs - am.take(sh)) > W, D[:, sh], _INF).min(0)
            leave *= _DEFLATE
            B[1, sh] = np.minimum(far.take(sh), leave)
        D[am, np.arange(f)] = _INF
        near = D.min(0, out=B[0])
        near *= _DEFLATE
        # nodes entering the window unmeasured stay bounded by far (far shrinks by the largest
        # movement of any node, so it keeps bounding them); near covers the measured ones
        return B

    # -- first call ----------------------------------------------------------------------------------
    def _representatives(self) -> np.ndarray:
        """Representative rows for the first search (see :func:`representatives`); returns them."""
        reps, self._rep_of, self._rep_e = representatives(self.G)
        self._reps, self._rep_pts = reps, self.G[reps]
        return reps

    def _start(self, Y: np.ndarray, Yp: np.ndarray) -> None:
        """the first search (or one after a change of N): nearest nodes, anchors and bounds."""
        M, N, W = self.M, Y.shape[0], self.W
        if M == 0:
            self.p, self.c = np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
            self.u, self.B = np.zeros(0), np.zeros((2, 0))
            return
        if M >= 4 * _STRIDE and N > self.K:
            reps = self._reps if self._reps is not None else self._representatives()
            if reps.size * N <= _DENSE:
                ra, Dw, rfar = self._full(Y, Yp, reps)
                if W > 1:
                    rmid = np.minimum(Dw[: W - 1].min(0), Dw[W + 2 :].min(0))
                    rmid *= _DEFLATE
                else:
                    rmid = np.full(ra.size, _INF)
            else:
                ra, rfar, rmid = self._kd(Y, reps, self._rep_pts, mid=True)
            # the window of each row is anchored at its representative's nearest node c; the row's
            # nearest node is searched among c - 1, c, c + 1 and certified by the representative's
            # bounds on the other nodes: ||g - y|| >= ||g_rep - y|| - ||g - g_rep||
            c = ra.take(self._rep_of)
            c += W
            e = self._rep_e
            far = rfar.take(self._rep_of)
            far -= e
            mid = rmid.take(self._rep_of)
            mid -= e
            d0, d1, d2 = self._dist(Yp, c + self._rel3)
            # smallest and second smallest of three, and where the smallest is
            lo, hi = np.minimum(d0, d1), np.maximum(d0, d1)
            p = (d1 < d0).view(np.int8).astype(np.intp)
            p[d2 < lo] = 2
            u = np.minimum(lo, d2)
            B = np.empty((2, M))
            near = np.minimum(hi, d2, out=B[0])
            np.maximum(near, lo, out=near)
            near *= _DEFLATE
            np.minimum(near, mid, out=near)
            B[1] = far
            bad = (u >= np.minimum(far, mid)).nonzero()[0]
            p += c
            p -= 1
            if bad.size:
                fa, fD, ffar = self._full(Y, Yp, bad)
                fa += W
                p[bad] = fa
                c[bad] = fa
                u[bad] = fD[W]
                B[:, bad] = self._bounds_full(fD, ffar)
        else:
            a, Dw, far = self._full(Y, Yp, self._rows)
            p = a + W
            c = p.copy()
            u = Dw[W].copy()
            B = self._bounds_full(Dw, far)
        self.p, self.c, self.u, self.B = p, c, u, B

    # -- the E-step ----------------------------------------------------------------------------------
    def __call__(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Assignment (M,) and exact distance (M,) of each data point to its nearest node of Y (N, d)."""
        Y = np.asarray(Y, dtype=float)
        if Y.ndim != 2 or Y.shape[1] != self.d or Y.shape[0] < 1:
            raise ValueError(f"nodes must be an (N, {self.d}) array with N >= 1, got shape {Y.shape}")
        N, W = Y.shape[0], self.W
        restart = self._shape != Y.shape or self._calls >= _REFRESH
        if restart:
            self._buffers(N)
        old = self._cur
        self._cur = cur = old ^ 1
        inner = self._inners[cur]
        inner[...] = Y
        Yp = self._views[cur]
        self._tree_cache = None
        if restart:
            if not np.isfinite(inner).all():
                self._shape = None
                raise ValueError("nodes must be finite")
            self._shape, self._calls = Y.shape, 0
            self._start(inner, Yp)
            return self.p - W, self.u.copy()
        self._calls += 1

        # movement of every node, exact for d <= 2
        if self.d <= 2:
            delta = np.abs(self._moving[cur] - self._moving[old])
        else:
            diff = self._moving[cur] - self._moving[old]
            sq = diff * diff
            delta = np.sqrt(sq.sum(0))
            # squares can underflow: sqrt(d) * max |diff| is an upper bound
            tiny = ((delta < 1e-140) & (diff != 0).any(0)).nonzero()[0]
            if tiny.size:
                delta[tiny] = np.abs(diff[:, tiny]).max(0) * np.sqrt(self.d)
        top = delta.max()
        if not top <= 1e300:  # inf or nan: non-finite nodes, or an overflowing jump
            self._shape = None  # start afresh next time (or now, if the nodes are finite)
            if not np.isfinite(inner).all():
                raise ValueError("nodes must be finite")
            return self(Y)
        if top == 0.0:
            return self.p - W, self.u.copy()
        nm = np.count_nonzero(delta)

        # shrink the bounds: near by the largest movement in the window, far by the largest of all
        # (inflated against rounding); DR is indexed by the padded node index
        dp, DR = self._dp, self._DR
        np.multiply(delta, _INFLATE, out=dp[2 * W : 2 * W + N])
        span, win = 1, dp  # win[i] = max dp[i .. i + span - 1]
        while 2 * span <= self.K:
            win = np.maximum(win[:-span], win[span:])
            span *= 2
        np.maximum(win[: N + 2 * W], win[self.K - span : self.K - span + N + 2 * W], out=DR[0])
        DR[1] = top * _INFLATE
        p, c, u, B = self.p, self.c, self.u, self.B
        B -= DR.take(c, axis=1)

        # exact distance to the assigned node
        if 4 * nm > N:
            u = self._dist(Yp, p)
        else:
            mv = (delta != 0).take(p - W).nonzero()[0]
            if mv.size:
                u[mv] = self._dist(Yp, p.take(mv), mv)

        fail = (u >= np.minimum(B[0], B[1])).nonzero()[0]
        if fail.size:
            # exact search of the window of the anchor, certified by the far bound
            f = fail.size
            cF = c.take(fail)
            D = self._dist(Yp, cF + self._rel, fail)
            am = D.argmin(0)
            best = D.min(0)
            farF = B[1].take(fail)
            bad = (best >= farF).nonzero()[0]
            pF = cF + am
            pF -= W
            p[fail] = pF
            u[fail] = best
            edge = (np.abs(am - W) >= W).nonzero()[0]
            if edge.size:
                # the nearest node reached the edge of the window: re-centre the window on it
                fe = fail.take(edge)
                B[:, fe] = self._recentre(D[:, edge], am.take(edge), farF.take(edge))
                c[fe] = pF.take(edge)
            D[am, np.arange(f)] = _INF
            near = D.min(0)
            near *= _DEFLATE
            if edge.size:
                near[edge] = B[0].take(fe)
            B[0, fail] = near
            if bad.size:
                fb = fail.take(bad)
                fa, fD, ffar = self._full(inner, Yp, fb)
                fa += W
                p[fb] = fa
                c[fb] = fa
                u[fb] = fD[W]
                B[:, fb] = self._bounds_full(fD, ffar)
        self.u = u
        return p - W, u.copy()


def representatives(G: np.ndarray, stride: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Representative rows of the data G (M, d) for the first search: (reps, rep_of, rep_e).

    The rows are taken as m interleaved time series (m found as the lag 1..16 between the most similar
    rows: several demonstrations are stacked that way); the rows of every ``stride``-th time step
    (default _STRIDE) represent the rows of their series at the time steps around it. reps: the
    representative rows; rep_of (M,): index into reps of each row's representative; rep_e (M,):
    ||g_j - g_rep(j)||, inflated against rounding."""
    G = np.asarray(G, dtype=float)
    M, s = G.shape[0], stride or _STRIDE
    rows = np.arange(M)

    d = G.shape[1]
    if d <= 2:
        g = np.ascontiguousarray(G).view(complex)[:, 0] if d == 2 else G[:, 0]

        def rowdist(i: np.ndarray, j: np.ndarray) -> np.ndarray:  # |complex| is hypot: no overflow or underflow
            t = g.take(j)
            t -= g.take(i)
            return np.abs(t)
    else:

        def rowdist(i: np.ndarray, j: np.ndarray) -> np.ndarray:
            return scaled_norms(G[j] - G[i])

    probe = np.arange(0, M - 16, max(1, (M - 16) // 64))
    lags = np.arange(1, 17)[:, None]
    score = rowdist(probe, probe + lags).sum(1) if probe.size else np.zeros(16)
    m = int(np.flatnonzero(score <= 1.5 * score.min())[0]) + 1
    if m == 1:
        reps = np.arange(0, M, s)
        rep_of = rows + s // 2
        rep_of //= s
        np.minimum(rep_of, reps.size - 1, out=rep_of)
        rep = rep_of * s
    else:
        t, r = np.divmod(rows, m)
        rep = t + s // 2
        rep //= s
        rep *= s * m
        rep += r
        late = rep >= M
        rep[late] = (t[late] // s) * (s * m) + r[late]
        reps = np.flatnonzero((t % s) == 0)
        inv = np.zeros(M, dtype=np.intp)
        inv[reps] = np.arange(reps.size)
        rep_of = inv.take(rep)
    rep_e = rowdist(rows, rep)
    rep_e *= _INFLATE
    return reps, rep_of, rep_e
