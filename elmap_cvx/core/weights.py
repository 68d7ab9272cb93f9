"""Data-point weights w (the approximation stiffness of each row of G), Sec. IV-D.

Each weighting maps one demonstration X (T, d) to T weights; with m demonstrations the weights are
computed per demonstration and interleaved exactly like G (``w[i*m + k] = w^k[i]``, see
:func:`elmap_cvx.core.demonstration.interleave`). The energy U_Y divides by sum w, so only relative
weights matter.

The stencils are applied to raw samples (not divided by the sample period), so curvature and jerk
weights are in data units (e.g. mm) and assume uniformly sampled demonstrations.

References
----------
[1] B. Hertel, M. Pelland, S. R. Ahmadzadeh, "Robot Learning from Demonstration Using Elastic Maps",
    IROS 2022, Sec. IV-D.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike

from ..numerics.geometry import row_norms
from ..numerics.onepass import stencil_weights
from ..numerics.validate import as_points
from .demonstration import Demonstration, interleave

Weighting = Callable[[np.ndarray], np.ndarray]
WeightMethod = Union[str, Weighting, ArrayLike]


def _check_demo(X: ArrayLike, min_samples: int, what: str, name: str = "X") -> np.ndarray:
    """X as a finite float (T, d) array with T >= min_samples (never written to)."""
    arr = as_points(X, name, min_rows=0, row="sample", letter="T")
    if arr.shape[0] < min_samples:
        need = f"{what} weights need" if what else "needs"
        raise ValueError(f"{name}: {need} T >= {min_samples} samples, got T={arr.shape[0]}")
    return arr


def _column_means(X: np.ndarray) -> np.ndarray:
    """X.mean(axis=0) (d,) of samples X (T, d), bit for bit, about twice as fast for C-ordered d >= 2.

    NumPy sums axis 0 of a C-ordered (T, d >= 2) array row after row (no pairwise summation: that is
    only along contiguous memory, as for d = 1 or Fortran order); ``cumsum`` adds in that same order, so
    its last row over T is the same mean (tests/test_weights.py holds the two equal)."""
    if X.ndim == 2 and X.shape[0] > 0 and X.shape[1] >= 2 and X.flags.c_contiguous:
        return np.cumsum(X, axis=0)[-1] / X.shape[0]
    return X.mean(axis=0)


def _stencil_norm(X: np.ndarray, coefficients: Sequence[float]) -> np.ndarray:
    """||sum_r c_r x_{j - h + r}|| for the interior samples j = h..T-1-h, h = len(c) // 2."""
    # the coefficients sum to zero, so centring changes nothing but the rounding: far from the origin
    # (X + 1e9) the differences of centred samples keep the digits that uncentred ones lose
    return _centred_stencil_norm(X - _column_means(X), coefficients)


def _centred_stencil_norm(X: np.ndarray, coefficients: Sequence[float]) -> np.ndarray:
    """:func:`_stencil_norm` of samples X already centred on their mean."""
    n = len(coefficients)
    T = X.shape[0]
    acc: np.ndarray | None = None
    for r, c in enumerate(coefficients):
        if c != 0.0:
            term = X[r : T - n + 1 + r]
            if acc is None:  # 0 + c x is c x: the first product starts the sum (same values, C order)
                acc = np.multiply(term, c, order="C")
            elif c == 1.0:
                acc += term
            elif c == -1.0:
                acc -= term
            else:
                acc += c * term
    if acc is None:
        acc = np.zeros((T - n + 1, X.shape[1]))
    return row_norms(acc)


def _pad_ends(interior: np.ndarray, half: int) -> np.ndarray:
    """Full-length weights with the first/last ``half`` values copied from the nearest interior one."""
    out = np.empty(interior.shape[0] + 2 * half)
    out[half : out.shape[0] - half] = interior
    out[:half] = interior[0]
    out[out.shape[0] - half :] = interior[-1]
    return out


def uniform(X: ArrayLike, h: float = 1.0) -> np.ndarray:
    """Uniform weights w_1 = ... = w_T = h with 0 < h <= 1 (Sec. IV-D).

    Parameters
    ----------
    X : (T, d) demonstration [data units].
    h : the common weight [dimensionless], 0 < h <= 1.

    Returns
    -------
    (T,) weights.
    """
    X = _check_demo(X, 1, "uniform")
    try:
        h = float(h)
    except (TypeError, ValueError):
        raise ValueError(f"h: must be a real number, got {h!r}") from None
    if not (0.0 < h <= 1.0):
        raise ValueError(f"h: uniform weight must satisfy 0 < h <= 1, got {h}")
    return np.full(X.shape[0], h)


def curvature(X: ArrayLike) -> np.ndarray:
    """Curvature weights w_j = ||x_{j-1} - 2 x_j + x_{j+1}|| (Sec. IV-D).

    The second difference of the samples [data units]; the end values are copied from their
    neighbours (w_0 = w_1, w_{T-1} = w_{T-2}). Zero everywhere on a straight, uniformly sampled
    demonstration. Needs T >= 3.

    Parameters
    ----------
    X : (T, d) demonstration [data units].

    Returns
    -------
    (T,) weights [data units].
    """
    X = _check_demo(X, 3, "curvature")
    return _pad_ends(_stencil_norm(X, (1.0, -2.0, 1.0)), 1)


def jerk(X: ArrayLike) -> np.ndarray:
    """Jerk weights as printed in the paper: w_j = ||-x_{j-2} + 2 x_{j-1} - 2 x_{j+1} + x_{j+2}||.

    This is twice the central third difference (2 h^3 times the jerk for sample period h)
    [data units]. The first two values equal w_2, the last two equal w_{T-3}. Zero on any
    demonstration that is quadratic in the sample index (e.g. a straight uniformly sampled one).
    Needs T >= 5.

    Parameters
    ----------
    X : (T, d) demonstration [data units].

    Returns
    -------
    (T,) weights [data units].
    """
    X = _check_demo(X, 5, "jerk")
    return _pad_ends(_stencil_norm(X, (-1.0, 2.0, 0.0, -2.0, 1.0)), 2)


def jerk_published(X: ArrayLike) -> np.ndarray:
    """The "jerk" weights of the authors' 2022 code: w_j = ||x_{j-2} + 2 x_{j-1} - 2 x_{j+1} - x_{j+2}||.

    This is NOT a jerk: the coefficients are antisymmetric with first moment
    sum_r c_r r = -8, so w_j is about 8 times the sample-to-sample speed ||x_{j+1} - x_j||
    (exactly 8 ||x_{j+1} - x_j|| on a uniformly sampled straight line) [data units]. It is kept
    because it is the stencil that produced the "Jerk" rows of the paper's Table I; use
    :func:`jerk` for the stencil the paper prints. The first two values equal w_2, the last two
    equal w_{T-3}. Needs T >= 5.

    Parameters
    ----------
    X : (T, d) demonstration [data units].

    Returns
    -------
    (T,) weights [data units].
    """
    X = _check_demo(X, 5, "jerk-published")
    return _pad_ends(_stencil_norm(X, (1.0, 2.0, 0.0, -2.0, -1.0)), 2)


WEIGHTINGS: dict[str, Callable[..., np.ndarray]] = {
    "uniform": uniform,
    "curvature": curvature,
    "jerk": jerk,
    "jerk-published": jerk_published,
}

#: the stencil weightings: coefficients and the number of end values copied from the interior
_STENCILS: dict[str, tuple[tuple[float, ...], int]] = {
    "curvature": ((1.0, -2.0, 1.0), 1),
    "jerk": ((-1.0, 2.0, 0.0, -2.0, 1.0), 2),
    "jerk-published": ((1.0, 2.0, 0.0, -2.0, -1.0), 2),
}

# stencil weights at most this times max |x| are treated as zero
_ROUNDING_LEVEL = 1e-12
_EPS = float(np.finfo(float).eps)

_MIN_SAMPLES: dict[str, int] = {"uniform": 1, "curvature": 3, "jerk": 5, "jerk-published": 5}

_ZERO_HINT: dict[str, str] = {
    "curvature": "curvature weights vanish on a straight, uniformly sampled demonstration",
    "jerk": "jerk weights vanish on demonstrations that are quadratic in the sample index, "
    "e.g. straight and uniformly sampled",
    "jerk-published": "jerk-published weights vanish only on demonstrations that do not move",
}


def _as_demo_arrays(demos: Any) -> list[np.ndarray]:
    """demos as a non-empty list of finite (T, d) arrays of one common shape."""
    if isinstance(demos, Demonstration):
        items: list[Any] = [demos]
    elif isinstance(demos, np.ndarray):
        if demos.ndim == 2:
            items = [demos]
        elif demos.ndim == 3:
            items = list(demos)
        else:
            raise ValueError(f"demos: expected (T, d) arrays, got an array of shape {demos.shape}")
    elif isinstance(demos, (list, tuple)):
        items = list(demos)
    else:
        raise ValueError(f"demos: expected a list of (T, d) arrays, got {type(demos).__name__}")
    if not items:
        raise ValueError("demos: no demonstrations given (empty list)")
    arrays = []
    for k, x in enumerate(items):
        # a Demonstration's positions were checked when it was made (finite float (T, d), read-only)
        arrays.append(x.positions if isinstance(x, Demonstration) else _check_demo(x, 1, "", name=f"demos[{k}]"))
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1:
        raise ValueError(
            f"demos: demonstrations must share one shape (T, d) (resample them first), got {sorted(shapes)}"
        )
    return arrays


def _check_weights(w: np.ndarray, m: int, zero_hint: str | None, name: str, zero_level: float = 0.0) -> np.ndarray:
    """Finite, non-negative weights with max w > zero_level (so sum w > 0); indices in G order."""
    if w.size:  # the common case in two reductions (NaN fails both comparisons, +-inf one of them)
        lo, hi = w.min(), w.max()
        if lo >= 0.0 and hi > zero_level and hi < np.inf:
            return w
    bad = ~np.isfinite(w)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{name}: weights must be finite, got {w[i]} at index {i} (demo {i % m}, sample {i // m})")
    neg = w < 0
    if neg.any():
        i = int(np.flatnonzero(neg)[0])
        raise ValueError(
            f"{name}: weights must be non-negative, got {w[i]} at index {i} (demo {i % m}, sample {i // m})"
        )
    if not (w.size and w.max() > zero_level):
        reason = f": {zero_hint}; use weights='uniform'" if zero_hint else ""
        level = f" (largest weight {w.max():.3g} is rounding noise)" if zero_level > 0 and w.size else ""
        raise ValueError(f"{name}: all weights are zero{reason}{level}; U_Y divides by sum w")
    return w


def data_weights(method: WeightMethod, demos: Any, M: int | None = None) -> np.ndarray:
    """Weights w (M,) of the rows of G = interleave(demos), M = m T.

    Parameters
    ----------
    method :
        A name from :data:`WEIGHTINGS` ("uniform", "curvature", "jerk", "jerk-published"; case and
        '_' vs '-' do not matter) or a callable ``X (T, d) -> (T,)``, both applied per demonstration
        and interleaved like G; or a user array, either (M,) already in G order or (m, T) per
        demonstration (then interleaved).
    demos : list of m equal-length (T, d) arrays (or Demonstration objects), resampled to a common T.
    M : if given, the expected number of rows of G (must equal m T).

    Returns
    -------
    (M,) finite, non-negative weights with a positive sum, a new array.
    """
    arrays = _as_demo_arrays(demos)
    m, T = len(arrays), arrays[0].shape[0]
    if M is not None:
        if isinstance(M, (bool, np.bool_)) or not isinstance(M, (int, np.integer)):
            raise ValueError(f"M: must be an integer, got {M!r}")
        if M != m * T:
            raise ValueError(f"M: expected M = m T = {m} * {T} = {m * T}, got M={M}")

    if isinstance(method, str):
        key = method.strip().lower().replace("_", "-").replace(" ", "-")
        if key not in WEIGHTINGS:
            raise ValueError(
                f"method: unknown weighting {method!r}; valid names are "
                + ", ".join(repr(k) for k in WEIGHTINGS)
                + ", or pass an array or a callable"
            )
        if T < _MIN_SAMPLES[key]:
            raise ValueError(f"demos: {key} weights need T >= {_MIN_SAMPLES[key]} samples per demonstration, got T={T}")
        if key == "uniform":
            w = interleave([uniform(X) for X in arrays]).astype(float)
            return _check_weights(w, m, None, f"weights {key!r}", 0.0)
        # the arrays are checked already: the stencil of the public functions on the samples centred
        # once (the same values as curvature(X) etc., without a second check and a second mean)
        # (one compiled pass per demonstration where it gives the same bits, numerics.onepass)
        coefficients, half = _STENCILS[key]
        per_demo, extents, offsets = [], [], []
        for X in arrays:
            one = stencil_weights(X, coefficients, half)
            if one is None:
                Xc = X - _column_means(X)
                one = (_pad_ends(_centred_stencil_norm(Xc, coefficients), half), np.abs(Xc).max(), np.abs(X).max())
            per_demo.append(one[0])
            extents.append(one[1])
            offsets.append(one[2])
        w = per_demo[0] if m == 1 else interleave(per_demo)  # float, a new array either way
        # On a straight, uniformly sampled demo the stencils give rounding noise, not exact zeros;
        # such weights would be arbitrary, so they count as zero.
        # (relative to each demonstration's extent about its mean, and at least the stencil of the
        # rounding of the samples themselves, which grows with their distance from the origin)
        extent, offset = max(extents), max(offsets)
        input_rounding = 16.0 * _EPS * offset
        hint = _ZERO_HINT.get(key)
        if input_rounding > _ROUNDING_LEVEL * extent and not (w.size and w.max() > input_rounding):
            hint = (
                f"{hint}, or the demonstration is too far from the origin for its size (|x| up to "
                f"{offset:.3g}, extent {extent:.3g}): rounding of the samples hides its shape; subtract an "
                f"offset first"
            )
        return _check_weights(w, m, hint, f"weights {key!r}", max(_ROUNDING_LEVEL * extent, input_rounding))

    if callable(method):
        label = f"weights {getattr(method, '__name__', type(method).__name__)!s}"
        per_demo = []
        for k, X in enumerate(arrays):
            X_ro = X.copy()
            X_ro.setflags(write=False)
            try:
                wk = np.array(method(X_ro), dtype=float, copy=True)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{label}: result for demos[{k}] is not numeric ({exc})") from None
            if wk.shape != (T,):
                raise ValueError(
                    f"{label}: must return shape (T,) = ({T},) per demonstration, got {wk.shape} for demos[{k}]"
                )
            per_demo.append(wk)
        return _check_weights(interleave(per_demo), m, None, label)

    try:
        arr = np.array(method, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"weights: must be a name, a callable or a numeric array ({exc})") from None
    if arr.ndim == 1 and arr.shape[0] == m * T:
        w = arr
    elif arr.shape == (m, T):
        w = interleave(list(arr))
    else:
        raise ValueError(
            f"weights: array must have shape (M,) = ({m * T},) in G order or (m, T) = "
            f"({m}, {T}) per demonstration, got {arr.shape}"
        )
    return _check_weights(w, m, None, "weights")
