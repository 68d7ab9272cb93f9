"""Tests written for the mutants of elmap_cvx/core/initialisation.py that survived the mutmut run
(issue 18, tests/MUTANTS.md): interpolated distance downsampling against a brute-force walk along the
polyline, the line distance in every dimension with an empty minor cache, and the checks of
user-given initial nodes."""

import numpy as np
import pytest

from elmap_cvx.core import initialisation
from elmap_cvx.core.initialisation import distance_interpolated, initial_nodes


def _walk(G: np.ndarray, s_target: float) -> np.ndarray:
    """The point at arc length s_target along the polyline G, one segment at a time."""
    for a, b in zip(G[:-1], G[1:]):
        length = float(np.linalg.norm(b - a))
        if s_target <= length and length > 0:
            return a + (s_target / length) * (b - a)
        s_target -= length
    return G[-1].copy()


@pytest.mark.parametrize(
    "G",
    [
        np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 12.0], [0.0, 0.0, 12.0]]),
        np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 2.0], [1.0, 2.0], [4.0, 6.0]]),  # repeats
        np.array([[0.0, 0.0], [2.0, 0.0]]),  # M = 2
        np.array([[0.0], [1.0], [3.0], [3.0], [7.0], [8.0]]),  # d = 1
        np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 1.0], [10.0, 2.0]]),  # targets on the first segment
    ],
)
def test_distance_interpolated_by_a_walk_along_the_polyline(G):
    L = float(np.sum(np.linalg.norm(np.diff(G, axis=0), axis=1)))
    for N in (n for n in (2, 3, 5) if n <= G.shape[0]):
        Y = distance_interpolated(G, N)
        expected = np.array([_walk(G, k * L / (N - 1)) for k in range(N)])
        np.testing.assert_allclose(Y, expected, rtol=0, atol=1e-12 * L)


def _line_distance_by_projection(P, a, b):
    v = b - a
    if not v.any():
        return np.linalg.norm(P - a, axis=1)
    w = P - a
    return np.linalg.norm(w - np.outer(w @ v / (v @ v), v), axis=1)


@pytest.mark.parametrize("d", [1, 2, 3, 4, 7, 16, 17])
def test_line_distance_in_every_dimension_with_an_empty_cache(d, monkeypatch):
    monkeypatch.setattr(initialisation, "_PAIRS", {})  # as in a fresh interpreter
    rng = np.random.default_rng(d)
    P, a, b = rng.normal(size=(9, d)), rng.normal(size=d), rng.normal(size=d)
    got = initialisation._line_distance(P, a, b)
    assert got.shape == (9,)
    np.testing.assert_allclose(got, _line_distance_by_projection(P, a, b), rtol=1e-9, atol=1e-12)
    if 2 < d <= initialisation._MINOR_MAX_DIM:
        i, j = initialisation._PAIRS[d]
        assert len(i) == d * (d - 1) // 2 and np.all(i < j)
    np.testing.assert_allclose(initialisation._line_distance(P, a, a), np.linalg.norm(P - a, axis=1))


def test_user_nodes_are_float_copies():
    G = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    user = [[0, 0], [2, 0]]
    Y = initial_nodes(user, G, None)
    assert Y.dtype == float
    np.testing.assert_array_equal(Y, [[0.0, 0.0], [2.0, 0.0]])
    assert initial_nodes(lambda G, n: [[0, 0], [1, 1], [2, 0]], G, 3).dtype == float


@pytest.mark.parametrize(
    "method, message",
    [
        (object(), "method: initial nodes must be a numeric (N, d) array"),
        ([[0.0, 0.0]], "method (number of initial nodes): needs N >= 2 nodes, got N=1"),
        ([[0.0, 0.0], [1.0, 1.0], [1.0, np.nan]], "method: initial nodes contain NaN or inf (first at row 2)"),
    ],
)
def test_user_node_messages(method, message):
    G = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    with pytest.raises(ValueError) as info:
        initial_nodes(method, G, None)
    assert str(info.value).startswith(message), str(info.value)


def test_data_and_option_messages():
    G = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    cases = [
        (lambda: initial_nodes("naive", np.zeros((1, 2)), 2), "G: needs at least 2 points, got M=1"),
        (lambda: initial_nodes("naive", np.zeros(4), 2), "G: must be a 2-D (M, d) array"),
        (
            lambda: initialisation.distance(np.ones((4, 2)), 3),
            "G: data has zero path length (all points coincide), distance-based initialisation is undefined",
        ),
        (
            lambda: initialisation.douglas_peucker_indices(G),
            "douglas_peucker: give exactly one of n_nodes and epsilon (got n_nodes=None, epsilon=None)",
        ),
        (lambda: initialisation.douglas_peucker_indices(G, epsilon="abc"), "epsilon: must be a real number, got 'abc'"),
        (
            lambda: initial_nodes("nope", G, 2),
            "method: unknown initialisation method 'nope'; valid names are "
            + ", ".join(repr(k) for k in initialisation.INITIALISERS)
            + ", or pass an array or a callable",
        ),
        (lambda: initial_nodes("naive", G, 2, foo=1), "options: ['foo'] not accepted by 'naive' (accepted: none)"),
        (
            lambda: initial_nodes("douglas peucker", G, 2, foo=1),
            "options: ['foo'] not accepted by 'douglas-peucker' (accepted: epsilon)",
        ),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value).startswith(message), str(info.value)


def test_short_paths_and_spaced_names():
    G = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.2]])  # path length 0.3 < 1
    np.testing.assert_allclose(initialisation.distance_interpolated(G, 3), [[0, 0], [0.1, 0.05], [0.1, 0.2]])
    np.testing.assert_array_equal(initial_nodes("Douglas Peucker", G, 2), G[[0, 2]])
    np.testing.assert_array_equal(
        initial_nodes(" DISTANCE INTERPOLATED ", G, 3), initialisation.distance_interpolated(G, 3)
    )


def test_callable_initialisers_get_n_nodes_as_given_and_are_named():
    G = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    seen = []

    def ends(G, n):
        seen.append(n)
        return G[[0, -1]]

    np.testing.assert_array_equal(initial_nodes(ends, G, None), G[[0, 2]])
    assert seen == [None]
    with pytest.raises(ValueError, match="n_nodes: needs N >= 2 nodes, got N=1"):
        initial_nodes(ends, G, 1)

    def flat(G, n):
        return np.zeros(4)

    import functools

    for func, label in ((flat, "method flat"), (functools.partial(flat), "method partial")):
        with pytest.raises(ValueError) as info:
            initial_nodes(func, G, None)
        assert str(info.value).startswith(f"{label}: initial nodes must be a 2-D (N, d) array"), str(info.value)


def _shuffled_arc(M: int = 400) -> np.ndarray:
    rng = np.random.default_rng(11)
    t = rng.permutation(np.linspace(0.0, 3.0, M))
    return np.column_stack([np.cos(t), np.sin(2.0 * t)]) + 0.01 * rng.normal(size=(M, 2))


def test_cloud_passes_its_options_and_defaults_to_seed_0():
    from elmap_cvx.core.cloud_init import cloud_nodes

    G = _shuffled_arc()
    n = 12
    # preconditions: the seed and the number of centres change the answer, else nothing below could fail
    assert not np.array_equal(cloud_nodes(G, n, seed=0), cloud_nodes(G, n, seed=1))
    assert not np.array_equal(cloud_nodes(G, n, coarse=5, seed=3), cloud_nodes(G, n, seed=3))
    np.testing.assert_array_equal(initialisation.cloud(G, n), cloud_nodes(G, n, coarse=None, seed=0))
    np.testing.assert_array_equal(initialisation.cloud(G, n, seed=1), cloud_nodes(G, n, seed=1))
    np.testing.assert_array_equal(initialisation.cloud(G, n, coarse=5, seed=3), cloud_nodes(G, n, coarse=5, seed=3))
    via_name = initialisation.initial_nodes("cloud", G, n, coarse=5, seed=3)
    np.testing.assert_array_equal(via_name, cloud_nodes(G, n, coarse=5, seed=3))
