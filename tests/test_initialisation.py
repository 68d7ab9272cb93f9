"""Initial node placement (Sec. IV-C): naive, distance-based, Douglas-Peucker, dispatch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from elmap_cvx.core.initialisation import (
    INITIALISERS,
    distance,
    distance_indices,
    distance_interpolated,
    douglas_peucker,
    douglas_peucker_indices,
    initial_nodes,
    naive,
)


def random_curve(M: int, d: int, seed: int) -> np.ndarray:
    """A random walk: generic (no three points collinear, no ties) in d >= 2."""
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.standard_normal((M, d)), axis=0)


def read_only(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


# ---------------------------------------------------------------- plain references (slow, obvious)


def line_dist(p, a, b) -> float:
    """Distance of p to the infinite line through a, b (to a if a == b), written out by hand."""
    d = len(p)
    w = [p[i] - a[i] for i in range(d)]
    v = [b[i] - a[i] for i in range(d)]
    vv = sum(x * x for x in v)
    if vv == 0.0:
        return math.sqrt(sum(x * x for x in w))
    s = 0.0
    for i in range(d):
        for j in range(i + 1, d):
            m = w[i] * v[j] - w[j] * v[i]
            s += m * m
    return math.sqrt(s / vv)


def dp_bruteforce(G: np.ndarray, N: int) -> list[int]:
    """Add the globally farthest point (lowest index on ties), recomputing every distance each step."""
    P = G.tolist()
    keep = [0, len(P) - 1]
    while len(keep) < N:
        ks = sorted(keep)
        best, arg = -1.0, -1
        for a, b in zip(ks, ks[1:]):
            for j in range(a + 1, b):
                dist = line_dist(P[j], P[a], P[b])
                if dist > best:
                    best, arg = dist, j
        keep.append(arg)
    return sorted(keep)


def dp_recursive(G: np.ndarray, eps: float) -> list[int]:
    """Textbook Douglas-Peucker (1973): split at the farthest point while it is farther than eps."""
    P = G.tolist()

    def rec(a: int, b: int) -> list[int]:
        best, arg = -1.0, -1
        for j in range(a + 1, b):
            dist = line_dist(P[j], P[a], P[b])
            if dist > best:
                best, arg = dist, j
        if arg < 0 or not best > eps:
            return []
        return rec(a, arg) + [arg] + rec(arg, b)

    return sorted([0] + rec(0, len(P) - 1) + [len(P) - 1])


# ---------------------------------------------------------------- naive


def test_naive_picks_linspace_rows():
    G = np.arange(11.0)[:, None] * np.array([1.0, -2.0])
    np.testing.assert_array_equal(naive(G, 4), G[[0, 3, 6, 10]])
    G = random_curve(1000, 3, 0)
    idx = [int(i) for i in np.linspace(0, 999, 100)]
    assert idx[:3] == [0, 10, 20] and idx[-1] == 999
    np.testing.assert_array_equal(naive(G, 100), G[idx])


def test_naive_all_rows_when_n_equals_m():
    G = random_curve(7, 2, 1)
    np.testing.assert_array_equal(naive(G, 7), G)


# ---------------------------------------------------------------- distance-based


@pytest.mark.parametrize("d", [1, 2, 3])
def test_distance_on_uniform_line_is_evenly_spaced(d):
    M, N = 1000, 37
    direction = np.arange(1.0, d + 1.0) / np.linalg.norm(np.arange(1.0, d + 1.0))
    G = 0.5 + np.arange(M)[:, None] * 0.01 * direction
    Y = distance(G, N)
    assert Y.shape == (N, d)
    np.testing.assert_array_equal(Y[0], G[0])
    np.testing.assert_array_equal(Y[-1], G[-1])
    gaps = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    Delta = 0.01 * (M - 1) / (N - 1)
    assert np.all(np.abs(gaps - Delta) <= 0.01 + 1e-12)  # within one data step


def test_distance_nodes_are_rows_of_g_chosen_by_the_first_sample_reaching_k_delta(curve2d):
    G = curve2d
    N = 50
    idx = distance_indices(G, N)
    Y = distance(G, N)
    assert len(idx) == N and idx[0] == 0 and idx[-1] == len(G) - 1
    np.testing.assert_array_equal(Y, G[idx])
    # the walk of the published code, written as a loop
    s = [0.0]
    for j in range(1, len(G)):
        s.append(s[-1] + float(np.linalg.norm(G[j] - G[j - 1])))
    Delta = s[-1] / (N - 1)
    expected = [0]
    for k in range(1, N - 1):
        expected.append(next(j for j in range(len(G)) if s[j] >= k * Delta))
    expected.append(len(G) - 1)
    np.testing.assert_array_equal(idx, expected)


def test_distance_takes_the_sample_exactly_at_k_delta():
    G = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])  # s = 0, 1, 2, 3, 4
    np.testing.assert_array_equal(distance_indices(G, 3), [0, 2, 4])  # s_2 = Delta = 2 exactly
    np.testing.assert_array_equal(distance_indices(G, 5), [0, 1, 2, 3, 4])


def test_distance_hand_example_with_long_steps_still_gives_n_nodes():
    G = np.array([[0.0], [1.0], [3.0], [6.0], [10.0]])  # s = 0, 1, 3, 6, 10
    np.testing.assert_array_equal(distance(G, 3), [[0.0], [6.0], [10.0]])
    # Delta = 2.5: targets 2.5, 5, 7.5 -> samples 2, 3, 4; the last node is forced to sample 4 too
    np.testing.assert_array_equal(distance(G, 5), [[0.0], [3.0], [6.0], [10.0], [10.0]])


def test_distance_interpolated_equal_arc_length_on_a_staircase():
    # axis-aligned staircase, irregularly sampled (repeated samples included): arc length = x + y
    rng = np.random.default_rng(3)
    corners = np.cumsum(
        np.vstack([[0.0, 0.0], rng.uniform(0.1, 2.0, (12, 2)) * np.tile([[1, 0], [0, 1]], (6, 1))]), axis=0
    )
    pieces = [corners[:1]]
    for a, b in zip(corners[:-1], corners[1:]):
        t = np.sort(rng.uniform(0.0, 1.0, rng.integers(0, 6)))
        pieces.append(a + t[:, None] * (b - a))
        pieces.append(np.repeat(b[None], rng.integers(1, 3), axis=0))
    G = np.vstack(pieces)
    assert np.any(np.all(np.diff(G, axis=0) == 0, axis=1))  # repeated samples present
    N = 23
    Y = distance_interpolated(G, N)
    assert Y.shape == (N, 2)
    s = Y.sum(axis=1) - G[0].sum()
    L = G[-1].sum() - G[0].sum()
    np.testing.assert_allclose(s, np.arange(N) * L / (N - 1), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(Y[[0, -1]], G[[0, -1]])


def test_distance_interpolated_on_irregular_line_is_equally_spaced_in_3d():
    rng = np.random.default_rng(4)
    t = np.sort(rng.uniform(0.0, 5.0, 200))
    G = np.array([1.0, -1.0, 2.0]) + t[:, None] * np.array([2.0, 1.0, -2.0]) / 3.0
    Y = distance_interpolated(G, 30)
    gaps = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    np.testing.assert_allclose(gaps, (t[-1] - t[0]) / 29, rtol=0, atol=1e-12)


@pytest.mark.parametrize("fn", [distance, distance_interpolated])
def test_zero_path_length_raises(fn):
    with pytest.raises(ValueError, match="zero path length"):
        fn(np.ones((10, 2)), 3)


# ---------------------------------------------------------------- Douglas-Peucker, node count


@pytest.mark.parametrize("d", [1, 2, 3, 5, 20])
def test_dp_n_nodes_matches_bruteforce_on_random_curves(d):
    rng = np.random.default_rng(100 + d)
    for trial in range(25 if d <= 3 else 8):
        M = int(rng.integers(2, 120))
        N = int(rng.integers(2, M + 1))
        G = random_curve(M, d, seed=1000 * d + trial)
        got = douglas_peucker_indices(G, n_nodes=N)
        assert got.tolist() == dp_bruteforce(G, N), (d, trial, M, N)


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 3).flatmap(
        lambda d: st.lists(st.lists(st.integers(-3, 3), min_size=d, max_size=d), min_size=2, max_size=25)
    ),
    st.data(),
)
def test_dp_n_nodes_matches_bruteforce_with_ties_and_repeated_points(points, data):
    # a small integer grid: many exactly equal distances, repeated points and coincident segment ends
    G = np.array(points, dtype=float)
    N = data.draw(st.integers(2, len(G)))
    assert douglas_peucker_indices(G, n_nodes=N).tolist() == dp_bruteforce(G, N)


def test_dp_returns_exactly_n_sorted_unique_rows():
    G = random_curve(500, 2, 7)
    for N in (2, 3, 17, 100, 499, 500):
        idx = douglas_peucker_indices(G, n_nodes=N)
        assert len(idx) == N and len(set(idx.tolist())) == N
        assert idx[0] == 0 and idx[-1] == 499 and np.all(np.diff(idx) > 0)
        np.testing.assert_array_equal(douglas_peucker(G, n_nodes=N), G[idx])


@pytest.mark.parametrize("d", [1, 2, 3])
def test_dp_on_collinear_data_still_returns_n_nodes_lowest_index_first(d):
    G = np.arange(50.0)[:, None] * (2.0 ** -np.arange(d))  # exactly collinear in floating point
    np.testing.assert_array_equal(douglas_peucker_indices(G, n_nodes=6), [0, 1, 2, 3, 4, 49])


def test_dp_picks_the_farthest_point_first_hand_example():
    # first line y = 0: distances 1, 3, 2 -> point 2; then point 3 is 7/sqrt(13) from the line
    # through points 2 and 4 and point 1 is 5/sqrt(13) from the line through points 0 and 2
    G = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, -3.0], [3.0, 2.0], [4.0, 0.0]])
    np.testing.assert_array_equal(douglas_peucker_indices(G, n_nodes=3), [0, 2, 4])
    assert line_dist(G[3], G[2], G[4]) == pytest.approx(7 / np.sqrt(13))
    assert line_dist(G[1], G[0], G[2]) == pytest.approx(5 / np.sqrt(13))
    np.testing.assert_array_equal(douglas_peucker_indices(G, n_nodes=4), [0, 2, 3, 4])


def test_dp_uses_the_infinite_line_not_the_segment():
    # point 1 lies beyond the end of segment [0, 2] but on its line: distance 0, point 2 is farther
    G = np.array([[0.0, 0.0], [5.0, 0.0], [1.0, 0.0], [1.0, 0.5], [2.0, 0.0]])
    assert douglas_peucker_indices(G, n_nodes=3).tolist() == [0, 3, 4]
    assert douglas_peucker_indices(G, n_nodes=4).tolist() == [0, 1, 3, 4]


@pytest.mark.parametrize("d", [2, 3])
def test_dp_indices_invariant_to_translation_scaling_rotation(d):
    rng = np.random.default_rng(d)
    Q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    for seed in range(10):
        G = random_curve(300, d, seed)
        for N in (5, 40):
            ref = douglas_peucker_indices(G, n_nodes=N)
            moved = 3.7 * G @ Q.T + rng.uniform(-100, 100, d)
            np.testing.assert_array_equal(douglas_peucker_indices(moved, n_nodes=N), ref)
        eps = 0.8
        ref = douglas_peucker_indices(G, epsilon=eps)
        np.testing.assert_array_equal(douglas_peucker_indices(2.0 * G + 5.0, epsilon=2 * eps), ref)


# ---------------------------------------------------------------- Douglas-Peucker, epsilon


@pytest.mark.parametrize("d", [1, 2, 3])
def test_dp_epsilon_matches_recursive_reference_and_bounds_dropped_points(d):
    rng = np.random.default_rng(200 + d)
    for trial in range(20):
        M = int(rng.integers(2, 150))
        G = random_curve(M, d, seed=3000 * d + trial)
        eps = float(rng.choice([0.0, 0.3, 1.0, 3.0]))
        got = douglas_peucker_indices(G, epsilon=eps)
        assert got.tolist() == dp_recursive(G, eps)
        for a, b in zip(got[:-1], got[1:]):
            v = G[b] - G[a]
            for j in range(a + 1, b):
                w = G[j] - G[a]
                r = w - (w @ v / (v @ v)) * v if v @ v > 0 else w
                assert np.linalg.norm(r) <= eps + 1e-9


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.lists(st.integers(-3, 3), min_size=2, max_size=2), min_size=2, max_size=25),
    st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0]),
)
def test_dp_epsilon_matches_recursive_reference_on_integer_grid(points, eps):
    G = np.array(points, dtype=float)
    assert douglas_peucker_indices(G, epsilon=eps).tolist() == dp_recursive(G, eps)


def test_dp_epsilon_zero_keeps_all_points_of_a_curve_without_collinear_points():
    t = np.linspace(0.0, 1.5 * np.pi, 200)
    G = np.column_stack([np.cos(t), np.sin(t), t**2])  # strictly convex arcs: no three collinear
    np.testing.assert_array_equal(douglas_peucker_indices(G, epsilon=0.0), np.arange(200))


def test_dp_large_epsilon_keeps_only_the_ends(curve2d):
    np.testing.assert_array_equal(douglas_peucker(curve2d, epsilon=1e6), curve2d[[0, -1]])


# ---------------------------------------------------------------- dispatch


def test_registry_names():
    assert set(INITIALISERS) == {"naive", "distance", "distance-interpolated", "douglas-peucker", "cloud"}


@pytest.mark.parametrize("name", sorted(INITIALISERS))
def test_initial_nodes_by_name_equals_the_function(name, curve2d):
    np.testing.assert_array_equal(initial_nodes(name, curve2d, 20), INITIALISERS[name](curve2d, 20))


def test_initial_nodes_name_spelling_and_epsilon_option(curve2d):
    np.testing.assert_array_equal(initial_nodes("Distance_Interpolated", curve2d, 9), distance_interpolated(curve2d, 9))
    np.testing.assert_array_equal(
        initial_nodes("douglas-peucker", curve2d, None, epsilon=0.5), douglas_peucker(curve2d, epsilon=0.5)
    )


def test_initial_nodes_user_array_is_validated_and_copied(curve2d):
    Y0 = curve2d[::30][:10].copy()
    out = initial_nodes(Y0, curve2d, 10)
    np.testing.assert_array_equal(out, Y0)
    assert not np.shares_memory(out, Y0)
    assert initial_nodes(Y0.tolist(), curve2d, None).shape == (10, 2)
    with pytest.raises(ValueError, match="n_nodes=11"):
        initial_nodes(Y0, curve2d, 11)
    with pytest.raises(ValueError, match="d=3"):
        initial_nodes(np.zeros((10, 3)), curve2d, 10)
    bad = Y0.copy()
    bad[4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        initial_nodes(bad, curve2d, 10)
    with pytest.raises(ValueError, match="2-D"):
        initial_nodes(np.zeros(10), curve2d, 10)


def test_initial_nodes_callable_gets_g_and_n_and_its_result_is_validated(curve2d):
    seen = {}

    def every_other(G, N):
        seen["args"] = (G.shape, N, G.flags.writeable)
        return G[:: len(G) // N][:N]

    out = initial_nodes(every_other, curve2d, 12)
    assert seen["args"] == (curve2d.shape, 12, False)
    np.testing.assert_array_equal(out, curve2d[:: len(curve2d) // 12][:12])
    with pytest.raises(ValueError, match="n_nodes=12"):
        initial_nodes(lambda G, N: G[:5], curve2d, 12)


def test_inputs_are_not_modified(curve2d):
    G = read_only(curve2d)
    Y0 = read_only(curve2d[:10])
    for name in INITIALISERS:
        initial_nodes(name, G, 15)
    douglas_peucker(G, epsilon=0.1)
    initial_nodes(Y0, G, 10)
    initial_nodes(lambda g, n: g[:n], G, 10)
    np.testing.assert_array_equal(G, curve2d)


# ---------------------------------------------------------------- bad input

G_OK = random_curve(40, 2, 9)


@pytest.mark.parametrize("fn", [naive, distance, distance_interpolated, douglas_peucker])
@pytest.mark.parametrize(
    "G, N, match",
    [
        (np.where(np.arange(80).reshape(40, 2) == 7, np.nan, G_OK), 5, "NaN or inf.*point 3"),
        (np.where(np.arange(80).reshape(40, 2) == 7, np.inf, G_OK), 5, "NaN or inf"),
        (G_OK[:, 0], 5, "G: must be a 2-D"),
        (G_OK[None], 5, "G: must be a 2-D"),
        (G_OK[:1], 2, "G: needs at least 2 points"),
        (G_OK, 1, "n_nodes: needs N >= 2"),
        (G_OK, 41, "n_nodes: N=41 is larger than the number of data points M=40"),
        (G_OK, 5.5, "n_nodes: must be an integer"),
        (G_OK, True, "n_nodes: must be an integer"),
        ("abc", 5, "G: must be a numeric"),
    ],
)
def test_bad_input_raises_naming_the_argument(fn, G, N, match):
    with pytest.raises(ValueError, match=match):
        fn(G, N)


def test_dp_argument_errors():
    with pytest.raises(ValueError, match="exactly one of n_nodes and epsilon"):
        douglas_peucker(G_OK)
    with pytest.raises(ValueError, match="exactly one of n_nodes and epsilon"):
        douglas_peucker(G_OK, n_nodes=5, epsilon=0.1)
    with pytest.raises(ValueError, match="epsilon: must be >= 0"):
        douglas_peucker(G_OK, epsilon=-0.1)
    with pytest.raises(ValueError, match="epsilon: must be finite"):
        douglas_peucker(G_OK, epsilon=np.nan)


def test_initial_nodes_errors():
    with pytest.raises(
        ValueError,
        match="unknown initialisation method 'random'.*'naive', 'distance', 'distance-interpolated', 'douglas-peucker'",
    ):
        initial_nodes("random", G_OK, 5)
    with pytest.raises(ValueError, match="epsilon.*not accepted by 'naive'"):
        initial_nodes("naive", G_OK, 5, epsilon=1.0)
    with pytest.raises(ValueError, match="n_nodes: required"):
        initial_nodes("distance", G_OK, None)
    with pytest.raises(ValueError, match="options"):
        initial_nodes(G_OK[:5], G_OK, 5, epsilon=1.0)
