"""Trajectory comparison metrics used to evaluate reproductions (paper Table I and Sec. VI).

A curve is an ``(n, d)`` array of ``n`` positions in ``d``-dimensional task space (any length unit;
a 1-D array is read as ``d = 1``). Every public function validates its input, raises ``ValueError``
naming the offending argument, and never writes into the caller's arrays.

Contents
--------
* :func:`frechet`, :func:`frechet_bruteforce` -- discrete Fréchet distance (Eiter & Mannila 1994).
* :func:`angular_dissimilarity` -- the "angular similarity" of the authors' evaluation code.
* :func:`total_jerk` -- the jerk sum of the authors' code (and two alternative stencils).
* :func:`curvature`, :func:`frechet_curvature` -- discrete curvature and Fréchet distance in
  curvature space.
* :func:`resample_arclength`, :func:`resample_index` -- polyline resampling.
* :func:`rmse`, :func:`path_length`, :func:`max_constraint_error`.
"""

from __future__ import annotations

import math
from numbers import Integral
from typing import Optional

import numpy as np
from scipy.spatial.distance import cdist

from .numerics.geometry import scaled_norms
from .numerics.validate import as_points

__all__ = [
    "frechet",
    "frechet_bruteforce",
    "angular_dissimilarity",
    "total_jerk",
    "JERK_STENCILS",
    "curvature",
    "frechet_curvature",
    "resample_arclength",
    "resample_index",
    "rmse",
    "path_length",
    "max_constraint_error",
]

JERK_STENCILS: tuple[str, ...] = ("published", "printed", "third-difference")


# --------------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------------


def _as_curve(x: object, name: str, min_points: int = 1) -> np.ndarray:
    """A float copy of ``x`` as an (n, d) array (1-D input is (n, 1)); ValueError naming ``name``."""
    return as_points(x, name, min_rows=min_points, row="point", letter="n", allow_1d=True, copy=True)


def _check_same_dim(a: np.ndarray, name_a: str, b: np.ndarray, name_b: str) -> None:
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"{name_a} and {name_b} must have the same dimension d, "
            f"got d={a.shape[1]} for {name_a} and d={b.shape[1]} for {name_b}"
        )


def _as_count(value: object, name: str, minimum: int) -> int:
    """Validate an integer count ``>= minimum`` (bools and floats are rejected)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return value


# --------------------------------------------------------------------------------------------------
# discrete Fréchet distance
# --------------------------------------------------------------------------------------------------


def _frechet_from_distances(D: np.ndarray) -> float:
    """Discrete Fréchet coupling value from a C-contiguous distance matrix ``D`` (n, m), n >= m.

    Runs ``ca[i,j] = max(D[i,j], min(ca[i-1,j], ca[i-1,j-1], ca[i,j-1]))`` one anti-diagonal
    ``k = i + j`` at a time: diagonal k needs only diagonals k-1 and k-2, so each step is three
    vectorised ufunc calls on at most m entries (n + m - 1 steps in total). Only min/max are used,
    so the result is exactly one of the entries of ``D``.
    """
    n, m = D.shape
    if m == 1:
        # a single point on one side: the only coupling pairs it with every point of the other
        return float(D.max())
    flat = D.ravel()
    step = m - 1  # flat index of cell (k - j, j) is k*m - j*(m - 1)
    # Buffers hold one diagonal indexed by j, shifted by one: position 0 is a permanent +inf pad
    # standing for j = -1. Entries outside a diagonal's valid j-range are never written and stay
    # +inf, which is what the recurrence needs for cells off the grid (valid ranges only move up).
    prev2 = np.full(m + 1, np.inf)
    prev1 = np.full(m + 1, np.inf)
    cur = np.full(m + 1, np.inf)
    prev1[1] = flat[0]  # diagonal 0: cell (0, 0)
    tmp = np.empty(m)
    for k in range(1, n + m - 1):
        lo = k - n + 1 if k >= n else 0
        hi = k + 1 if k < m else m  # exclusive
        t = tmp[: hi - lo]
        np.minimum(prev1[lo + 1 : hi + 1], prev1[lo:hi], out=t)  # (i-1, j) and (i, j-1)
        np.minimum(t, prev2[lo:hi], out=t)  # (i-1, j-1)
        start = k * m - (hi - 1) * step
        diag = flat[start : k * m - lo * step + 1 : step][::-1]  # D[k-j, j] for j = lo..hi-1
        np.maximum(t, diag, out=cur[lo + 1 : hi + 1])
        prev2, prev1, cur = prev1, cur, prev2
    return float(prev1[m])


def frechet(P: np.ndarray, Q: np.ndarray) -> float:
    """Exact discrete Fréchet distance between polylines P (n, d) and Q (m, d), Euclidean metric.

    ``δ_dF(P, Q) = min over monotone couplings C of max_{(i, j) in C} ||P_i - Q_j||``, computed with
    the Eiter & Mannila (1994) recurrence (see :func:`frechet_bruteforce`) vectorised along
    anti-diagonals: O(nm) time, O(nm) memory for the distance matrix. Same unit as the inputs.

    Parameters
    ----------
    P : (n, d) array_like
        First polyline [any length unit].
    Q : (m, d) array_like
        Second polyline, same d and unit.

    Returns
    -------
    float
        The discrete Fréchet distance, in the inputs' unit.
    """
    P = _as_curve(P, "P", 1)
    Q = _as_curve(Q, "Q", 1)
    _check_same_dim(P, "P", Q, "Q")
    if P.shape[0] < Q.shape[0]:
        P, Q = Q, P  # δ_dF is symmetric; keep the short curve along the diagonals
    big = max(float(np.abs(P).max()), float(np.abs(Q).max()))
    if big > 1e150:
        # squared differences overflow above ~1e154: δ_dF(sP, sQ) = s δ_dF(P, Q), and a power of two
        # scales exactly
        scale = 2.0 ** -np.ceil(np.log2(big))
        return frechet(P * scale, Q * scale) / scale
    from .core import compiled

    if compiled.ENABLED and compiled._safe(P) and compiled._safe(Q):
        return compiled.frechet(P, Q)  # the same recurrence, compiled, no n x m matrix (10-20x faster)
    D = cdist(P, Q)
    small = D < 1e-145
    if small.any():
        # squares of differences this small lose precision or vanish
        i, j = np.nonzero(small)
        D[i, j] = scaled_norms(P[i] - Q[j])
    return _frechet_from_distances(D)


def frechet_bruteforce(P: np.ndarray, Q: np.ndarray) -> float:
    """Discrete Fréchet distance by the textbook O(nm) double loop (reference implementation).

    ``ca[0,0] = d_00``, ``ca[i,0] = max(d_i0, ca[i-1,0])``, ``ca[0,j] = max(d_0j, ca[0,j-1])``,
    ``ca[i,j] = max(d_ij, min(ca[i-1,j], ca[i-1,j-1], ca[i,j-1]))`` with ``d_ij = ||P_i - Q_j||``;
    returns ``ca[n-1, m-1]``. Slow (pure Python); use :func:`frechet` for real work.

    Parameters
    ----------
    P : (n, d) array_like
        First polyline.
    Q : (m, d) array_like
        Second polyline, same d.

    Returns
    -------
    float
        The same distance as :func:`frechet`, by the plain O(nm) recurrence (the reference for tests).
    """
    P = _as_curve(P, "P", 1)
    Q = _as_curve(Q, "Q", 1)
    _check_same_dim(P, "P", Q, "Q")
    n, m = P.shape[0], Q.shape[0]
    Pl, Ql = P.tolist(), Q.tolist()
    ca = [[0.0] * m for _ in range(n)]
    for i in range(n):
        for j in range(m):
            dij = math.sqrt(sum((a - b) ** 2 for a, b in zip(Pl[i], Ql[j])))
            if i == 0 and j == 0:
                ca[i][j] = dij
            elif i == 0:
                ca[i][j] = max(dij, ca[0][j - 1])
            elif j == 0:
                ca[i][j] = max(dij, ca[i - 1][0])
            else:
                ca[i][j] = max(dij, min(ca[i - 1][j], ca[i - 1][j - 1], ca[i][j - 1]))
    return float(ca[n - 1][m - 1])


# --------------------------------------------------------------------------------------------------
# angular dissimilarity (authors' evaluation code)
# --------------------------------------------------------------------------------------------------


def angular_dissimilarity(demo: np.ndarray, repro: np.ndarray) -> float:
    """Angular dissimilarity between a demonstration (N, d) and a reproduction (n, d), in [0, 1).

    This is the "angular similarity" reported in the paper's tables, reproduced from the authors'
    evaluation code (lower is better, 0 for identical curves):

    1. Translate both curves to start at the origin: ``D_j = demo_j - demo_0``,
       ``R_i = repro_i - repro_0``.
    2. Match reproduction points to demonstration points: ``R_0 -> D_0`` and ``R_{n-1} -> D_{N-1}``;
       then, greedily in reproduction order ``i = 1 .. n-2``, ``R_i`` takes the Euclidean-nearest
       demonstration point not used yet, ``m_i = argmin_{j unused} ||D_j - R_i||``. Each
       demonstration point is used at most once and the two end points count as used from the
       start, so the candidates are the interior points ``D_1 .. D_{N-2}``; ties go to the lowest
       index. Hence ``N >= n`` is required. The matches need not be monotone in j.
    3. For each reproduction segment ``k = 0 .. n-2`` with ``r_k = R_{k+1} - R_k`` and matched
       demonstration segment ``e_k = D_{m_{k+1}} - D_{m_k}``:
       ``a_k = arccos(clip(<r_k, e_k> / (||r_k|| ||e_k||), -1, 1)) / pi``, and ``a_k = 0`` when the
       cosine is NaN (a zero-length segment).
    4. Return ``sum_k a_k / n`` -- divided by the number of reproduction *points* n, not by the
       n - 1 segments, so the value is at most (n-1)/n < 1.

    Dimensionless. The clip only guards against round-off pushing a cosine just outside [-1, 1]
    (where arccos would give NaN); otherwise it matches the authors' code, including its round-off:
    arccos is ill-conditioned near cos = 1, so parallel segments contribute up to ~1e-8 instead of 0.

    Parameters
    ----------
    demo : (N, d) array_like
        The demonstration, N >= n points.
    repro : (n, d) array_like
        The reproduction (for example the map's nodes).

    Returns
    -------
    float
        The dissimilarity in [0, (n-1)/n), dimensionless; 0 for identical curves.
    """
    D = _as_curve(demo, "demo", 2)
    R = _as_curve(repro, "repro", 2)
    _check_same_dim(D, "demo", R, "repro")
    N, n = D.shape[0], R.shape[0]
    if N < n:
        raise ValueError(
            f"demo needs at least as many points as repro (each interior repro point takes a distinct "
            f"interior demo point), got {N} demo points for {n} repro points"
        )
    D = D - D[0]
    R = R - R[0]
    match = np.empty(n, dtype=np.intp)
    match[0], match[-1] = 0, N - 1
    if n > 2:
        dist = cdist(R[1:-1], D)  # (n-2, N), our own array: used columns are overwritten with inf
        dist[:, 0] = np.inf
        dist[:, N - 1] = np.inf
        for row in range(n - 2):
            j = int(np.argmin(dist[row]))  # first minimum = lowest index among ties
            match[row + 1] = j
            dist[row + 1 :, j] = np.inf
    r = np.diff(R, axis=0)
    e = np.diff(D[match], axis=0)
    denom = np.linalg.norm(r, axis=1) * np.linalg.norm(e, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("ij,ij->i", r, e) / denom
    ang = np.arccos(np.clip(cos, -1.0, 1.0)) / np.pi
    ang[np.isnan(cos)] = 0.0
    return float(ang.sum() / n)


# --------------------------------------------------------------------------------------------------
# jerk
# --------------------------------------------------------------------------------------------------


def total_jerk(curve: np.ndarray, stencil: str = "published") -> float:
    """Sum of the norms of a finite-difference "jerk" stencil along a curve (same unit as curve).

    * ``"published"`` (default; the authors' 2022 code behind Table I):
      ``J = sum_{i=2}^{n-3} || x_{i-2} + 2 x_{i-1} - 2 x_{i+1} - x_{i+2} ||``. On a smooth curve the
      stencil is about ``-8 h x'`` (h = sample spacing), so J is about 8 x path length -- it measures
      length, not jerk. Needs n >= 5.
    * ``"printed"`` (the stencil printed in the paper):
      ``J = sum_{i=2}^{n-3} || -x_{i-2} + 2 x_{i-1} - 2 x_{i+1} + x_{i+2} ||`` (= 2 h^3 ||x'''||
      to leading order; zero on any quadratic). Needs n >= 5.
    * ``"third-difference"``: ``J = sum_{i=0}^{n-4} || x_{i+3} - 3 x_{i+2} + 3 x_{i+1} - x_i ||``
      (= h^3 ||x'''||). Needs n >= 4.

    No division by time steps: the sum is in the curve's length unit.

    Parameters
    ----------
    curve : (n, d) array_like
        The curve (a reproduction) [length unit].
    stencil : {'published', 'printed', 'third-difference'}
        Which finite-difference stencil (see above).

    Returns
    -------
    float
        The sum of the stencil's norms, in the curve's length unit.
    """
    if not isinstance(stencil, str) or stencil not in JERK_STENCILS:
        raise ValueError(f"stencil must be one of {', '.join(map(repr, JERK_STENCILS))}; got {stencil!r}")
    x = _as_curve(curve, "curve", 4 if stencil == "third-difference" else 5)
    if stencil == "published":
        v = x[:-4] + 2.0 * x[1:-3] - 2.0 * x[3:-1] - x[4:]
    elif stencil == "printed":
        v = -x[:-4] + 2.0 * x[1:-3] - 2.0 * x[3:-1] + x[4:]
    else:
        v = x[3:] - 3.0 * x[2:-1] + 3.0 * x[1:-2] - x[:-3]
    return float(np.linalg.norm(v, axis=1).sum())


# --------------------------------------------------------------------------------------------------
# curvature
# --------------------------------------------------------------------------------------------------


def _turning_curvature(x: np.ndarray) -> np.ndarray:
    """Turning angle per unit length at interior vertices of a validated (n >= 3, d >= 2) polyline."""
    a = x[1:-1] - x[:-2]
    b = x[2:] - x[1:-1]
    la = np.linalg.norm(a, axis=1)
    lb = np.linalg.norm(b, axis=1)
    ok = (la > 0) & (lb > 0)
    kappa = np.zeros(x.shape[0] - 2)
    if ok.any():
        ua = a[ok] / la[ok, None]
        ub = b[ok] / lb[ok, None]
        # Kahan's formula: accurate for angles near 0 and pi, unlike arccos of the dot product
        theta = 2.0 * np.arctan2(np.linalg.norm(ua - ub, axis=1), np.linalg.norm(ua + ub, axis=1))
        kappa[ok] = theta / (0.5 * (la[ok] + lb[ok]))
    return kappa


def curvature(curve: np.ndarray) -> np.ndarray:
    """Discrete curvature at the interior vertices of a polyline (n, d), d >= 2; shape (n-2,).

    ``kappa_i = theta_i / ((||x_i - x_{i-1}|| + ||x_{i+1} - x_i||) / 2)`` for i = 1 .. n-2, where
    ``theta_i`` in [0, pi] is the angle between ``x_i - x_{i-1}`` and ``x_{i+1} - x_i`` (turning
    angle); ``kappa_i = 0`` if either segment has zero length. Unit: radians per length unit
    (a circle of radius r sampled finely gives about 1/r). Unsigned, so defined in any d >= 2.

    Parameters
    ----------
    curve : (n, d) array_like
        A polyline with n >= 3 points in d >= 2 dimensions.

    Returns
    -------
    (n-2,) ndarray
        The unsigned curvature at each interior vertex [rad per length unit].
    """
    x = _as_curve(curve, "curve", 3)
    if x.shape[1] < 2:
        raise ValueError(f"curve must have dimension d >= 2 for curvature, got d={x.shape[1]}")
    return _turning_curvature(x)


def frechet_curvature(P: np.ndarray, Q: np.ndarray, n_samples: int = 200) -> float:
    """Fréchet distance in curvature space (paper Table I caption; definition is ours).

    No published code defines this metric, so this module defines it as:

    1. resample P and Q uniformly by arc length to ``n_samples`` points each
       (:func:`resample_arclength`);
    2. compute the turning-angle curvature ``kappa`` of each resampled polyline at its interior
       points i = 1 .. n_samples-2 (:func:`curvature`);
    3. form the 2-D curves ``C_P = {(s_i, kappa^P_i)}`` and ``C_Q = {(s_i, kappa^Q_i)}`` with the
       normalised arc length ``s_i = i / (n_samples - 1)`` in (0, 1);
    4. return the discrete Fréchet distance ``frechet(C_P, C_Q)``.

    The s-coordinate (dimensionless) and kappa (radians per length unit) are combined unscaled,
    so the value depends on the length unit; it is 0 iff the curvature profiles coincide.
    Both curves need d >= 2 and the same d; ``n_samples >= 3``.

    Parameters
    ----------
    P : (n, d) array_like
        First curve, d >= 2.
    Q : (m, d) array_like
        Second curve, same d.
    n_samples : int, default 200
        Arc-length samples per curve, >= 3.

    Returns
    -------
    float
        The Fréchet distance between the two curvature profiles (mixed units, see above).
    """
    n_samples = _as_count(n_samples, "n_samples", 3)
    Pc = _as_curve(P, "P", 2)
    Qc = _as_curve(Q, "Q", 2)
    _check_same_dim(Pc, "P", Qc, "Q")
    if Pc.shape[1] < 2:
        raise ValueError(f"P and Q must have dimension d >= 2 for curvature, got d={Pc.shape[1]}")
    s = np.linspace(0.0, 1.0, n_samples)[1:-1]
    kp = _turning_curvature(_resample_arclength(Pc, n_samples))
    kq = _turning_curvature(_resample_arclength(Qc, n_samples))
    return frechet(np.column_stack([s, kp]), np.column_stack([s, kq]))


# --------------------------------------------------------------------------------------------------
# resampling
# --------------------------------------------------------------------------------------------------


def _interp_polyline(knots: np.ndarray, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of the rows of x (strictly increasing knots) at t, end points kept."""
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    w = (t - knots[seg]) / (knots[seg + 1] - knots[seg])
    out = x[seg] + w[:, None] * (x[seg + 1] - x[seg])
    out[0] = x[0]
    out[-1] = x[-1]
    return out


def _resample_arclength(x: np.ndarray, n_samples: int) -> np.ndarray:
    seg_len = np.linalg.norm(np.diff(x, axis=0), axis=1)
    keep = np.concatenate([[True], seg_len > 0])  # drop repeated points so knots increase strictly
    if keep.sum() < 2:
        return np.repeat(x[:1], n_samples, axis=0)
    xk = x[keep]
    s = np.concatenate([[0.0], np.cumsum(seg_len[keep[1:]])])
    return _interp_polyline(s, xk, np.linspace(0.0, s[-1], n_samples))


def resample_arclength(curve: np.ndarray, n_samples: int) -> np.ndarray:
    """Resample a polyline (n, d) to ``n_samples`` points equally spaced in arc length.

    Points lie at arc lengths ``s_k = k L / (n_samples - 1)``, k = 0 .. n_samples-1, with
    ``L = sum_i ||x_{i+1} - x_i||``, by linear interpolation along the polyline; the first and last
    points are kept exactly. A zero-length curve (all points equal) gives n_samples copies of its
    point. Returns a new (n_samples, d) array in the curve's unit; ``n_samples >= 2``.

    Parameters
    ----------
    curve : (n, d) array_like
        The polyline.
    n_samples : int
        Number of output points, >= 2.

    Returns
    -------
    (n_samples, d) ndarray
        Points equally spaced in arc length, in the curve's unit (a new array).
    """
    n_samples = _as_count(n_samples, "n_samples", 2)
    x = _as_curve(curve, "curve", 1)
    return _resample_arclength(x, n_samples)


def resample_index(curve: np.ndarray, n_samples: int) -> np.ndarray:
    """Resample a polyline (n, d) to ``n_samples`` points equally spaced in sample index.

    Evaluates the linear interpolant of ``i -> x_i`` at ``t_k = k (n - 1) / (n_samples - 1)``
    (uniform in normalised time), end points kept exactly. A single-point curve gives n_samples
    copies. Returns a new (n_samples, d) array; ``n_samples >= 2``.

    Parameters
    ----------
    curve : (n, d) array_like
        The polyline.
    n_samples : int
        Number of output points, >= 2.

    Returns
    -------
    (n_samples, d) ndarray
        Points equally spaced in sample index (a new array).
    """
    n_samples = _as_count(n_samples, "n_samples", 2)
    x = _as_curve(curve, "curve", 1)
    n = x.shape[0]
    if n == 1:
        return np.repeat(x, n_samples, axis=0)
    return _interp_polyline(np.arange(n, dtype=float), x, np.linspace(0.0, n - 1.0, n_samples))


# --------------------------------------------------------------------------------------------------
# simple metrics
# --------------------------------------------------------------------------------------------------


def rmse(demo: np.ndarray, repro: np.ndarray, n_samples: Optional[int] = None) -> float:
    """Root mean squared Euclidean distance between two curves after arc-length resampling.

    Both curves are resampled by :func:`resample_arclength` to ``N`` points (default
    ``N = max(len(demo), len(repro))``) and ``RMSE = sqrt((1/N) sum_k ||a_k - b_k||^2)``.
    Same unit as the inputs. Each curve needs at least 2 points; ``n_samples >= 2``.

    Parameters
    ----------
    demo : (N, d) array_like
        First curve, >= 2 points.
    repro : (n, d) array_like
        Second curve, same d.
    n_samples : int, optional
        Arc-length samples (default max(N, n)), >= 2.

    Returns
    -------
    float
        The root mean squared distance, in the inputs' unit.
    """
    a = _as_curve(demo, "demo", 2)
    b = _as_curve(repro, "repro", 2)
    _check_same_dim(a, "demo", b, "repro")
    if n_samples is None:
        n_samples = max(a.shape[0], b.shape[0])
    n_samples = _as_count(n_samples, "n_samples", 2)
    diff = _resample_arclength(a, n_samples) - _resample_arclength(b, n_samples)
    return float(np.sqrt(np.mean(np.einsum("ij,ij->i", diff, diff))))


def path_length(curve: np.ndarray) -> float:
    """Polyline length ``L = sum_{i=0}^{n-2} ||x_{i+1} - x_i||`` (curve's unit; 0 for one point).

    Parameters
    ----------
    curve : (n, d) array_like
        The polyline.

    Returns
    -------
    float
        Its length L, in the curve's unit.
    """
    x = _as_curve(curve, "curve", 1)
    return float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())


def max_constraint_error(nodes: np.ndarray, points: np.ndarray, node_indices: np.ndarray) -> float:
    """Largest violation of point constraints: ``max_k ||nodes[node_indices[k]] - points[k]||``.

    ``nodes`` (N, d) are the map nodes, ``points`` (K, d) the constraint positions and
    ``node_indices`` (K,) integers in [0, N) (negative indices are rejected, not wrapped).
    Same unit as the inputs; 0.0 when there are no constraints (K = 0).

    Parameters
    ----------
    nodes : (N, d) array_like
        The map's nodes.
    points : (K, d) array_like
        The constraint positions, same unit.
    node_indices : (K,) array_like of int
        The node of each point, in [0, N).

    Returns
    -------
    float
        max_k ||nodes[node_indices[k]] - points[k]||, in the inputs' unit; 0.0 for K = 0.
    """
    X = _as_curve(nodes, "nodes", 1)
    C = _as_curve(points, "points", 0)
    _check_same_dim(X, "nodes", C, "points")
    try:
        idx = np.array(node_indices, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"node_indices must be a 1-D integer array ({exc})") from None
    if idx.ndim != 1:
        raise ValueError(f"node_indices must be a 1-D array of shape (K,), got shape {idx.shape}")
    if idx.size == 0:
        idx = idx.astype(np.intp)
    if idx.dtype.kind not in "iu":
        raise ValueError(f"node_indices must contain integers, got dtype {idx.dtype}")
    K = C.shape[0]
    if idx.shape[0] != K:
        raise ValueError(f"node_indices has {idx.shape[0]} entries but points has K={K} rows")
    if K == 0:
        return 0.0
    N = X.shape[0]
    bad = (idx < 0) | (idx >= N)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"node_indices must be in [0, {N}); entry {k} is {int(idx[k])}")
    return float(np.linalg.norm(X[idx] - C, axis=1).max())
