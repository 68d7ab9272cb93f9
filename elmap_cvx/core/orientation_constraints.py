"""Constraints on the orientations of an orientation elastic map (beyond the paper): exact orientation
via-points, and "tool axis within theta of a direction" cones that
:func:`~elmap_cvx.core.orientation_map.fit_orientation_map` linearises every EM iteration."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .so3 import (
    exp_vectors as _exp,
    rotation_matrices,
)

__all__ = ["OrientationViaPoint", "ToolAxisWithin", "rotate_into_cone"]


@dataclass(frozen=True)
class OrientationViaPoint:
    """Node ``node`` has exactly the orientation ``rotation``.

    Parameters
    ----------
    rotation : (4,) or (3, 3) array_like
        One orientation: a quaternion xyzw or a rotation matrix (stored as the matrix, read-only).
    node : int
        The node index (negative counts from the end).

    Raises
    ------
    ValueError
        Not one valid rotation, or ``node`` not an integer.
    """

    rotation: np.ndarray
    node: int

    def __post_init__(self) -> None:
        R = rotation_matrices(self.rotation, "OrientationViaPoint: rotation")
        if R.shape[0] != 1:
            raise ValueError("OrientationViaPoint: give one rotation")
        R = R[0]
        R.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        if isinstance(self.node, bool) or not isinstance(self.node, (int, np.integer)):
            raise ValueError(f"OrientationViaPoint: node must be an integer index, got {self.node!r}")

    def node_index(self, n_nodes: int) -> int:
        """The node index in a map of ``n_nodes`` nodes (negative counts from the end).

        Parameters
        ----------
        n_nodes : int
            N.

        Returns
        -------
        int
            In 0..N-1.

        Raises
        ------
        ValueError
            ``node`` out of range.
        """
        if not -n_nodes <= int(self.node) < n_nodes:
            raise ValueError(f"OrientationViaPoint: node {self.node} is out of range for {n_nodes} nodes")
        return int(self.node) % n_nodes


@dataclass(frozen=True)
class ToolAxisWithin:
    """The tool axis R_k t within ``max_angle`` of ``direction`` at the nodes ``nodes``: angle(R_k t, d) <= theta.

    Parameters
    ----------
    max_angle : float
        theta [deg], in (0, 180).
    direction : (3,) tuple of float
        d in the base frame (normalised on construction); default straight down.
    tool_axis : (3,) tuple of float
        t in the tool frame (normalised on construction); default the tool's z axis.
    nodes : tuple of int, optional
        The node indices (negative from the end); None: all nodes.

    Raises
    ------
    ValueError
        ``max_angle`` outside (0, 180), a zero or non-finite vector, or non-integer ``nodes``.
    """

    max_angle: float
    direction: tuple = (0.0, 0.0, -1.0)
    tool_axis: tuple = (0.0, 0.0, 1.0)
    nodes: tuple | None = None

    def __post_init__(self) -> None:
        if (
            isinstance(self.max_angle, bool)
            or not isinstance(self.max_angle, (int, float, np.floating))
            or not 0.0 < float(self.max_angle) < 180.0
        ):
            raise ValueError(f"ToolAxisWithin: max_angle must be in (0, 180) degrees, got {self.max_angle!r}")
        object.__setattr__(self, "max_angle", float(self.max_angle))
        for name in ("direction", "tool_axis"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) < 1e-12:
                raise ValueError(f"ToolAxisWithin: {name} must be a non-zero 3-vector, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple((v / np.linalg.norm(v)).tolist()))
        if self.nodes is not None:
            idx = np.asarray(self.nodes).reshape(-1)
            if idx.size == 0 or not np.issubdtype(idx.dtype, np.integer):
                raise ValueError(f"ToolAxisWithin: nodes must be integer indices or None, got {self.nodes!r}")
            object.__setattr__(self, "nodes", tuple(int(i) for i in idx))

    def node_indices(self, n_nodes: int) -> np.ndarray:
        """The indices of the nodes the cone applies to, for a map of ``n_nodes`` nodes.

        Parameters
        ----------
        n_nodes : int
            N.

        Returns
        -------
        ndarray of int
            Sorted, unique, in 0..N-1 (all nodes when ``nodes`` is None).

        Raises
        ------
        ValueError
            An index out of range.
        """
        if self.nodes is None:
            return np.arange(n_nodes)
        idx = np.asarray(self.nodes)
        if np.any((idx < -n_nodes) | (idx >= n_nodes)):
            raise ValueError(f"ToolAxisWithin: node indices {list(self.nodes)} out of range for {n_nodes} nodes")
        return np.unique(idx % n_nodes)

    def angles(self, R: np.ndarray) -> np.ndarray:
        """Angle between the tool axis and the direction (accurate at 0 and pi).

        Parameters
        ----------
        R : (n, 3, 3) array_like
            Rotations.

        Returns
        -------
        (n,) ndarray
            [rad].
        """
        a = np.asarray(R).reshape(-1, 3, 3) @ np.asarray(self.tool_axis)
        d = np.asarray(self.direction)
        # atan2 of |a x d| and a . d: accurate at 0 and pi
        return np.arctan2(np.linalg.norm(np.cross(a, d), axis=1), a @ d)


def rotate_into_cone(R: np.ndarray, cone: ToolAxisWithin) -> np.ndarray:
    """Each rotation turned by the smallest rotation that brings its tool axis into the cone (about
    abar x direction; unchanged if inside): the naive per-node fix, for comparisons.

    Parameters
    ----------
    R : (n, 3, 3) or (n, 4) array_like
        Rotations (matrices, or quaternions xyzw).
    cone : ToolAxisWithin
        The cone.

    Returns
    -------
    (n, 3, 3) ndarray
        The rotated matrices.
    """
    R = rotation_matrices(R, "R")
    return np.array([_rotate_towards(r, cone, math.radians(cone.max_angle)) for r in R])


def _rotate_towards(R: np.ndarray, cone: ToolAxisWithin, target: float) -> np.ndarray:
    """R (3, 3) rotated by the smallest rotation that puts its tool axis at most ``target`` [rad] from
    the cone's direction (unchanged if already there)."""
    a = R @ np.asarray(cone.tool_axis)
    d = np.asarray(cone.direction)
    phi = float(cone.angles(R)[0])
    if phi <= target:
        return R
    n = np.cross(a, d)
    if np.linalg.norm(n) < 1e-12:  # pointing opposite: any perpendicular axis
        n = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
    return _exp(n / np.linalg.norm(n) * (phi - target))[0] @ R
