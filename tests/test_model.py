"""The banded operators and energies against dense, textbook constructions."""

import numpy as np
import pytest

from elmap_cvx.core.model import ElasticMap, band_matvec, band_to_dense, cluster_sums, energy_gradient, energy_terms
from elmap_cvx.core.reference import dense_bending, dense_stretching


@pytest.mark.parametrize("n", [2, 3, 4, 7, 50])
def test_bands_match_dense_matrices(n):
    emap = ElasticMap.create(n, lam=0.3, mu=0.7)
    np.testing.assert_allclose(band_to_dense(emap.stretching_band()), dense_stretching(n, 0.3), atol=1e-15)
    np.testing.assert_allclose(band_to_dense(emap.bending_band()), dense_bending(n, 0.7), atol=1e-15)


def test_bending_rows_are_the_papers_pattern():
    S = band_to_dense(ElasticMap.create(8, lam=0.0, mu=1.0).bending_band())
    np.testing.assert_array_equal(S[0, :3], [1, -2, 1])
    np.testing.assert_array_equal(S[1, :4], [-2, 5, -4, 1])
    np.testing.assert_array_equal(S[3, 1:6], [1, -4, 6, -4, 1])
    E = band_to_dense(ElasticMap.create(5, lam=1.0, mu=0.0).stretching_band())
    np.testing.assert_array_equal(np.diag(E), [1, 2, 2, 2, 1])
    np.testing.assert_array_equal(np.diag(E, 1), [-1, -1, -1, -1])


def test_printed_bending_is_a_quarter():
    a = band_to_dense(ElasticMap.create(9, mu=0.4, bending="printed").bending_band())
    b = band_to_dense(ElasticMap.create(9, mu=0.4).bending_band())
    np.testing.assert_allclose(a, b / 4)


def test_quadratic_forms_equal_the_energy_sums():
    rng = np.random.default_rng(1)
    n = 12
    lam, mu = rng.uniform(0.1, 2, n - 1), rng.uniform(0.1, 2, n - 2)
    emap = ElasticMap.create(n, lam, mu)
    Y = rng.standard_normal((n, 3))
    UE = sum(lam[i] * np.sum((Y[i + 1] - Y[i]) ** 2) for i in range(n - 1))
    UR = sum(mu[i] * np.sum((Y[i] - 2 * Y[i + 1] + Y[i + 2]) ** 2) for i in range(n - 2))
    assert emap.stretching_energy(Y) == pytest.approx(UE, rel=1e-13)
    assert emap.bending_energy(Y) == pytest.approx(UR, rel=1e-13)
    assert np.trace(Y.T @ band_to_dense(emap.stretching_band()) @ Y) == pytest.approx(UE, rel=1e-12)
    assert np.trace(Y.T @ band_to_dense(emap.bending_band()) @ Y) == pytest.approx(UR, rel=1e-12)
    np.testing.assert_allclose(
        band_matvec(emap.stiffness_band(), Y), band_to_dense(emap.stiffness_band()) @ Y, atol=1e-12
    )


def test_gradient_matches_finite_differences():
    rng = np.random.default_rng(2)
    n, M = 6, 40
    emap = ElasticMap.create(n, 0.2, 0.05)
    G, w, Y = rng.standard_normal((M, 2)), rng.uniform(0.5, 1.5, M), rng.standard_normal((n, 2))
    a = rng.integers(0, n, M)
    grad = energy_gradient(emap, Y, G, w, a)
    h = 1e-6
    for i in range(n):
        for k in range(2):
            Yp, Ym = Y.copy(), Y.copy()
            Yp[i, k] += h
            Ym[i, k] -= h
            fd = (energy_terms(emap, Yp, G, w, a).total - energy_terms(emap, Ym, G, w, a).total) / (2 * h)
            assert grad[i, k] == pytest.approx(fd, abs=1e-7)


def test_cluster_sums_with_empty_clusters():
    G = np.array([[0.0, 0], [1, 1], [2, 2]])
    V, C = cluster_sums(G, np.array([1.0, 2, 3]), np.array([0, 0, 3]), 5)
    np.testing.assert_array_equal(V, [3, 0, 0, 3, 0])
    np.testing.assert_array_equal(C, [[2, 2], [0, 0], [0, 0], [6, 6], [0, 0]])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_nodes": 1}, "n_nodes"),
        ({"n_nodes": 2.5}, "n_nodes"),
        ({"lam": -1}, "lam"),
        ({"mu": np.nan}, "mu"),
        ({"lam": "0.1"}, "lam"),
        ({"lam": np.ones(3)}, "lam"),
        ({"bending": "quarter"}, "bending"),
    ],
)
def test_bad_parameters(kwargs, match):
    args = {"n_nodes": 10, "lam": 0.1, "mu": 0.1, **kwargs}
    with pytest.raises(ValueError, match=match):
        ElasticMap.create(**args)
