"""Tests written for the mutants of elmap_cvx/core/estep.py and core/_estep_numpy.py (issue 18,
tests/MUTANTS.md): the messages, the diagnostics counter ``queried``, integer data, the k-d tree path with one
and two nodes, the backend factory's choices, and the contract of :func:`representatives` (each row's bound
is the exact distance to the representative it is given), all against brute force."""

import numpy as np
import pytest

from elmap_cvx.core import _estep_numpy as estep_numpy
from elmap_cvx.core import compiled
from elmap_cvx.core.estep import NearestNodes, nearest_nodes, representatives

from conftest import wavy_curve
from test_estep import assert_exact, em_like


def test_messages_name_the_problem():
    with pytest.raises(ValueError, match=r"^data must be finite$"):
        NearestNodes(np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match=r"^window must be at least 1$"):
        NearestNodes(np.zeros((3, 2)), window=0)
    with pytest.raises(ValueError, match=r"^data must be an \(M, d\) array with d >= 1, got shape \(3,\)$"):
        NearestNodes(np.zeros(3))
    e = NearestNodes(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"^nodes must be an \(N, 2\) array with N >= 1, got shape \(0, 2\)$"):
        e(np.zeros((0, 2)))
    with pytest.raises(ValueError, match=r"^nodes must be finite$"):
        e(np.array([[0.0, np.inf]]))
    with pytest.raises(ValueError, match=r"^backend must be 'auto', 'compiled' or 'numpy', got 'fast'$"):
        nearest_nodes(np.zeros((3, 2)), backend="fast")


def test_queried_counts_the_points_searched_in_full():
    G = wavy_curve(40, 2)  # fewer than 4 * _STRIDE rows: the first call searches every row in full
    e = NearestNodes(G)
    assert e.queried == 0
    Y = G[::4].copy()
    assert_exact(G, Y, *e(Y))
    assert e.queried == 40
    assert_exact(G, Y, *e(Y))  # no movement: nothing searched
    assert e.queried == 40
    Y2 = Y + 1e3  # everything jumps far: the bounds fail everywhere, every row is searched again
    assert_exact(G, Y2, *e(Y2))
    assert e.queried == 80
    # the k-d tree path counts the same way
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(estep_numpy, "_DENSE", 0)
        e = NearestNodes(G)
        assert_exact(G, Y, *e(Y))
        assert e.queried == 40
        assert_exact(G, Y2, *e(Y2))
        assert e.queried == 80


@pytest.mark.parametrize("d", [1, 2, 3])
def test_integer_data_and_nodes(d):
    rng = np.random.default_rng(d)
    G = rng.integers(-50, 50, size=(300, d))
    e = NearestNodes(G)
    for Y in (rng.integers(-50, 50, size=(12, d)), rng.integers(-50, 50, size=(12, d)) + 0.5):
        assert_exact(G.astype(float), np.asarray(Y, dtype=float), *e(Y))
    e2 = nearest_nodes(G, backend="numpy")
    assert_exact(G.astype(float), np.asarray(Y, dtype=float), *e2(Y))


@pytest.mark.parametrize("N", [1, 2, 3])
@pytest.mark.parametrize("d", [1, 2, 3])
def test_the_k_d_tree_path_with_few_nodes(N, d, monkeypatch):
    """Every full search through the tree (_DENSE = 0), with fewer nodes than the window holds."""
    monkeypatch.setattr(estep_numpy, "_DENSE", 0)
    rng = np.random.default_rng(10 * N + d)
    G = wavy_curve(200, d, seed=N) if d > 1 else np.sort(rng.uniform(0, 10, 200))[:, None]
    e = NearestNodes(G)
    Y = G[rng.integers(0, 200, N)].copy()
    for _ in range(6):
        a, dist = e(Y)
        assert_exact(G, Y, a, dist)
        assert a.dtype == np.intp
        Y = Y + rng.normal(scale=2.0, size=Y.shape)


def test_the_factory_choices(monkeypatch):
    G = wavy_curve(100, 2)
    for window in (1, 4):
        assert nearest_nodes(G, window, backend="numpy").W == window
        assert nearest_nodes(G, window, backend="auto").W == window
        with compiled.disabled():
            e = nearest_nodes(G, window)
            assert isinstance(e, NearestNodes) and e.W == window
    if compiled.AVAILABLE:
        # beyond 1e100 "auto" hands the data to NumPy
        huge = 1e120 * G
        assert isinstance(nearest_nodes(huge), NearestNodes)
        with compiled.disabled():  # switched off, "compiled" still means compiled
            assert isinstance(nearest_nodes(G, backend="compiled"), compiled.CompiledNearestNodes)
        assert nearest_nodes(G, 2, backend="compiled").W == 2
        assert isinstance(nearest_nodes(G.astype(int)), compiled.CompiledNearestNodes)
    monkeypatch.setattr(compiled, "AVAILABLE", False)
    monkeypatch.setattr(compiled, "ENABLED", False)
    assert isinstance(nearest_nodes(G), NearestNodes)  # "auto" without numba: NumPy, no error
    with pytest.raises(ImportError, match=r"^the compiled E-step needs numba: pip install numba$"):
        nearest_nodes(G, backend="compiled")


def _interleave(parts):
    L = min(len(p) for p in parts)
    return np.stack([p[:L] for p in parts], axis=1).reshape(-1, parts[0].shape[1])


@pytest.mark.parametrize("demos", [1, 2, 3, 5])
@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("extra", [0, 7])
def test_representatives_contract(demos, d, extra):
    """reps are the rows of every stride-th time step of each of the m interleaved series; each row's
    representative is a rep of its own series nearest in time; rep_e is the exact distance to it."""
    rng = np.random.default_rng(demos * 10 + d)
    if d == 1:
        parts = [np.sort(rng.uniform(0, 10, 600))[:, None] + 20.0 * k for k in range(demos)]
    else:
        parts = [wavy_curve(600, d, seed=k) + 5.0 * k for k in range(demos)]
    G = _interleave(parts)
    G = G[: len(G) - extra]  # a last time step with fewer rows
    M, s = len(G), estep_numpy._STRIDE
    reps, rep_of, rep_e = representatives(G)
    rows = np.arange(M)
    t, r = np.divmod(rows, demos)
    np.testing.assert_array_equal(reps, np.flatnonzero(t % s == 0))
    rep_rows = reps[rep_of]
    assert ((rep_rows - rows) % demos == 0).all()  # the same series
    assert (np.abs(rep_rows // demos - t) <= s // 2 + s).all()  # near in time (the last ones round down)
    inner = rows[(t + s // 2) // s * s * demos + r < M]
    np.testing.assert_array_equal(rep_rows[inner] // demos, (t[inner] + s // 2) // s * s)
    exact = np.linalg.norm(G - G[rep_rows], axis=1)
    np.testing.assert_allclose(rep_e, exact * (1 + 1e-9), rtol=1e-14, atol=0)
    assert (rep_e >= exact).all()
    # a stride of its own
    reps5, rep_of5, rep_e5 = representatives(G, stride=5)
    np.testing.assert_array_equal(reps5, np.flatnonzero(t % 5 == 0))
    np.testing.assert_allclose(rep_e5, np.linalg.norm(G - G[reps5[rep_of5]], axis=1) * (1 + 1e-9), rtol=1e-14)


def test_representatives_of_short_and_integer_data():
    for M in (1, 5, 16, 17, 30):
        G = np.arange(2 * M).reshape(M, 2)
        reps, rep_of, rep_e = representatives(G)
        assert reps[0] == 0 and (rep_of < reps.size).all()
        np.testing.assert_allclose(rep_e, np.linalg.norm(G - G[reps[rep_of]], axis=1) * (1 + 1e-9), rtol=1e-14)


def test_every_first_search_through_representatives_is_exact():
    """Interleaved demonstrations, enough rows for the representatives, nodes along them: exact, and few
    rows searched in full."""
    rng = np.random.default_rng(0)
    for demos in (1, 2, 3):
        parts = [wavy_curve(400, 2, seed=k) + [0.0, 0.2 * k] for k in range(demos)]
        G = _interleave(parts)
        for Y in em_like(G, 40, rng, 3):
            e = NearestNodes(G)
            assert_exact(G, Y, *e(Y))


def test_later_calls_overflowing_jumps_non_finite_nodes_and_a_unit_move():
    G = wavy_curve(300, 2)
    e = NearestNodes(G)
    Y = G[::10].copy()
    assert_exact(G, Y, *e(Y))
    # a move of exactly 1.0 in every node (the largest movement is 1): the distances must follow
    Y1 = Y + [1.0, 0.0]
    assert_exact(G, Y1, *e(Y1))
    # a jump whose size overflows (finite nodes, infinite movement): start afresh, still exact
    far = np.full_like(Y, -1e308)
    a, dist = e(far)
    assert (a == 0).all() or np.ptp(dist) == 0.0
    back = np.full_like(Y, 1e308)
    back[3] = [0.0, 0.0]
    a, dist = e(back)
    assert (a == 3).all()
    assert_exact(G, Y, *e(Y))
    # non-finite nodes in a later call: the message, and the object recovers
    bad = Y.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"^nodes must be finite$"):
        e(bad)
    assert_exact(G, Y1, *e(Y1))


@pytest.mark.parametrize("window", [1, 2, 3])
def test_first_search_through_representatives_with_small_windows(window):
    """The dense first search of the representatives (its window bounds of offsets 2 .. W; none for
    W = 1), on nodes that lie across the data so that many rows need those bounds."""
    rng = np.random.default_rng(window)
    G = wavy_curve(1200, 2, seed=window)
    for Y in (G[::30].copy(), G[::30][rng.permutation(40)], G[::25] + 0.05 * rng.normal(size=(48, 2))):
        e = NearestNodes(G, window=window)
        assert_exact(G, Y, *e(Y))
        assert_exact(G, Y + 0.01, *e(Y + 0.01))


def test_constant_data_and_repeated_rows():
    """Every row the same (the lag scores are all zero) and rows repeated in blocks."""
    G = np.ones((100, 2))
    e = NearestNodes(G)
    Y = np.column_stack([np.linspace(0, 2, 9), np.ones(9)])
    assert_exact(G, Y, *e(Y))
    reps, rep_of, rep_e = representatives(G)
    assert not rep_e.any()
    G2 = np.repeat(wavy_curve(25, 3), 4, axis=0)
    e2 = NearestNodes(G2)
    Y2 = G2[::7].copy()
    assert_exact(G2, Y2, *e2(Y2))


def test_the_window_movement_covers_its_anchor_node():
    """Window 2: the nearest node moves off the anchor (no re-centring), then the anchor node itself moves
    onto the point. Its movement must shrink the bound on the window's other nodes."""
    G = np.zeros((1, 1))
    e = NearestNodes(G, window=2)
    Y = np.array([10.0, 8.0, 6.0, 1.0, 6.5, 9.0, 12.0])[:, None]
    steps = [Y, Y.copy(), Y.copy()]
    steps[1][4] = 0.5  # node 4 becomes the nearest (one step from the anchor 3: no re-centring)
    steps[2][4] = 0.5
    steps[2][3] = 0.1  # then the anchor node 3 comes closest
    got = []
    for Yk in steps:
        a, dist = e(Yk)
        assert_exact(G, Yk, a, dist)
        got.append(int(a[0]))
    assert got == [3, 4, 3]


def test_a_node_moving_by_exactly_one():
    """Few nodes move (only the moved ones' distances are recomputed), one of them by exactly 1.0."""
    G = np.array([[0.0], [30.0]])
    Y = np.concatenate([[0.5], np.arange(5.0, 44.0)])[:, None]  # 40 nodes, node 0 nearest to the first point
    e = NearestNodes(G)
    assert_exact(G, Y, *e(Y))
    Y2 = Y.copy()
    Y2[0] = 1.5
    a, dist = e(Y2)
    assert_exact(G, Y2, a, dist)
    assert dist[0] == 1.5
