"""The incremental E-step (NumPy and compiled) against a brute-force nearest-node search, over many node movements."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elmap_cvx as em
import elmap_cvx.core.em as em_module
from elmap_cvx.core import _estep_numpy as estep_numpy
from elmap_cvx.core import compiled
from elmap_cvx.core.estep import NearestNodes, nearest_nodes

from conftest import wavy_curve

REL = 1e-12
IMPLEMENTATIONS = {"numpy": NearestNodes, "compiled": compiled.CompiledNearestNodes}


@pytest.fixture(params=list(IMPLEMENTATIONS))
def impl(request):
    """each test runs with both implementations of the E-step (the compiled one needs numba)."""
    if request.param == "compiled" and not compiled.AVAILABLE:
        if os.environ.get("CI") == "true":
            pytest.fail("numba is a dependency: the compiled E-step must be tested in CI")
        pytest.skip("numba not installed")
    return IMPLEMENTATIONS[request.param]


def brute(G, Y):
    """exact distances (M, N) by explicit differences, scaled by the largest one (no underflow)."""
    D = G[:, None, :] - Y[None, :, :]
    m = np.abs(D).max(-1, initial=0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = m * np.sqrt(((D / m[..., None]) ** 2).sum(-1))
    return np.where(m > 0, out, 0.0)


def assert_exact(G, Y, a, dist):
    """a is a brute-force argmin up to exact ties (1e-12 relative); dist is the distance to it."""
    M = G.shape[0]
    D = brute(G, Y)
    assert a.shape == (M,) and dist.shape == (M,)
    assert np.issubdtype(a.dtype, np.integer)
    assert a.min(initial=0) >= 0 and a.max(initial=0) < Y.shape[0]
    rows = np.arange(M)
    mine, best = D[rows, a], D.min(1) if M else np.zeros(0)
    wrong = np.flatnonzero(mine > best * (1 + REL))
    assert wrong.size == 0, f"rows {wrong[:10]}: {mine[wrong[:10]]} > {best[wrong[:10]]}"
    np.testing.assert_allclose(dist, mine, rtol=REL, atol=0)


def run(G, Ys, impl=NearestNodes, **kwargs):
    e = impl(G, **kwargs)
    for Y in Ys:
        a, dist = e(Y)
        assert_exact(G, Y, a, dist)
    return e


def curve(M, d, rng, noise=0.05):
    """time-ordered data along a smooth curve in d dimensions."""
    if d == 1:
        return np.sort(rng.uniform(0, 10, M))[:, None] + noise * rng.standard_normal((M, 1))
    return wavy_curve(M, d, seed=int(rng.integers(1 << 30)))


def em_like(G, N, rng, steps):
    """nodes moving like EM: from a subsample of the data towards smoothed cluster means, with noise
    that shrinks, then settles."""
    Y = G[np.linspace(0, len(G) - 1, N).astype(int)] + 0.3 * rng.standard_normal((N, G.shape[1]))
    out = [Y.copy()]
    for t in range(steps):
        a = brute(G, Y).argmin(1)
        for i in range(N):
            members = a == i
            if members.any():
                Y[i] = 0.5 * Y[i] + 0.5 * G[members].mean(0)
        if t < steps // 2:
            Y += 0.05 / (t + 1) * rng.standard_normal(Y.shape)
        out.append(Y.copy())
    return out


def perturbed(Y0, rng, steps, scale):
    """a sequence of node sets with every kind of movement."""
    Y = Y0.copy()
    N, d = Y.shape
    out = [Y.copy()]
    span = float(np.ptp(Y0)) + 1.0
    for t in range(steps):
        kind = t % 8
        if kind == 0:  # small jitter of everything
            Y = Y + 1e-3 * scale * rng.standard_normal(Y.shape)
        elif kind == 1:  # a few nodes jump far
            k = rng.integers(0, N, size=max(1, N // 10))
            Y[k] += 10 * span * rng.standard_normal((k.size, d))
        elif kind == 2:  # swap pairs of nodes
            i, j = rng.integers(0, N, 2)
            Y[[i, j]] = Y[[j, i]]
            Y = Y[rng.permutation(N)] if rng.random() < 0.3 else Y
        elif kind == 3:  # duplicate nodes
            i, j = rng.integers(0, N, 2)
            Y[i] = Y[j]
        elif kind == 4:  # local movement of a stretch of nodes
            s = rng.integers(0, N)
            Y[s : s + 5] += 0.2 * scale * rng.standard_normal(Y[s : s + 5].shape)
        elif kind == 5:  # everything translates
            Y = Y + span * rng.standard_normal(d)
        elif kind == 6:  # no movement at all
            pass
        else:  # back near the start
            Y = Y0 + 0.01 * scale * rng.standard_normal(Y.shape)
        out.append(Y.copy())
    return out


@pytest.mark.parametrize("d", [1, 2, 3, 7])
@pytest.mark.parametrize("N", [1, 2, 5, 100])
def test_random_movements_match_brute_force(d, N, impl):
    rng = np.random.default_rng(1000 * d + N)
    for M in (1, 7, 300, 2000):
        G = curve(M, d, rng) if M > 7 else rng.standard_normal((M, d))
        Y0 = G[rng.integers(0, M, N)] + 0.1 * rng.standard_normal((N, d))
        run(G, perturbed(Y0, rng, 17, scale=1.0), impl=impl)


@pytest.mark.parametrize("d", [1, 2, 3, 7])
@pytest.mark.parametrize("N", [2, 5, 30, 100])
def test_em_like_sequences_match_brute_force(d, N, impl):
    rng = np.random.default_rng(7 * d + N)
    G = curve(1500, d, rng)
    run(G, em_like(G, N, rng, 12), impl=impl)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_few_nodes_moving_a_little(d, impl):
    """Late EM: most nodes stay exactly where they are and a few move slightly; the distances of
    the points of the moving nodes must follow exactly."""
    rng = np.random.default_rng(d)
    G = curve(1500, d, rng)
    Y = G[np.linspace(0, len(G) - 1, 100).astype(int)].copy()
    Ys = [Y.copy()]
    for _ in range(25):
        s = rng.integers(0, 98)
        Y[s : s + 3] += 1e-3 * rng.standard_normal((3, d))
        Ys.append(Y.copy())
    run(G, Ys, impl=impl)


@pytest.mark.parametrize("order", ["time", "random", "reversed", "two-demos", "seven-demos", "fast"])
def test_data_order_does_not_matter(order, impl):
    rng = np.random.default_rng(3)
    G = wavy_curve(1200, 2, seed=5)
    if order == "random":
        G = G[rng.permutation(len(G))]
    elif order == "reversed":
        G = G[::-1].copy()
    elif order == "two-demos":
        G = np.empty((1200, 2))
        G[0::2] = wavy_curve(600, 2, seed=1)
        G[1::2] = wavy_curve(600, 2, seed=2) + [0.0, 3.0]
    elif order == "seven-demos":  # interleaved as em.fit stacks them, plus 3 soft-constraint rows
        demos = [wavy_curve(170, 2, seed=s) + [0.0, 0.5 * s] for s in range(7)]
        G = np.vstack([np.stack(demos, axis=1).reshape(-1, 2), [[0.0, 0.0], [10.0, 1.0], [5.0, 5.0]]])
    elif order == "fast":  # few rows per node: a row's nearest node is often far from its
        G = wavy_curve(300, 2, seed=5)  # representative's
    run(G, em_like(G, 80 if order != "fast" else 100, rng, 10), impl=impl)


@pytest.mark.parametrize("window", [1, 2, 3, 5])
@pytest.mark.parametrize("dense", [0, 10**9])
def test_window_sizes_and_both_full_searches(window, dense, monkeypatch, impl):
    """dense = 0 sends every full search to the k-d tree, 10**9 to the dense search."""
    monkeypatch.setattr(estep_numpy, "_DENSE", dense)
    rng = np.random.default_rng(window)
    for d in (1, 2, 3):
        G = curve(800, d, rng)
        run(G, em_like(G, 60, rng, 6) + perturbed(G[::20][:40].copy(), rng, 12, 1.0), window=window, impl=impl)


def test_first_search_through_representatives_falls_back_where_needed(monkeypatch, impl):
    """scattered rows make the representatives useless: every row must be searched in full."""
    rng = np.random.default_rng(11)
    G = rng.uniform(-100, 100, size=(1000, 2))
    Y = rng.uniform(-100, 100, size=(100, 2))
    e = impl(G)
    assert_exact(G, Y, *e(Y))
    assert e.queried > 125  # more than the representatives were searched
    for stride in (2, 8, 50):
        monkeypatch.setattr(estep_numpy, "_STRIDE", stride)
        Gc = wavy_curve(1000, 2, seed=stride)
        run(Gc, em_like(Gc, 100, rng, 4), impl=impl)


@pytest.mark.parametrize("demos", [1, 2, 3])
def test_first_search_certifies_time_series_from_representatives(demos, impl):
    """Rows of demonstrations stacked as em.fit does (interleaved): the first call searches only
    the representatives in full (a count, not a timing)."""
    parts = [wavy_curve(600, 2, seed=k) + [0.0, 6.0 * k] for k in range(demos)]
    parts = [p if k % 2 == 0 else p[::-1] for k, p in enumerate(parts)]  # a polyline through all
    G = np.stack(parts, axis=1).reshape(-1, 2)
    Y = np.vstack([p[::12] for p in parts])
    e = impl(G)
    assert_exact(G, Y, *e(Y))
    assert e.queried <= 0.1 * len(G)


def test_refresh_after_many_calls(monkeypatch, impl):
    monkeypatch.setattr(estep_numpy, "_REFRESH", 3)
    monkeypatch.setattr(compiled, "_REFRESH", 3)
    rng = np.random.default_rng(5)
    G = wavy_curve(500, 2)
    run(G, em_like(G, 40, rng, 10), impl=impl)


def test_far_jumps_and_extreme_scales(impl):
    rng = np.random.default_rng(2)
    for offset, scale in [(0.0, 1.0), (1e6, 1.0), (0.0, 1e-6), (-3e4, 1e5), (1e8, 1e-3)]:
        G = offset + scale * wavy_curve(600, 2, seed=1)
        Y0 = G[::12][:50].copy()
        Ys = [
            Y0,
            Y0 + 1e9 * scale,
            Y0[::-1].copy(),
            Y0 + 1e-9 * scale,
            Y0,
            np.full_like(Y0, offset),
            Y0 + scale * rng.standard_normal(Y0.shape),
        ]
        run(G, Ys, impl=impl)


@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_distances_too_small_to_square(d, impl):
    """Distances below 1.5e-154 have subnormal squares, below 1e-162 they vanish: the nearest node
    must still be found and its distance be exact (the compiled E-step once returned node 0 at 0)."""
    G = np.zeros((2, d))
    G[1] = 5.0
    Y = np.zeros((3, d))
    Y[0, 0], Y[1, 0], Y[2] = 3e-170, 1e-170, 5.0
    a, dist = impl(G)(Y)
    assert a.tolist() == [1, 2] and dist[0] == pytest.approx(1e-170, rel=1e-12)
    rng = np.random.default_rng(d)
    for scale in (1e-150, 1e-160, 1e-170, 1e-300):
        Gs = scale * curve(300, d, rng)
        Ys = [Gs[::15][:20] + scale * 0.01 * rng.standard_normal((20, d)) for _ in range(5)]
        run(Gs, Ys + [0.5 * Ys[-1], Ys[-1] + 1e-310], impl=impl)
    # ordinary data, nodes converging onto points at the origin
    G = np.vstack([np.zeros((1, d)), curve(200, d, rng)])
    Y0 = G[::10][:15].copy()
    run(G, [Y0 * f for f in (1.0, 1e-100, 1e-160, 1e-200, 1e-320, 0.0)], impl=impl)


def test_ties_and_points_on_nodes(impl):
    G = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.0], [2.0, 2.0], [0.5, 1.0]] * 20)
    for Y in (
        np.array([[0.0, 0.0], [1.0, 0.0]]),  # (0.5, 0) is an exact tie
        np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]),  # duplicate nodes
        np.zeros((7, 2)),  # all nodes in one place
        G[:5].copy(),
    ):  # every point on a node
        e = impl(G)
        for _ in range(3):
            a, dist = e(Y)
            assert_exact(G, Y, a, dist)
            Y = Y.copy()
            Y[0] += 1e-15
    e = impl(G)
    a, dist = e(G[:5])
    np.testing.assert_array_equal(dist, 0.0)
    np.testing.assert_array_equal(a, np.tile(np.arange(5), 20))


@pytest.mark.parametrize("d", [1, 2, 3])
def test_recentred_window_bounds_the_nodes_entering_it(d, impl):
    """A polyline folded back on itself (window half-width 1, one point at 0): the nearest node moves
    from 2 to 3, the window is re-centred to 2..4, and node 4 (never measured, only bounded by the
    far bound) then becomes the nearest."""
    G = np.zeros((1, d))
    line = lambda xs: np.column_stack([xs] + [np.zeros(len(xs))] * (d - 1))  # noqa: E731
    Ys = [
        line([10.0, 5.0, 1.0, 1.2, 2.2]),  # nearest 2; window {1, 2, 3}; far bound 2.2 (node 4)
        line([10.0, 5.0, 2.5, 0.5, 2.2]),  # nearest 3 inside the window: re-centred to {2, 3, 4}
        line([10.0, 5.0, 2.5, 0.5, 0.3]),
    ]  # node 4 comes closest
    e = impl(G, window=1)
    got = [e(Y)[0][0] for Y in Ys]
    assert got == [2, 3, 4]


def test_shape_changes_between_calls(impl):
    rng = np.random.default_rng(4)
    G = wavy_curve(700, 3, seed=4)
    e = impl(G)
    for N in (50, 50, 3, 1, 1, 120, 120, 2):
        Y = G[rng.integers(0, len(G), N)] + 0.2 * rng.standard_normal((N, 3))
        assert_exact(G, Y, *e(Y))
        assert_exact(G, Y + 0.01, *e(Y + 0.01))


def test_returned_arrays_are_not_changed_by_later_calls(impl):
    rng = np.random.default_rng(6)
    G = wavy_curve(900, 2)
    Ys = em_like(G, 60, rng, 8) + perturbed(G[::15][:60].copy(), rng, 10, 1.0)
    e = impl(G)
    kept = []
    for Y in Ys:
        a, dist = e(Y)
        kept.append((a, dist, a.copy(), dist.copy()))
    assert any(not np.array_equal(kept[0][2], k[2]) for k in kept)  # the assignment did change
    for a, dist, a0, d0 in kept:
        np.testing.assert_array_equal(a, a0)
        np.testing.assert_array_equal(dist, d0)
    a, dist = e(Ys[-1])
    a[:] = 0  # the caller may scribble on the results
    dist[:] = -1.0
    assert_exact(G, Ys[-1], *e(Ys[-1]))
    assert_exact(G, Ys[0], *e(Ys[0]))


def test_inputs_are_not_modified(impl):
    rng = np.random.default_rng(8)
    G = wavy_curve(600, 2)
    G0 = G.copy()
    G.flags.writeable = False
    e = impl(G)
    for Y in em_like(G0, 40, rng, 6):
        Y.flags.writeable = False
        Yc = Y.copy()
        assert_exact(G0, Y, *e(Y))
        np.testing.assert_array_equal(Y, Yc)
    np.testing.assert_array_equal(G, G0)
    # the object keeps its own copy of the data: changing the caller's array later has no effect
    G2 = G0.copy()
    e2 = impl(G2)
    Y = G0[::10].copy()
    e2(Y)
    G2 += 100.0
    assert_exact(G0, Y + 1e-3, *e2(Y + 1e-3))


def test_other_input_types(impl):
    G = wavy_curve(300, 2)
    Y = G[::10]
    for G_in in (G.tolist(), np.asfortranarray(G), G.astype(np.float32).astype(float)):
        e = impl(G_in)
        Gf = np.asarray(G_in, dtype=float)
        for Y_in in (Y.tolist(), np.asfortranarray(Y), Y[::-1], (10 * Y).astype(int)):
            assert_exact(Gf, np.asarray(Y_in, dtype=float), *e(Y_in))


def test_empty_data(impl):
    e = impl(np.zeros((0, 2)))
    for Y in (np.zeros((3, 2)), np.ones((3, 2)), np.ones((4, 2))):
        a, dist = e(Y)
        assert a.shape == (0,) and dist.shape == (0,)


def test_bad_input_raises_and_the_object_recovers(impl):
    G = wavy_curve(200, 2)
    with pytest.raises(ValueError, match="finite"):
        impl(np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match="shape"):
        impl(np.zeros(5))
    e = impl(G)
    Y = G[::10].copy()
    assert_exact(G, Y, *e(Y))
    for bad in (np.zeros((5, 3)), np.zeros(5), np.zeros((0, 2))):
        with pytest.raises(ValueError, match="shape"):
            e(bad)
    Yn = Y.copy()
    Yn[3, 1] = np.inf
    with pytest.raises(ValueError, match="finite"):
        e(Yn)
    Yn[3, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        e(Yn)
    assert_exact(G, Y + 0.1, *e(Y + 0.1))
    assert_exact(G, Y, *e(Y))


def _checked(cls):
    """an E-step class that checks every call of a real fit against brute force."""

    class Checked(cls):
        calls = 0

        def __call__(self, Y):
            a, dist = super().__call__(Y)
            assert_exact(self.G, np.asarray(Y), a, dist)
            type(self).calls += 1
            return a, dist

    return Checked


@pytest.mark.parametrize("d, N, init", [(2, 100, "distance"), (2, 30, "naive"), (3, 40, "distance"), (1, 15, "naive")])
def test_every_e_step_of_a_fit_is_exact(d, N, init, impl, monkeypatch):
    checked = _checked(impl)
    monkeypatch.setattr(em_module, "nearest_nodes", lambda G: checked(G))
    X = wavy_curve(1000, d, seed=N)
    rep = em.fit(X, n_nodes=N, lam=0.01, mu=0.001, init=init)
    assert checked.calls == rep.iterations + 1 >= 3
    assert_exact(rep.data, rep.nodes, rep.assignment, np.linalg.norm(rep.data - rep.nodes[rep.assignment], axis=1))


@pytest.mark.parametrize("d", [1, 2, 3, 5])
def test_compiled_and_numpy_fits_agree(d):
    """the compiled kernels (E-step, cluster sums, internal energy) give the NumPy fit, node for node."""
    if not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    X = wavy_curve(1000, d, seed=3)
    fast = em.fit(X, n_nodes=80)
    with compiled.disabled():
        assert not compiled.ENABLED
        slow = em.fit(X, n_nodes=80)
    assert compiled.ENABLED
    np.testing.assert_array_equal(fast.assignment, slow.assignment)
    np.testing.assert_allclose(fast.nodes, slow.nodes, rtol=0, atol=1e-12 * np.ptp(X))
    assert fast.iterations == slow.iterations and fast.stop_reason == slow.stop_reason
    np.testing.assert_allclose(fast.energies, slow.energies, rtol=1e-12)
    assert fast.energy.total == pytest.approx(slow.energy.total, rel=1e-12)


def test_both_implementations_use_the_same_margins():
    for name in ("_SLACK", "_DEFLATE", "_INFLATE", "_TINY", "_REFRESH"):
        assert getattr(compiled, name) == getattr(estep_numpy, name), name


def test_factory_picks_the_backend():
    G = wavy_curve(300, 2)
    assert isinstance(nearest_nodes(G, backend="numpy"), NearestNodes)
    with compiled.disabled():
        assert isinstance(nearest_nodes(G), NearestNodes)
    if compiled.AVAILABLE:
        assert isinstance(nearest_nodes(G), compiled.CompiledNearestNodes)
        assert isinstance(nearest_nodes(G, backend="compiled"), compiled.CompiledNearestNodes)
    # beyond 1e100 the squares could overflow: the NumPy version takes over, still exact
    huge = 1e120 * G
    e = nearest_nodes(huge)
    assert isinstance(e, NearestNodes)
    assert_exact(huge, huge[::10], *e(huge[::10]))
    with pytest.raises(ValueError, match="backend"):
        nearest_nodes(G, backend="fast")


def test_compiled_hands_huge_nodes_to_numpy():
    if not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    G = wavy_curve(300, 2)
    e = compiled.CompiledNearestNodes(G)
    for Y in (G[::10], 1e150 * G[::10], G[::10] + 0.01, G[::10] + 0.02):
        assert_exact(G, Y, *e(Y))
    with pytest.raises(ValueError, match="1e"):
        compiled.CompiledNearestNodes(1e120 * G)


def test_compiled_cluster_sums_equal_bincount():
    if not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(0)
    G, w = rng.standard_normal((500, 3)), rng.uniform(0, 2, 500)
    a = rng.integers(0, 40, 500)
    V, C = compiled.cluster_sums(G, w, a, 40)
    np.testing.assert_array_equal(V, np.bincount(a, weights=w, minlength=40))
    for k in range(3):
        np.testing.assert_array_equal(C[:, k], np.bincount(a, weights=w * G[:, k], minlength=40))
    with pytest.raises(ValueError, match="outside"):
        compiled.cluster_sums(G, w, np.full(500, 40), 40)
    with pytest.raises(ValueError, match="match"):
        compiled.cluster_sums(G, w[:-1], a, 40)
    with pytest.raises(ValueError, match="integer node indices"):
        compiled.cluster_sums(G, w, a + 0.7, 40)
    with pytest.raises(ValueError, match="integer node indices"):
        compiled.cluster_sums(G, w, a > 3, 40)


def test_compiled_frechet_refuses_what_it_cannot_index():
    if not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    P = np.ones((4, 2))
    for A, B in ((np.ones((0, 2)), P), (P, np.ones((0, 2))), (P, np.ones((4, 3))), (P[0], P)):
        with pytest.raises(ValueError, match="frechet: P and Q"):
            compiled.frechet(A, B)


@st.composite
def problems(draw):
    d = draw(st.integers(1, 4))
    N = draw(st.integers(1, 12))
    M = draw(st.integers(0, 60))
    seed = draw(st.integers(0, 2**32 - 1))
    moves = draw(
        st.lists(
            st.sampled_from(["jitter", "jump", "swap", "dup", "same", "shift", "tiny", "collapse"]),
            min_size=1,
            max_size=10,
        )
    )
    grid = draw(st.booleans())  # integer coordinates: many exact ties
    return d, N, M, seed, moves, grid


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
@given(problems())
def test_hypothesis_sequences(impl, problem):
    d, N, M, seed, moves, grid = problem
    rng = np.random.default_rng(seed)
    if grid:
        G = rng.integers(-3, 4, size=(M, d)).astype(float)
        Y = rng.integers(-3, 4, size=(N, d)).astype(float)
    else:
        G = np.cumsum(rng.standard_normal((M, d)), axis=0)
        Y = G[rng.integers(0, M, N)] if M else rng.standard_normal((N, d))
    e = impl(G, window=int(rng.integers(1, 4)))
    assert_exact(G, Y, *e(Y))
    for move in moves:
        Y = Y.copy()
        i, j = rng.integers(0, N, 2)
        if move == "jitter":
            Y += 0.01 * rng.standard_normal(Y.shape)
        elif move == "jump":
            Y[i] += 1e3 * rng.standard_normal(d)
        elif move == "swap":
            Y[[i, j]] = Y[[j, i]]
        elif move == "dup":
            Y[i] = Y[j]
        elif move == "shift":
            Y += rng.standard_normal(d)
        elif move == "tiny":
            Y[i] += 1e-300
        elif move == "collapse":
            Y[:] = Y[i]
        if grid:
            Y = np.round(Y)
        assert_exact(G, Y, *e(Y))
