"""Tests for elmap_cvx.metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from elmap_cvx.core import compiled
from elmap_cvx.metrics import (
    JERK_STENCILS,
    angular_dissimilarity,
    curvature,
    frechet,
    frechet_bruteforce,
    frechet_curvature,
    max_constraint_error,
    path_length,
    resample_arclength,
    resample_index,
    rmse,
    total_jerk,
)


def _line(n: int, h: float = 1.0, direction=(1.0, 0.0)) -> np.ndarray:
    u = np.asarray(direction, dtype=float)
    return np.arange(n)[:, None] * h * u[None, :]


def _circle(n: int, r: float, closed: bool = True) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=closed)
    return r * np.column_stack([np.cos(t), np.sin(t)])


# --------------------------------------------------------------------------------------------------
# Fréchet distance
# --------------------------------------------------------------------------------------------------


@pytest.fixture(params=["compiled", "numpy"])
def frechet_path(request):
    """run a Fréchet test through the compiled recurrence and through the NumPy one."""
    if request.param == "numpy":
        with compiled.disabled():
            yield request.param
    else:
        if not compiled.AVAILABLE:
            pytest.skip("numba not installed")
        yield request.param


def test_frechet_matches_bruteforce_random_pairs(frechet_path):
    rng = np.random.default_rng(12345)
    sizes = [(1, 1), (1, 7), (9, 1), (2, 2), (2, 13), (17, 3), (30, 30), (41, 5), (5, 41)]
    sizes += [tuple(rng.integers(1, 40, size=2)) for _ in range(120)]
    for trial, (n, m) in enumerate(sizes):
        d = 1 + trial % 3
        P = rng.normal(size=(n, d)) * rng.uniform(0.1, 10)
        Q = rng.normal(size=(m, d)) + rng.normal(size=d)
        assert abs(frechet(P, Q) - frechet_bruteforce(P, Q)) <= 1e-12, (n, m, d)


def test_frechet_matches_bruteforce_with_ties(frechet_path):
    # integer grids give many equal distances, which stresses the min/max bookkeeping
    rng = np.random.default_rng(7)
    for _ in range(100):
        n, m = rng.integers(1, 20, size=2)
        d = int(rng.integers(1, 4))
        P = rng.integers(-3, 4, size=(n, d)).astype(float)
        Q = rng.integers(-3, 4, size=(m, d)).astype(float)
        assert abs(frechet(P, Q) - frechet_bruteforce(P, Q)) <= 1e-12


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    d=st.integers(1, 3),
    n=st.integers(1, 15),
    m=st.integers(1, 15),
    data=st.data(),
)
def test_frechet_matches_bruteforce_hypothesis(frechet_path, d, n, m, data):
    elems = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
    P = data.draw(hnp.arrays(np.float64, (n, d), elements=elems))
    Q = data.draw(hnp.arrays(np.float64, (m, d), elements=elems))
    assert abs(frechet(P, Q) - frechet_bruteforce(P, Q)) <= 1e-12 * max(1.0, frechet_bruteforce(P, Q))


@pytest.mark.parametrize("scale", [1e-300, 1e-160, 1e-3, 1.0, 1e3, 1e120])
def test_frechet_moves_with_translation_and_scaling(frechet_path, scale):
    """delta(cP + t, cQ + t) = c delta(P, Q); at 1e120 the compiled path hands over to NumPy, below
    1e-154 the squares of the differences underflow and both paths must rescale."""
    rng = np.random.default_rng(3)
    P, Q = rng.normal(size=(40, 2)), rng.normal(size=(25, 2)) + 0.5
    t = rng.normal(size=2) * scale
    assert frechet(scale * P + t, scale * Q + t) == pytest.approx(scale * frechet(P, Q), rel=1e-12)


def test_frechet_one_point_is_max_distance(frechet_path):
    rng = np.random.default_rng(1)
    P = rng.normal(size=(1, 3))
    Q = rng.normal(size=(25, 3))
    expected = np.linalg.norm(Q - P, axis=1).max()
    assert frechet(P, Q) == pytest.approx(expected, abs=1e-14)
    assert frechet(Q, P) == pytest.approx(expected, abs=1e-14)


def test_frechet_parallel_lines_offset():
    h = 0.37
    P = _line(50)
    Q = P + np.array([0.0, h])
    assert frechet(P, Q) == pytest.approx(h, abs=1e-14)


def test_frechet_hand_computed_1d(frechet_path):
    # D = |p - q| = [[0, 2], [1, 1], [2, 0]]; best coupling (0,0),(1,0)|(1,1),(2,1) has max 1
    assert frechet([0.0, 1.0, 2.0], [0.0, 2.0]) == pytest.approx(1.0, abs=0)
    # a back-and-forth excursion must be paid in full: Q goes out to 5 and back
    assert frechet([0.0, 1.0], [0.0, 5.0, 1.0]) == pytest.approx(4.0, abs=0)


def test_frechet_self_zero_and_symmetry():
    rng = np.random.default_rng(2)
    P = rng.normal(size=(60, 2))
    Q = rng.normal(size=(23, 2))
    assert frechet(P, P) == 0.0
    assert frechet(P, Q) == frechet(Q, P)


def test_frechet_translation_and_scaling():
    rng = np.random.default_rng(3)
    P = np.cumsum(rng.normal(size=(80, 3)), axis=0)
    Q = np.cumsum(rng.normal(size=(35, 3)), axis=0)
    base = frechet(P, Q)
    v = np.array([10.0, -3.0, 0.5])
    assert frechet(P + v, Q + v) == pytest.approx(base, rel=1e-12)
    for s in (0.01, 2.5, 1000.0):
        assert frechet(s * P, s * Q) == pytest.approx(s * base, rel=1e-12)


def test_frechet_lower_bounds():
    # δ_dF >= end-point distances and >= the discrete Hausdorff distance
    rng = np.random.default_rng(4)
    for _ in range(20):
        P = rng.normal(size=(int(rng.integers(1, 30)), 2))
        Q = rng.normal(size=(int(rng.integers(1, 30)), 2))
        D = np.linalg.norm(P[:, None] - Q[None], axis=2)
        hausdorff = max(D.min(axis=1).max(), D.min(axis=0).max())
        f = frechet(P, Q)
        assert f >= D[0, 0] and f >= D[-1, -1] and f >= hausdorff - 1e-15


# --------------------------------------------------------------------------------------------------
# angular dissimilarity
# --------------------------------------------------------------------------------------------------


def test_angular_identical_is_zero():
    c = _circle(120, 3.0, closed=False)[:100]
    # not exactly 0: arccos(1 - 2^-52) ~ 2e-8 for parallel segments (same round-off as the authors')
    assert angular_dissimilarity(c, c) == pytest.approx(0.0, abs=1e-7)
    assert angular_dissimilarity(_line(50), _line(50)) == 0.0


def test_angular_reversed_line():
    # demo goes +x, repro goes -x from the same start: after greedy matching demo index = repro index
    # (each interior repro point (-k, 0) is nearest to the unused (k, 0) with smallest k), every
    # segment is anti-parallel (term 1), 4 segments / 5 points = 0.8
    demo = _line(5)
    repro = -_line(5)
    assert angular_dissimilarity(demo, repro) == pytest.approx(0.8, abs=1e-15)


def test_angular_perpendicular_line():
    # repro along +y, demo along +x: matches are index-to-index, each term is 1/2: 4 * 0.5 / 5 = 0.4
    demo = _line(5) + np.array([7.0, -2.0])  # start offset is removed by the translation step
    repro = _line(5, direction=(0.0, 1.0))
    assert angular_dissimilarity(demo, repro) == pytest.approx(0.4, abs=1e-15)


def test_angular_two_point_repro_uses_end_points_and_divides_by_n():
    demo = np.array([[0.0, 0.0], [5.0, 5.0], [-3.0, 1.0], [1.0, 0.0]])
    repro = np.array([[0.0, 0.0], [0.0, 2.0]])
    # single segment (0,2) vs demo[-1]-demo[0] = (1,0): 1/2, divided by n = 2
    assert angular_dissimilarity(demo, repro) == pytest.approx(0.25, abs=1e-15)


def test_angular_each_demo_point_used_once():
    # R1=(1,1) takes D1=(1,0) (nearest); R2=(1,.5) would also prefer D1 but must take D2=(5,5)
    demo = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0], [2.0, 0.0]])
    repro = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.5], [2.0, 0.0]])
    a0 = 0.25  # (1,1) vs (1,0): 45 degrees
    a1 = math.acos(-2.5 / (0.5 * math.sqrt(41.0))) / math.pi  # (0,-.5) vs (4,5)
    a2 = math.acos(-0.5 / math.sqrt(1.25 * 34.0)) / math.pi  # (1,-.5) vs (-3,-5)
    assert angular_dissimilarity(demo, repro) == pytest.approx((a0 + a1 + a2) / 4, abs=1e-14)


def test_angular_zero_length_segment_counts_zero():
    demo = _line(5)
    repro = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.0], [0.0, 3.0], [0.0, 4.0]])
    # matches 0,1,2,3,4; segment 1 of repro has zero length -> 0; the other three are perpendicular
    assert angular_dissimilarity(demo, repro) == pytest.approx(3 * 0.5 / 5, abs=1e-15)


def test_angular_range_and_translation_invariance():
    rng = np.random.default_rng(8)
    for _ in range(30):
        n = int(rng.integers(2, 40))
        N = n + int(rng.integers(0, 200))
        demo = rng.normal(size=(N, 3))
        repro = rng.normal(size=(n, 3))
        a = angular_dissimilarity(demo, repro)
        assert 0.0 <= a < 1.0
        assert a <= (n - 1) / n + 1e-15
        shifted = angular_dissimilarity(demo + 4.0, repro - 2.0)
        assert shifted == pytest.approx(a, abs=1e-12)


def test_angular_demo_too_short():
    with pytest.raises(ValueError, match="demo"):
        angular_dissimilarity(_line(4), _line(6))


# --------------------------------------------------------------------------------------------------
# total jerk
# --------------------------------------------------------------------------------------------------


def test_jerk_published_straight_line():
    # x_k = k h u: (i-2) + 2(i-1) - 2(i+1) - (i+2) = -8, so each of the n-4 terms is 8h
    n, h = 30, 0.25
    u = np.array([0.6, 0.0, 0.8])
    x = _line(n, h, u)
    assert total_jerk(x) == pytest.approx((n - 4) * 8 * h, rel=1e-13)
    assert total_jerk(x, stencil="published") == pytest.approx((n - 4) * 8 * h, rel=1e-13)
    # ... which is 8 (n-4)/(n-1) times the path length, not a jerk
    assert total_jerk(x) == pytest.approx(8 * (n - 4) / (n - 1) * path_length(x), rel=1e-13)


def test_jerk_printed_straight_line_and_cubic():
    # -(i-2) + 2(i-1) - 2(i+1) + (i+2) = 0: the printed stencil vanishes on a uniform line
    assert total_jerk(_line(20, 0.3), stencil="printed") == pytest.approx(0.0, abs=1e-13)
    # on x_k = (k h)^3: -(i-2)^3 + 2(i-1)^3 - 2(i+1)^3 + (i+2)^3 = 12, so each term is 12 h^3
    n, h = 15, 0.5
    x = (np.arange(n) * h) ** 3
    assert total_jerk(x, stencil="printed") == pytest.approx((n - 4) * 12 * h**3, rel=1e-12)


def test_jerk_third_difference():
    n, h = 25, 0.2
    k = np.arange(n) * h
    quad = np.column_stack([k**2, 3 * k**2 - k])
    assert total_jerk(quad, stencil="third-difference") == pytest.approx(0.0, abs=1e-12)
    # third difference of (k h)^3 is 6 h^3 at each of the n-3 positions
    cubic = k**3
    assert total_jerk(cubic, stencil="third-difference") == pytest.approx((n - 3) * 6 * h**3, rel=1e-12)
    assert total_jerk(cubic[:4], stencil="third-difference") == pytest.approx(6 * h**3, rel=1e-12)


def test_jerk_unknown_stencil_lists_names():
    with pytest.raises(ValueError, match="stencil.*'published'.*'printed'.*'third-difference'"):
        total_jerk(_line(10), stencil="snap")
    assert JERK_STENCILS == ("published", "printed", "third-difference")


def test_jerk_too_few_points():
    with pytest.raises(ValueError, match="curve: needs at least 5 points"):
        total_jerk(_line(4))
    with pytest.raises(ValueError, match="curve: needs at least 4 points"):
        total_jerk(_line(3), stencil="third-difference")


# --------------------------------------------------------------------------------------------------
# curvature
# --------------------------------------------------------------------------------------------------


def test_curvature_circle():
    r = 2.5
    c = _circle(2001, r)
    kappa = curvature(c)
    assert kappa.shape == (1999,)
    np.testing.assert_allclose(kappa, 1.0 / r, rtol=1e-5)
    # exact polygon value: turning angle δ over chord 2 r sin(δ/2)
    delta = 2 * np.pi / 2000
    np.testing.assert_allclose(kappa, delta / (2 * r * np.sin(delta / 2)), rtol=1e-9)


def test_curvature_circle_in_3d():
    r = 0.7
    c2 = _circle(500, r)
    R, _ = np.linalg.qr(np.random.default_rng(9).normal(size=(3, 3)))
    c3 = np.column_stack([c2, np.zeros(len(c2))]) @ R.T
    np.testing.assert_allclose(curvature(c3), curvature(c2), rtol=1e-9)


def test_curvature_corner_line_and_zero_segment():
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(curvature(corner), [np.pi / 2], rtol=1e-14)
    back = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]])  # U-turn: pi over mean length 2
    np.testing.assert_allclose(curvature(back), [np.pi / 2], rtol=1e-14)
    np.testing.assert_allclose(curvature(_line(10, 0.1)), 0.0, atol=1e-12)
    uneven = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]])  # mean of lengths 1 and 3 is 2
    np.testing.assert_allclose(curvature(uneven), [np.pi / 4], rtol=1e-14)
    dup = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_array_equal(curvature(dup), [0.0, 0.0])


def test_curvature_rejects_1d():
    with pytest.raises(ValueError, match="curve must have dimension d >= 2"):
        curvature(np.arange(5.0))


def test_frechet_curvature_values():
    n_samples = 200
    r = 2.0
    delta = 2 * np.pi / (n_samples - 1)
    circle = _circle(n_samples, r)  # already uniform in arc length, so resampling keeps it
    line = _line(50, 0.1)
    # constant curvature k0 against 0 on the same s grid: every coupling pays at least k0 at (0, 0)
    k0 = delta / (2 * r * np.sin(delta / 2))
    assert frechet_curvature(circle, line, n_samples) == pytest.approx(k0, rel=1e-9)
    assert frechet_curvature(line, 3 * line + 1.0) == pytest.approx(0.0, abs=1e-12)
    c = _circle(300, 1.0, closed=False)[:200] * np.array([1.0, 0.5])
    assert frechet_curvature(c, c) == 0.0
    # translation does not change curvature
    assert frechet_curvature(c, c + 5.0) == pytest.approx(0.0, abs=1e-6)


def test_frechet_curvature_rejects():
    with pytest.raises(ValueError, match="n_samples"):
        frechet_curvature(_line(5), _line(5), n_samples=2)
    with pytest.raises(ValueError, match="d >= 2"):
        frechet_curvature(np.arange(5.0), np.arange(6.0))
    with pytest.raises(ValueError, match="P and Q must have the same dimension d"):
        frechet_curvature(_line(5), _line(5, direction=(1.0, 0.0, 0.0)))


# --------------------------------------------------------------------------------------------------
# resampling, rmse, path length, constraints
# --------------------------------------------------------------------------------------------------


def test_resample_arclength_corner():
    c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    out = resample_arclength(c, 5)
    np.testing.assert_allclose(out, [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], atol=1e-15)


def test_resample_arclength_uniform_spacing_and_end_points():
    rng = np.random.default_rng(10)
    x = np.sort(rng.uniform(0, 10, size=40))
    x[0], x[-1] = -1.0, 11.3
    line = np.column_stack([x, 2 * x])
    out = resample_arclength(line, 17)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    np.testing.assert_allclose(steps, path_length(line) / 16, rtol=1e-12)
    assert np.array_equal(out[0], line[0]) and np.array_equal(out[-1], line[-1])


def test_resample_arclength_repeated_and_zero_length():
    c = np.array([[0.0], [0.0], [1.0], [1.0], [3.0]])
    np.testing.assert_allclose(resample_arclength(c, 4), [[0.0], [1.0], [2.0], [3.0]], atol=1e-15)
    p = np.full((6, 3), 2.5)
    out = resample_arclength(p, 9)
    assert out.shape == (9, 3) and np.all(out == 2.5)
    assert np.all(resample_arclength([[1.0, 2.0]], 3) == [1.0, 2.0])


def test_resample_index():
    c = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    out = resample_index(c, 5)
    np.testing.assert_allclose(out[:, 0], [0.0, 0.5, 1.0, 2.0, 3.0], atol=1e-15)
    assert np.array_equal(resample_index(c, 3), c)
    assert resample_index([[4.0, 5.0]], 4).shape == (4, 2)


def test_resample_bad_n_samples():
    for bad in (1, 0, 2.0, True, "5"):
        with pytest.raises(ValueError, match="n_samples"):
            resample_arclength(_line(5), bad)
        with pytest.raises(ValueError, match="n_samples"):
            resample_index(_line(5), bad)


def test_rmse():
    rng = np.random.default_rng(11)
    c = np.cumsum(rng.normal(size=(70, 3)), axis=0)
    assert rmse(c, c) == 0.0
    v = np.array([0.3, -1.2, 2.0])
    assert rmse(c, c + v) == pytest.approx(np.linalg.norm(v), rel=1e-10)
    # same straight segment sampled differently -> identical after arc-length resampling
    assert rmse(_line(11, 0.1), _line(101, 0.01)) == pytest.approx(0.0, abs=1e-12)
    # non-constant distances 0, 1, 2 at N = 3: sqrt((0 + 1 + 4) / 3)
    assert rmse([[0.0, 0.0], [2.0, 0.0]], [[0.0, 0.0], [2.0, 2.0]], n_samples=3) == pytest.approx(
        math.sqrt(5.0 / 3.0), rel=1e-14
    )
    # parallel segments 1 apart, default N = max(n) and an explicit N
    assert rmse(_line(5), _line(5) + [0.0, 1.0], n_samples=50) == pytest.approx(1.0, rel=1e-14)


def test_path_length():
    assert path_length([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]) == pytest.approx(9.0, rel=1e-15)
    assert path_length([[1.0, 1.0]]) == 0.0
    assert path_length(np.array([0.0, 2.0, -1.0])) == pytest.approx(5.0, rel=1e-15)


def test_max_constraint_error():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    points = np.array([[0.0, 0.5], [2.0, -2.0]])
    assert max_constraint_error(nodes, points, [0, 2]) == pytest.approx(2.0, rel=1e-15)
    assert max_constraint_error(nodes, points[:1], np.array([0])) == pytest.approx(0.5, rel=1e-15)
    assert max_constraint_error(nodes, np.empty((0, 2)), []) == 0.0
    with pytest.raises(ValueError, match=r"node_indices must be in \[0, 3\)"):
        max_constraint_error(nodes, points, [0, 3])
    with pytest.raises(ValueError, match=r"node_indices must be in \[0, 3\)"):
        max_constraint_error(nodes, points, [-1, 0])
    with pytest.raises(ValueError, match="node_indices must contain integers"):
        max_constraint_error(nodes, points, [0.0, 1.0])
    with pytest.raises(ValueError, match="node_indices has 1 entries but points has K=2"):
        max_constraint_error(nodes, points, [0])
    with pytest.raises(ValueError, match="node_indices must be a 1-D"):
        max_constraint_error(nodes, points, [[0, 1]])
    with pytest.raises(ValueError, match="nodes and points must have the same dimension d"):
        max_constraint_error(nodes, np.ones((2, 3)), [0, 1])


# --------------------------------------------------------------------------------------------------
# input validation shared by all functions
# --------------------------------------------------------------------------------------------------

GOOD = _circle(30, 1.0, closed=False)

# (function, positional args with a placeholder for the bad curve, name of that argument)
TWO_CURVE = [
    (frechet, "P", "Q"),
    (frechet_bruteforce, "P", "Q"),
    (angular_dissimilarity, "demo", "repro"),
    (frechet_curvature, "P", "Q"),
    (rmse, "demo", "repro"),
]
ONE_CURVE = [
    (lambda c: total_jerk(c), "curve"),
    (lambda c: total_jerk(c, stencil="third-difference"), "curve"),
    (curvature, "curve"),
    (lambda c: resample_arclength(c, 10), "curve"),
    (lambda c: resample_index(c, 10), "curve"),
    (path_length, "curve"),
    (lambda c: max_constraint_error(c, GOOD[:1], [0]), "nodes"),
]


def _with_nan(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[3, 1] = np.nan
    return a


def _with_inf(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[5, 0] = -np.inf
    return a


@pytest.mark.parametrize("func,first,second", TWO_CURVE)
def test_two_curve_functions_reject_bad_input(func, first, second):
    big = np.vstack([GOOD, GOOD + [0.0, 2.0]])  # long enough to be a valid demo for angular
    for bad, problem in (
        (_with_nan(GOOD), "NaN or inf"),
        (_with_inf(GOOD), "NaN or inf"),
        (GOOD[None], "shape"),
        ("abc", "numeric"),
    ):
        with pytest.raises(ValueError, match=f"{first}: .*{problem}"):
            func(bad, big)
        with pytest.raises(ValueError, match=f"{second}: .*{problem}"):
            func(big, bad)
    with pytest.raises(ValueError, match=f"{first} and {second} must have the same dimension d"):
        func(big, np.column_stack([GOOD, GOOD[:, :1]]))


@pytest.mark.parametrize("func,first,second", TWO_CURVE)
def test_two_curve_functions_reject_too_few_points(func, first, second):
    if func in (frechet, frechet_bruteforce):
        with pytest.raises(ValueError, match=f"{first}: needs at least 1 points"):
            func(np.empty((0, 2)), GOOD)
        with pytest.raises(ValueError, match=f"{second}: needs at least 1 points"):
            func(GOOD, np.empty((0, 2)))
    else:
        with pytest.raises(ValueError, match=f"{first}: needs at least 2 points"):
            func(GOOD[:1], GOOD)
        with pytest.raises(ValueError, match=f"{second}: needs at least 2 points"):
            func(GOOD, GOOD[:1])


@pytest.mark.parametrize("func,name", ONE_CURVE)
def test_one_curve_functions_reject_bad_input(func, name):
    with pytest.raises(ValueError, match=f"{name}: contains NaN or inf"):
        func(_with_nan(GOOD))
    with pytest.raises(ValueError, match=f"{name}: contains NaN or inf"):
        func(_with_inf(GOOD))
    with pytest.raises(ValueError, match=f"{name}: must be a 1-D \\(n,\\) or 2-D \\(n, d\\) array"):
        func(GOOD[None])
    with pytest.raises(ValueError, match=f"{name}: must be real-valued"):
        func(GOOD + 1j)
    with pytest.raises(ValueError, match=f"{name}: needs at least"):
        func(np.empty((0, 2)))


def test_one_d_input_means_d_equals_one():
    x = np.array([0.0, 1.0, 3.0, 6.0, 10.0])
    assert path_length(x) == path_length(x[:, None]) == 10.0
    assert frechet(x, x[::-1].copy()) == frechet(x[:, None], x[::-1, None])
    assert resample_index(x, 3).shape == (3, 1)


def test_inputs_not_modified():
    rng = np.random.default_rng(13)
    demo = np.cumsum(rng.normal(size=(120, 2)), axis=0)
    repro = np.cumsum(rng.normal(size=(40, 2)), axis=0) + 3.0
    idx = np.array([0, 10, 39])
    pts = rng.normal(size=(3, 2))
    arrays = [demo, repro, idx, pts]
    copies = [a.copy() for a in arrays]
    for a in arrays:
        a.setflags(write=False)  # any in-place write would raise
    frechet(demo, repro)
    frechet_bruteforce(demo[:20], repro[:10])
    angular_dissimilarity(demo, repro)
    for s in JERK_STENCILS:
        total_jerk(repro, stencil=s)
    curvature(repro)
    frechet_curvature(demo, repro, 50)
    resample_arclength(repro, 77)
    resample_index(repro, 77)
    rmse(demo, repro)
    path_length(demo)
    max_constraint_error(repro, pts, idx)
    for a, c in zip(arrays, copies):
        assert np.array_equal(a, c)
    # results are fresh arrays, never views of the input
    out = resample_index(repro, 40)
    assert not np.shares_memory(out, repro)
    assert not np.shares_memory(curvature(repro), repro)


def test_frechet_of_huge_coordinates_does_not_overflow():
    """Squares overflow above ~1e154: found by mutation testing (issue 18); the distance scales exactly."""
    from elmap_cvx.metrics import frechet

    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[0.0, 1.0], [1.0, 1.0]])
    for s in (1e154, 1e160, 1e300):
        assert frechet(s * a, s * b) == pytest.approx(s, rel=1e-15)
    rng = np.random.default_rng(0)
    P, Q = rng.standard_normal((20, 3)), rng.standard_normal((15, 3))
    assert frechet(1e200 * P, 1e200 * Q) == pytest.approx(1e200 * frechet(P, Q), rel=1e-14)
