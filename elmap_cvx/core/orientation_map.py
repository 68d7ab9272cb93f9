"""Orientation elastic maps (beyond the paper, issue 17 item 2): each node carries a position y_i [m] and an orientation
R_i in SO(3), fitted together by EM.

Energy (one length scale s [m/rad] turns radians into metres: the map is a 6-D elastic map of z_i = (y_i, s *
rotation)):

    U = U_pos(Y) + s^2 U_rot(R)
    U_pos = (1/b) sum_j w_j ||g_j - y_a(j)||^2 + sum_i lam_i ||y_{i+1} - y_i||^2
            + sum_i mu_i ||y_i - 2 y_{i+1} + y_{i+2}||^2                               eqs. (1)-(3)
    U_rot = (1/b) sum_j w_j theta(Q_j, R_a(j))^2 + sum_i lam_i |d_i|^2 + sum_i mu_i |d_{i+1} - d_i|^2

with Q_j the recorded orientations, theta(A, B) = |log(A B^T)| the geodesic angle [rad] and d_i = log(R_{i+1} R_i^T)
(N-1, 3) the spatial rotation vector from node i to node i+1 [rad]. Every term is invariant to a global rotation of the
data (positions and orientations rotated together), and the data enter as rotation matrices (quaternions are recomputed
from those), so a quaternion and its negative give bit-identical fits.

E-step (``estep``): ``"combined"`` (default) assigns g_j to the node minimising ||g_j - y_i||^2 + s^2 theta(Q_j, R_i)^2
(exactly: candidates pruned by position, exact angles), the data term of U, so EM never increases U; ``"position"`` is
the paper's E-step (nearest node by position alone; the positions are then exactly those of :func:`elmap_cvx.fit`, and
s plays no part).

M-step: positions by the M-step of :func:`elmap_cvx.fit` (the same certified solvers and hard constraints).
Orientations in the tangent chart at the current nodes (Riemannian EM, re-centred every iteration): R_i = exp(w_i)
Rbar_i, with the unrolled chart coordinates z_i = a_i + w_i, a_0 = 0, a_{i+1} = a_i + log(Rbar_{i+1} Rbar_i^T), and
data u_j = a_a(j) + log(Q_j Rbar_a(j)^T). Then stretching ||z_{i+1} - z_i||^2, bending ||z_i - 2 z_{i+1} + z_{i+2}||^2
and data ||u_j - z_a(j)||^2 equal the terms of U_rot exactly at w = 0, and the chart problem is the ordinary
elastic-map M-step in 3-D, solved by the same backends. Data and stretching are also exact to first order; bending is
made so by a linear term (the exact gradient through the Jacobians of log, minus the chart's), so a chart step of zero
means a stationary point of U_rot (with cones: a KKT point of the cones tightened by ``margin``). A step t w (t = 1,
1/2, 1/4, ...) is accepted only if U_rot (exact, for the fixed assignment) does not increase and every orientation
constraint holds exactly; so every accepted iterate is feasible and U never increases.

Orientation constraints: :class:`OrientationViaPoint` (R_k = R, a pinned chart node: exact, bit for bit);
:class:`ToolAxisWithin` ("tool axis within theta of a direction", a non-convex cone) by sequential convex programming:
at the current orientation (axis abar = Rbar_k t at angle phibar from the direction) the cone becomes the half-space
phibar - n . w_k <= theta - margin (n = abar x dir / |.|) inside a trust box |w_k|_inf <= trust [rad]; far inside
(phibar < theta / 2) only the box |w_k|_inf <= (theta - phibar) / sqrt(3), an inner approximation (the axis moves by at
most |w_k|). The half-space is exact to first order only: a node that the step leaves outside the cone by the
second-order excess is turned back to theta - margin by the smallest rotation (restoration), and then the step must
pass the energy test. The true angle of every accepted iterate is checked.

The result class :class:`OrientationReproduction` is in :mod:`elmap_cvx.core.orientation_result`, the combined
E-step in :mod:`elmap_cvx.core.orientation_estep`, the rotation energy and the chart M-step in
:mod:`elmap_cvx.core.orientation_mstep`; this module imports them, and the public ones keep its name as their
module."""

from __future__ import annotations

import math
import time
from typing import Sequence, Union

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation, Slerp

from .. import solvers as solver_registry
from ..constraints import compile_constraints, via_point_residuals
from ..numerics.validate import constraint_tuple
from .demonstration import DemoLike, as_demonstrations, common_length, interleave
from .estep import nearest_nodes
from .initialisation import initial_nodes
from .model import ElasticMap, cluster_sums
from .orientation_constraints import OrientationViaPoint, ToolAxisWithin, _rotate_towards, rotate_into_cone
from .orientation_estep import _combined_estep
from .orientation_mstep import _as_solver, _orientation_step, _rotation_energy, rotation_energy
from .orientation_result import OrientationReproduction
from .weights import data_weights
from .so3 import (
    geodesic_angles,
    qlog as _qlog,  # noqa: F401 (tests import it from here)
    qrel as _qrel,  # noqa: F401
    quat as _quat,
    rotation_matrices,
    unrolled_rotation_vectors,
)

__all__ = [
    "OrientationViaPoint",
    "ToolAxisWithin",
    "OrientationReproduction",
    "OrientationMapError",
    "fit_orientation_map",
    "rotation_matrices",
    "unrolled_rotation_vectors",
    "rotate_into_cone",
    "geodesic_angles",
    "rotation_energy",
    "ESTEPS",
]

ESTEPS = ("combined", "position")

# The public names that moved to orientation_result and orientation_mstep keep this module as theirs, so
# pickles and reprs name them as before (elmap_cvx.core.orientation_map.OrientationReproduction).
for _moved in (OrientationReproduction, rotation_energy):
    _moved.__module__ = __name__
del _moved


class OrientationMapError(RuntimeError):
    """An orientation constraint does not hold on a result (never returned, always raised)."""


def _demo_rotations(demo_list, orientations, key: str, T: int) -> list[np.ndarray]:
    """Per demonstration, its orientations as matrices (T, 3, 3) at the common length T (Slerp in phase)."""
    if orientations is None:
        orientations = []
        for d in demo_list:
            if key not in d.extras:
                raise ValueError(f"demonstration {d.name!r} has no {key!r} in extras; pass orientations=")
            orientations.append(d.extras[key])
    elif len(demo_list) == 1 and not isinstance(orientations, (list, tuple)):
        orientations = [orientations]
    if len(orientations) != len(demo_list):
        raise ValueError(f"{len(orientations)} orientation arrays for {len(demo_list)} demonstrations")
    out = []
    for k, (d, ori) in enumerate(zip(demo_list, orientations)):
        R = rotation_matrices(ori, f"orientations of demonstration {k}")
        if R.shape[0] != d.n_samples:
            raise ValueError(f"demonstration {k}: {R.shape[0]} orientations for {d.n_samples} positions")
        if d.n_samples != T:  # the positions are resampled in phase; so are the orientations
            s = d.phase()
            keep = np.concatenate([[True], np.diff(s) > 0])
            R = Slerp(s[keep], Rotation.from_matrix(R[keep]))(np.linspace(0.0, 1.0, T)).as_matrix()
        out.append(R)
    return out


def _chordal_means(Q: np.ndarray, w: np.ndarray, assignment: np.ndarray, n: int, fallback: np.ndarray) -> np.ndarray:
    """argmin_R sum_j w_j ||R - Q_j||_F^2 over SO(3) per cluster (SVD projection); empty: ``fallback``."""
    S = np.zeros((n, 3, 3))
    np.add.at(S, assignment, Q * w[:, None, None])
    R = fallback.copy()
    full = np.bincount(assignment, minlength=n) > 0
    U, _, Vt = np.linalg.svd(S[full])
    D = np.ones((U.shape[0], 3))
    D[:, 2] = np.sign(np.linalg.det(U @ Vt))
    R[full] = (U * D[:, None, :]) @ Vt
    return R


def _check_number(value, name: str, positive: bool = True) -> float:
    if (
        isinstance(value, (bool, str, bytes))
        or not isinstance(value, (int, float, np.floating, np.integer))
        or not np.isfinite(value)
        or (value <= 0 if positive else value < 0)
    ):
        raise ValueError(f"{name} must be a {'positive' if positive else 'non-negative'} number, got {value!r}")
    return float(value)


def fit_orientation_map(
    demos: Union[DemoLike, Sequence[DemoLike]],
    orientations=None,
    n_nodes: int = 100,
    lam=0.01,
    mu=0.001,
    length_scale: float = 0.1,
    lam_rot=None,
    mu_rot=None,
    estep: str = "combined",
    init: str = "distance",
    weights="curvature",
    constraints: Sequence[object] = (),
    orientation_constraints: Sequence[object] = (),
    solver: str = "auto",
    max_iter: int = 300,
    rot_tol: float = 1e-9,
    trust: float = 0.2,
    margin: float = 1e-3,
    key: str = "quaternion_xyzw",
) -> OrientationReproduction:
    """Fit positions and orientations of an elastic map of ``n_nodes`` nodes (see the module docstring).

    Parameters
    ----------
    demos : Demonstration, (T, 3) array_like, or a sequence of them [m]
    orientations : sequence of (T, 4) or (T, 3, 3) array_like, optional
        Per demonstration quaternions xyzw (either sign) or matrices; None: each demonstration's ``extras[key]``.
    n_nodes : int; N in [2, M]
    lam : float or (N-1,) array_like; the positions' stretching stiffness (as in elmap_cvx.fit)
    mu : float or (N-2,) array_like; the positions' bending stiffness
    length_scale : float; s > 0 [m/rad]: 1 rad of orientation counts as s metres
    lam_rot : float or array_like or None; the orientations' stretching (times s^2 in U), None: lam (one 6-D map)
    mu_rot : float or array_like or None; the orientations' bending (times s^2 in U), None: mu
    estep : {"combined", "position"}
    init : str; as in elmap_cvx.fit
    weights : str or array_like; as in elmap_cvx.fit
    solver : str; as in elmap_cvx.fit
    constraints : sequence of ViaPoint, Box, HalfSpace, ... (hard position constraints, no soft via-points)
    orientation_constraints : sequence of OrientationViaPoint and ToolAxisWithin
    max_iter : int >= 1; EM iterations
    rot_tol : float >= 0 [rad]; an orientation step below it counts as none
    trust : float > 0 [rad]; the SCP trust box
    margin : float >= 0 [rad]; the linearised cone is tightened by it
    key : str; the extras entry of the recorded quaternions

    Returns
    -------
    OrientationReproduction

    Raises
    ------
    ValueError
        Bad input: not 3-D, an out-of-range number, conflicting orientation via-points, a via-point outside a cone.
    OrientationMapError
        An orientation constraint does not hold on the result (never returned).
    """
    t_start = time.perf_counter()
    originals = as_demonstrations(demos)
    demo_list = common_length(originals)  # resampled copies lose their extras: orientations from the originals
    if demo_list[0].dim != 3:
        raise ValueError(f"orientation maps need 3-D positions, got d={demo_list[0].dim}")
    s = _check_number(length_scale, "length_scale")
    rot_tol = _check_number(rot_tol, "rot_tol", positive=False)
    trust = _check_number(trust, "trust")
    margin = _check_number(margin, "margin", positive=False)
    if estep not in ESTEPS:
        raise ValueError(f"estep must be one of {ESTEPS}, got {estep!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    T = demo_list[0].n_samples
    rots = _demo_rotations(originals, orientations, key, T)
    positions = [d.positions for d in demo_list]
    G = interleave(positions)
    Q = interleave(rots)
    qQ = _quat(Q)  # from the matrices: a quaternion's sign never enters
    M = G.shape[0]
    if not isinstance(n_nodes, (int, np.integer)) or isinstance(n_nodes, bool) or not 2 <= n_nodes <= M:
        raise ValueError(f"n_nodes must be an integer in [2, {M}], got {n_nodes!r}")
    w = data_weights(weights, positions)
    b = float(np.sum(w))
    Y = np.array(initial_nodes(init, G, n_nodes), dtype=float)
    emap = ElasticMap.create(n_nodes, lam, mu)
    try:  # (ElasticMap names them lam and mu: here they are the rotation stiffnesses the user gave)
        rmap = ElasticMap.create(n_nodes, lam if lam_rot is None else lam_rot, mu if mu_rot is None else mu_rot)
    except ValueError as exc:
        text = str(exc)
        name = "lam" if text.startswith("lam") else "mu"
        raise ValueError(text.replace(name, f"{name}_rot", 1) if text.startswith(name) else text) from None
    constraints = constraint_tuple(constraints)
    if any(getattr(c, "soft", False) for c in constraints):
        raise ValueError("fit_orientation_map takes hard position constraints only (no soft via-points)")
    hard = compile_constraints(constraints, n_nodes, 3)
    Y, feasible = hard.make_feasible(Y)
    vias: dict = {}
    cones: list = []
    for c in orientation_constraints:
        if isinstance(c, OrientationViaPoint):
            k = c.node_index(n_nodes)
            if k in vias and geodesic_angles(vias[k][None], c.rotation[None])[0] > 1e-12:
                raise ValueError(f"two OrientationViaPoints fix node {k} to different orientations")
            vias[k] = c.rotation
        elif isinstance(c, ToolAxisWithin):
            c.node_indices(n_nodes)
            cones.append(c)
        else:
            raise ValueError(
                f"orientation_constraints: expected OrientationViaPoint or ToolAxisWithin, got {type(c).__name__}"
            )
    for cone in cones:  # a pinned orientation outside a cone on its node: no feasible map
        for k in set(cone.node_indices(n_nodes)) & set(vias):
            phi = float(cone.angles(vias[k])[0])
            if phi > math.radians(cone.max_angle) + 1e-12:
                raise ValueError(
                    f"OrientationViaPoint on node {k} has its tool axis {math.degrees(phi):.3f} deg "
                    f"from the direction, outside ToolAxisWithin({cone.max_angle:g} deg)"
                )
    pos_solver = _as_solver(solver, solver_registry.MStepProblem(emap.stiffness_band(), 3, hard, {}), G)

    # initial orientations: chordal means of the position clusters, then the constraints put in
    pos_estep = nearest_nodes(G)
    a0, _ = pos_estep(Y)
    nearest_rot = Q[cKDTree(G).query(Y)[1]]  # for empty clusters: the nearest sample's
    R = _chordal_means(Q, w, a0, n_nodes, nearest_rot)
    for k, Rv in vias.items():
        R[k] = Rv
    for cone in cones:
        target = math.radians(cone.max_angle) - margin
        for k in cone.node_indices(n_nodes):
            if k not in vias:
                R[k] = _rotate_towards(R[k], cone, max(target, 0.0))

    s2 = s * s
    timings = {
        "setup": time.perf_counter() - t_start,
        "e_step": 0.0,
        "m_step_positions": 0.0,
        "m_step_orientations": 0.0,
    }

    def e_step(Y, R, prev):
        t0 = time.perf_counter()
        if estep == "combined":
            a, _ = _combined_estep(G, qQ, Y, R, s2, prev)
        else:
            a, _ = pos_estep(Y)
        timings["e_step"] += time.perf_counter() - t0
        return a

    def energy(Y, R, a):
        pos = np.sum((G - Y[a]) ** 2, axis=1)
        rot = _rotation_energy(rmap, R, _quat(R), qQ, w, a)
        return float(np.dot(w, pos) / b) + emap.internal_energy(Y) + s2 * sum(rot), rot

    assignment = e_step(Y, R, None)
    energies = [energy(Y, R, assignment)[0] if feasible else np.nan]
    stop_reason, iterations = "max_iter", 0
    ls = {"halvings": 0, "rejected_iterations": 0}
    cache: dict = {}  # the chart M-step solver, reused while there are no orientation constraints
    while iterations < max_iter:
        t0 = time.perf_counter()
        V, C = cluster_sums(G, w, assignment, n_nodes)
        Y = pos_solver.solve(V / b, C / b, Y)
        t1 = time.perf_counter()
        timings["m_step_positions"] += t1 - t0
        R, step = _orientation_step(rmap, R, qQ, w, b, assignment, vias, cones, trust, margin, solver, ls, cache)
        timings["m_step_orientations"] += time.perf_counter() - t1
        iterations += 1
        new = e_step(Y, R, assignment)
        energies.append(energy(Y, R, new)[0])
        if np.array_equal(new, assignment) and step <= rot_tol:
            stop_reason = "assignment"
            break
        assignment = new
    _, rot = energy(Y, R, assignment)
    cone_angles = []
    for cone in cones:
        ang = cone.angles(R[cone.node_indices(n_nodes)])
        if np.any(ang > math.radians(cone.max_angle) + 1e-9):
            raise OrientationMapError(
                f"tool axis {math.degrees(ang.max()):.6f} deg from the direction, above "
                f"ToolAxisWithin({cone.max_angle:g} deg)"
            )
        cone_angles.append(np.degrees(ang))
    for k, Rv in vias.items():
        if not np.array_equal(R[k], Rv):
            raise OrientationMapError(f"node {k} lost its OrientationViaPoint")
    timings["total"] = time.perf_counter() - t_start
    return OrientationReproduction(
        nodes=Y,
        rotations=R,
        length_scale=s,
        assignment=assignment,
        iterations=iterations,
        energies=np.array(energies),
        converged=stop_reason == "assignment",
        stop_reason=stop_reason,
        energy={
            "position_data": float(np.dot(w, np.sum((G - Y[assignment]) ** 2, axis=1)) / b),
            "position_stretching": emap.stretching_energy(Y),
            "position_bending": emap.bending_energy(Y),
            "rotation_data": rot[0],
            "rotation_stretching": rot[1],
            "rotation_bending": rot[2],
        },
        data=G,
        data_rotations=Q,
        weights=w,
        elastic_map=emap,
        rotation_map=rmap,
        estep=estep,
        solver=pos_solver.name,
        constraints=constraints,
        orientation_constraints=tuple(orientation_constraints),
        constraint_residuals=via_point_residuals(Y, constraints),
        cone_angles=tuple(cone_angles),
        line_search=ls,
        timings=timings,
    )
