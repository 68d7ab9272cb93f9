"""Guards that are on by default in :func:`~elmap_cvx.robot.pipeline.plan`, and errors that name the
via-point the user gave rather than an internal node.

* largest joint step between consecutive nodes (:data:`MAX_NODE_STEP` = 0.5 rad): a branch flip (elbow,
  wrist) between two nodes moves a joint by ~pi; on the four UR5e recordings fitted with N = 100 the
  largest step is 0.05-0.12 rad.
* FK of the sampled trajectory within :data:`PATH_TOLERANCE` = 10 mm of the node polyline (the four
  recordings: 0.3-1.5 mm; between nodes the arm follows a joint-space spline, not the straight segment).
* manipulability: the smallest singular value of the 6 x n tool Jacobian at each node; below
  :data:`MIN_SINGULAR_VALUE` = 0.02 a :class:`SingularityWarning` names the node (the recordings: >= 0.09).
  Near a singularity small tool motions need large joint motions, the timing slows right down and
  IK accuracy drops; a wrist singularity (wrist_2 near 0) is the common one on the UR5e.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = [
    "MAX_NODE_STEP",
    "PATH_TOLERANCE",
    "MIN_SINGULAR_VALUE",
    "SingularityWarning",
    "ViaPointRef",
    "via_point_refs",
    "name_via_point",
    "manipulability",
    "beyond_reach",
]

MAX_NODE_STEP = 0.5  # [rad]
PATH_TOLERANCE = 10e-3  # [m]
MIN_SINGULAR_VALUE = 0.02  # [m/rad, rad/rad] smallest singular value of the tool Jacobian
_NEAR_NODES = 3  # a failure within this many nodes of a via-point's node is blamed on it


class SingularityWarning(UserWarning):
    """The path passes close to a kinematic singularity (names the node)."""


@dataclass(frozen=True)
class ViaPointRef:
    """A via-point as the user gave it, for error messages.

    Attributes
    ----------
    index : int
        Its index in the user's list.
    position : tuple of float
        Its position (3,) [m].
    node : int
        The node it acts on.
    label : str
        The user's label ("" for none).
    """

    index: int
    position: tuple
    node: int
    label: str = ""

    def describe(self) -> str:
        """The via-point's label (or index), position [m] and node, for error messages."""
        name = self.label or f"via-point {self.index}"
        return f"{name} at {[round(float(v), 4) for v in self.position]} m (node {self.node})"


def via_point_refs(via_points, n_nodes: int) -> list[ViaPointRef]:
    """ViaPointRefs from ViaPoint objects (``constraints.ViaPoint``), (label, ViaPoint) pairs, or refs.

    Parameters
    ----------
    via_points : sequence of ViaPoint, (str, ViaPoint) or ViaPointRef, or None
        The user's via-points (None: none).
    n_nodes : int
        N, to resolve phases and negative node indices.

    Returns
    -------
    list of ViaPointRef

    Raises
    ------
    TypeError
        An entry that is not a via-point.
    """
    refs = []
    for i, v in enumerate(via_points or ()):
        if isinstance(v, ViaPointRef):
            refs.append(v)
            continue
        label = ""
        if isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str):
            label, v = v
        if not hasattr(v, "node_index") or not hasattr(v, "position"):
            raise TypeError(f"via_points[{i}]: expected a ViaPoint, got {type(v).__name__}")
        pos = np.asarray(v.position, dtype=float).reshape(-1)
        refs.append(ViaPointRef(i, tuple(pos.tolist()), int(v.node_index(n_nodes)), label))
    return refs


def name_via_point(refs: Sequence[ViaPointRef], node: int, target=None) -> ViaPointRef | None:
    """The via-point behind a failure at ``node``.

    Parameters
    ----------
    refs : sequence of ViaPointRef
        The via-points.
    node : int
        The failing node.
    target : (3,) array_like, optional
        The failing target position [m].

    Returns
    -------
    ViaPointRef or None
        The one on that node, else the nearest one within 3 nodes, else one whose position is within 5 cm
        of ``target``; None if none is.
    """
    if not refs or node is None or node < 0:
        return None
    exact = [r for r in refs if r.node == node]
    if exact:
        return exact[0]
    near = sorted(refs, key=lambda r: abs(r.node - node))
    if abs(near[0].node - node) <= _NEAR_NODES:
        return near[0]
    if target is not None:
        t = np.asarray(target, dtype=float).reshape(-1)
        d = [float(np.linalg.norm(np.asarray(r.position) - t)) for r in refs]
        k = int(np.argmin(d))
        if d[k] <= 0.05:
            return refs[k]
    return None


def manipulability(model, Q: np.ndarray) -> np.ndarray:
    """Smallest singular value of the tool Jacobian at each configuration.

    Parameters
    ----------
    model : RobotModel
        The arm.
    Q : (N, n) array_like
        Joint configurations [rad].

    Returns
    -------
    (N,) ndarray
        sigma_min of the 6 x n Jacobian [m/rad and rad/rad mixed, as :data:`MIN_SINGULAR_VALUE`].
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, model.n_joints)
    return np.array([np.linalg.svd(model.jacobian(q), compute_uv=False)[-1] for q in Q])


def warn_singular(model, Q: np.ndarray, threshold: float, refs: Sequence[ViaPointRef] = ()) -> np.ndarray:
    """Warn (:class:`SingularityWarning`, naming the worst node) when a node's smallest singular value is
    below ``threshold``.

    Parameters
    ----------
    model : RobotModel
        The arm.
    Q : (N, n) array_like
        Joint configurations at the nodes [rad].
    threshold : float
        The warning level (:data:`MIN_SINGULAR_VALUE` in :func:`~elmap_cvx.robot.pipeline.plan`).
    refs : sequence of ViaPointRef
        Via-points, so that the warning names the one near the node.

    Returns
    -------
    (N,) ndarray
        The smallest singular value at every node (:func:`manipulability`).
    """
    sv = manipulability(model, Q)
    low = np.flatnonzero(sv < threshold)
    if low.size:
        i = int(low[np.argmin(sv[low])])
        ref = name_via_point(refs, i)
        via = f" (near {ref.describe()})" if ref else ""
        warnings.warn(
            f"node {i}{via}: the tool Jacobian's smallest singular value is {sv[i]:.3g} "
            f"(< {threshold:g}): close to a singularity ({low.size} node(s) below); joint speeds "
            f"grow and the timing slows down there",
            SingularityWarning,
            stacklevel=3,
        )
    return sv


def beyond_reach(model, position, radius: float = 0.0) -> str | None:
    """Why ``position`` [m] is out of the arm's reach, or None: the test |p - c| > reach + radius, with c the
    first joint's origin and ``model.reach`` an upper bound on the distance from it to the tool [m] (so a point
    it refuses is unreachable; a ball via-point of ``radius`` [m] only needs a point of the ball in reach)."""
    dist = float(np.linalg.norm(np.asarray(position, dtype=float) - model.first_joint_position()))
    if dist <= model.reach + radius:
        return None
    return (
        f"{np.round(position, 4).tolist()} m is {dist:.3f} m from the arm's first joint, beyond its reach of "
        f"{model.reach:.3f} m"
    )
