"""The one point-array check behind demonstrations, G, weightings and metrics."""

import numpy as np
import pytest

from elmap_cvx.numerics.validate import as_points


@pytest.mark.parametrize(
    "bad, match",
    [
        ("abc", r"X: must be a numeric \(n, d\) array"),
        ([[1.0, "a"]], r"X: must be a numeric"),
        (np.ones((4, 2)) + 1j, "X: must be real-valued, got complex"),
        (np.ones((2, 3, 2)), r"X: must be a 2-D \(n, d\) array, got ndim=3 .*reshape\(-1, 1\)"),
        (np.ones(5), r"X: must be a 2-D"),
        (np.ones((5, 0)), "X: has no coordinates"),
        (np.ones((2, 2)), "X: needs at least 3 points, got n=2"),
        (np.where(np.arange(10).reshape(5, 2) == 7, np.inf, 1.0), "X: contains NaN or inf .first at point 3"),
    ],
)
def test_bad_arrays_are_refused_with_the_argument_named(bad, match):
    with pytest.raises(ValueError, match=match):
        as_points(bad, "X", min_rows=3)


def test_one_d_input_and_the_words_of_the_messages():
    assert as_points([1.0, 2.0, 3.0], "x", allow_1d=True).shape == (3, 1)
    with pytest.raises(ValueError, match=r"demo: must be a 1-D \(T,\) or 2-D \(T, d\) array"):
        as_points(np.ones((2, 2, 2)), "demo", allow_1d=True, letter="T")
    with pytest.raises(ValueError, match="demo: contains NaN or inf .first at sample 1"):
        as_points([[0.0], [np.nan]], "demo", row="sample", letter="T")
    with pytest.raises(ValueError, match="needs at least 4 samples, got T=2"):
        as_points(np.ones((2, 1)), "demo", min_rows=4, row="sample", letter="T")


def test_copies_only_when_asked_or_needed_and_never_writes():
    X = np.arange(6.0).reshape(3, 2)
    X.flags.writeable = False
    assert as_points(X, "X") is X  # already a float (n, d) array
    Y = as_points(X, "X", copy=True)
    assert Y is not X and np.array_equal(Y, X) and Y.flags.writeable
    ints = np.arange(6).reshape(3, 2)
    out = as_points(ints, "X")
    assert out.dtype == float and np.array_equal(out, ints) and ints.dtype.kind == "i"
