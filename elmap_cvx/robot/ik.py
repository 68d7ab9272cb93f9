"""Inverse kinematics along a path of tool poses: damped least squares on SE(3), warm-started.

For node i with target (R*_i, p*_i) in the base frame, starting from a prediction of q_i, iterate

    e = [p* - p(q);  log3(R* R(q)^T)]                      [m; rad], both in base-frame axes
    dq = J^T (J J^T + lambda^2 I)^-1 e                      [rad]   (damped least squares)
    lambda^2 = damping^2 min(1, |e| / 1e-2)^2                (fades near the target)
    q <- clip(q + dq, q_min, q_max)                          (joint position limits)

with J = [dp/dq; omega/qdot] (6, n) the tool Jacobian (computed in the URDF root frame, to which the
targets are moved once: the base frame is fixed, norms are the same). R(q+dq) ~ exp(J_omega dq) R(q), so
log3(R* R^T) is exactly the rotation still to be made and the step is a Gauss-Newton step; the
iteration converges quadratically near a regular solution. The damping keeps steps bounded near
singularities far from the target and fades near it, so that even a pose next to a singularity
(smallest singular value of J ~ 1e-4) reaches the tolerance instead of creeping towards it.
Position-only mode keeps the first three rows (the redundant orientation then follows the minimum-norm
joint change from the warm start). Steps are capped at ``max_step`` [rad] per joint per iteration.

Warm start: node i starts from q_{i-1} + (q_{i-1} - q_{i-2}) (linear extrapolation of the two previous
solutions, clipped to the limits), node 0 from the seed. Consecutive nodes close in task space are
then solved in 1-3 iterations, and the solution follows the seed's branch (elbow up/down, wrist flip)
without jumping: nothing ever pulls it towards another branch.

Node i is solved when ||p* - p|| <= tol_position [m] and the rotation angle |log3(R* R^T)| <=
tol_orientation [rad]. A target farther from the first joint than the arm's reach is rejected
before iterating; any node that does not reach the tolerance in ``max_iter`` iterations raises
:class:`IKError` naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv as _posv

from .orientation import OrientationLike, as_rotation_matrices

if TYPE_CHECKING:  # a type-only back-reference: RobotModel.ik calls solve_path
    from .model import RobotModel
    from .guards import ViaPointRef

__all__ = ["IKError", "UnreachablePoseError", "IKResult", "solve_path"]

_SINGULAR = 1e-2  # smallest singular value of the Jacobian below which an IK failure is blamed on a singularity
_DAMPING_FADE = 1e-2  # error norm [m, rad] below which the damping fades as lambda^2 (|e| / 1e-2)^2


class IKError(ValueError):
    """IK failed at a node.

    Parameters
    ----------
    message : str
        What failed.
    node : int
        The node's index (0-based) in the path.

    Attributes
    ----------
    node : int
        As given.
    via_point : ViaPointRef or None
        The via-point that node carries (set by the pipeline when there is one).
    """

    via_point: ViaPointRef | None = None

    def __init__(self, message: str, node: int) -> None:
        super().__init__(message)
        self.node = node


class UnreachablePoseError(IKError):
    """The target of a node lies outside the arm's reach.

    Attributes
    ----------
    nodes : ndarray of int or None
        All nodes out of reach (when known).
    distances : ndarray or None
        Their distances from the first joint [m] (when known).
    """

    nodes: np.ndarray | None = None
    distances: np.ndarray | None = None


@dataclass(frozen=True)
class IKResult:
    """Joint configurations along a path and how well they reach it.

    Attributes
    ----------
    q : (N, n) ndarray
        Joint angles at the nodes [rad].
    iterations : (N,) ndarray of int
        Damped least-squares iterations per node.
    position_error : (N,) ndarray
        ||p* - p(q)|| at the solution [m].
    orientation_error : (N,) ndarray
        Rotation angle |log3(R* R(q)^T)| at the solution [rad]; NaN in position-only mode.
    joint_steps : (N-1,) ndarray
        max_j |q_{i+1,j} - q_{i,j}| between consecutive nodes [rad].
    position_only : bool
        True when no orientations were given.
    """

    q: np.ndarray
    iterations: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    joint_steps: np.ndarray
    position_only: bool

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return self.q.shape[0]

    @property
    def max_joint_step(self) -> float:
        """Largest joint change between consecutive nodes [rad] (0 for one node)."""
        return float(self.joint_steps.max()) if self.joint_steps.size else 0.0

    @property
    def max_joint_step_index(self) -> int:
        """i such that the largest joint step is between nodes i and i+1 (-1 for one node)."""
        return int(np.argmax(self.joint_steps)) if self.joint_steps.size else -1

    @property
    def max_position_error(self) -> float:
        """Largest tool position error over the nodes [m]."""
        return float(self.position_error.max())

    @property
    def max_orientation_error(self) -> float:
        """Largest tool orientation error over the nodes [rad] (NaN in position-only mode)."""
        return float(np.nanmax(self.orientation_error)) if not self.position_only else float("nan")

    def summary(self) -> str:
        """One line: nodes, iterations, largest errors and joint step."""
        ori = "position only" if self.position_only else f"max orientation error {self.max_orientation_error:.2e} rad"
        return (
            f"IK: {self.n_nodes} nodes, {int(self.iterations.sum())} iterations "
            f"(max {int(self.iterations.max())} per node), max position error "
            f"{self.max_position_error:.2e} m, {ori}, largest joint step {self.max_joint_step:.4f} rad "
            f"(between nodes {self.max_joint_step_index} and {self.max_joint_step_index + 1})"
        )


def _check_positions(positions: np.ndarray) -> np.ndarray:
    P = np.array(positions, dtype=float, copy=True)
    if P.ndim == 1:
        P = P[None, :]
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] == 0:
        raise ValueError(f"positions must have shape (N, 3) or (3,) [m], got {np.shape(positions)}")
    if not np.isfinite(P).all():
        i = int(np.argwhere(~np.isfinite(P))[0, 0])
        raise ValueError(f"positions contain NaN or inf (first at node {i})")
    return P


def solve_path(
    model: RobotModel,
    positions: np.ndarray,
    orientations: OrientationLike | None,
    q_seed: np.ndarray,
    *,
    tol_position: float = 1e-6,
    tol_orientation: float = 1e-5,
    max_iter: int = 100,
    damping: float = 1e-3,
    max_step: float = 0.5,
    max_node_step: float | None = None,
    extrapolate: bool = True,
) -> IKResult:
    """IK of tool poses (N targets) along a path, warm-started node to node (see module docstring).

    Parameters
    ----------
    model : RobotModel
        The arm (built-in UR5e or a URDF).
    positions : (N, 3) or (3,) array_like
        Tool positions [m] in the base frame, e.g. a map's nodes.
    orientations : OrientationLike or None
        ``None`` (position only), one orientation for all nodes or one per node (quaternions xyzw,
        rotation matrices, a scipy ``Rotation`` or :class:`~elmap_cvx.robot.orientation.NodeOrientations`).
    q_seed : (n,) array_like
        Start configuration [rad] within the joint limits (e.g. the first recorded joints).
    tol_position : float
        Convergence tolerance on the position error [m].
    tol_orientation : float
        Convergence tolerance on the rotation angle [rad].
    max_iter : int
        Damped least-squares iterations per node.
    damping : float
        lambda [m] of the DLS step (it fades near the target).
    max_step : float
        Cap per joint per iteration [rad].
    max_node_step : float, optional
        A joint change larger than this [rad] between consecutive nodes is an error (a branch flip).
    extrapolate : bool
        Warm start by linear extrapolation of the two previous solutions (else the previous one).

    Returns
    -------
    IKResult
        q (N, n) [rad] with the iterations and the position [m] / orientation [rad] errors per node;
        :class:`UnreachablePoseError` / :class:`IKError` name the node that fails.
    """
    P = _check_positions(positions)
    N = P.shape[0]
    position_only = orientations is None
    Rt = None if position_only else as_rotation_matrices(orientations, N)
    for name, v in (
        ("tol_position", tol_position),
        ("tol_orientation", tol_orientation),
        ("damping", damping),
        ("max_step", max_step),
    ):
        if not (np.isfinite(v) and v > 0) and not (name == "damping" and v == 0):
            raise ValueError(f"{name} must be positive, got {v}")
    if max_iter < 1:
        raise ValueError(f"max_iter must be >= 1, got {max_iter}")
    lim = model.limits
    q0 = model.check_q(q_seed, "q_seed")
    if q0.ndim != 1:
        raise ValueError(f"q_seed must have shape ({model.n_joints},), got {q0.shape}")
    outside = lim.violation(q0)
    if np.any(outside > 1e-12):
        j = int(np.argmax(outside))
        raise ValueError(
            f"q_seed joint {j} ({model.joint_names[j]}) = {q0[j]:.6g} rad lies outside its "
            f"limits [{lim.lower[j]:.6g}, {lim.upper[j]:.6g}]"
        )

    # reach test before iterating: |p* - p_joint1| > reach is certainly unreachable
    centre = model.first_joint_position()
    dist = np.linalg.norm(P - centre, axis=1)
    far = np.flatnonzero(dist > model.reach)
    if far.size:
        i = int(far[0])
        far_err = UnreachablePoseError(
            f"node {i}: target position {np.round(P[i], 4).tolist()} m is {dist[i]:.3f} m from the first "
            f"joint, beyond the arm's reach of {model.reach:.3f} m ({far.size} node(s) out of reach, "
            f"nodes {int(far[0])}-{int(far[-1])})",
            i,
        )
        far_err.nodes = far.copy()  # every node out of reach (a via-point that pulled the path out is among them)
        far_err.distances = dist[far].copy()
        raise far_err

    n = model.n_joints
    damping2 = damping**2
    eye_r = np.eye(3 if position_only else 6)
    Q = np.empty((N, n))
    iterations = np.zeros(N, dtype=np.int64)
    perr = np.empty(N)
    oerr = np.full(N, np.nan)
    lower, upper = lim.lower, lim.upper
    # targets in the URDF root frame (errors have the same norms there)
    Rt_root, P_root = model._base_to_root(Rt, P)
    q = q0.copy()
    for i in range(N):
        if i >= 2 and extrapolate:
            q = np.minimum(np.maximum(2.0 * Q[i - 1] - Q[i - 2], lower), upper)
        elif i >= 1:
            q = Q[i - 1].copy()
        p_star = P_root[i]
        R_star = None if Rt_root is None else Rt_root[i]
        converged = False
        it = 0
        while True:
            R, p = model._root_pose(q)
            e_p = p_star - p
            ep_norm = math.sqrt(e_p @ e_p)
            if R_star is None:
                e = e_p
                eo_norm = 0.0
            else:
                e_o = pin.log3(R_star @ R.T)
                eo_norm = math.sqrt(e_o @ e_o)
                e = np.concatenate((e_p, e_o))
            if ep_norm <= tol_position and eo_norm <= tol_orientation:
                converged = True
                break
            if it >= max_iter:
                break
            J = model._root_jacobian_at_last_pose()
            if R_star is None:
                J = J[:3]
            # damping fades with the error (Levenberg-Marquardt style): robust far from the target,
            # Gauss-Newton near it, so near-singular poses still converge to the tolerance
            err = math.sqrt(ep_norm * ep_norm + eo_norm * eo_norm)
            lam2 = damping2 * min(1.0, err / _DAMPING_FADE) ** 2
            A = J @ J.T + lam2 * eye_r
            _, y, info = _posv(A, e)
            if info != 0:  # not positive definite (singular J, damping faded): least squares instead
                y = np.linalg.lstsq(A, e, rcond=None)[0]
            dq = J.T @ y
            big = np.abs(dq).max()
            if big > max_step:
                dq *= max_step / big
            q = np.minimum(np.maximum(q + dq, lower), upper)
            it += 1
        iterations[i] = it
        perr[i] = ep_norm
        if R_star is not None:
            oerr[i] = eo_norm
        if not converged:
            at_limit = [model.joint_names[j] for j in range(n) if q[j] <= lower[j] + 1e-9 or q[j] >= upper[j] - 1e-9]
            model._root_pose(q)
            J_end = model._root_jacobian_at_last_pose()
            sv_min = float(np.linalg.svd(J_end if R_star is not None else J_end[:3], compute_uv=False)[-1])
            if sv_min < _SINGULAR:
                # near a singularity the joints it leaves free wander to their limits: say so first
                hint = (
                    f"; the arm is at a singularity there (smallest singular value of the tool Jacobian "
                    f"{sv_min:.2g}; e.g. wrist_2 near 0 aligns wrist_1 and wrist_3)"
                )
                if at_limit:
                    hint += f"; joints at a position limit: {', '.join(at_limit)}"
            else:
                hint = (
                    f"; joints at a position limit: {', '.join(at_limit)}"
                    if at_limit
                    else "; the pose may be outside the workspace or need another arm configuration"
                )
            ori = "" if R_star is None else f", orientation error {eo_norm:.3g} rad (tol {tol_orientation:g})"
            raise IKError(
                f"node {i}: IK did not reach the tolerance in {max_iter} iterations (position "
                f"error {ep_norm:.3g} m (tol {tol_position:g}){ori}) for target "
                f"{np.round(P[i], 4).tolist()} m{hint}",
                i,
            )
        Q[i] = q
        if max_node_step is not None and i >= 1:
            step = np.abs(Q[i] - Q[i - 1])
            if step.max() > max_node_step:
                j = int(np.argmax(step))
                raise IKError(
                    f"node {i}: joint {model.joint_names[j]} moves {step[j]:.3f} rad from node "
                    f"{i - 1}, more than max_node_step = {max_node_step:g} rad (a branch change?)",
                    i,
                )
    steps = np.abs(np.diff(Q, axis=0)).max(axis=1) if N > 1 else np.zeros(0)
    return IKResult(Q, iterations, perr, oerr, steps, position_only)
