"""The result of an orientation elastic map (:func:`elmap_cvx.core.orientation_map.fit_orientation_map`):
:class:`OrientationReproduction`, the nodes' positions and orientations with the fit's record."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .model import ElasticMap

__all__ = ["OrientationReproduction"]


@dataclass(repr=False)
class OrientationReproduction:
    """The result of :func:`fit_orientation_map`.

    Attributes
    ----------
    nodes : (N, 3) ndarray [m]
    rotations : (N, 3, 3) ndarray; the node orientations R_i
    length_scale : float; s [m/rad]
    assignment : (M,) ndarray of int; the node of each data point
    iterations : int; EM iterations run
    energies : (iterations + 1,) ndarray [m^2]
        U = U_pos + s^2 U_rot after each iteration (never increasing with estep="combined").
    converged : bool; stop_reason == "assignment"
    stop_reason : str; "assignment" (assignment unchanged, no orientation step above rot_tol) or "max_iter"
    energy : dict
        The terms: position data/stretching/bending [m^2], rotation data/stretching/bending [rad^2].
    data : (M, 3) ndarray [m]; the stacked positions G
    data_rotations : (M, 3, 3) ndarray; the stacked orientations Q_j
    weights : (M,) ndarray; the data weights w
    elastic_map : ElasticMap of the positions' stiffnesses
    rotation_map : ElasticMap of the orientations' stiffnesses
    estep : str; "combined" or "position"
    solver : str; the position M-step backend
    constraints : tuple; the hard position constraints
    orientation_constraints : tuple of OrientationViaPoint and ToolAxisWithin
    constraint_residuals : ndarray [m]; ||y_k - c|| of each position via-point
    cone_angles : tuple of ndarray [deg]; per ToolAxisWithin the achieved angles at its nodes
    line_search : dict; counts of step halvings and of iterations where no step was accepted
    timings : dict [s]
    """

    nodes: np.ndarray
    rotations: np.ndarray
    length_scale: float
    assignment: np.ndarray
    iterations: int
    energies: np.ndarray
    converged: bool
    stop_reason: str
    energy: dict
    data: np.ndarray
    data_rotations: np.ndarray
    weights: np.ndarray
    elastic_map: ElasticMap
    rotation_map: ElasticMap
    estep: str
    solver: str
    constraints: tuple = ()
    orientation_constraints: tuple = ()
    constraint_residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cone_angles: tuple = ()
    line_search: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        """N, the number of nodes of the map."""
        return self.nodes.shape[0]

    @property
    def quaternions_xyzw(self) -> np.ndarray:
        """Node orientations as sign-continuous unit quaternions xyzw (N, 4) (first w >= 0)."""
        q = Rotation.from_matrix(self.rotations).as_quat().reshape(-1, 4)
        if q[0, 3] < 0:
            q[0] = -q[0]
        signs = np.cumprod(np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0, -1.0, 1.0))
        q[1:] *= signs[:, None]
        return q

    def __repr__(self) -> str:
        return (
            f"OrientationReproduction(n_nodes={self.n_nodes}, data={self.data.shape[0]}, "
            f"length_scale={self.length_scale:g} m/rad, estep={self.estep!r}, iterations={self.iterations}, "
            f"stop_reason={self.stop_reason!r}, energy={self.energies[-1]:.6g})"
        )
