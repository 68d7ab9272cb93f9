"""Tool orientations for the nodes of a task-space reproduction.

An elastic map reproduces positions only. Each node y_i gets an orientation either

* fixed, given by the user (one quaternion or rotation matrix for all nodes), or
* from the demonstration: the recorded quaternions (x, y, z, w) interpolated with
  ``scipy.spatial.transform.Slerp`` at a time t_i matched to the node.

Matching nodes to demonstration times (match_times)
-----------------------------------------------------------
``"monotone"`` (default): the time-ordered samples x_1..x_T are aligned to the nodes y_1..y_N by the
monotone assignment k_1 <= k_2 <= ... <= k_N minimising sum_i ||y_i - x_{k_i}|| (a dynamic programme,
O(N T)); then t_i is refined inside the neighbouring segment: y_i is projected onto [x_k, x_{k+1}]
(and [x_{k-1}, x_k]), giving t_i = t_k + u (t_{k+1} - t_k) with u in [0, 1], and a running maximum keeps
t_i non-decreasing. Nodes are matched by *where* they are, not by their index, and never backwards:
a path that retraces itself (pressing: down to a button and up along the same line) keeps its order,
which the plain nearest sample (even with a running maximum) gets wrong when a node on the way down
is nearest to a sample on the way up.

``"nearest"``: the nearest sample of each node, made monotone by a running maximum (the simple rule).

``"phase"``: t_i = t_0 + s_i (t_T - t_0), s_i = i / (N - 1), the node's phase in the demonstration's
normalised time. Right only if nodes are spread like the samples in time; elastic-map nodes are spread
by arc length, so a demonstration that dwells (the pressing skill stops at each button) drifts: on the
pressing recording (N = 100) phase-matched orientations differ by up to 50 deg from those recorded
within 5 mm of the node, monotone-matched ones by 0.1 deg (``tests/test_robot_pipeline.py``).

Positions alone cannot separate a node on the way down from one at the same place on the way up; the
order decides wherever it can, and an exact tie goes to the later sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Union

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..core.demonstration import Demonstration

__all__ = [
    "NodeOrientations",
    "MATCH_METHODS",
    "as_rotation_matrices",
    "match_times",
    "slerp_quaternions",
    "orientations_from_demonstration",
    "fixed_orientation",
    "continuous_quaternions",
]

MATCH_METHODS = ("monotone", "nearest", "phase")
MatchMethod = Literal["monotone", "nearest", "phase"]


@dataclass(frozen=True)
class NodeOrientations:
    """Orientations of N nodes, fixed or derived from a demonstration.

    Attributes
    ----------
    quaternions_xyzw : (N, 4) ndarray
        Unit quaternions xyzw, sign-continuous.
    times : (N,) ndarray or None
        For demonstration-derived ones the matched times [s] (or sample indices, for a demonstration
        without times); None for a fixed orientation.
    sample_index : (N,) ndarray of int or None
        The nearest sample index of each node (demonstration-derived ones).
    method : str
        The matching method (``"monotone"``, ``"nearest"``, ``"phase"``), ``"fixed"``, or ``"map"`` (from an
        orientation elastic map).
    """

    quaternions_xyzw: np.ndarray
    times: np.ndarray | None = None
    sample_index: np.ndarray | None = None
    method: str = "fixed"

    @property
    def rotations(self) -> np.ndarray:
        """Rotation matrices (N, 3, 3)."""
        return Rotation.from_quat(self.quaternions_xyzw).as_matrix()

    def __len__(self) -> int:
        return self.quaternions_xyzw.shape[0]


OrientationLike = Union[NodeOrientations, Rotation, np.ndarray, list, tuple]


def continuous_quaternions(quats: np.ndarray) -> np.ndarray:
    """Quaternions with signs flipped so that consecutive ones have q_i . q_{i-1} >= 0, first w >= 0.

    Parameters
    ----------
    quats : (N, 4) array_like
        Quaternions xyzw (either sign).

    Returns
    -------
    (N, 4) ndarray
        A new array, the same rotations.
    """
    q = np.array(quats, dtype=float, copy=True)
    if q.shape[0] == 0:
        return q
    if q[0, 3] < 0:
        q[0] = -q[0]
    # sign of each relative to the first, propagated: s_i = prod_{j<=i} sign(q_j . q_{j-1})
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    signs = np.cumprod(np.where(dots < 0, -1.0, 1.0))
    q[1:] *= signs[:, None]
    return q


def _check_finite(arr: np.ndarray, what: str) -> None:
    if not np.isfinite(arr).all():
        idx = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{what} contains NaN or inf (first at index {tuple(int(i) for i in idx)})")


def _quats_from_array(arr: np.ndarray, what: str) -> np.ndarray:
    """(4,) / (N, 4) xyzw quaternions or (3, 3) / (N, 3, 3) rotation matrices -> unit quaternions (N, 4)."""
    _check_finite(arr, what)
    if arr.shape == (4,) or (arr.ndim == 2 and arr.shape[1] == 4):
        q = arr.reshape(-1, 4)
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms < 1e-9):
            raise ValueError(f"{what}: quaternion {int(np.argmin(norms))} has zero norm")
        return q / norms[:, None]
    if arr.shape == (3, 3) or (arr.ndim == 3 and arr.shape[1:] == (3, 3)):
        R = arr.reshape(-1, 3, 3)
        err = np.abs(np.einsum("nij,nkj->nik", R, R) - np.eye(3)).max(axis=(1, 2))
        det = np.linalg.det(R)
        bad = np.flatnonzero((err > 1e-6) | (det < 0))
        if bad.size:
            raise ValueError(
                f"{what}: matrix {int(bad[0])} is not a rotation (R R^T - I up to "
                f"{err[bad[0]]:.2g}, det {det[bad[0]]:.3g})"
            )
        return Rotation.from_matrix(R).as_quat()
    raise ValueError(
        f"{what} must be a quaternion xyzw (4,) or (N, 4), or rotation matrices (3, 3) or "
        f"(N, 3, 3), got shape {arr.shape}"
    )


def as_rotation_matrices(orientations: OrientationLike, n: int, what: str = "orientations") -> np.ndarray:
    """Any accepted orientation input as rotation matrices; a single one is repeated n times.

    Parameters
    ----------
    orientations : OrientationLike
        :class:`NodeOrientations`, a scipy ``Rotation`` (single or of length n), quaternions xyzw (4,) or
        (n, 4), rotation matrices (3, 3) or (n, 3, 3).
    n : int
        The number of nodes.
    what : str
        Its name, for the message.

    Returns
    -------
    (n, 3, 3) ndarray

    Raises
    ------
    ValueError
        Not numeric, a count other than 1 or n, or not rotations (zero quaternion, not orthonormal with
        det +1, NaN).
    """
    if isinstance(orientations, NodeOrientations):
        quats = orientations.quaternions_xyzw
    elif isinstance(orientations, Rotation):
        quats = orientations.as_quat().reshape(-1, 4)
    else:
        try:
            arr = np.array(orientations, dtype=float, copy=True)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{what} must be numeric ({exc})") from None
        quats = _quats_from_array(arr, what)
    if quats.shape[0] == 1:
        quats = np.repeat(quats, n, axis=0)
    if quats.shape[0] != n:
        raise ValueError(f"{what}: {quats.shape[0]} orientations given for {n} nodes")
    return Rotation.from_quat(quats).as_matrix()


def fixed_orientation(orientation: OrientationLike, n_nodes: int) -> NodeOrientations:
    """One orientation for all ``n_nodes`` nodes.

    Parameters
    ----------
    orientation : (4,) or (3, 3) array_like, or Rotation
        A quaternion xyzw, a rotation matrix or a single scipy ``Rotation``.
    n_nodes : int
        N.

    Returns
    -------
    NodeOrientations
        N copies (method ``"fixed"``, first w >= 0).

    Raises
    ------
    ValueError
        Not a rotation (wrong shape, zero quaternion, a matrix that is not orthonormal with det +1, NaN).
    """
    R = as_rotation_matrices(orientation, 1, "orientation")
    q = Rotation.from_matrix(R).as_quat()
    q = continuous_quaternions(q)
    return NodeOrientations(np.repeat(q, n_nodes, axis=0), method="fixed")


def _check_nodes(nodes: np.ndarray, dim: int) -> np.ndarray:
    Y = np.array(nodes, dtype=float, copy=True)
    if Y.ndim != 2 or Y.shape[1] != dim or Y.shape[0] < 1:
        raise ValueError(f"nodes must have shape (N, {dim}) to match the demonstration, got {Y.shape}")
    _check_finite(Y, "nodes")
    return Y


def _sample_times(demo: Demonstration) -> np.ndarray:
    return np.asarray(demo.times, dtype=float) if demo.times is not None else np.arange(demo.n_samples, dtype=float)


def _monotone_assignment(Y: np.ndarray, X: np.ndarray) -> np.ndarray:
    """k (N,) non-decreasing minimising sum_i ||Y_i - X_{k_i}|| (dynamic programme over prefix minima)."""
    N, T = Y.shape[0], X.shape[0]
    back = np.empty((N, T), dtype=np.int64)
    cost = np.linalg.norm(X - Y[0], axis=1)
    back[0] = np.arange(T)
    idx = np.arange(T)
    for i in range(1, N):
        # prefix argmin of the previous row: best predecessor k' <= k
        is_new_min = np.empty(T, dtype=bool)
        prefix = np.minimum.accumulate(cost)
        is_new_min[0] = True
        is_new_min[1:] = cost[1:] <= prefix[:-1]
        arg = np.maximum.accumulate(np.where(is_new_min, idx, 0))
        back[i] = arg
        cost = prefix + np.linalg.norm(X - Y[i], axis=1)
    k = np.empty(N, dtype=np.int64)
    k[-1] = int(np.argmin(cost))
    for i in range(N - 1, 0, -1):
        k[i - 1] = back[i, k[i]]
    return k


def _refine(Y: np.ndarray, X: np.ndarray, t: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Fractional times: y_i projected on the sample segment next to x_{k_i} ([k-1, k] or [k, k+1],
    whichever passes nearer), t = (1 - u) t_a + u t_b; then a running maximum keeps them monotone."""
    T = X.shape[0]
    best_t: np.ndarray | None = None
    best_d: np.ndarray | None = None
    for side in (-1, 0):
        a = np.clip(k + side, 0, T - 2)
        b = a + 1
        seg = X[b] - X[a]
        L2 = np.einsum("ij,ij->i", seg, seg)
        u = np.einsum("ij,ij->i", Y - X[a], seg) / np.where(L2 > 0, L2, 1.0)
        u = np.clip(np.where(L2 > 0, u, 0.0), 0.0, 1.0)
        dist = np.linalg.norm(X[a] + u[:, None] * seg - Y, axis=1)
        cand = (1.0 - u) * t[a] + u * t[b]
        if best_t is None:
            best_t, best_d = cand, dist
        else:
            nearer = dist < best_d
            best_t = np.where(nearer, cand, best_t)
    assert best_t is not None  # the loop ran twice
    return np.maximum.accumulate(best_t)


def match_times(
    nodes: np.ndarray, demo: Demonstration, method: MatchMethod = "monotone"
) -> tuple[np.ndarray, np.ndarray]:
    """Times t_i of the demonstration matched to the nodes, and the nearest sample index of each.

    See the module docstring for the methods; times are non-decreasing for all of them. A demonstration
    without time stamps uses the sample index as its time.

    Parameters
    ----------
    nodes : (N, d) array_like
        The nodes, in the demonstration's units and dimension d.
    demo : Demonstration
        The demonstration (positions (T, d), times [s] or none).
    method : {"monotone", "nearest", "phase"}
        The matching rule.

    Returns
    -------
    times : (N,) ndarray
        t_i [s] (sample indices without time stamps), non-decreasing.
    sample_index : (N,) ndarray of int
        The sample each node was matched to.

    Raises
    ------
    ValueError
        Unknown ``method``, or nodes of the wrong shape or with NaN.
    """
    if method not in MATCH_METHODS:
        raise ValueError(f"unknown matching method {method!r}; expected one of {', '.join(MATCH_METHODS)}")
    X = np.asarray(demo.positions, dtype=float)
    Y = _check_nodes(nodes, X.shape[1])
    t = _sample_times(demo)
    N = Y.shape[0]
    if method == "phase":
        s = np.linspace(0.0, 1.0, N) if N > 1 else np.zeros(1)
        ti = (1.0 - s) * t[0] + s * t[-1]
        k = np.clip(np.searchsorted(t, ti), 0, len(t) - 1)
        prev = np.clip(k - 1, 0, len(t) - 1)
        k = np.where(np.abs(t[prev] - ti) <= np.abs(t[k] - ti), prev, k)
        return ti, k
    if method == "nearest":
        d2 = ((Y[:, None, :] - X[None, :, :]) ** 2).sum(-1) if N * X.shape[0] <= 4_000_000 else None
        if d2 is None:
            k = np.array([int(np.argmin(((X - y) ** 2).sum(1))) for y in Y])
        else:
            k = np.argmin(d2, axis=1)
        k = np.maximum.accumulate(k)
    else:
        k = _monotone_assignment(Y, X)
    return _refine(Y, X, t, k), k


def slerp_quaternions(times: np.ndarray, quaternions_xyzw: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Slerp of recorded quaternions, evaluated at times ``at``.

    Repeated time stamps keep their first sample (Slerp needs increasing times); ``at`` is clipped to
    the recorded range.

    Parameters
    ----------
    times : (T,) array_like
        The recording's time stamps [s], non-decreasing.
    quaternions_xyzw : (T, 4) array_like
        The recorded quaternions xyzw (any sign, normalised here).
    at : (N,) array_like
        Where to evaluate [s].

    Returns
    -------
    (N, 4) ndarray
        Sign-continuous unit quaternions xyzw.

    Raises
    ------
    ValueError
        A count of quaternions different from T, a zero quaternion, NaN.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    Q = _quats_from_array(np.array(quaternions_xyzw, dtype=float, copy=True), "quaternions")
    if Q.shape[0] != t.shape[0]:
        raise ValueError(f"{Q.shape[0]} quaternions for {t.shape[0]} time stamps")
    at = np.clip(np.asarray(at, dtype=float).reshape(-1), t[0], t[-1])
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, Q = t[keep], Q[keep]
    if t.shape[0] == 1:
        return continuous_quaternions(np.repeat(Q, at.shape[0], axis=0))
    out = Slerp(t, Rotation.from_quat(Q))(at).as_quat().reshape(-1, 4)
    return continuous_quaternions(out)


def orientations_from_demonstration(
    nodes: np.ndarray, demo: Demonstration, method: MatchMethod = "monotone", key: str = "quaternion_xyzw"
) -> NodeOrientations:
    """Orientation of each node from the demonstration's recorded quaternions ``extras[key]`` (T, 4, xyzw),
    Slerp-interpolated at the times :func:`match_times` gives (``method``).

    Parameters
    ----------
    nodes : (N, d) array_like
        The nodes, in the demonstration's units.
    demo : Demonstration
        A demonstration with recorded quaternions (e.g. from :func:`elmap_cvx.datasets.ur5e`).
    method : {"monotone", "nearest", "phase"}
        How nodes are matched to times (module docstring).
    key : str
        The ``extras`` entry holding the quaternions.

    Returns
    -------
    NodeOrientations
        With the matched times and sample indices.

    Raises
    ------
    ValueError
        No ``extras[key]``, or one that is not (T, 4); the errors of :func:`match_times`.
    """
    if key not in demo.extras:
        raise ValueError(
            f"demonstration {demo.name!r} has no {key!r} in extras "
            f"(has: {sorted(demo.extras)}); give a fixed orientation instead"
        )
    Q = np.asarray(demo.extras[key], dtype=float)
    if Q.ndim != 2 or Q.shape[1] != 4:
        raise ValueError(f"demonstration {demo.name!r}: extras[{key!r}] must be (T, 4), got {Q.shape}")
    ti, k = match_times(nodes, demo, method)
    quats = slerp_quaternions(_sample_times(demo), Q, ti)
    return NodeOrientations(quats, ti, k, method)
