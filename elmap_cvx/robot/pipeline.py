"""From a task-space reproduction to a robot trajectory in one call.

    import elmap_cvx as em
    from elmap_cvx import robot

    demo = em.datasets.ur5e("pressing.h5")[0]
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.001)
    result = robot.plan_demonstration(rep, demo)          # IK + TOPP-RA + checks
    result.trajectory.save("pressing_500hz.csv")
    print(result.summary())

:func:`plan` takes the nodes (N, 3) [m], their orientations (or None for position-only IK) and a seed
configuration; :func:`plan_demonstration` takes them from a UR5e demonstration (seed = its first
recorded joint angles, orientations = its recorded quaternions Slerp-ed at the nodes' matched times).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.demonstration import Demonstration
from .checks import TrajectoryReport, check_trajectory
from .ik import IKResult, solve_path
from .model import RobotModel, UR5e
from .orientation import (MATCH_METHODS, NodeOrientations, OrientationLike, as_rotation_matrices,
                          continuous_quaternions, orientations_from_demonstration)
from .timing import SAMPLE_RATE, JointTrajectory, time_parameterize

__all__ = ["Plan", "plan", "plan_demonstration"]


@dataclass(frozen=True)
class Plan:
    """trajectory: the sampled joint trajectory; ik: per-node IK result (joint steps, errors);
    nodes (N, 3) [m]; orientations: the node orientations used (None: position only);
    report: the checks (None if not run)."""

    trajectory: JointTrajectory
    ik: IKResult
    nodes: np.ndarray
    orientations: NodeOrientations | None
    report: TrajectoryReport | None

    @property
    def duration(self) -> float:
        """Trajectory duration [s]."""
        return self.trajectory.duration

    @property
    def max_joint_step(self) -> float:
        """Largest joint change between consecutive nodes [rad]."""
        return self.ik.max_joint_step

    def summary(self) -> str:
        lines = [self.ik.summary(),
                 f"TOPP-RA: duration {self.trajectory.duration:.3f} s, {self.trajectory.n_samples} samples "
                 f"at {1.0 / self.trajectory.sample_period:.0f} Hz"]
        if self.report is not None:
            lines.append("checks: " + self.report.summary())
        return "\n".join(lines)


def _nodes_of(nodes) -> np.ndarray:
    """Nodes (N, 3) from an array or anything with a ``nodes`` attribute (an elastic-map Reproduction)."""
    arr = getattr(nodes, "nodes", nodes)
    Y = np.array(arr, dtype=float, copy=True)
    if Y.ndim != 2 or Y.shape[1] != 3 or Y.shape[0] < 2:
        raise ValueError(f"nodes must have shape (N >= 2, 3) [m] (task-space positions), got {Y.shape}")
    if not np.isfinite(Y).all():
        i = int(np.argwhere(~np.isfinite(Y))[0, 0])
        raise ValueError(f"nodes contain NaN or inf (first at node {i})")
    return Y


def plan(nodes, orientations: OrientationLike | None, q_seed: np.ndarray, model: RobotModel | None = None, *,
         velocity_scale: float = 1.0, acceleration_scale: float = 1.0, start_at_rest: bool = True,
         end_at_rest: bool = True, sample_rate: float = SAMPLE_RATE, check: bool = True,
         ik_options: dict | None = None, timing_options: dict | None = None) -> Plan:
    """IK along the nodes, TOPP-RA, and the checks; a failed check raises
    :class:`~elmap_cvx.robot.checks.TrajectoryCheckError` (``check=False`` skips them).

    nodes (N, 3) [m] in the base frame (or a Reproduction); orientations: one for all nodes, one per
    node, or None (position-only IK); q_seed (n,) [rad]; model: default :class:`UR5e`. velocity_scale,
    acceleration_scale, start_at_rest, end_at_rest, sample_rate [Hz]: see
    :func:`~elmap_cvx.robot.timing.time_parameterize`; ik_options / timing_options: further keyword
    arguments of :func:`~elmap_cvx.robot.ik.solve_path` / ``time_parameterize``.
    """
    Y = _nodes_of(nodes)
    model = UR5e() if model is None else model
    node_ori = None
    if orientations is not None:
        if isinstance(orientations, NodeOrientations):
            node_ori = orientations
        else:
            R = as_rotation_matrices(orientations, Y.shape[0])
            node_ori = NodeOrientations(continuous_quaternions(Rotation.from_matrix(R).as_quat()))
        if len(node_ori) != Y.shape[0]:
            raise ValueError(f"{len(node_ori)} orientations for {Y.shape[0]} nodes")
    ik = solve_path(model, Y, node_ori, q_seed, **(ik_options or {}))
    traj = time_parameterize(ik.q, model, velocity_scale=velocity_scale, acceleration_scale=acceleration_scale,
                             start_at_rest=start_at_rest, end_at_rest=end_at_rest, sample_rate=sample_rate,
                             **(timing_options or {}))
    report = None
    if check:
        report = check_trajectory(traj, model, Y, node_ori, raise_on_failure=True)
    return Plan(traj, ik, Y, node_ori, report)


def plan_demonstration(nodes, demo: Demonstration, model: RobotModel | None = None, *,
                       orientation: str | OrientationLike | None = "monotone",
                       q_seed: np.ndarray | None = None, **kwargs) -> Plan:
    """:func:`plan` for nodes reproducing a UR5e demonstration (from :func:`elmap_cvx.datasets.ur5e`).

    orientation: ``"monotone"``, ``"nearest"`` or ``"phase"`` (recorded quaternions Slerp-ed at the
    matched times, see :mod:`elmap_cvx.robot.orientation`), a fixed orientation (quaternion xyzw,
    rotation matrix, ``Rotation``) or per-node orientations, or None (position-only IK).
    q_seed: default the demonstration's first recorded joint angles ``extras["joint_positions"][0]``.
    Other keyword arguments go to :func:`plan`.
    """
    Y = _nodes_of(nodes)
    if q_seed is None:
        if "joint_positions" not in demo.extras:
            raise ValueError(f"demonstration {demo.name!r} has no recorded joint_positions; give q_seed")
        q_seed = np.asarray(demo.extras["joint_positions"][0], dtype=float)
    if isinstance(orientation, str):
        if orientation not in MATCH_METHODS:
            raise ValueError(f"orientation {orientation!r}: expected one of {', '.join(MATCH_METHODS)}, an "
                             f"orientation array or None")
        ori = orientations_from_demonstration(Y, demo, orientation)
    else:
        ori = orientation  # None (position only), one orientation or one per node: plan() handles them
    return plan(Y, ori, q_seed, model, **kwargs)
