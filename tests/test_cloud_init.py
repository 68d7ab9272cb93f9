"""init='cloud' (elmap_cvx/core/cloud_init.py): an ordered initial map for an unordered point cloud."""

import warnings

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import metrics
from elmap_cvx.core.cloud_init import cloud_nodes, kmeans_centres, longest_tree_path


def _helix(M=6000, noise=0.05, seed=0):
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0.0, 1.0, M))
    X = np.c_[np.cos(4 * np.pi * s), np.sin(4 * np.pi * s), 2 * s] + noise * rng.standard_normal((M, 3))
    t = np.linspace(0.0, 1.0, 2000)
    curve = np.c_[np.cos(4 * np.pi * t), np.sin(4 * np.pi * t), 2 * t]
    return X[rng.permutation(M)], curve


def test_the_map_follows_a_shuffled_helix_in_order():
    X, curve = _helix()
    Y = cloud_nodes(X, 40)
    assert Y.shape == (40, 3)
    true_length = metrics.path_length(curve)
    assert 0.8 * true_length <= metrics.path_length(Y) <= 1.2 * true_length
    assert metrics.frechet(curve, Y) < 0.35  # in order along the curve, not across the turns
    steps = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    np.testing.assert_allclose(steps, steps.mean(), rtol=0.05)  # equal arc length (chords at the bends)
    ends = sorted([np.linalg.norm(Y[0] - curve[0]), np.linalg.norm(Y[0] - curve[-1])])
    assert ends[0] < 0.35  # starts at one end of the helix


def test_the_map_starts_at_the_end_nearer_the_first_row():
    X, curve = _helix(seed=1)
    for first in (curve[0], curve[-1]):
        G = np.vstack([first, X])
        Y = cloud_nodes(G, 30)
        assert np.linalg.norm(Y[0] - first) < np.linalg.norm(Y[-1] - first)


def test_translating_and_scaling_the_cloud_moves_the_map_alike():
    X, _ = _helix(M=3000, seed=2)
    Y = cloud_nodes(X, 25, seed=4)
    shift, scale = np.array([100.0, -3.0, 7.5]), 250.0
    np.testing.assert_allclose(cloud_nodes(scale * X + shift, 25, seed=4), scale * Y + shift, atol=1e-9 * scale)


def test_em_from_the_cloud_map_beats_the_time_order_initialisations_on_a_shuffled_cloud():
    X, _ = _helix(M=5000, seed=3)
    kw = dict(n_nodes=40, lam=0.01, mu=0.001, weights="uniform", max_iter=400)
    cloud = em.fit(X, init="cloud", **kw)
    with pytest.warns(UserWarning, match="unordered"):
        distance = em.fit(X, init="distance", **kw)
    assert cloud.stop_reason == "assignment"
    assert cloud.energies[-1] < distance.energies[-1]
    assert np.all(np.diff(cloud.energies) <= 1e-12 * cloud.energies[0])


def test_longest_tree_path_orders_points_on_a_line():
    rng = np.random.default_rng(7)
    t = rng.permutation(np.linspace(0.0, 1.0, 30))
    P = np.c_[t, 2 * t]
    order = longest_tree_path(P)
    assert sorted(order.tolist()) == list(range(30))
    assert np.all(np.diff(t[order]) > 0) or np.all(np.diff(t[order]) < 0)


def test_kmeans_centres_are_the_means_of_their_clusters():
    rng = np.random.default_rng(0)
    S = np.vstack([rng.normal(c, 0.1, (200, 2)) for c in ([0, 0], [5, 0], [0, 5])])
    C = kmeans_centres(S, 3, np.random.default_rng(1), iterations=50)
    labels = np.argmin(((S[:, None, :] - C[None]) ** 2).sum(-1), axis=1)  # brute-force nearest centre
    for j in range(len(C)):
        np.testing.assert_allclose(C[j], S[labels == j].mean(axis=0), atol=1e-12)
    assert sorted(np.round(C).tolist()) == [[0, 0], [0, 5], [5, 0]]


def test_degenerate_and_bad_inputs():
    P = np.tile([1.0, 2.0], (10, 1))
    np.testing.assert_array_equal(cloud_nodes(P, 4), np.tile([1.0, 2.0], (4, 1)))
    with pytest.raises(ValueError, match="coarse"):
        cloud_nodes(np.random.default_rng(0).normal(size=(50, 2)), 5, coarse=1)
    with pytest.raises(ValueError, match=r"\(M, d\)"):
        cloud_nodes(np.zeros(5), 3)


def test_cloud_is_a_named_initialisation_with_its_options():
    X, _ = _helix(M=2000, seed=5)
    a = em.fit(X, n_nodes=20, init="cloud", init_options={"seed": 3, "coarse": 15}, max_iter=3)
    np.testing.assert_array_equal(a.initial_nodes, cloud_nodes(X, 20, coarse=15, seed=3))
    with pytest.raises(ValueError, match="not accepted by 'cloud'"):
        em.fit(X, n_nodes=20, init="cloud", init_options={"epsilon": 1.0})
    with pytest.raises(ValueError, match="n_nodes"):
        em.fit(X, n_nodes=3000, init="cloud")


def test_fit_warns_when_rows_are_not_in_time_order_and_names_its_arguments():
    X, _ = _helix(M=1000, seed=6)
    with pytest.warns(UserWarning, match='init="cloud"'):
        em.fit(X, n_nodes=20, max_iter=2)
    ordered = np.c_[np.linspace(0.0, 1.0, 500), np.sin(np.linspace(0.0, 6.0, 500))]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        em.fit(ordered, n_nodes=20, max_iter=2)  # a time series: no warning
        em.fit(X, n_nodes=20, init="cloud", max_iter=2)  # the cloud init: no warning
    with pytest.raises(ValueError, match=r"^weights: unknown weighting 'foo'"):
        em.fit(ordered, weights="foo")
    with pytest.raises(ValueError, match=r"^init: unknown initialisation method 'bogus'"):
        em.fit(ordered, init="bogus")


def test_rows_look_unordered_tells_a_shuffled_cloud_from_time_series():
    from elmap_cvx.core.demonstration import rows_look_unordered

    rng = np.random.default_rng(8)
    for shape in ("Angle", "Spoon", "heee"):
        X = em.datasets.lasa(shape)[0].positions
        assert not rows_look_unordered(X)
        assert rows_look_unordered(rng.permutation(X))
    assert not rows_look_unordered(rng.permutation(em.datasets.lasa("Angle")[0].positions[:99]))  # too short to tell
