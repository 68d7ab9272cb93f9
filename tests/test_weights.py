"""Data-point weights (Sec. IV-D): stencils, end rules, interleaving over demonstrations, validation."""

from __future__ import annotations

import numpy as np
import pytest

from elmap_cvx.core.demonstration import Demonstration, interleave
from elmap_cvx.core.weights import WEIGHTINGS, curvature, data_weights, jerk, jerk_published, uniform

# a tiny 2-D demonstration used for hand-computed values
X6 = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [3.0, 1.0], [3.0, 4.0], [0.0, 4.0]])


def read_only(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


def line(T: int, d: int, h: float) -> np.ndarray:
    u = np.arange(1.0, d + 1.0)
    u /= np.linalg.norm(u)
    return 0.3 + np.arange(T)[:, None] * h * u


# ---------------------------------------------------------------- stencils


def test_uniform():
    np.testing.assert_array_equal(uniform(X6), np.ones(6))
    np.testing.assert_array_equal(uniform(X6, h=0.25), np.full(6, 0.25))
    for h in (0.0, -0.5, 1.5, np.nan, "x"):
        with pytest.raises(ValueError, match="h:"):
            uniform(X6, h=h)


def test_curvature_hand_values_and_end_copying():
    # interior second differences: (-1, 1), (2, -1), (-2, 3), (-3, -3)
    expected = np.sqrt([2.0, 2.0, 5.0, 13.0, 18.0, 18.0])
    np.testing.assert_allclose(curvature(X6), expected, rtol=1e-15)


def test_jerk_hand_values_and_end_copying():
    # -x0 + 2 x1 - 2 x3 + x4 = (-1, 2); -x1 + 2 x2 - 2 x4 + x5 = (-5, -2)
    np.testing.assert_allclose(jerk(X6), np.sqrt([5.0, 5.0, 5.0, 29.0, 29.0, 29.0]), rtol=1e-15)


def test_jerk_published_hand_values_and_end_copying():
    # x0 + 2 x1 - 2 x3 - x4 = (-7, -6); x1 + 2 x2 - 2 x4 - x5 = (-3, -10)
    np.testing.assert_allclose(jerk_published(X6), np.sqrt([85.0, 85.0, 85.0, 109.0, 109.0, 109.0]), rtol=1e-15)


def test_end_rules_on_a_longer_demo():
    rng = np.random.default_rng(0)
    X = rng.standard_normal((12, 3))
    c, j, p = curvature(X), jerk(X), jerk_published(X)
    assert c[0] == c[1] and c[-1] == c[-2] and c[1] != c[2]
    for w in (j, p):
        assert w[0] == w[1] == w[2] and w[-1] == w[-2] == w[-3] and w[2] != w[3]
    np.testing.assert_allclose(c[5], np.linalg.norm(X[4] - 2 * X[5] + X[6]))
    np.testing.assert_allclose(j[5], np.linalg.norm(-X[3] + 2 * X[4] - 2 * X[6] + X[7]))
    np.testing.assert_allclose(p[5], np.linalg.norm(X[3] + 2 * X[4] - 2 * X[6] - X[7]))


@pytest.mark.parametrize("T", [12, 100, 501])
def test_curvature_on_uniform_circle_is_constant(T):
    R = 2.5
    theta = 2 * np.pi / T
    t = np.arange(T) * theta
    X = np.column_stack([R * np.cos(t) + 1.0, R * np.sin(t) - 4.0])
    w = curvature(X)
    # ||x_{j-1} - 2 x_j + x_{j+1}|| = 2 R (1 - cos theta) = 4 R sin^2(theta / 2)
    np.testing.assert_allclose(w, 4 * R * np.sin(theta / 2) ** 2, rtol=1e-9)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_straight_uniform_line(d):
    h = 0.7
    X = line(50, d, h)
    np.testing.assert_allclose(curvature(X), 0.0, atol=1e-12)
    np.testing.assert_allclose(jerk(X), 0.0, atol=1e-12)
    # published stencil on x_k = k h u: sum_r c_r (k + r) h = (sum_r c_r r) h = (-2 - 2 - 2 - 2) h = -8 h
    np.testing.assert_allclose(jerk_published(X), 8 * h, rtol=1e-12)


def test_jerk_is_a_third_difference_and_published_one_is_not():
    k = np.arange(20.0)[:, None]
    # quadratic in the sample index: zero third difference
    np.testing.assert_allclose(jerk(3.0 * k**2 - k), 0.0, atol=1e-9)
    assert np.all(jerk_published(3.0 * k**2 - k)[2:-2] > 1.0)
    # cubic x = k^3: -(-8) + 2(-1) - 2(1) + 8 = 12 at every interior sample
    np.testing.assert_allclose(jerk(k**3), 12.0, rtol=1e-12)
    assert not np.allclose(jerk(X6), jerk_published(X6))


@pytest.mark.parametrize("fn, T_min", [(curvature, 3), (jerk, 5), (jerk_published, 5)])
def test_too_short_demos_raise(fn, T_min):
    assert fn(line(T_min, 2, 1.0)).shape == (T_min,)
    with pytest.raises(ValueError, match=f"X: .*T >= {T_min}"):
        fn(line(T_min - 1, 2, 1.0))


@pytest.mark.parametrize("fn", [uniform, curvature, jerk, jerk_published])
def test_stencil_bad_input(fn):
    bad = X6.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="X: contains NaN or inf.*sample 3"):
        fn(bad)
    with pytest.raises(ValueError, match="X: must be a 2-D"):
        fn(X6[:, 0])


def test_registry():
    assert WEIGHTINGS == {"uniform": uniform, "curvature": curvature, "jerk": jerk, "jerk-published": jerk_published}


# ---------------------------------------------------------------- data_weights


def two_demos():
    rng = np.random.default_rng(5)
    A = np.cumsum(rng.standard_normal((30, 2)), axis=0)
    return A, A[::-1] * 2.0 + 1.0


@pytest.mark.parametrize("name", sorted(WEIGHTINGS))
def test_data_weights_interleaves_per_demo_weights(name):
    A, B = two_demos()
    w = data_weights(name, [A, B])
    wa, wb = WEIGHTINGS[name](A), WEIGHTINGS[name](B)
    np.testing.assert_array_equal(w, interleave([wa, wb]))
    np.testing.assert_array_equal(w[0::2], wa)
    np.testing.assert_array_equal(w[1::2], wb)
    assert w.shape == (60,)


def test_data_weights_single_demo_and_demonstration_objects():
    A, B = two_demos()
    np.testing.assert_array_equal(data_weights("curvature", A), curvature(A))
    np.testing.assert_array_equal(
        data_weights("Jerk_Published", [Demonstration(A), Demonstration(B)]),
        interleave([jerk_published(A), jerk_published(B)]),
    )
    np.testing.assert_array_equal(data_weights("jerk", np.stack([A, B])), interleave([jerk(A), jerk(B)]))


def test_data_weights_callable_applied_per_demo():
    A, B = two_demos()
    seen = []

    def speed(X):
        seen.append((X.shape, X.flags.writeable))
        return np.r_[np.linalg.norm(np.diff(X, axis=0), axis=1), 1.0]

    w = data_weights(speed, [A, B])
    assert seen == [((30, 2), False), ((30, 2), False)]
    np.testing.assert_array_equal(w, interleave([speed(A), speed(B)]))
    with pytest.raises(ValueError, match=r"shape \(T,\) = \(30,\)"):
        data_weights(lambda X: np.ones(29), [A, B])
    with pytest.raises(ValueError, match="non-negative"):
        data_weights(lambda X: -np.ones(30), [A, B])


def test_data_weights_user_arrays():
    A, B = two_demos()
    flat = np.arange(1.0, 61.0)
    out = data_weights(flat, [A, B])
    np.testing.assert_array_equal(out, flat)
    assert not np.shares_memory(out, flat)
    per_demo = np.vstack([np.full(30, 1.0), np.full(30, 2.0)])
    np.testing.assert_array_equal(data_weights(per_demo, [A, B]), np.tile([1.0, 2.0], 30))
    np.testing.assert_array_equal(data_weights(per_demo.tolist(), [A, B], M=60), np.tile([1.0, 2.0], 30))
    # zeros are allowed as long as some weight is positive
    w = np.zeros(60)
    w[17] = 1.0
    np.testing.assert_array_equal(data_weights(w, [A, B]), w)


def test_data_weights_errors():
    A, B = two_demos()
    w = np.ones(60)
    w[7] = -0.5
    with pytest.raises(ValueError, match=r"weights must be non-negative, got -0.5 at index 7 \(demo 1, sample 3\)"):
        data_weights(w, [A, B])
    w[7] = np.nan
    with pytest.raises(ValueError, match="weights must be finite.*index 7"):
        data_weights(w, [A, B])
    with pytest.raises(ValueError, match="weights: array must have shape"):
        data_weights(np.ones(59), [A, B])
    with pytest.raises(ValueError, match="weights: array must have shape"):
        data_weights(np.ones((30, 2)), [A, B])
    with pytest.raises(ValueError, match="all weights are zero"):
        data_weights(np.zeros(60), [A, B])
    with pytest.raises(
        ValueError,
        match="all weights are zero: curvature weights vanish on a straight, "
        "uniformly sampled demonstration; use weights='uniform'",
    ):
        data_weights("curvature", [line(30, 2, 0.1), line(30, 2, 0.2)])
    with pytest.raises(ValueError, match="all weights are zero: jerk"):
        data_weights("jerk", line(30, 3, 0.1))
    with pytest.raises(ValueError, match="all weights are zero: curvature"):
        data_weights("curvature", np.arange(10.0)[:, None])  # exactly zero
    with pytest.raises(ValueError, match="unknown weighting 'speed'.*'uniform', 'curvature', 'jerk', 'jerk-published'"):
        data_weights("speed", [A, B])
    with pytest.raises(ValueError, match="demos: demonstrations must share one shape"):
        data_weights("uniform", [A, B[:-1]])
    with pytest.raises(ValueError, match="demos: no demonstrations"):
        data_weights("uniform", [])
    bad = B.copy()
    bad[2, 0] = np.inf
    with pytest.raises(ValueError, match=r"demos\[1\]: contains NaN or inf"):
        data_weights("uniform", [A, bad])
    with pytest.raises(ValueError, match="M: expected M = m T = 2 \\* 30 = 60, got M=61"):
        data_weights("uniform", [A, B], M=61)
    with pytest.raises(ValueError, match="demos: jerk weights need T >= 5"):
        data_weights("jerk", [A[:4], B[:4]])


def test_data_weights_does_not_modify_inputs():
    A, B = two_demos()
    ra, rb = read_only(A), read_only(B)
    for name in WEIGHTINGS:
        data_weights(name, [ra, rb])
    user = read_only(np.ones(60))
    out = data_weights(user, [ra, rb])
    out[0] = 5.0
    np.testing.assert_array_equal(user, np.ones(60))
    np.testing.assert_array_equal(ra, A)


def test_small_but_real_curvature_is_not_treated_as_zero():
    X = line(30, 2, 1.0) + 100.0
    X[15, 1] += 1e-7  # a bend far above rounding level (1e-12 x 130)
    w = data_weights("curvature", X)
    assert w.max() == pytest.approx(2e-7, rel=1e-3)


@pytest.mark.parametrize("key", ["curvature", "jerk", "jerk-published", "uniform"])
def test_data_weights_equal_the_public_stencil_functions_bit_for_bit(key):
    """data_weights centres each demonstration once for its stencil; the values are those of the
    public per-demonstration functions, interleaved like G."""
    rng = np.random.default_rng(4)
    demos = [np.cumsum(rng.normal(size=(60, 3)), axis=0) + 1e6 * k for k in range(3)]
    np.testing.assert_array_equal(data_weights(key, demos), interleave([WEIGHTINGS[key](X) for X in demos]))
