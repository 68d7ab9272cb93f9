"""Tests written for the mutants of elmap_cvx/core/weights.py that survived the mutmut run (issue 18,
tests/MUTANTS.md): the stencils against exact rational arithmetic far from the origin, invariance of
the weights to scale and position, the rounding-noise rule and its hint, and messages that name the
argument, the demonstration and the sample."""

import functools
from fractions import Fraction

import numpy as np
import pytest

from elmap_cvx.core import weights
from elmap_cvx.core.demonstration import Demonstration
from elmap_cvx.core.weights import data_weights


def _curve(T: int = 60, amplitude: float = 1.0, offset=(0.0, 0.0)) -> np.ndarray:
    t = np.linspace(0.0, 1.0, T)
    return amplitude * np.column_stack([np.cos(3 * t), np.sin(2 * t)]) + np.asarray(offset)


def _exact_stencil_norms(X: np.ndarray, coefficients) -> np.ndarray:
    """||sum_r c_r x_{j+r}|| of the given floats in exact rational arithmetic (one rounding at the end)."""
    rows = [[Fraction(float(v)) for v in x] for x in X]
    n = len(coefficients)
    out = []
    for j in range(len(rows) - n + 1):
        acc = [sum(Fraction(c) * rows[j + r][k] for r, c in enumerate(coefficients)) for k in range(X.shape[1])]
        out.append(float(sum(a * a for a in acc)) ** 0.5)
    return np.array(out)


@pytest.mark.parametrize(
    "func, coefficients, half",
    [
        (weights.curvature, (1, -2, 1), 1),
        (weights.jerk, (-1, 2, 0, -2, 1), 2),
        (weights.jerk_published, (1, 2, 0, -2, -1), 2),
    ],
)
def test_stencils_far_from_the_origin_are_exact(func, coefficients, half):
    X = _curve(40, offset=(1e6, -3e6))  # the two coordinates far from the origin, in opposite directions
    interior = _exact_stencil_norms(X, coefficients)
    got = func(X)
    np.testing.assert_allclose(got[half:-half], interior, rtol=1e-9, atol=0)
    assert np.all(got[:half] == got[half]) and np.all(got[-half:] == got[-half - 1])


@pytest.mark.parametrize("method", ["curvature", "jerk", "jerk-published"])
@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_named_weights_scale_with_the_data(method, scale):
    X = _curve()
    np.testing.assert_allclose(data_weights(method, [scale * X]), scale * data_weights(method, [X]), rtol=1e-9)


def test_small_curve_far_from_the_origin_keeps_its_weights():
    X = _curve(amplitude=1e-7)
    far = X + np.array([1e3, -1e3])
    np.testing.assert_allclose(data_weights("curvature", [far]), data_weights("curvature", [X]), rtol=1e-2)


def test_uniform_weights_do_not_depend_on_the_position():
    X = np.zeros((4, 2)) + 1e17  # a resting demonstration far from the origin
    np.testing.assert_array_equal(data_weights("uniform", [X, X]), np.ones(8))
    np.testing.assert_array_equal(weights.uniform(np.zeros((1, 2))), [1.0])
    np.testing.assert_array_equal(data_weights("uniform", [np.zeros((1, 3))]), [1.0])


def test_named_weights_at_their_minimum_length():
    assert data_weights("curvature", [_curve(3)]).shape == (3,)
    assert data_weights("jerk", [_curve(5)]).shape == (5,)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: weights.curvature(np.zeros((0, 2))), "X: curvature weights need T >= 3 samples, got T=0"),
        (lambda: weights.uniform(np.zeros((0, 2))), "X: uniform weights need T >= 1 samples, got T=0"),
        (lambda: weights.jerk(np.zeros((4, 2))), "X: jerk weights need T >= 5 samples, got T=4"),
        (lambda: weights.jerk_published(np.zeros((4, 2))), "X: jerk-published weights need T >= 5 samples, got T=4"),
        (lambda: weights.curvature(np.zeros(5)), "X: must be a 2-D (T, d) array"),
        (lambda: data_weights("uniform", [np.zeros((0, 2))]), "demos[0]: needs T >= 1 samples, got T=0"),
        (
            lambda: data_weights("uniform", np.zeros((2, 3, 4, 5))),
            "demos: expected (T, d) arrays, got an array of shape (2, 3, 4, 5)",
        ),
        (lambda: data_weights("uniform", 5), "demos: expected a list of (T, d) arrays, got int"),
        (lambda: data_weights("uniform", []), "demos: no demonstrations given (empty list)"),
        (lambda: data_weights("uniform", [np.zeros((3, 2))], M=3.0), "M: must be an integer, got 3.0"),
        (
            lambda: data_weights("nope", [np.zeros((3, 2))]),
            "method: unknown weighting 'nope'; valid names are 'uniform', 'curvature', 'jerk', 'jerk-published', "
            "or pass an array or a callable",
        ),
        (lambda: data_weights(object(), [np.zeros((3, 2))]), "weights: must be a name, a callable or a numeric array"),
        (
            lambda: data_weights(np.ones(5), [np.zeros((3, 2)), np.zeros((3, 2))]),
            "weights: array must have shape (M,) = (6,) in G order or (m, T) = (2, 3) per demonstration, got (5,)",
        ),
    ],
)
def test_messages_name_the_argument(call, message):
    with pytest.raises(ValueError) as info:
        call()
    assert str(info.value).startswith(message), str(info.value)


def test_bad_weights_name_the_demonstration_and_the_sample():
    demos = [np.zeros((3, 2)), np.zeros((3, 2))]
    w = np.ones(6)
    w[5] = np.nan  # G row 5 = sample 2 of demo 1
    with pytest.raises(ValueError) as info:
        data_weights(w, demos)
    assert str(info.value) == "weights: weights must be finite, got nan at index 5 (demo 1, sample 2)"
    w[5] = -1.0
    with pytest.raises(ValueError) as info:
        data_weights(w, demos)
    assert str(info.value) == "weights: weights must be non-negative, got -1.0 at index 5 (demo 1, sample 2)"
    with pytest.raises(ValueError) as info:
        data_weights(np.zeros(6), demos)
    assert str(info.value) == "weights: all weights are zero; U_Y divides by sum w"


def test_zero_named_weights_say_why():
    line = np.column_stack([np.linspace(0.0, 1000.0, 50), np.linspace(0.0, 1000.0, 50)])
    with pytest.raises(ValueError) as info:
        data_weights("curvature", [line])
    msg = str(info.value)
    assert msg.startswith("weights 'curvature': all weights are zero: curvature weights vanish on a straight")
    assert "is rounding noise)" in msg and "too far from the origin" not in msg
    far = _curve(amplitude=1e-4, offset=(1e12, 1e12))  # the samples' rounding (~4e-3) hides the shape
    with pytest.raises(ValueError) as info:
        data_weights("curvature", [far])
    assert "the demonstration is too far from the origin for its size (|x| up to 1e+12" in str(info.value)


def test_names_are_normalised():
    X = _curve()
    expected = data_weights("jerk-published", [X])
    for name in ("Jerk Published", " JERK_PUBLISHED ", "jerk published"):
        np.testing.assert_array_equal(data_weights(name, [X]), expected)


def test_a_demonstration_object_is_accepted():
    X = _curve(10)
    demo = Demonstration(X, np.linspace(0.0, 1.0, 10))
    np.testing.assert_array_equal(data_weights("curvature", demo), weights.curvature(X))


def test_callable_and_array_weights_are_float_and_named_in_messages():
    X = _curve(6)
    assert data_weights(lambda X: [1, 2, 3, 4, 5, 6], [X]).dtype == float
    assert data_weights([1, 2, 3, 4, 5, 6], [X]).dtype == float

    def three(X):
        return np.ones(3)

    def negative(X):
        return -np.ones(len(X))

    def text(X):
        return ["a"] * len(X)

    cases = [
        (three, "weights three: must return shape (T,) = (6,) per demonstration, got (3,) for demos[0]"),
        (negative, "weights negative: weights must be non-negative, got -1.0 at index 0 (demo 0, sample 0)"),
        (text, "weights text: result for demos[0] is not numeric"),
        (functools.partial(three), "weights partial: must return shape (T,)"),
    ]
    for func, message in cases:
        with pytest.raises(ValueError) as info:
            data_weights(func, [X])
        assert str(info.value).startswith(message), str(info.value)


def test_a_resting_demonstration_at_the_origin_is_not_called_far_from_it():
    with pytest.raises(ValueError) as info:
        data_weights("curvature", [np.zeros((5, 2))])
    msg = str(info.value)
    assert msg.startswith("weights 'curvature': all weights are zero: curvature weights vanish")
    assert "too far from the origin" not in msg


@pytest.mark.parametrize("d", [1, 2, 3])
def test_column_means_are_numpys_mean_bit_for_bit_in_every_layout(d: int) -> None:
    # the cumsum shortcut is NumPy's row-after-row order only for C-ordered d >= 2; d = 1 and Fortran
    # order are summed pairwise by NumPy, so they must take X.mean (the rerun at 1891a9b found the gate
    # untested once the stencil weights of C-ordered d = 2 moved to numerics.onepass)
    rng = np.random.default_rng(d)
    for T in (1, 9, 1000):
        X = rng.normal(size=(T, d)) * 3.0 + 1e3 * rng.normal(size=d)
        for arr in (X, np.asfortranarray(X), np.repeat(X, 2, axis=0)[::2]):
            got = weights._column_means(arr)
            want = np.array([float(np.sum(np.array(arr[:, k], order="C"))) for k in range(d)])  # pairwise
            assert got.shape == (d,)
            np.testing.assert_array_equal(got, arr.mean(axis=0))
            np.testing.assert_allclose(got * T, want, rtol=1e-13)


def test_an_infinite_user_weight_is_refused() -> None:
    X = _curve(8)
    for bad in (np.inf, -np.inf, np.nan):
        w = np.ones(8)
        w[3] = bad
        with pytest.raises(ValueError, match=r"must be finite, got .* at index 3"):
            data_weights(w, [X])
        with pytest.raises(ValueError, match=r"must be finite"):
            data_weights(lambda Y, b=bad: np.where(np.arange(len(Y)) == 5, b, 1.0), [X])
