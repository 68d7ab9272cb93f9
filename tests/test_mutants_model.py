"""Tests written for the mutants of elmap_cvx/core/model.py that survived the mutmut run (issue 18,
tests/MUTANTS.md): the NumPy versions of the internal energy and the cluster sums (the ones that run
without Numba) against brute-force loops, the dispatch to the compiled kernels, and the validation of
the stiffnesses."""

import numpy as np
import pytest

from elmap_cvx.core import compiled, model
from elmap_cvx.core.model import ElasticMap, cluster_sums


def _internal_by_loops(Y: np.ndarray, lam: np.ndarray, mu: np.ndarray) -> float:
    """U_E + U_R of eqs. (2)-(3), one edge and one rib at a time."""
    e = sum(lam[i] * np.sum((Y[i + 1] - Y[i]) ** 2) for i in range(len(Y) - 1))
    r = sum(mu[i] * np.sum((Y[i] - 2 * Y[i + 1] + Y[i + 2]) ** 2) for i in range(len(Y) - 2))
    return float(e + r)


def _sums_by_loops(G, w, assignment, n_nodes):
    V = np.zeros(n_nodes)
    C = np.zeros((n_nodes, G.shape[1]))
    for j, i in enumerate(assignment):
        V[i] += w[j]
        C[i] += w[j] * G[j]
    return V, C


@pytest.mark.parametrize("N", [2, 3, 4, 11])
@pytest.mark.parametrize("use_compiled", [False, True])
def test_internal_energy_by_loops(N, use_compiled):
    if use_compiled and not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(N)
    Y = rng.normal(size=(N, 3))
    emap = ElasticMap.create(N, lam=rng.uniform(0.5, 2.0, N - 1), mu=rng.uniform(0.5, 2.0, max(N - 2, 0)))
    expected = _internal_by_loops(Y, emap.lam, emap.mu)
    if use_compiled:
        got = emap.internal_energy(Y)
    else:
        with compiled.disabled():
            got = emap.internal_energy(Y)
    assert got == pytest.approx(expected, rel=1e-12)
    assert got == pytest.approx(emap.stretching_energy(Y) + emap.bending_energy(Y), rel=1e-12)


def test_bending_energy_of_two_and_three_nodes():
    Y3 = np.array([[0.0, 0.0], [1.0, 2.0], [0.0, 1.0]])  # one rib: (0,0) - 2(1,2) + (0,1) = (-2,-3)
    assert ElasticMap.create(3, mu=0.5).bending_energy(Y3) == pytest.approx(0.5 * 13.0)
    assert ElasticMap.create(2, mu=0.5).bending_energy(Y3[:2]) == 0.0


@pytest.mark.parametrize("use_compiled", [False, True])
@pytest.mark.parametrize("pass_wG", [False, True])
def test_cluster_sums_by_loops(use_compiled, pass_wG):
    if use_compiled and not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(5)
    G = rng.normal(size=(40, 3))
    w = rng.uniform(0.1, 3.0, 40)
    n_nodes = 9
    assignment = rng.integers(0, 6, 40)  # nodes 6, 7, 8 (the last ones) stay empty
    assignment[:3] = [0, 3, 5]
    kwargs = dict(wG=G * w[:, None]) if pass_wG else {}
    if use_compiled:
        V, C = cluster_sums(G, w, assignment, n_nodes, **kwargs)
    else:
        with compiled.disabled():
            V, C = cluster_sums(G, w, assignment, n_nodes, **kwargs)
    V0, C0 = _sums_by_loops(G, w, assignment, n_nodes)
    assert V.shape == (n_nodes,) and C.shape == (n_nodes, 3)
    np.testing.assert_allclose(V, V0, rtol=1e-13, atol=0)
    np.testing.assert_allclose(C, C0, rtol=1e-12, atol=1e-14)
    assert np.all(V[6:] == 0) and np.all(C[6:] == 0)


def test_dispatch_to_the_compiled_kernels(monkeypatch):
    if not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    monkeypatch.setattr(model, "_COMPILED", None)  # as in a fresh interpreter
    assert model._compiled() is compiled  # imported on first use and kept
    assert model._COMPILED is compiled
    with compiled.disabled():
        assert model._compiled() is None
    assert model._compiled() is compiled


def test_create_defaults_and_normalisation():
    emap = ElasticMap.create(5)
    np.testing.assert_array_equal(emap.lam, np.full(4, 0.01))
    np.testing.assert_array_equal(emap.mu, np.full(3, 0.001))
    assert emap.bending == "eq3"
    printed = ElasticMap.create(5, bending="printed")
    assert printed.bending == "printed"
    np.testing.assert_array_equal(printed.mu, np.full(3, 0.00025))
    ints = ElasticMap.create(4, lam=[1, 2, 3], mu=[1, 2])
    assert ints.lam.dtype == float and ints.mu.dtype == float
    two = ElasticMap.create(2, mu=0.5)
    assert two.mu.shape == (0,) and two.lam.shape == (1,)
    assert ElasticMap.create(2, mu=[]).mu.shape == (0,)


def test_create_copies_the_users_arrays():
    lam, mu = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0])
    emap = ElasticMap.create(4, lam=lam, mu=mu)
    lam[0] = mu[0] = 99.0
    np.testing.assert_array_equal(emap.lam, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(emap.mu, [4.0, 5.0])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(lam=object()), "lam must be a non-negative number or array, got <object"),
        (dict(mu=object()), "mu must be a non-negative number or array, got <object"),
        (dict(lam=[1.0, 2.0]), "lam must be a scalar or have 4 entries (one per edge), got shape (2,)"),
        (dict(mu=[1.0, 2.0]), "mu must be a scalar or have 3 entries (one per rib), got shape (2,)"),
        (dict(lam=-1.0), "lam must be non-negative"),
        (dict(mu=np.inf), "mu must be finite"),
    ],
)
def test_bad_stiffnesses_are_named(kwargs, message):
    with pytest.raises(ValueError) as info:
        ElasticMap.create(5, **kwargs)
    assert message in str(info.value)


def _dense_stiffness(lam: np.ndarray, mu: np.ndarray, n: int) -> np.ndarray:
    """E + S as a dense (N, N) matrix from the difference operators, by loops."""
    A = np.zeros((n, n))
    for i, lam_i in enumerate(lam):  # edge i joins nodes i, i + 1
        for a, ca in ((i, 1.0), (i + 1, -1.0)):
            for b, cb in ((i, 1.0), (i + 1, -1.0)):
                A[a, b] += lam_i * ca * cb
    for i, mu_i in enumerate(mu):  # rib i: nodes i, i + 1, i + 2 with (1, -2, 1)
        for a, ca in ((i, 1.0), (i + 1, -2.0), (i + 2, 1.0)):
            for b, cb in ((i, 1.0), (i + 1, -2.0), (i + 2, 1.0)):
                A[a, b] += mu_i * ca * cb
    return A


def _band_to_dense(ab: np.ndarray) -> np.ndarray:
    n = ab.shape[1]
    A = np.zeros((n, n))
    for k in range(3):  # ab[2 - k, j] = A[j - k, j]
        for j in range(k, n):
            A[j - k, j] = A[j, j - k] = ab[2 - k, j]
    return A


@pytest.fixture
def empty_band_cache():
    """An empty stiffness-band cache (the mutation run's stats pass fills it before each mutant's tests)."""
    saved = dict(model._STIFFNESS_BANDS)
    model._STIFFNESS_BANDS.clear()
    yield model._STIFFNESS_BANDS
    model._STIFFNESS_BANDS.clear()
    model._STIFFNESS_BANDS.update(saved)


def test_stiffness_band_on_a_miss_and_a_hit_is_e_plus_s(empty_band_cache):
    rng = np.random.default_rng(3)
    for n in (2, 3, 4, 9):
        lam, mu = rng.uniform(0.1, 2.0, n - 1), rng.uniform(0.1, 2.0, max(n - 2, 0))
        emap = ElasticMap.create(n, lam=lam, mu=mu)
        want = _dense_stiffness(lam, mu, n)
        for _ in range(2):  # first call computes, second reads the cache
            ab = emap.stiffness_band()
            assert ab.shape == (3, n)
            np.testing.assert_allclose(_band_to_dense(ab), want, rtol=1e-14, atol=1e-15)
            ab[:] = -1.0  # a copy: the cached band must not change
        assert emap.stretching_band().shape == (3, n) and emap.bending_band().shape == (3, n)
        np.testing.assert_allclose(_band_to_dense(emap.stretching_band()), _dense_stiffness(lam, [], n), atol=1e-15)


def test_stiffness_band_cache_tells_lambda_from_mu(empty_band_cache):
    n = 6
    base = ElasticMap.create(n, lam=0.5, mu=0.25)
    other_lam = ElasticMap.create(n, lam=0.75, mu=0.25)
    other_mu = ElasticMap.create(n, lam=0.5, mu=0.125)
    for emap in (base, other_lam, other_mu, base):
        np.testing.assert_allclose(
            _band_to_dense(emap.stiffness_band()), _dense_stiffness(emap.lam, emap.mu, n), rtol=1e-14, atol=1e-15
        )


def test_stiffness_band_cache_keeps_at_most_its_size(empty_band_cache):
    size = model._STIFFNESS_CACHE_SIZE
    maps = [ElasticMap.create(4, lam=1.0 + k, mu=0.5) for k in range(size + 5)]
    for emap in maps:
        emap.stiffness_band()
        assert len(empty_band_cache) <= size
    assert len(empty_band_cache) == size
    for emap in maps[:6] + maps[-3:]:  # evicted (oldest first) and kept entries both give E + S
        np.testing.assert_allclose(
            _band_to_dense(emap.stiffness_band()), _dense_stiffness(emap.lam, emap.mu, 4), rtol=1e-14
        )


@pytest.mark.parametrize("kind", [np.float64, np.float32, np.int64, np.array])
def test_numpy_scalar_stiffnesses_equal_python_ones(kind):
    emap = ElasticMap.create(5, lam=kind(3), mu=kind(2))
    np.testing.assert_array_equal(emap.lam, np.full(4, 3.0))
    np.testing.assert_array_equal(emap.mu, np.full(3, 2.0))
    assert emap.lam.dtype == float and emap.mu.dtype == float
    zero = ElasticMap.create(5, lam=kind(0), mu=np.zeros(3))  # zero stiffness is allowed in every form
    np.testing.assert_array_equal(zero.lam, np.zeros(4))
    np.testing.assert_array_equal(zero.mu, np.zeros(3))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(lam=np.float64("nan")), "lam must be finite, got "),
        (dict(mu=np.array([1.0, np.inf, 1.0])), "mu must be finite, got "),
        (dict(lam=np.float64(-0.5)), "lam must be non-negative, got "),
        (dict(mu=np.array([1.0, -1e-300, 1.0])), "mu must be non-negative, got "),
    ],
)
def test_bad_array_stiffnesses_are_named(kwargs, message):
    with pytest.raises(ValueError) as info:
        ElasticMap.create(5, **kwargs)
    assert message in str(info.value)
