"""Initial node placement Y0 (N x d) of the elastic map from the stacked data G (M x d), Sec. IV-C.

Three downsampling rules of the paper, plus an interpolating variant of the distance rule:

- ``naive``: every (M-1)/(N-1)-th row of G, starting with the first [1].
- ``distance``: the samples reached each time the arc length along G passes a multiple of
  Delta = L / (N - 1), L the total path length [1].
- ``distance_interpolated``: nodes exactly at arc lengths k Delta on the polyline G.
- ``douglas_peucker``: Douglas-Peucker line simplification [2], either with a node count N (the variant
  the authors' code uses) or with the classic tolerance epsilon.

All positions are in the units of G (LASA: millimetres, robot recordings: metres).

References
----------
[1] B. Hertel, M. Pelland, S. R. Ahmadzadeh, "Robot Learning from Demonstration Using Elastic Maps",
    IROS 2022, Sec. IV-C.
[2] D. H. Douglas, T. K. Peucker, "Algorithms for the reduction of the number of points required to
    represent a digitized line or its caricature", Cartographica 10(2), 1973.
"""

from __future__ import annotations

import heapq
import operator
from typing import Any, Callable, Union

import numpy as np
from numpy.typing import ArrayLike

from ..numerics.geometry import row_norms
from ..numerics.onepass import arc_length
from ..numerics.validate import as_points
from .cloud_init import cloud_nodes

#: a user initialiser (G, n_nodes) -> (N, d); it receives n_nodes as the caller gave it, None included
Initialiser = Callable[[np.ndarray, Union[int, None]], np.ndarray]
InitMethod = Union[str, Initialiser, ArrayLike]

# Above this dimension the 2x2-minor form of the line distance (d(d-1)/2 minors per point) is replaced
# by the projection residual, which costs O(d) per point.
_MINOR_MAX_DIM = 16


# --------------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------------


def _check_data(G: ArrayLike, name: str = "G") -> np.ndarray:
    """G as a finite float (M, d) array, M >= 2 (a new array when a conversion was needed; never written to)."""
    return as_points(G, name, min_rows=2, row="point", letter="M")


def _check_n_nodes(n_nodes: Any, M: int, name: str = "n_nodes") -> int:
    """n_nodes as an int with 2 <= N <= M."""
    if isinstance(n_nodes, (bool, np.bool_)):
        raise ValueError(f"{name}: must be an integer, got {n_nodes!r}")
    try:
        N = operator.index(n_nodes)
    except TypeError:
        raise ValueError(f"{name}: must be an integer, got {n_nodes!r}") from None
    if N < 2:
        raise ValueError(f"{name}: needs N >= 2 nodes, got N={N}")
    if N > M:
        raise ValueError(f"{name}: N={N} is larger than the number of data points M={M}")
    return N


def _check_nodes(Y: Any, G: np.ndarray, n_nodes: int | None, name: str) -> np.ndarray:
    """A user- or callable-provided Y0: finite (N, d) with d = G's d, N = n_nodes if given; copied."""
    try:
        arr = np.array(Y, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: initial nodes must be a numeric (N, d) array ({exc})") from None
    if arr.ndim != 2:
        raise ValueError(f"{name}: initial nodes must be a 2-D (N, d) array, got shape {arr.shape}")
    N, d = arr.shape
    if d != G.shape[1]:
        raise ValueError(f"{name}: initial nodes have d={d} coordinates but G has d={G.shape[1]}")
    if n_nodes is not None:
        n_nodes = _check_n_nodes(n_nodes, G.shape[0])
        if N != n_nodes:
            raise ValueError(f"{name}: {N} initial nodes given but n_nodes={n_nodes}")
    _check_n_nodes(N, G.shape[0], name=f"{name} (number of initial nodes)")
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0, 0])
        raise ValueError(f"{name}: initial nodes contain NaN or inf (first at row {row})")
    return arr


# --------------------------------------------------------------------------------------------------
# naive and distance-based downsampling
# --------------------------------------------------------------------------------------------------


def naive(G: ArrayLike, n_nodes: int) -> np.ndarray:
    """Naive downsampling: Y0 = G[idx], idx = int(linspace(0, M-1, N)).

    The first row and (about) every (M-1)/(N-1)-th row after it; the last row is always included.

    Parameters
    ----------
    G : (M, d) stacked data [data units].
    n_nodes : N, number of nodes, 2 <= N <= M.

    Returns
    -------
    (N, d) initial nodes [data units], a new array.
    """
    G = _check_data(G)
    N = _check_n_nodes(n_nodes, G.shape[0])
    return G[np.linspace(0, G.shape[0] - 1, N).astype(int)].copy()


def _arc_length(G: np.ndarray) -> np.ndarray:
    """Cumulative arc length s (M,): s_0 = 0, s_j = sum_{i<j} ||g_{i+1} - g_i|| [data units] (one
    compiled pass where it gives the same bits, :func:`elmap_cvx.numerics.onepass.arc_length`)."""
    s = arc_length(G)
    if s is not None:
        return s
    s = np.zeros(G.shape[0])
    np.cumsum(row_norms(G[1:] - G[:-1]), out=s[1:])
    return s


def _targets(G: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(s, k Delta for k = 1..N-2, N) with Delta = L/(N-1); ValueError if L = 0."""
    N = _check_n_nodes(n_nodes, G.shape[0])
    s = _arc_length(G)
    L = s[-1]
    if not L > 0.0:
        raise ValueError(
            "G: data has zero path length (all points coincide), distance-based initialisation is undefined"
        )
    return s, np.arange(1, N - 1) * (L / (N - 1)), N


def distance_indices(G: ArrayLike, n_nodes: int) -> np.ndarray:
    """Row indices of G chosen by :func:`distance`.

    Parameters
    ----------
    G : (M, d) stacked data [data units].
    n_nodes : N, number of nodes, 2 <= N <= M.

    Returns
    -------
    (N,) ndarray of int, non-decreasing, first 0 and last M-1.
    """
    return _distance_indices(_check_data(G), n_nodes)


def _distance_indices(G: np.ndarray, n_nodes: int) -> np.ndarray:
    """:func:`distance_indices` of data G that is checked already."""
    s, targets, N = _targets(G, n_nodes)
    idx = np.empty(N, dtype=np.intp)
    idx[0], idx[-1] = 0, G.shape[0] - 1
    # first j with s_j >= k Delta; k Delta < L = s_{M-1}, so j <= M-1 always
    idx[1:-1] = np.searchsorted(s, targets, side="left")
    return idx


def distance(G: ArrayLike, n_nodes: int) -> np.ndarray:
    """Distance-based downsampling as published: the samples reached at arc lengths k Delta.

    With s_j the arc length along G up to sample j, L = s_{M-1} and Delta = L / (N - 1):
    y_1 = g_1, y_N = g_M (forced to the last sample) and, for k = 1..N-2, y_{k+1} = g_j with j the
    first sample with s_j >= k Delta (no interpolation, so the spacing is Delta only up to one
    data step). Always exactly N nodes; if one data step is longer than Delta, consecutive nodes can
    be the same sample.

    Parameters
    ----------
    G : (M, d) stacked data [data units].
    n_nodes : N, 2 <= N <= M.

    Returns
    -------
    (N, d) initial nodes, rows of G [data units].

    Raises
    ------
    ValueError
        On bad input, or if the data has zero path length (L = 0).
    """
    return _distance(_check_data(G), n_nodes)


def _distance(G: np.ndarray, n_nodes: int) -> np.ndarray:
    """:func:`distance` of data G that is checked already."""
    return G[_distance_indices(G, n_nodes)].copy()


def distance_interpolated(G: ArrayLike, n_nodes: int) -> np.ndarray:
    """Distance-based downsampling with interpolation: nodes exactly at arc lengths k Delta.

    y_{k+1} = g_j + (k Delta - s_j) / (s_{j+1} - s_j) (g_{j+1} - g_j) with s_j <= k Delta < s_{j+1},
    Delta = L / (N - 1), k = 0..N-1 (the ends are g_1 and g_M exactly). Consecutive nodes are
    Delta apart along the polyline G (not necessarily in straight-line distance).

    Parameters
    ----------
    G : (M, d) stacked data [data units].
    n_nodes : N, 2 <= N <= M.

    Returns
    -------
    (N, d) initial nodes on the polyline G [data units].
    """
    G = _check_data(G)
    s, targets, N = _targets(G, n_nodes)
    M = G.shape[0]
    # j with s_j <= k Delta < s_{j+1}: never a zero-length segment, even with repeated samples
    j = np.clip(np.searchsorted(s, targets, side="right") - 1, 0, M - 2)
    frac = (targets - s[j]) / (s[j + 1] - s[j])
    Y = np.empty((N, G.shape[1]))
    Y[0], Y[-1] = G[0], G[-1]
    Y[1:-1] = G[j] + frac[:, None] * (G[j + 1] - G[j])
    return Y


# --------------------------------------------------------------------------------------------------
# Douglas-Peucker
# --------------------------------------------------------------------------------------------------

_PAIRS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _pairs(d: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i < j, of the 2x2 minors in dimension d (cached)."""
    if d not in _PAIRS:
        _PAIRS[d] = np.triu_indices(d, k=1)
    return _PAIRS[d]


def _line_distance(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Perpendicular distance of each row of P to the infinite line through a and b (to a if a = b).

    dist^2 = ||w||^2 - (w.v)^2 / ||v||^2 = sum_{i<j} (w_i v_j - w_j v_i)^2 / ||v||^2 (Lagrange's
    identity), w = p - a, v = b - a [data units]. The 2x2-minor form has no cancellation: points that
    are exactly collinear in floating point (and every point when d = 1) get distance exactly 0,
    which makes the tie rules below deterministic.
    """
    v = b - a
    w = P - a
    vv = float(v @ v)
    if vv == 0.0:
        return np.sqrt(np.einsum("ij,ij->i", w, w))
    d = P.shape[1]
    if d == 1:
        return np.zeros(P.shape[0])
    if d == 2:
        cross = w[:, 0] * v[1] - w[:, 1] * v[0]
        return np.sqrt(cross * cross / vv)
    if d <= _MINOR_MAX_DIM:
        i, j = _pairs(d)
        minors = w[:, i] * v[j] - w[:, j] * v[i]
        return np.sqrt(np.sum(minors * minors, axis=1) / vv)
    r = w - np.outer(w @ v / vv, v)
    return np.sqrt(np.einsum("ij,ij->i", r, r))


def douglas_peucker_indices(G: ArrayLike, n_nodes: int | None = None, epsilon: float | None = None) -> np.ndarray:
    """Row indices of G kept by Douglas-Peucker simplification (sorted, first 0 and last M-1).

    Starting from the segment [0, M-1], the interior point farthest from the infinite line through
    its segment's end points (distance as in :func:`douglas_peucker`) splits that segment in two.

    - ``n_nodes=N`` (the variant of the authors' code): split at the globally farthest point until N
      indices are kept. Ties go to the lowest index. When no point is off its segment's line any more
      (e.g. collinear data) splitting simply continues in the same order (distance descending, index
      ascending), so exactly N indices are always returned.
    - ``epsilon`` (classic Douglas & Peucker 1973): split while some point lies farther than epsilon
      from its segment's line; epsilon = 0 keeps every point not exactly on its segment's line.

    Exactly one of ``n_nodes`` and ``epsilon`` must be given. Each split recomputes the distances of
    the split segment's points only; a heap of per-segment maxima finds the next split, so a call
    costs O(M log N) numpy work for balanced splits (O(M N) at worst). In d = 1 every line is the
    whole axis, so all distances are 0 (unless a segment's ends coincide) and the lowest indices win.

    Parameters
    ----------
    G : (M, d) data [data units].
    n_nodes : N, 2 <= N <= M.
    epsilon : tolerance >= 0 [data units].

    Returns
    -------
    (K,) int array of sorted row indices (K = N with n_nodes).
    """
    G = _check_data(G)
    M = G.shape[0]
    if (n_nodes is None) == (epsilon is None):
        raise ValueError(
            f"douglas_peucker: give exactly one of n_nodes and epsilon (got n_nodes={n_nodes!r}, epsilon={epsilon!r})"
        )
    if n_nodes is not None:
        target = _check_n_nodes(n_nodes, M)
        eps = -np.inf
    else:
        try:
            eps = float(epsilon)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"epsilon: must be a real number, got {epsilon!r}") from None
        if not np.isfinite(eps):
            raise ValueError(f"epsilon: must be finite, got {eps}")
        if eps < 0.0:
            raise ValueError(f"epsilon: must be >= 0, got {eps}")
        target = M

    keep = [0, M - 1]
    # heap entries (-max distance, index of the farthest point, segment start, segment end): the
    # heap's tuple order pops the largest distance first and, among equal distances, the lowest index.
    heap: list[tuple[float, int, int, int]] = []

    def push(a: int, b: int) -> None:
        if b - a < 2:
            return
        dist = _line_distance(G[a + 1 : b], G[a], G[b])
        k = int(np.argmax(dist))  # first maximum = lowest index within the segment
        heapq.heappush(heap, (-float(dist[k]), a + 1 + k, a, b))

    push(0, M - 1)
    while len(keep) < target and heap:
        neg, p, a, b = heap[0]
        if not -neg > eps:
            break
        heapq.heappop(heap)
        keep.append(p)
        push(a, p)
        push(p, b)
    return np.sort(np.asarray(keep, dtype=np.intp))


def douglas_peucker(G: ArrayLike, n_nodes: int | None = None, epsilon: float | None = None) -> np.ndarray:
    """Douglas-Peucker downsampling: the rows of G kept by :func:`douglas_peucker_indices`, in order.

    Distance of a point g to segment [g_a, g_b]: its perpendicular distance to the infinite line
    through g_a and g_b in R^d, ||(g - g_a) - ((g - g_a).v / ||v||^2) v||, v = g_b - g_a, or
    ||g - g_a|| if g_a = g_b [data units].

    Parameters
    ----------
    G : (M, d) stacked data [data units].
    n_nodes : N, 2 <= N <= M (published variant: keep splitting until N nodes).
    epsilon : tolerance >= 0 [data units] (classic variant: split while a point is farther away).

    Returns
    -------
    (K, d) initial nodes, rows of G in index order [data units]; K = N with n_nodes.
    """
    G = _check_data(G)
    return G[douglas_peucker_indices(G, n_nodes=n_nodes, epsilon=epsilon)].copy()


# --------------------------------------------------------------------------------------------------
# dispatch
# --------------------------------------------------------------------------------------------------


def cloud(G: ArrayLike, n_nodes: int, coarse: int | None = None, seed: int = 0) -> np.ndarray:
    """For an unordered point cloud (no time order in the rows of G): k-means centres along the longest
    path of their minimum spanning tree, resampled to n_nodes at equal arc length
    (:func:`elmap_cvx.core.cloud_init.cloud_nodes`).

    Parameters
    ----------
    G : (M, d) data, rows in any order [data units].
    n_nodes : N, number of nodes, 2 <= N <= M.
    coarse : number of k-means centres, >= 2 (None: min(N, 100)).
    seed : seed of the subsample and of the k-means++ seeding.

    Returns
    -------
    (N, d) initial nodes [data units], a new array.
    """
    G = _check_data(G)
    n_nodes = _check_n_nodes(n_nodes, G.shape[0])
    return cloud_nodes(G, n_nodes, coarse=coarse, seed=seed)


INITIALISERS: dict[str, Callable[..., np.ndarray]] = {
    "naive": naive,
    "distance": distance,
    "distance-interpolated": distance_interpolated,
    "douglas-peucker": douglas_peucker,
    "cloud": cloud,
}

_OPTIONS: dict[str, frozenset[str]] = {
    "naive": frozenset(),
    "distance": frozenset(),
    "distance-interpolated": frozenset(),
    "douglas-peucker": frozenset({"epsilon"}),
    "cloud": frozenset({"coarse", "seed"}),
}


def _method_key(method: str, valid: dict[str, Any], what: str) -> str:
    """Normalised registry key (case-insensitive, '_' and ' ' read as '-'); ValueError if unknown."""
    key = method.strip().lower().replace("_", "-").replace(" ", "-")
    if key not in valid:
        raise ValueError(
            f"method: unknown {what} {method!r}; valid names are "
            + ", ".join(repr(k) for k in valid)
            + ", or pass an array or a callable"
        )
    return key


def initial_nodes(method: InitMethod, G: ArrayLike, n_nodes: int | None, **options: Any) -> np.ndarray:
    """Initial nodes Y0 (N, d) of the elastic map.

    Parameters
    ----------
    method :
        A name from :data:`INITIALISERS` ("naive", "distance", "distance-interpolated",
        "douglas-peucker", "cloud" for unordered point clouds; case and '_' vs '-' do not matter), a
        callable ``(G, n_nodes) -> (N, d)`` (it receives a read-only copy of G and n_nodes as given), or
        an (N, d) array-like of nodes.
    G : (M, d) stacked data [data units].
    n_nodes : N, 2 <= N <= M. May be None for a user array (any N then) and for "douglas-peucker"
        with ``epsilon``.
    **options : epsilon for "douglas-peucker", coarse and seed for "cloud"; nothing else
        is accepted.

    Returns
    -------
    (N, d) float array [data units], never sharing memory with G or with a user array.
    """
    return _initial_nodes(method, _check_data(G), n_nodes, options)


def _initial_nodes(method: InitMethod, G: np.ndarray, n_nodes: int | None, options: dict[str, Any]) -> np.ndarray:
    """:func:`initial_nodes` of data G that is a finite float (M, d) array with M >= 2 already (the data
    :func:`elmap_cvx.core.em.fit` stacks from checked demonstrations), without checking it again."""
    if isinstance(method, str):
        key = _method_key(method, INITIALISERS, "initialisation method")
        unknown = set(options) - _OPTIONS[key]
        if unknown:
            allowed = ", ".join(sorted(_OPTIONS[key])) or "none"
            raise ValueError(f"options: {sorted(unknown)} not accepted by {key!r} (accepted: {allowed})")
        if key == "douglas-peucker":
            return douglas_peucker(G, n_nodes=n_nodes, epsilon=options.get("epsilon"))
        if n_nodes is None:
            raise ValueError(f"n_nodes: required for initialisation method {key!r}")
        named = INITIALISERS[key]
        if named is distance:  # the default: the same rows, without a second check of G
            return _distance(G, n_nodes)
        return named(G, n_nodes, **options)
    if options:
        raise ValueError(f"options: {sorted(options)} only apply to named initialisation methods")
    if callable(method):
        if n_nodes is not None:
            n_nodes = _check_n_nodes(n_nodes, G.shape[0])
        G_view = G.copy()
        G_view.setflags(write=False)
        label = f"method {getattr(method, '__name__', type(method).__name__)!s}"
        return _check_nodes(method(G_view, n_nodes), G, n_nodes, label)
    return _check_nodes(method, G, n_nodes, "method")
