"""Checks of a sampled joint trajectory before it goes to the robot.

:func:`check_trajectory` measures, on the samples themselves:

* velocity ratio   max_k,j |qd_kj| / v_max_j                 (passes at <= ``ratio_tol`` = 1.01)
* acceleration ratio max_k,j |qdd_kj| / a_max_j              (passes at <= ``ratio_tol``)
* position violation max_k,j distance of q_kj outside the interval (q_min_j, q_max_j) [rad]   (passes at 0)
* sample-step ratio max_k,j |q_{k+1,j} - q_kj| / (v_max_j (t_{k+1} - t_k))      (passes at <= ``ratio_tol``):
  no jump between samples larger than the velocity limit allows
* at the nodes (when task-space nodes are given): ||FK(q(t_i)) - y_i|| [m] (passes at <= 1 mm) and the
  rotation angle between FK(q(t_i)) and the node's orientation [rad] (passes at <= 1e-3 rad), with
  q(t_i) at the waypoint times t_i by a second-order Taylor step from the sample before t_i
  (:meth:`JointTrajectory.state_at`). Without waypoint times (a trajectory read back from CSV) the
  nearest sampled tool position to each node is used instead.
* jerk-limited trajectories (``traj.jerk_limit`` set): finite differences of the samples at their rate,
  velocity diff(q)/dt, acceleration diff(qd)/dt and jerk diff(qdd)/dt, each within ``fd_tol`` = 1.02 of
  its limit; the acceleration the positions alone carry continuous (:func:`stream_acceleration_steps`:
  a position-streaming controller such as servoj receives only q, and the acceleration it sees,
  a_k = diff(q, 2)/dt^2, must not step by more than jerk_limit dt ``step_tol`` (1.05) between samples,
  i.e. |diff(q, 3)| <= ``step_tol`` jerk_limit dt^3; this also catches positions that do not match the
  sampled qd and qdd, which the finite differences of qd and qdd cannot see); and at rest at both ends
  (|qd|, |qdd| <= 1e-9 at the first and last sample)
* path deviation: the largest distance of a sampled tool position from the node polyline [m]
  (reported; a failure only if ``path_tolerance`` is given: between nodes the arm follows a joint-space
  spline, not the straight segment).

The limits are those the trajectory was planned with (``traj.velocity_limit`` etc., i.e. scaled),
else the model's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .model import RobotModel
from .orientation import OrientationLike, as_rotation_matrices
from .timing import JointTrajectory

__all__ = [
    "TrajectoryReport",
    "TrajectoryCheckError",
    "check_trajectory",
    "polyline_distance",
    "stream_acceleration_steps",
]


class TrajectoryCheckError(ValueError):
    """A trajectory failed one or more checks (the message lists them)."""


@dataclass(frozen=True)
class TrajectoryReport:
    """Measured quantities (see the module docstring) and the checks that failed (empty: all passed)."""

    velocity_ratio: float
    acceleration_ratio: float
    position_violation: float
    sample_step_ratio: float
    node_position_error: float | None
    node_orientation_error: float | None
    path_deviation: float | None
    nodes_at_waypoint_times: bool
    tolerances: dict = field(default_factory=dict)
    failures: tuple = ()
    fd_velocity_ratio: float | None = None
    fd_acceleration_ratio: float | None = None
    fd_jerk_ratio: float | None = None
    acceleration_step_ratio: float | None = None
    end_speed: float | None = None

    @property
    def ok(self) -> bool:
        """True when no check failed."""
        return not self.failures

    def raise_if_failed(self) -> "TrajectoryReport":
        """Raise :class:`TrajectoryCheckError` listing the failed checks; return self otherwise."""
        if self.failures:
            raise TrajectoryCheckError("trajectory check failed: " + "; ".join(self.failures))
        return self

    def summary(self) -> str:
        """One line with every measured ratio and error."""
        parts = [
            f"velocity {self.velocity_ratio:.4f}x",
            f"acceleration {self.acceleration_ratio:.4f}x",
            f"position outside limits {self.position_violation:.2g} rad",
            f"sample step {self.sample_step_ratio:.4f}x of v_max dt",
        ]
        if self.fd_jerk_ratio is not None:
            parts.append(
                f"finite differences: velocity {self.fd_velocity_ratio:.4f}x, acceleration "
                f"{self.fd_acceleration_ratio:.4f}x, jerk {self.fd_jerk_ratio:.4f}x, largest "
                f"acceleration step of the positions {self.acceleration_step_ratio:.4f}x of jerk_limit dt"
            )
        if self.node_position_error is not None:
            parts.append(f"node position error {self.node_position_error * 1e3:.4f} mm")
        if self.node_orientation_error is not None:
            parts.append(f"node orientation error {self.node_orientation_error:.2e} rad")
        if self.path_deviation is not None:
            parts.append(f"path deviation {self.path_deviation * 1e3:.2f} mm")
        return (
            ("OK: " if self.ok else "FAILED: ")
            + ", ".join(parts)
            + ("" if self.ok else " -- " + "; ".join(self.failures))
        )


def polyline_distance(points: np.ndarray, vertices: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Distance of each point from the polyline through the vertices (N = 1: from a point).

    Parameters
    ----------
    points : (M, 3) array_like
        Points [m].
    vertices : (N, 3) array_like
        The polyline's vertices [m].
    chunk : int
        Points per vectorised block (memory M x N per block).

    Returns
    -------
    (M,) ndarray
        The distances [m].
    """
    P = np.asarray(points, dtype=float)
    V = np.asarray(vertices, dtype=float)
    if V.shape[0] == 1:
        return np.linalg.norm(P - V[0], axis=1)
    A, B = V[:-1], V[1:]
    AB = B - A
    L2 = np.einsum("ij,ij->i", AB, AB)
    L2 = np.where(L2 > 0, L2, 1.0)
    out = np.empty(P.shape[0])
    for start in range(0, P.shape[0], chunk):
        p = P[start : start + chunk, None, :]
        u = np.clip(np.einsum("mij,ij->mi", p - A[None], AB) / L2, 0.0, 1.0)
        closest = A[None] + u[..., None] * AB[None]
        out[start : start + chunk] = np.linalg.norm(p - closest, axis=2).min(axis=1)
    return out


def stream_acceleration_steps(t: np.ndarray, q: np.ndarray, jerk_limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steps of the acceleration that the positions alone carry, as multiples of jerk_limit x dt.

    A position-streaming controller (servoj) receives only q. From the samples (t_k, q_k):
    v_k = (q_{k+1} - q_k) / (t_{k+1} - t_k) at m_k = (t_k + t_{k+1}) / 2, a_k = (v_{k+1} - v_k) /
    (m_{k+1} - m_k) at c_k = (m_k + m_{k+1}) / 2, and the step ratio
    |a_{k+1} - a_k| / (jerk_limit (c_{k+1} - c_k)); at a fixed rate |diff(q, 3)| / (jerk_limit dt^3).

    Parameters
    ----------
    t : (K,) ndarray
        Sample times [s], increasing.
    q : (K, n) ndarray
        Joint positions [rad].
    jerk_limit : (n,) ndarray
        Jerk limit per joint [rad/s^3].

    Returns
    -------
    ratios : (K - 3, n) ndarray
        The step ratios (empty for fewer than 4 samples).
    times : (K - 3,) ndarray
        c_k [s], where each step starts (t_{k+1} at a fixed rate).
    """
    dt = np.diff(t)
    v = np.diff(q, axis=0) / dt[:, None]
    m = 0.5 * (t[1:] + t[:-1])
    a = np.diff(v, axis=0) / np.diff(m)[:, None]
    c = 0.5 * (m[1:] + m[:-1])
    ratios = np.abs(np.diff(a, axis=0)) / (jerk_limit * np.diff(c)[:, None])
    return ratios, c[:-1]


def check_trajectory(
    traj: JointTrajectory,
    model: RobotModel,
    nodes: np.ndarray | None = None,
    orientations: OrientationLike | None = None,
    *,
    ratio_tol: float = 1.01,
    node_tolerance: float = 1e-3,
    orientation_tolerance: float = 1e-3,
    path_tolerance: float | None = None,
    raise_on_failure: bool = False,
    fd_tol: float = 1.02,
    step_tol: float = 1.05,
    path_window: tuple | None = None,
) -> TrajectoryReport:
    """Check a sampled trajectory against the limits and (optionally) the task-space nodes (module docstring).

    Parameters
    ----------
    traj : JointTrajectory
        The sampled trajectory.
    model : RobotModel
        The arm it was planned for (FK, limits when the trajectory carries none).
    nodes : (N, 3) array_like, optional
        The task-space nodes [m] the trajectory should pass.
    orientations : OrientationLike, optional
        Their tool orientations.
    ratio_tol, fd_tol, step_tol : float
        Allowed ratios to the limits: samples, finite differences, acceleration steps (jerk x dt).
    node_tolerance, orientation_tolerance : float
        Allowed errors at the nodes [m], [rad].
    path_tolerance : float, optional
        Allowed distance [m] of the tool from the node polyline (reported only when None).
    raise_on_failure : bool
        Raise :class:`TrajectoryCheckError` instead of returning a failed report.
    path_window : (float, float), optional
        (t0, t1) [s]: measure the path deviation on these samples only (the path part after an approach).

    Returns
    -------
    TrajectoryReport
        Every measured ratio and error; ``ok`` is True when all checks pass.
    """
    if not isinstance(traj, JointTrajectory):
        raise TypeError(f"traj must be a JointTrajectory, got {type(traj).__name__}")
    if traj.n_joints != model.n_joints:
        raise ValueError(f"trajectory has {traj.n_joints} joints, the model {model.n_joints}")
    lim = model.limits
    vmax = traj.velocity_limit if traj.velocity_limit is not None else lim.velocity
    amax = traj.acceleration_limit if traj.acceleration_limit is not None else lim.acceleration
    failures = []

    v_ratio = float((np.abs(traj.qd) / vmax).max())
    a_ratio = float((np.abs(traj.qdd) / amax).max())
    pos_violation = float(lim.violation(traj.q).max())
    if traj.n_samples > 1:
        dt = np.diff(traj.t)[:, None]
        step_ratio = float((np.abs(np.diff(traj.q, axis=0)) / (vmax * dt)).max())
    else:
        step_ratio = 0.0
    if v_ratio > ratio_tol:
        failures.append(f"joint velocity reaches {v_ratio:.4f}x its limit (allowed {ratio_tol}x)")
    if a_ratio > ratio_tol:
        failures.append(f"joint acceleration reaches {a_ratio:.4f}x its limit (allowed {ratio_tol}x)")
    if pos_violation > 1e-9:
        failures.append(f"joint positions leave their limits by {pos_violation:.3g} rad")
    if step_ratio > ratio_tol:
        failures.append(f"a joint jumps {step_ratio:.3f}x the distance its velocity limit allows between two samples")

    fd: list[float | None] = [None] * 5
    if traj.jerk_limit is not None and traj.n_samples > 1:
        jmax = traj.jerk_limit
        dt = np.diff(traj.t)[:, None]
        dqd, dqdd = np.diff(traj.qd, axis=0), np.diff(traj.qdd, axis=0)
        steps, step_times = stream_acceleration_steps(traj.t, traj.q, jmax)
        r5 = [
            float((np.abs(np.diff(traj.q, axis=0)) / (vmax * dt)).max()),
            float((np.abs(dqd) / (amax * dt)).max()),
            float((np.abs(dqdd) / (jmax * dt)).max()),
            float(steps.max()) if steps.size else 0.0,
            float(max(np.abs(traj.qd[[0, -1]]).max(), np.abs(traj.qdd[[0, -1]]).max())),
        ]
        fd = [*r5]
        for label, r in (("velocity", r5[0]), ("acceleration", r5[1]), ("jerk", r5[2])):
            if r > fd_tol:
                failures.append(f"finite-difference joint {label} reaches {r:.4f}x its limit (allowed {fd_tol}x)")
        if r5[3] > step_tol:
            k = int(np.unravel_index(np.argmax(steps), steps.shape)[0])
            failures.append(
                f"the acceleration of the positions steps by {r5[3]:.3f}x jerk_limit dt at t = {step_times[k]:.3f} s "
                f"(allowed {step_tol}x)"
            )
        if r5[4] > 1e-9:
            failures.append(f"not at rest at the ends (|qd| or |qdd| = {r5[4]:.3g})")

    node_err = ori_err = deviation = None
    at_times = False
    if nodes is not None:
        Y = np.array(nodes, dtype=float, copy=True)
        if Y.ndim != 2 or Y.shape[1] != 3:
            raise ValueError(f"nodes must have shape (N, 3) [m], got {Y.shape}")
        if not np.isfinite(Y).all():
            raise ValueError("nodes contain NaN or inf")
        Rs, P = model.rotations_batch(traj.q)
        in_window = (
            np.ones(traj.n_samples, dtype=bool)
            if path_window is None
            else ((traj.t >= path_window[0] - 1e-12) & (traj.t <= path_window[1] + 1e-12))
        )
        deviation = float(polyline_distance(P[in_window], Y).max()) if in_window.any() else 0.0
        wt = traj.waypoint_times
        if wt is not None and wt.shape[0] == Y.shape[0]:
            at_times = True
            qw, _, _ = traj.state_at(wt)
            Rn, Pn = model.rotations_batch(qw)
            node_err = float(np.linalg.norm(Pn - Y, axis=1).max())
        else:
            if orientations is not None:
                raise ValueError(
                    "orientations can only be checked with waypoint times matching the nodes "
                    f"(trajectory has {None if wt is None else wt.shape[0]} waypoint times, "
                    f"{Y.shape[0]} nodes)"
                )
            d = np.linalg.norm(P[None, :, :] - Y[:, None, :], axis=2) if P.shape[0] * Y.shape[0] <= 4e6 else None
            node_err = (
                float(d.min(axis=1).max())
                if d is not None
                else float(max(np.linalg.norm(P - y, axis=1).min() for y in Y))
            )
        if node_err > node_tolerance:
            failures.append(f"tool misses a node by {node_err * 1e3:.3f} mm (allowed {node_tolerance * 1e3:g} mm)")
        if orientations is not None:
            Rt = as_rotation_matrices(orientations, Y.shape[0])
            ang = Rotation.from_matrix(np.einsum("nij,nkj->nik", Rt, Rn)).magnitude()
            ori_err = float(ang.max())
            if ori_err > orientation_tolerance:
                failures.append(
                    f"tool orientation misses a node by {ori_err:.3g} rad (allowed {orientation_tolerance:g} rad)"
                )
        if path_tolerance is not None and deviation > path_tolerance:
            failures.append(
                f"tool leaves the node polyline by {deviation * 1e3:.2f} mm (allowed {path_tolerance * 1e3:g} mm)"
            )
    elif orientations is not None:
        raise ValueError("orientations given without nodes")

    report = TrajectoryReport(
        v_ratio,
        a_ratio,
        pos_violation,
        step_ratio,
        node_err,
        ori_err,
        deviation,
        at_times,
        dict(
            ratio_tol=ratio_tol,
            node_tolerance=node_tolerance,
            orientation_tolerance=orientation_tolerance,
            path_tolerance=path_tolerance,
            fd_tol=fd_tol,
            step_tol=step_tol,
        ),
        tuple(failures),
        *fd,
    )
    if raise_on_failure:
        report.raise_if_failed()
    return report
