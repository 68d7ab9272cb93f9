"""Tests written for the mutants of elmap_cvx/core/compiled.py (issue 18, tests/MUTANTS.md): each kernel called
directly against brute-force loops written here (the kernels run compiled in the ordinary suite and as Python
under ``make mutants MUTANTS_MODULE=compiled``, where tests/mutants/undecorate.py strips their decorators),
the state CompiledNearestNodes keeps between calls checked against its definition (exact distances, valid
bounds, the count of full searches), the wrappers' messages, ``_njit``'s options and what ``warm_up``
compiles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elmap_cvx.core import compiled as C

DEFLATE = 1.0 - 1e-9
INFLATE = 1.0 + 1e-9
needs_numba = pytest.mark.skipif(not C.AVAILABLE, reason="numba not installed")


def _sq(a: np.ndarray, b: np.ndarray) -> float:
    """squared distance, one coordinate at a time."""
    return float(sum((float(x) - float(y)) ** 2 for x, y in zip(a, b)))


def _window_of(i: int, N: int, W: int) -> range:
    """the index window i - W .. i + W clipped to the nodes."""
    return range(max(0, i - W), min(N - 1, i + W) + 1)


def _brute_bounds(G: np.ndarray, j: int, Y: np.ndarray, W: int) -> tuple[int, float, float, float]:
    """nearest node of row j (first of ties), its distance, and the exact minima over its window and outside."""
    d = [math.dist(G[j], Y[i]) for i in range(len(Y))]
    arg = int(np.argmin(d))
    win = set(_window_of(arg, len(Y), W))
    near = min((d[i] for i in win if i != arg), default=math.inf)
    far = min((d[i] for i in range(len(Y)) if i not in win), default=math.inf)
    return arg, d[arg], near, far


@pytest.mark.parametrize("d", [1, 2, 3, 4, 5])
def test_squared_and_scaled_distances_by_hand(d):
    rng = np.random.default_rng(d)
    G, Y = rng.normal(size=(4, d)), rng.normal(size=(3, d))
    for j in range(4):
        for i in range(3):
            assert C._sqdist(G, j, Y, i) == pytest.approx(_sq(G[j], Y[i]), rel=1e-14, abs=0.0)
            assert C._scaled_dist(G, j, Y, i) == pytest.approx(math.dist(G[j], Y[i]), rel=1e-14, abs=0.0)
            assert C._scaled_dist_call(G, j, Y, i) == pytest.approx(math.dist(G[j], Y[i]), rel=1e-14, abs=0.0)
    tiny = 1e-170  # squares underflow to 0: only the scaled distance is right
    Gt, Yt = G * tiny, Y * tiny
    for j in range(4):
        for i in range(3):
            assert C._scaled_dist(Gt, j, Yt, i) == pytest.approx(math.dist(Gt[j], Yt[i]), rel=1e-14, abs=0.0)
    assert C._scaled_dist(G, 0, G, 0) == 0.0
    assert C._scaled_dist(G, 0, -G, 0) == pytest.approx(2.0 * math.dist(G[0], 0 * G[0]), rel=1e-14, abs=0.0)
    # one coordinate dominating: the largest |t_k| is found whichever coordinate holds it
    for k in range(d):
        A, B = np.zeros((1, d)), np.zeros((1, d))
        A[0, k] = -3e-200
        B[0, (k + 1) % d] = 1e-200 if d > 1 else 0.0
        assert C._scaled_dist(A, 0, B, 0) == pytest.approx(math.dist(A[0], B[0]), rel=1e-14, abs=0.0)


def test_inexact_squares():
    a = np.array([[0.0, 0.0]])
    assert not C._inexact(a, 0, a, 0, 0.0)  # coinciding points: an exact 0
    b = np.array([[1e-170, 0.0]])  # its square underflows to 0
    assert C._inexact(a, 0, b, 0, 0.0)
    assert C._inexact(b, 0, a, 0, 0.0)
    c = np.array([[0.0, 1e-170]])  # only the last coordinate differs
    assert C._inexact(a, 0, c, 0, 0.0)
    assert C._inexact(a, 0, a, 0, 1e-300)  # below _TINY: may be wrong
    assert C._inexact(a, 0, a, 0, C._TINY * 0.999)
    assert not C._inexact(a, 0, b, 0, C._TINY)  # at _TINY: exact enough
    assert not C._inexact(a, 0, b, 0, 1.0)
    assert C._TINY == 1e-290 and C._SQRT_TINY == 1e-145 and C._SAFE == 1e100 and C._REFRESH == 1_000_000


@pytest.mark.parametrize("seed", range(6))
def test_nearest_and_bounds_by_brute_force(seed):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(1, 12))
    buf = np.concatenate([rng.integers(0, 5, N).astype(float), [-1.0, -2.0]])  # ties; entries past N not read
    for W in (1, 2, 3, N + 2):
        arg, best, near, far = C._nearest_and_bounds(buf, N, W)
        vals = buf[:N]
        a = int(np.argmin(vals))
        win = set(_window_of(a, N, W))
        assert (arg, best) == (a, vals[a])
        assert near == min((vals[i] for i in win if i != a), default=math.inf)
        assert far == min((vals[i] for i in range(N) if i not in win), default=math.inf)


def test_nearest_and_bounds_at_the_ends():
    # the minimum at each end, every other value distinct: each bound is one known entry
    buf = np.array([0.0, 5.0, 4.0, 3.0, 2.0, 1.0, 9.0])
    assert C._nearest_and_bounds(buf, 6, 1) == (0, 0.0, 5.0, 1.0)
    assert C._nearest_and_bounds(buf, 6, 4) == (0, 0.0, 2.0, 1.0)
    buf = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 0.0])
    assert C._nearest_and_bounds(buf, 6, 1) == (5, 0.0, 5.0, 1.0)
    assert C._nearest_and_bounds(buf, 6, 4) == (5, 0.0, 2.0, 1.0)
    buf = np.array([1.0, 2.0, 0.0, 2.5, 0.5])
    assert C._nearest_and_bounds(buf, 5, 1) == (2, 0.0, 2.0, 0.5)


def _state(M: int) -> tuple[np.ndarray, ...]:
    return np.zeros(M, dtype=np.intp), np.zeros(M), np.zeros(M), np.zeros(M)


@pytest.mark.parametrize(("d", "scale"), [(1, 1.0), (2, 1.0), (3, 1.0), (4, 1.0), (2, 1e-160), (3, 1e-200)])
def test_full_search_by_brute_force(d, scale):
    rng = np.random.default_rng(d)
    M, N, W = 15, 9, 2
    G, Y = rng.normal(size=(M, d)) * scale, rng.normal(size=(N, d)) * scale
    G[3] = Y[4]  # a point on a node
    p, u, ln, lf = _state(M)
    buf = np.empty(N)
    for j in range(M):
        C._full(G, j, Y, W, p, u, ln, lf, buf)
        arg, best, near, far = _brute_bounds(G, j, Y, W)
        assert p[j] == arg
        assert u[j] == pytest.approx(best, rel=1e-14, abs=0.0)
        assert ln[j] == pytest.approx(near * DEFLATE, rel=1e-13, abs=0.0)
        assert lf[j] == pytest.approx(far * DEFLATE, rel=1e-13, abs=0.0)
        assert ln[j] <= near and lf[j] <= far


def test_full_search_with_one_tiny_distance_among_ordinary_ones():
    # one node within 1e-150 of the point (its square underflows), the others at distance ~1
    G = np.array([[0.0, 0.0]])
    Y = np.array([[1.0, 0.0], [3e-150, 4e-150], [0.0, 2.0], [5.0, 5.0]])
    p, u, ln, lf = _state(1)
    C._full(G, 0, Y, 1, p, u, ln, lf, np.empty(4))
    assert p[0] == 1
    assert u[0] == pytest.approx(5e-150, rel=1e-14, abs=0.0)
    assert ln[0] == pytest.approx(1.0 * DEFLATE, rel=1e-13, abs=0.0)
    assert lf[0] == pytest.approx(math.sqrt(50.0) * DEFLATE, rel=1e-13, abs=0.0)


def _window_expected(G, j, Y, W, anchor, far):
    """what the window search must give: None if its best node cannot be certified, else (p, u, ln, lf)."""
    N = len(Y)
    old = list(_window_of(anchor, N, W))
    d = [math.dist(G[j], Y[i]) for i in range(N)]
    arg = min(old, key=lambda i: (d[i], i))
    if not d[arg] < far:
        return None
    new = set(_window_of(arg, N, W))
    near = min((d[i] for i in new if i != arg), default=math.inf)
    leave = min((d[i] for i in old if i not in new), default=math.inf)
    return arg, d[arg], near * DEFLATE, min(far, leave * DEFLATE)


@pytest.mark.parametrize("seed", range(8))
def test_window_search_by_brute_force(seed):
    rng = np.random.default_rng(seed)
    M, N = 6, 14
    W = int(rng.integers(1, 4))
    # nodes along a line, points near it: the window's best is often a node away from the anchor
    Y = np.column_stack([np.arange(N, dtype=float), rng.normal(0, 0.3, N)])
    G = np.column_stack([rng.uniform(0, N - 1, M), rng.normal(0, 0.5, M)])
    for j in range(M):
        for anchor in (0, int(rng.integers(0, N)), N - 1):
            dists = sorted(math.dist(G[j], y) for y in Y)
            for far in (math.inf, dists[1] + 1e-3, dists[0] * 0.5, 0.0):
                p, u, ln, lf = (a + 7 for a in _state(M))
                before = [a.copy() for a in (p, u, ln, lf)]
                ok = C._window(G, j, Y, W, anchor, far, p, u, ln, lf, np.empty(N))
                exp = _window_expected(G, j, Y, W, anchor, far)
                assert ok == (exp is not None)
                if exp is None:
                    for a, b in zip((p, u, ln, lf), before):
                        np.testing.assert_array_equal(a, b)  # nothing written
                    continue
                assert p[j] == exp[0]
                assert u[j] == pytest.approx(exp[1], rel=1e-14, abs=0.0)
                assert ln[j] == pytest.approx(exp[2], rel=1e-13, abs=0.0)
                assert lf[j] == pytest.approx(exp[3], rel=1e-13, abs=0.0)
                others = [i for i in range(M) if i != j]
                np.testing.assert_array_equal(p[others], before[0][others])


def test_window_search_refuses_squares_that_underflowed():
    G = np.array([[0.0, 0.0]])
    Y = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [1e-170, 0.0], [9.0, 0.0]])
    p, u, ln, lf = _state(1)
    # the tiny node inside the anchor's window, and (second call) only entering the moved window
    assert not C._window(G, 0, Y, 1, 2, math.inf, p, u, ln, lf, np.empty(5))
    Y2 = np.array([[1.0, 0.0], [0.5, 0.0], [1e-170, 0.0], [3.0, 0.0], [9.0, 0.0]])
    assert not C._window(G, 0, Y2, 1, 0, math.inf, p, u, ln, lf, np.empty(5))
    assert p[0] == 0 and u[0] == 0.0  # nothing written
    # an exact 0 (the point on a node) is fine
    Y3 = np.array([[1.0, 0.0], [0.0, 0.0], [3.0, 0.0]])
    assert C._window(G, 0, Y3, 1, 0, math.inf, p, u, ln, lf, np.empty(3))
    assert (p[0], u[0]) == (1, 0.0)


def _searched(G, Y, W):
    """the state after a full search of every row."""
    p, u, ln, lf = _state(len(G))
    for j in range(len(G)):
        C._full(G, j, Y, W, p, u, ln, lf, np.empty(len(Y)))
    return p, u, ln, lf


def _line_problem(rng, M, N, d=2):
    """nodes along a line with noise, points near it (a time series)."""
    Y = np.column_stack([np.arange(N, dtype=float)] + [rng.normal(0, 0.3, N) for _ in range(d - 1)])
    t = np.sort(rng.uniform(0, N - 1, M))
    G = np.column_stack([t] + [rng.normal(0, 0.5, M) for _ in range(d - 1)])
    return G, Y


def _check_searched(j, G, Y, W, p, u, ln, lf):
    arg, best, near, far = _brute_bounds(G, j, Y, W)
    assert p[j] == arg
    assert u[j] == pytest.approx(best, rel=1e-14, abs=0.0)
    assert ln[j] == pytest.approx(near * DEFLATE, rel=1e-13, abs=0.0)
    assert lf[j] == pytest.approx(far * DEFLATE, rel=1e-13, abs=0.0)


def test_update_by_brute_force():
    taken = {"stay": 0, "window": 0, "full": 0}
    for seed in range(12):
        rng = np.random.default_rng(seed)
        M, N, W = 40, 12, int(rng.integers(1, 4))
        G, Y = _line_problem(rng, M, N)
        p, u, ln, lf = _searched(G, Y, W)
        p0, ln0, lf0 = p.copy(), ln.copy(), lf.copy()
        step = rng.normal(0, [0.01, 0.1, 0.5, 2.0][seed % 4], Y.shape)
        step[rng.random(N) < 0.3] = 0.0  # some nodes stay
        Y2 = Y + step
        delta, dwin = np.empty(N), np.empty(N)
        full = C._update(G, Y2, Y, W, p, u, ln, lf, np.empty(N), delta, dwin)
        mv = [math.dist(Y2[i], Y[i]) * INFLATE for i in range(N)]
        np.testing.assert_allclose(delta, mv, rtol=1e-13, atol=0.0)
        top = max(mv)
        win_mv = [max(mv[k] for k in _window_of(i, N, W)) for i in range(N)]
        np.testing.assert_allclose(dwin, win_mv, rtol=1e-13, atol=0.0)
        expected_full = 0
        for j in range(M):
            lnj, lfj = ln0[j] - win_mv[p0[j]], lf0[j] - top
            uj = math.dist(G[j], Y2[p0[j]])
            if uj < lnj and uj < lfj:
                taken["stay"] += 1
                assert p[j] == p0[j]
                assert u[j] == pytest.approx(uj, rel=1e-14, abs=0.0)
                assert ln[j] == pytest.approx(lnj, rel=1e-12, abs=1e-14)
                assert lf[j] == pytest.approx(lfj, rel=1e-12, abs=1e-14)
                continue
            exp = _window_expected(G, j, Y2, W, p0[j], lfj)
            if exp is None:
                taken["full"] += 1
                expected_full += 1
                _check_searched(j, G, Y2, W, p, u, ln, lf)
                continue
            taken["window"] += 1
            assert p[j] == exp[0]
            assert u[j] == pytest.approx(exp[1], rel=1e-14, abs=0.0)
            assert ln[j] == pytest.approx(exp[2], rel=1e-13, abs=0.0)
            assert lf[j] == pytest.approx(exp[3], rel=1e-12, abs=1e-14)
        assert full == expected_full
    assert min(taken.values()) > 0, taken


def test_update_with_movements_too_small_to_square_or_too_large():
    rng = np.random.default_rng(3)
    G, Y = _line_problem(rng, 10, 6, d=3)
    Y[2] = 0.0
    p, u, ln, lf = _searched(G, Y, 1)
    Y2 = Y.copy()
    Y2[2] = [1e-170, -2e-170, 2e-170]  # squares underflow to 0: the bound sqrt(d) max|t| is used
    delta, dwin = np.empty(6), np.empty(6)
    assert C._update(G, Y2, Y, 1, p, u, ln, lf, np.empty(6), delta, dwin) == 0
    true = 3e-170
    assert true <= delta[2] <= math.sqrt(3) * 2e-170 * INFLATE * (1 + 1e-14)
    assert delta[2] == pytest.approx(math.sqrt(3) * 2e-170 * INFLATE, rel=1e-14, abs=0.0)
    assert delta[1] == 0.0 and dwin[1] == delta[2] and dwin[4] == 0.0
    # no movement at all: nothing is searched and the bounds stay
    ln0, lf0 = ln.copy(), lf.copy()
    assert C._update(G, Y, Y, 1, p, u, ln, lf, np.empty(6), delta, dwin) == 0
    np.testing.assert_array_equal(ln, ln0)
    np.testing.assert_array_equal(lf, lf0)
    # a movement beyond 1e300 (or not finite): -1, the caller starts afresh
    for bad in (2e300, np.inf, np.nan):
        Y3 = Y.copy()
        Y3[0, 0] = bad
        assert C._update(G, Y3, Y, 1, p, u, ln, lf, np.empty(6), delta, dwin) == -1
    Y3 = Y.copy()
    Y3[5, 1] += 1e150  # large, its square finite: searched
    assert C._update(G, Y3, Y, 1, *_searched(G, Y, 1), np.empty(6), delta, dwin) >= 0


def test_update_searches_again_a_point_whose_node_came_too_close_to_square():
    G = np.array([[0.0, 0.0], [5.0, 0.0]])
    Y = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    p, u, ln, lf = _searched(G, Y, 1)
    Y2 = Y.copy()
    Y2[0] = [1e-170, 0.0]  # the nearest node moves onto the point but not exactly
    full = C._update(G, Y2, Y, 1, p, u, ln, lf, np.empty(4), np.empty(4), np.empty(4))
    assert full == 1  # row 0 searched again in full (scaled distances); row 1 stays
    assert p[0] == 0 and u[0] == pytest.approx(1e-170, rel=1e-14, abs=0.0)
    assert ln[0] == pytest.approx(2.0 * DEFLATE, rel=1e-13, abs=0.0)
    assert lf[0] == pytest.approx(3.0 * DEFLATE, rel=1e-13, abs=0.0)
    assert p[1] == 3 and u[1] == 1.0


@pytest.mark.parametrize("seed", range(4))
def test_first_search_by_brute_force(seed):
    from elmap_cvx.core._estep_numpy import representatives

    rng = np.random.default_rng(seed)
    M, N, W = 120, 15, 2
    G, Y = _line_problem(rng, M, N)
    if seed % 2:
        G[rng.integers(0, M, 6)] += rng.normal(0, 4.0, (6, 2))  # a few outliers: their windows fail
    reps, rep_of, rep_e = representatives(G)
    is_rep = np.zeros(M, dtype=np.bool_)
    is_rep[reps] = True
    rep_row = reps[rep_of]
    p, u, ln, lf = _state(M)
    full = C._start(G, Y, W, rep_row, rep_e, is_rep, p, u, ln, lf, np.empty(N))
    ref_p, _, _, ref_lf = _searched(G, Y, W)
    expected_full, windows = int(is_rep.sum()), 0
    for j in range(M):
        if is_rep[j]:
            _check_searched(j, G, Y, W, p, u, ln, lf)
            continue
        r = rep_row[j]
        exp = _window_expected(G, j, Y, W, ref_p[r], ref_lf[r] - rep_e[j])
        if exp is None:
            expected_full += 1
            _check_searched(j, G, Y, W, p, u, ln, lf)
            continue
        windows += 1
        assert p[j] == exp[0]
        assert u[j] == pytest.approx(exp[1], rel=1e-14, abs=0.0)
        assert ln[j] == pytest.approx(exp[2], rel=1e-13, abs=0.0)
        assert lf[j] == pytest.approx(exp[3], rel=1e-12, abs=1e-14)
    assert full == expected_full
    assert windows > 0 and 0 < int(is_rep.sum()) < M


def test_cluster_sums_by_loops_and_messages():
    rng = np.random.default_rng(1)
    G, w = rng.normal(size=(30, 3)), rng.uniform(0.1, 2.0, 30)
    a = rng.integers(0, 7, 30).astype(np.int32)
    V, S = C.cluster_sums(G, w, a, 7)
    for i in range(7):
        assert V[i] == pytest.approx(sum(w[j] for j in range(30) if a[j] == i), rel=1e-14, abs=0.0)
        for k in range(3):
            assert S[i, k] == pytest.approx(sum(w[j] * G[j, k] for j in range(30) if a[j] == i), rel=1e-13, abs=1e-15)
    assert V.shape == (7,) and S.shape == (7, 3)
    # integer data and weights, and an unused node at the end
    Vi, Si = C.cluster_sums(np.arange(6).reshape(3, 2), np.array([1, 2, 3]), np.array([0, 0, 1]), 3)
    np.testing.assert_array_equal(Vi, [3.0, 3.0, 0.0])
    np.testing.assert_array_equal(Si, [[0.0 + 2 * 2, 1.0 + 2 * 3], [12.0, 15.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match=r"^cluster_sums: assignment outside 0\.\.6$"):
        C.cluster_sums(G, w, np.full(30, 7), 7)
    with pytest.raises(ValueError, match=r"^cluster_sums: assignment outside 0\.\.6$"):
        C.cluster_sums(G, w, np.full(30, -1), 7)
    msg = (
        r"^cluster_sums: G \(M, d\), w \(M,\) and assignment \(M,\) must match, got shapes \(30, 3\), \(30,\), \(29,\)$"
    )
    with pytest.raises(ValueError, match=msg):
        C.cluster_sums(G, w, a[:29], 7)
    with pytest.raises(ValueError, match=r"must match, got shapes \(30, 3\), \(29,\), \(30,\)$"):
        C.cluster_sums(G, w[:29], a, 7)
    with pytest.raises(ValueError, match=r"must match, got shapes \(30,\), \(30,\), \(30,\)$"):
        C.cluster_sums(G[:, 0], w, a, 7)
    with pytest.raises(
        ValueError, match=r"^cluster_sums: the assignment must hold integer node indices, got dtype float64$"
    ):
        C.cluster_sums(G, w, a + 0.5, 7)


def test_internal_energy_by_loops_and_messages():
    rng = np.random.default_rng(2)
    for N in (1, 2, 3, 6):
        Y = rng.normal(size=(N, 2))
        lam, mu = rng.uniform(0.5, 2, max(N - 1, 0)), rng.uniform(0.5, 2, max(N - 2, 0))
        e = sum(lam[i] * _sq(Y[i + 1], Y[i]) for i in range(N - 1))
        r = sum(mu[i] * _sq(Y[i + 2] - Y[i + 1], Y[i + 1] - Y[i]) for i in range(N - 2))
        assert C.internal_energy(Y, lam, mu) == pytest.approx(e + r, rel=1e-13, abs=0.0)
    assert C.internal_energy(np.array([[1, 2], [3, 5]]), np.array([2]), np.zeros(0)) == 2.0 * 13.0
    msg = r"^internal_energy: nodes \(4, 2\) do not match lam \(2,\) and mu \(2,\)$"
    with pytest.raises(ValueError, match=msg):
        C.internal_energy(np.ones((4, 2)), np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match=r"nodes \(4, 2\) do not match lam \(3,\) and mu \(3,\)$"):
        C.internal_energy(np.ones((4, 2)), np.ones(3), np.ones(3))
    with pytest.raises(ValueError, match=r"nodes \(4,\) do not match lam \(3,\) and mu \(2,\)$"):
        C.internal_energy(np.ones(4), np.ones(3), np.ones(2))


def _frechet_by_recursion(P: np.ndarray, Q: np.ndarray) -> float:
    """Eiter and Mannila's recursion, the whole table."""
    n, m = len(P), len(Q)
    ca = np.full((n, m), math.inf)
    for i in range(n):
        for j in range(m):
            dij = math.dist(P[i], Q[j])
            if i == 0 and j == 0:
                ca[i, j] = dij
            elif i == 0:
                ca[i, j] = max(ca[i, j - 1], dij)
            elif j == 0:
                ca[i, j] = max(ca[i - 1, j], dij)
            else:
                ca[i, j] = max(min(ca[i - 1, j], ca[i - 1, j - 1], ca[i, j - 1]), dij)
    return float(ca[n - 1, m - 1])


@pytest.mark.parametrize("seed", range(5))
def test_frechet_kernel_by_recursion(seed):
    rng = np.random.default_rng(seed)
    n, m, d = int(rng.integers(1, 7)), int(rng.integers(1, 7)), int(rng.integers(1, 4))
    P, Q = rng.normal(size=(n, d)), rng.normal(size=(m, d))
    for scale in (1.0, 1e-160):
        assert C.frechet(P * scale, Q * scale) == pytest.approx(
            _frechet_by_recursion(P * scale, Q * scale), rel=1e-14, abs=0.0
        )
    assert C.frechet(np.round(P * 3).astype(int), np.round(Q * 3).astype(int)) == pytest.approx(
        _frechet_by_recursion(np.round(P * 3), np.round(Q * 3)), rel=1e-14, abs=0.0
    )


def test_frechet_kernel_cases_by_hand():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    Q = np.array([[0.0, 1.0], [2.0, 1.0]])
    assert C.frechet(P, Q) == math.sqrt(2.0)  # the middle point of P against either end of Q
    assert C.frechet(P, P[::-1]) == 2.0
    assert C.frechet(P[:1], Q) == math.sqrt(5.0)
    assert C.frechet(Q, P[:1]) == math.sqrt(5.0)
    # distances whose squares underflow, beside larger ones: the scaled distance replaces the square root
    A, B = np.array([[0.0, 0.0], [3e-170, 4e-170]]), np.array([[0.0, 0.0], [0.0, 0.0]])
    assert C.frechet(A, B) == pytest.approx(5e-170, rel=1e-14, abs=0.0)
    A, B = np.array([[0.0], [3e-170], [1.0]]), np.array([[0.0], [1.0]])
    assert C.frechet(A, B) == pytest.approx(3e-170, rel=1e-14, abs=0.0)
    assert C.frechet(A[:2], B[:1]) == pytest.approx(3e-170, rel=1e-14, abs=0.0)
    msg = (
        r"^frechet: P and Q must be non-empty \(n, d\) and \(m, d\) arrays of the same d >= 1, "
        r"got shapes \(0, 2\) and \(2, 2\)$"
    )
    with pytest.raises(ValueError, match=msg):
        C.frechet(np.ones((0, 2)), Q)
    for A, B in ((np.ones((2, 0)), np.ones((2, 0))), (Q, np.ones((0, 2))), (Q, np.ones((2, 3))), (Q[0], Q)):
        with pytest.raises(ValueError, match=r"^frechet: P and Q must be non-empty"):
            C.frechet(A, B)


def test_range_codes():
    assert C._range_code(np.zeros((2, 3))) == 0
    assert C._range_code(np.array([[9.99e99, -9.99e99]])) == 0
    assert C._range_code(np.array([[1e100]])) == 2
    assert C._range_code(np.array([[0.0], [-1e100]])) == 2
    assert C._range_code(np.array([[1e200, np.nan]])) == 1  # not finite wins over too large
    assert C._range_code(np.array([[np.nan, 1e200]])) == 1
    assert C._range_code(np.array([[1.0, -np.inf]])) == 1
    assert C._range_code(np.zeros((0, 2))) == 0
    assert C._safe(np.array([1.0, 2.0])) and C._safe(np.ones((2, 2, 2))) and C._safe([[1, 2]])
    assert not C._safe(np.array([1.0, np.nan])) and not C._safe(np.array([[1e100]]))
    assert not C._safe(np.ones((2, 2, 2)) * 1e101) and C._safe(np.zeros(0))
    assert C._safe(np.asfortranarray(np.arange(6.0).reshape(2, 3)))


def _brute_nearest(G: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.array([[math.dist(g, y) for y in Y] for g in G])
    return d.argmin(axis=1), d.min(axis=1)


@needs_numba
def test_nearest_nodes_counts_its_full_searches():
    from elmap_cvx.core._estep_numpy import representatives

    rng = np.random.default_rng(7)
    G, Y = _line_problem(rng, 96, 20)
    e = C.CompiledNearestNodes(G, window=2)
    assert (e.W, e.queried, e.M, e.d, e._Y) == (2, 0, 96, 2, None)
    reps, rep_of, rep_e = representatives(G)
    np.testing.assert_array_equal(np.flatnonzero(e._is_rep), np.sort(reps))
    np.testing.assert_array_equal(e._rep_row, reps[rep_of])
    np.testing.assert_array_equal(e._rep_e, rep_e)
    # the same kernels on a state of our own: the object's count is the sum of their returns
    is_rep = np.zeros(96, dtype=np.bool_)
    is_rep[reps] = True
    p, u, ln, lf = _state(96)
    expected = C._start(G, Y, 2, reps[rep_of], rep_e, is_rep, p, u, ln, lf, np.empty(20))
    assert 0 < expected < 96
    Y_old = Y
    for step in range(6):
        a, dist = e(Y)
        ref_a, ref_d = _brute_nearest(G, Y)
        np.testing.assert_array_equal(a, ref_a)
        np.testing.assert_allclose(dist, ref_d, rtol=1e-14, atol=0.0)
        if step:
            expected += C._update(G, Y, Y_old, 2, p, u, ln, lf, np.empty(20), np.empty(20), np.empty(20))
        assert e.queried == expected and e._calls == step
        np.testing.assert_array_equal(e._p, p)
        np.testing.assert_array_equal(e._ln, ln)
        np.testing.assert_array_equal(e._lf, lf)
        Y_old, Y = Y, Y + rng.normal(0, [0.01, 0.3][step % 2], Y.shape)


@needs_numba
@pytest.mark.parametrize(("M", "all_full"), [(47, True), (48, False)])
def test_representatives_from_48_points(M, all_full):
    rng = np.random.default_rng(M)
    G, Y = _line_problem(rng, M, 20)
    e = C.CompiledNearestNodes(G)
    assert e._is_rep.all() == all_full
    e(Y)
    assert (e.queried == M) == all_full


@needs_numba
@pytest.mark.parametrize(("W", "N", "all_full"), [(3, 7, True), (3, 8, False), (1, 3, True), (1, 4, False)])
def test_few_nodes_search_every_row_in_full(W, N, all_full):
    rng = np.random.default_rng(N)
    G, Y = _line_problem(rng, 120, N)
    e = C.CompiledNearestNodes(G, window=W)
    a, _ = e(Y)
    np.testing.assert_array_equal(a, _brute_nearest(G, Y)[0])
    assert (e.queried == 120) == all_full


@needs_numba
def test_nearest_nodes_restarts(monkeypatch):
    rng = np.random.default_rng(11)
    G, Y = _line_problem(rng, 60, 10)
    monkeypatch.setattr(C, "_REFRESH", 2)
    e = C.CompiledNearestNodes(G, window=1)
    fresh_count = None
    for call in range(5):
        Yc = Y + 0.05 * call
        e(Yc)
        f = C.CompiledNearestNodes(G, window=1)
        f(Yc)
        fresh_count = f.queried if fresh_count is None else fresh_count
        assert e._calls == [0, 1, 2, 0, 1][call]
        if call in (0, 3):  # a fresh start: the same state as a new object's
            np.testing.assert_array_equal(e._ln, f._ln)
            np.testing.assert_array_equal(e._lf, f._lf)
    # a new number of nodes starts afresh, and so do nodes beyond the range after an answer from NumPy
    q = e.queried
    Y2 = np.vstack([Y, Y[-1:] + 1.0])
    a, _ = e(Y2)
    np.testing.assert_array_equal(a, _brute_nearest(G, Y2)[0])
    assert e._calls == 0 and e.queried > q
    a, dist = e(Y2 * 1e101)
    np.testing.assert_array_equal(a, _brute_nearest(G, Y2 * 1e101)[0])
    assert e._Y is None
    q = e.queried
    e(Y2)
    g = C.CompiledNearestNodes(G, window=1)
    g(Y2)
    assert e._calls == 0 and e.queried - q == g.queried
    with pytest.raises(ValueError, match=r"^nodes must be finite$"):
        e(np.full((11, 2), np.nan))
    assert e._Y is None
    e(Y2)
    assert e._calls == 0


@needs_numba
def test_nearest_nodes_messages_and_copies(monkeypatch):
    G = np.arange(12.0).reshape(6, 2)
    with pytest.raises(ValueError, match=r"^data must be an \(M, d\) array with d >= 1, got shape \(12,\)$"):
        C.CompiledNearestNodes(G.ravel())
    with pytest.raises(ValueError, match=r"^data must be an \(M, d\) array with d >= 1, got shape \(6, 0\)$"):
        C.CompiledNearestNodes(np.ones((6, 0)))
    with pytest.raises(ValueError, match=r"^data must be finite$"):
        C.CompiledNearestNodes(np.array([[0.0, np.inf]]))
    with pytest.raises(
        ValueError, match=r"^data beyond 1e\+100 in magnitude: use elmap_cvx\.core\.estep\.NearestNodes$"
    ):
        C.CompiledNearestNodes(np.array([[0.0, 1e100]]))
    with pytest.raises(ValueError, match=r"^window must be at least 1$"):
        C.CompiledNearestNodes(G, window=0)
    e = C.CompiledNearestNodes(G, window=1.9)
    assert e.W == 1
    msg = r"^nodes must be an \(N, 2\) array with N >= 1, got shape \(3, 3\)$"
    with pytest.raises(ValueError, match=msg):
        e(np.ones((3, 3)))
    with pytest.raises(ValueError, match=r"got shape \(0, 2\)$"):
        e(np.ones((0, 2)))
    with pytest.raises(ValueError, match=r"got shape \(2,\)$"):
        e(np.ones(2))
    source = G.copy()
    e = C.CompiledNearestNodes(source)
    source[:] = 100.0  # the object keeps its own copy
    Y = G[[0, 5]].copy()
    a, dist = e(Y)
    np.testing.assert_array_equal(a, [0, 0, 0, 1, 1, 1])
    Y[:] = 50.0  # and its own copy of the nodes for the next call's movements
    a2, _ = e(G[[0, 5]])
    np.testing.assert_array_equal(a2, a)
    assert e.queried == 6  # no movement: no search
    a[:] = 9
    dist[:] = -1.0
    a3, d3 = e(G[[0, 5]])
    np.testing.assert_array_equal(a3, [0, 0, 0, 1, 1, 1])
    assert (d3 >= 0).all()
    monkeypatch.setattr(C, "AVAILABLE", False)
    with pytest.raises(ImportError, match=r"^the compiled E-step needs numba \(pip install numba\)$"):
        C.CompiledNearestNodes(G)


def test_njit_options(monkeypatch):
    seen = []

    class FakeNumba:
        @staticmethod
        def njit(**options):
            seen.append(options)
            return lambda f: ("jitted", f)

    def f():
        return None

    monkeypatch.setattr(C, "numba", FakeNumba)
    monkeypatch.setattr(C, "AVAILABLE", True)
    assert C._njit(f) == ("jitted", f)
    assert C._njit(inline="always")(f) == ("jitted", f)
    base = {"cache": True, "nogil": True, "error_model": "numpy"}
    assert seen == [base, dict(base, inline="always")]
    monkeypatch.setattr(C, "AVAILABLE", False)
    assert C._njit(f) is f
    assert C._njit(inline="always")(f) is f


def _warm_up_and_fit_signatures(monkeypatch, kernels):
    """The Numba signatures (``numba.typeof`` of the arguments) with which three fits and a Fréchet distance call
    each of ``kernels`` ((module, attribute) pairs), and those with which warm_up calls them."""
    import numba

    import elmap_cvx as em
    from elmap_cvx import metrics

    calls: dict[str, set] = {name: set() for _, name in kernels}

    def recorder(name, fn):
        def wrapped(*args):
            calls[name].add(tuple(str(numba.typeof(a)) for a in args))
            return fn(*args)

        return wrapped

    for module, name in kernels:
        monkeypatch.setattr(module, name, recorder(name, getattr(module, name)))
    t = np.linspace(0, 1, 300)
    curve = np.column_stack([np.cos(3 * t), np.sin(2 * t)])
    em.fit(curve, n_nodes=40)
    em.fit(curve, n_nodes=40, constraints=[em.Box([-0.5, -0.6], [0.9, 0.8])], solver="active-set")
    em.fit(np.column_stack([curve, t]), n_nodes=30)
    metrics.frechet(curve, curve[::3])
    used = {name: set(sigs) for name, sigs in calls.items()}
    for sigs in calls.values():
        sigs.clear()
    monkeypatch.setattr(C, "_WARM", False)
    assert C.warm_up() is None
    assert C._WARM
    warmed = {name: set(sigs) for name, sigs in calls.items()}
    for sigs in calls.values():
        sigs.clear()
    C.warm_up()  # once per process
    assert not any(calls.values())
    monkeypatch.setattr(C, "_WARM", False)
    monkeypatch.setattr(C, "AVAILABLE", False)
    C.warm_up()
    assert not any(calls.values()) and not C._WARM
    return used, warmed


@needs_numba
def test_warm_up_compiles_what_fits_call(monkeypatch):
    """warm_up calls every top-level kernel of compiled.py, and the residual and active-set kernels, with the
    argument types (Numba's signatures) that fits use."""
    from elmap_cvx.numerics import residual
    from elmap_cvx.solvers import active_set

    kernels = [
        (C, "_start"),
        (C, "_update"),
        (C, "_cluster_sums"),
        (C, "_internal_energy"),
        (C, "_frechet_points"),
        (C, "_range_code"),
        (residual, "_compiled_terms"),
        (residual, "_compiled_bound_terms"),
        (active_set, "_active_set_kernel"),
    ]
    used, warmed = _warm_up_and_fit_signatures(monkeypatch, kernels)
    assert all(used.values()), used
    missing = {name: sigs - warmed[name] for name, sigs in used.items() if sigs - warmed[name]}
    assert not missing, missing


@needs_numba
def test_warm_up_compiles_the_one_pass_kernels_fits_call(monkeypatch):
    """The same for numerics.onepass's kernels (added to warm_up in 60bf194 and 4e7deb0)."""
    from elmap_cvx.numerics import onepass

    names = ["_stencil_kernel", "_unordered_kernel", "_any_finite_kernel", "_arc_length_kernel"]
    kernels = [(onepass, n) for n in names if getattr(onepass, n, None) is not None]
    assert kernels
    used, warmed = _warm_up_and_fit_signatures(monkeypatch, kernels)
    assert any(used.values()), used
    missing = {name: sigs - warmed[name] for name, sigs in used.items() if sigs - warmed[name]}
    assert not missing, missing


def test_window_search_keeps_the_first_of_tied_nodes():
    G = np.array([[0.0, 0.0]])
    Y = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 5.0], [0.0, 1.0]])
    p, u, ln, lf = _state(1)
    assert C._window(G, 0, Y, 1, 0, math.inf, p, u, ln, lf, np.empty(4))
    assert (p[0], u[0]) == (0, 1.0)  # nodes 0 and 1 tie: the first, as the full search and NumPy's argmin
    assert C._window(G, 0, Y, 1, 2, math.inf, p, u, ln, lf, np.empty(4))
    assert (p[0], u[0]) == (1, 1.0)  # nodes 1 and 3 tie in the window of node 2


def test_update_by_a_movement_of_exactly_one():
    # the largest movement, inflated, is exactly 1.0: still a movement (the bounds shrink, rows are searched)
    t = 1.0 / INFLATE
    for _ in range(64):
        if np.sqrt(t * t) * INFLATE == 1.0:
            break
        t = np.nextafter(t, 2.0)
    assert np.sqrt(t * t) * INFLATE == 1.0
    G = np.array([[0.0], [2.0], [4.2]])
    Y = np.array([[0.0], [3.0], [10.0]])
    p, u, ln, lf = _searched(G, Y, 1)
    Y2 = Y.copy()
    Y2[1, 0] -= t  # node 1 moves to just below 2: now the nearest node of the point at 2
    delta, dwin = np.empty(3), np.empty(3)
    C._update(G, Y2, Y, 1, p, u, ln, lf, np.empty(3), delta, dwin)
    assert delta.max() == 1.0
    ref_a, ref_d = _brute_nearest(G, Y2)
    np.testing.assert_array_equal(p, ref_a)
    np.testing.assert_allclose(u, ref_d, rtol=1e-14, atol=0.0)


def test_update_counts_each_search_with_scaled_distances_and_goes_on():
    G = np.array([[0.0, 0.0], [0.0, 0.0], [5.0, 0.0]])
    Y = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    p, u, ln, lf = _searched(G, Y, 1)
    Y2 = Y.copy()
    Y2[0] = [1e-170, 0.0]  # rows 0 and 1: their node too close to square, searched again in full
    Y2[3] = [4.5, 0.0]  # row 2, after them: its node moved
    full = C._update(G, Y2, Y, 1, p, u, ln, lf, np.empty(4), np.empty(4), np.empty(4))
    assert full == 2
    assert list(p) == [0, 0, 3] and u[2] == 0.5


def test_update_leaves_a_point_on_its_node_without_search():
    G = np.array([[0.0, 0.0], [3.0, 0.3]])
    Y = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    p, u, ln, lf = _searched(G, Y, 1)
    Y2 = Y.copy()
    Y2[3] = [3.0, 0.2]  # the point on node 0 stays on it: u = 0 is below both bounds
    assert C._update(G, Y2, Y, 1, p, u, ln, lf, np.empty(4), np.empty(4), np.empty(4)) == 0
    assert (p[0], u[0], p[1]) == (0, 0.0, 3) and u[1] == pytest.approx(0.1, rel=1e-12)


def test_integer_coordinates_whose_squares_overflow_int64():
    # 4e9 apart: the square 1.6e19 exceeds int64; the wrappers compute in float
    P = np.array([[0, 0], [4_000_000_000, 0]], dtype=np.int64)
    Q = np.array([[0, 4_000_000_000], [4_000_000_000, 4_000_000_000]], dtype=np.int64)
    assert C.frechet(P, Q) == 4e9
    assert C.frechet(Q, P) == 4e9
    assert C.frechet(P, Q.astype(float)) == 4e9 and C.frechet(P.astype(float), Q) == 4e9
    Y = np.array([[0, 0], [4_000_000_000, 0], [0, 0]], dtype=np.int64)
    assert C.internal_energy(Y, np.ones(2), np.ones(1)) == pytest.approx(2 * 1.6e19 + 6.4e19, rel=1e-14)


@needs_numba
def test_default_window_and_empty_data_count_no_search():
    from elmap_cvx.core._estep_numpy import NearestNodes

    G = np.arange(12.0).reshape(6, 2)
    assert C.CompiledNearestNodes(G).W == 3 == NearestNodes(G).W
    e = C.CompiledNearestNodes(np.zeros((0, 2)))
    Y = np.array([[0.0, 0.0], [1.0, 1.0]])
    for step in range(3):
        a, dist = e(Y + step)
        assert a.shape == (0,) and dist.shape == (0,)
    assert e.queried == 0


@needs_numba
def test_nearest_nodes_of_large_integer_data():
    # int64 data 3e9 apart along a line: its squared differences would overflow int64, so the data are float
    rng = np.random.default_rng(8)
    t = np.sort(rng.integers(0, 60, 96))
    G = np.column_stack([t * 3_000_000_000, rng.integers(-5, 5, 96) * 1_000_000_000]).astype(np.int64)
    Y = np.column_stack([np.arange(0, 60, 3) * 3e9, np.zeros(20)])
    e = C.CompiledNearestNodes(G)
    for step in range(3):
        a, dist = e(Y + step * 1e8)
        ref_a, ref_d = _brute_nearest(G.astype(float), Y + step * 1e8)
        np.testing.assert_array_equal(a, ref_a)
        np.testing.assert_allclose(dist, ref_d, rtol=1e-14, atol=0.0)
