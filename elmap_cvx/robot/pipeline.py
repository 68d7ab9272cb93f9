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
recorded joint angles, orientations = its recorded quaternions Slerp-ed at the nodes' matched times, or
with ``orientation="map"`` those of an orientation elastic map, beyond the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.demonstration import Demonstration
from .approach import concatenate, joint_move
from .checks import TrajectoryReport, check_trajectory
from .guards import MAX_NODE_STEP, MIN_SINGULAR_VALUE, PATH_TOLERANCE, name_via_point, via_point_refs, warn_singular
from .ik import IKError, IKResult, solve_path
from .jerk import jerk_limited
from .model import RobotModel, UR5e
from .orientation import (
    MATCH_METHODS,
    MatchMethod,
    NodeOrientations,
    OrientationLike,
    as_rotation_matrices,
    continuous_quaternions,
    orientations_from_demonstration,
)
from .timing import MAX_SAMPLES, SAMPLE_RATE, JointTrajectory, TimeParameterizationError, check_scale, time_parameterize

if TYPE_CHECKING:
    from .collision import CollisionReport

__all__ = ["Plan", "plan", "plan_demonstration", "TIMINGS"]

#: Timing laws of :func:`plan`.
TIMINGS = ("toppra", "jerk-limited")


@dataclass(frozen=True)
class Plan:
    """The result of :func:`plan`: a joint trajectory and how it was made and checked.

    Attributes
    ----------
    trajectory : JointTrajectory
        The sampled joint trajectory (approach, path and retreat when asked for).
    ik : IKResult
        The per-node IK result (joint steps, errors).
    nodes : (N, 3) ndarray
        The task-space nodes [m].
    orientations : NodeOrientations or None
        The node orientations used (None: position only).
    report : TrajectoryReport or None
        The checks (None if not run).
    timing : str
        ``"toppra"`` or ``"jerk-limited"``.
    toppra_duration : float or None
        The time-optimal TOPP-RA duration of the path alone [s] (the reference).
    path_start : float
        When the path part starts in ``trajectory`` [s].
    path_end : float or None
        When the path part ends in ``trajectory`` [s].
    approach_duration : float
        Duration of the approach move [s] (0 without).
    retreat_duration : float
        Duration of the retreat move [s] (0 without).
    singular_values : (N,) ndarray or None
        The smallest singular value of the tool Jacobian at every node.
    collisions : CollisionReport or None
        The collision report (None if not checked).
    """

    trajectory: JointTrajectory
    ik: IKResult
    nodes: np.ndarray
    orientations: NodeOrientations | None
    report: TrajectoryReport | None
    timing: str = "toppra"
    toppra_duration: float | None = None
    path_start: float = 0.0
    path_end: float | None = None
    approach_duration: float = 0.0
    retreat_duration: float = 0.0
    singular_values: np.ndarray | None = None
    collisions: CollisionReport | None = None

    @property
    def duration(self) -> float:
        """Trajectory duration [s]."""
        return self.trajectory.duration

    @property
    def path_duration(self) -> float:
        """Duration of the path part alone [s] (without approach and retreat)."""
        end = self.trajectory.duration if self.path_end is None else self.path_end
        return end - self.path_start - (0.0 if self.path_end is not None else self.retreat_duration)

    @property
    def max_joint_step(self) -> float:
        """Largest joint change between consecutive nodes [rad]."""
        return self.ik.max_joint_step

    def __repr__(self) -> str:
        """One line: timing, duration, nodes and the checks' verdict (:meth:`summary` says more)."""
        checks = "not checked" if self.report is None else ("checks ok" if self.report.ok else "checks FAILED")
        return (
            f"Plan(timing={self.timing!r}, duration={self.duration:.4g} s, nodes={len(self.nodes)}, "
            f"samples={self.trajectory.n_samples}, {checks})"
        )

    def summary(self) -> str:
        """A few lines: IK, timing (durations, samples), approach and retreat, collisions and checks."""
        tr = self.trajectory
        name = "TOPP-RA" if self.timing == "toppra" else "jerk-limited"
        lines = [
            self.ik.summary(),
            f"{name}: duration {tr.duration:.3f} s, {tr.n_samples} samples at {1.0 / tr.sample_period:.0f} Hz"
            + (
                f"; path {self.path_duration:.3f} s vs TOPP-RA {self.toppra_duration:.3f} s "
                f"({self.path_duration / self.toppra_duration:.2f}x)"
                if self.timing != "toppra" and self.toppra_duration
                else ""
            )
            + (f"; approach {self.approach_duration:.3f} s" if self.approach_duration else "")
            + (f"; retreat {self.retreat_duration:.3f} s" if self.retreat_duration else ""),
        ]
        if self.collisions is not None:
            lines.append("collisions: " + self.collisions.summary())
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


def plan(
    nodes,
    orientations: OrientationLike | None,
    q_seed: np.ndarray,
    model: RobotModel | None = None,
    *,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    start_at_rest: bool = True,
    end_at_rest: bool = True,
    sample_rate: float = SAMPLE_RATE,
    check: bool = True,
    ik_options: dict | None = None,
    timing_options: dict | None = None,
    timing: str = "toppra",
    jerk_limit=None,
    jerk_scale: float = 1.0,
    q_start: np.ndarray | None = None,
    retreat=None,
    via_points=None,
    max_node_step: float | None = MAX_NODE_STEP,
    path_tolerance: float | None = PATH_TOLERANCE,
    min_singular_value: float | None = MIN_SINGULAR_VALUE,
    collision=None,
    max_samples: int = MAX_SAMPLES,
    orientation_limit=None,
) -> Plan:
    """IK along the nodes, time parameterisation, and the checks.

    Guards (on by default, None turns one off; :mod:`~elmap_cvx.robot.guards`) are ``max_node_step``,
    ``path_tolerance`` and ``min_singular_value``.

    Parameters
    ----------
    nodes : (N, 3) array_like or Reproduction
        Tool positions in the base frame [m] (anything with a ``nodes`` attribute works).
    orientations : OrientationLike or None
        One orientation for all nodes, one per node, or None (position-only IK).
    q_seed : (n,) array_like
        The IK seed [rad].
    model : RobotModel, optional
        The arm; default :class:`UR5e`.
    velocity_scale : float
        Factor on the velocity limits, 0 < scale <= 1 (see :func:`~elmap_cvx.robot.timing.time_parameterize`).
    acceleration_scale : float
        Factor on the acceleration limits, 0 < scale <= 1.
    start_at_rest : bool
        Start with zero joint velocity.
    end_at_rest : bool
        End with zero joint velocity.
    sample_rate : float
        Samples per second [Hz].
    check : bool
        Run the checks; a failed one raises :class:`~elmap_cvx.robot.checks.TrajectoryCheckError`.
    ik_options : dict, optional
        Further keyword arguments of :func:`~elmap_cvx.robot.ik.solve_path`.
    timing_options : dict, optional
        Further keyword arguments of the timing function.
    timing : {"toppra", "jerk-limited"}
        ``"toppra"``: time-optimal, piecewise-constant acceleration; ``"jerk-limited"``
        (:func:`~elmap_cvx.robot.jerk.jerk_limited`): continuous acceleration, rest at both ends.
    jerk_limit : float or (n,) array_like, optional
        Jerk limits [rad/s^3] of ``"jerk-limited"``, scalar or per joint (None:
        :data:`~elmap_cvx.robot.jerk.DEFAULT_JERK_LIMIT`).
    jerk_scale : float
        Factor on ``jerk_limit``.
    q_start : (n,) array_like, optional
        The robot's current joints [rad]; a joint-space approach move from there to the path start is
        prepended (:mod:`~elmap_cvx.robot.approach`).
    retreat : (n,) array_like or True, optional
        Joints to move to after the path [rad], or True for back to ``q_start``.
    via_points : sequence of ViaPoint or of (label, ViaPoint), optional
        The via-points the nodes were fitted to, so that errors name them.
    max_node_step : float or None
        Largest joint change between consecutive nodes [rad] (larger: a branch flip, an error).
    path_tolerance : float or None
        Largest distance of the sampled tool path from the node polyline [m].
    min_singular_value : float or None
        A :class:`~elmap_cvx.robot.guards.SingularityWarning` where the tool Jacobian's smallest singular
        value falls below it.
    collision : CollisionChecker or environment, optional
        A :class:`~elmap_cvx.robot.collision.CollisionChecker` (or an environment for one) to check every
        sample against.
    max_samples : int
        Cap on the samples (a longer trajectory is an error before it is sampled).
    orientation_limit : ToolAxisCone, optional
        "The tool points down within N degrees": node orientations are moved into the cone before IK (with
        orientations=None: the seed's orientation, moved into the cone, for every node) and every sample of
        the path is checked against it (the approach starts wherever the arm is).

    Returns
    -------
    Plan

    Raises
    ------
    ValueError
        Bad input: nodes, orientations, ``timing``, scales, ``q_start`` / ``retreat`` shapes or limits.
    IKError
        A node cannot be reached (:class:`~elmap_cvx.robot.ik.UnreachablePoseError` beyond the reach).
    TimeParameterizationError
        The timing law fails, or the trajectory would exceed ``max_samples``.
    TrajectoryCheckError
        A check fails (``check=True``).
    CollisionError
        A sample collides (with ``collision``).
    OrientationLimitError
        A sample of the path leaves ``orientation_limit``'s cone by more than its tolerance (``check=True``).

    Warns
    -----
    SingularityWarning
        A node's smallest singular value is below ``min_singular_value``.
    """
    Y = _nodes_of(nodes)
    model = UR5e() if model is None else model
    if timing not in TIMINGS:
        raise ValueError(f"timing must be one of {', '.join(TIMINGS)}, got {timing!r}")
    for name, v in (
        ("velocity_scale", velocity_scale),
        ("acceleration_scale", acceleration_scale),
        ("jerk_scale", jerk_scale),
    ):
        check_scale(name, v)
    refs = via_point_refs(via_points, Y.shape[0])
    qs, qr = _approach_ends(model, q_start, retreat, start_at_rest, end_at_rest)
    node_ori = None
    if orientations is not None:
        if isinstance(orientations, NodeOrientations):
            node_ori = orientations
        else:
            R = as_rotation_matrices(orientations, Y.shape[0])
            node_ori = NodeOrientations(continuous_quaternions(Rotation.from_matrix(R).as_quat()))
        if len(node_ori) != Y.shape[0]:
            raise ValueError(f"{len(node_ori)} orientations for {Y.shape[0]} nodes")
    if orientation_limit is not None:
        if node_ori is None:
            R_all = np.repeat(model.pose(model.check_q(q_seed, "q_seed"))[0][None], Y.shape[0], axis=0)
        else:
            R_all = as_rotation_matrices(node_ori, Y.shape[0])
        R_in = orientation_limit.project(R_all)
        node_ori = NodeOrientations(continuous_quaternions(Rotation.from_matrix(R_in).as_quat()))
    ik_kw = dict(ik_options or {})
    ik_kw.setdefault("max_node_step", max_node_step)
    try:
        ik = solve_path(model, Y, node_ori, q_seed, **ik_kw)
    except IKError as exc:
        ref = None
        far = getattr(exc, "nodes", None)
        if far is not None and refs:  # the via-point farthest out among the nodes out of reach
            inside = [r for r in refs if r.node in set(int(k) for k in far)]
            if inside:
                ref = max(
                    inside, key=lambda r: float(np.linalg.norm(np.asarray(r.position) - model.first_joint_position()))
                )
        if ref is None:
            ref = name_via_point(refs, exc.node, Y[exc.node] if 0 <= exc.node < Y.shape[0] else None)
        if ref is None:
            raise
        err = type(exc)(f"{ref.describe()}: {exc}", exc.node)
        err.via_point = ref
        raise err from None
    sv = warn_singular(model, ik.q, min_singular_value, refs) if min_singular_value is not None else None
    t_kw = dict(timing_options or {})
    common: dict[str, Any] = dict(
        velocity_scale=velocity_scale,
        acceleration_scale=acceleration_scale,
        sample_rate=sample_rate,
        max_samples=max_samples,
    )
    if timing == "toppra":
        path_traj = time_parameterize(
            ik.q, model, start_at_rest=start_at_rest, end_at_rest=end_at_rest, **common, **t_kw
        )
        reference = path_traj.duration
        move_kw = dict(common)
    else:
        if not (start_at_rest and end_at_rest):
            raise ValueError(
                'timing="jerk-limited" plans rest-to-rest trajectories (start_at_rest and end_at_rest must be True)'
            )
        path_traj = jerk_limited(ik.q, model, jerk_limit=jerk_limit, jerk_scale=jerk_scale, **common, **t_kw)
        reference = float(path_traj.info["toppra_duration"])
        move_kw = dict(common, jerk_limit=jerk_limit, jerk_scale=jerk_scale)
    approach = retreat_traj = None
    if qs is not None:
        approach = joint_move(qs, ik.q[0], model, timing=timing, **move_kw)
    if qr is not None:
        retreat_traj = joint_move(ik.q[-1], qr, model, timing=timing, **move_kw)
    total = sum(p.n_samples for p in (approach, path_traj, retreat_traj) if p is not None)
    if total > max_samples:  # before the parts are joined into one (large) array
        raise TimeParameterizationError(
            f"approach, path and retreat need {total} samples together, more than max_samples = {max_samples}"
        )
    traj, starts = concatenate([approach, path_traj, retreat_traj], main=1)
    path_start = starts[1]
    path_end = path_start + path_traj.duration
    report = None
    if check:
        report = check_trajectory(
            traj,
            model,
            Y,
            node_ori,
            path_tolerance=path_tolerance,
            path_window=(path_start, path_start + path_traj.t[-1]),
        )
        if not report.ok:
            hint = ""
            if (
                report.path_deviation is not None
                and path_tolerance is not None
                and report.path_deviation > path_tolerance
                and refs
            ):
                hint = " (fitted to " + "; ".join(r.describe() for r in refs) + ")"
            report.raise_if_failed() if not hint else _raise_with(report, hint)
    if orientation_limit is not None and check:
        orientation_limit.check(traj, model, window=(path_start, path_start + path_traj.t[-1]))
    collisions = None
    if collision is not None:
        from .collision import CollisionChecker

        checker = collision if isinstance(collision, CollisionChecker) else CollisionChecker(model, collision)
        collisions = checker.check_trajectory(
            traj, waypoint_times=traj.waypoint_times, via_points=refs, raise_on_collision=True
        )
    return Plan(
        traj,
        ik,
        Y,
        node_ori,
        report,
        timing,
        reference,
        path_start,
        path_end,
        0.0 if approach is None else approach.duration,
        0.0 if retreat_traj is None else retreat_traj.duration,
        sv,
        collisions,
    )


def _approach_ends(model: RobotModel, q_start, retreat, start_at_rest: bool, end_at_rest: bool):
    """The checked joints (n,) to approach from and to retreat to (None: no such move)."""
    qs = qr = None
    if q_start is not None:
        qs = model.check_q(q_start, "q_start")
        if qs.shape != (model.n_joints,):
            raise ValueError(f"q_start must have shape ({model.n_joints},), got {qs.shape}")
        if not start_at_rest:
            raise ValueError("an approach move needs start_at_rest=True")
        _within_limits(model, qs, "q_start")
    if retreat is not None and retreat is not False:
        if retreat is True:
            if qs is None:
                raise ValueError("retreat=True moves back to q_start, and no q_start was given")
            qr = qs.copy()
        else:
            qr = model.check_q(retreat, "retreat")
        if qr.shape != (model.n_joints,):
            raise ValueError(f"retreat must be True or have shape ({model.n_joints},), got {qr.shape}")
        if not end_at_rest:
            raise ValueError("a retreat move needs end_at_rest=True")
        _within_limits(model, qr, "retreat")
    return qs, qr


def _within_limits(model: RobotModel, q: np.ndarray, what: str) -> None:
    outside = model.limits.violation(q)
    if np.any(outside > 1e-12):
        j = int(np.argmax(outside))
        raise ValueError(
            f"{what}: joint {j} ({model.joint_names[j]}) = {q[j]:.6g} rad lies outside its limits "
            f"[{model.limits.lower[j]:.6g}, {model.limits.upper[j]:.6g}]"
        )


def _raise_with(report: TrajectoryReport, hint: str):
    from .checks import TrajectoryCheckError

    raise TrajectoryCheckError("trajectory check failed: " + "; ".join(report.failures) + hint)


def plan_demonstration(
    nodes,
    demo: Demonstration,
    model: RobotModel | None = None,
    *,
    orientation: str | OrientationLike | None = "monotone",
    q_seed: np.ndarray | None = None,
    q_start="demonstration",
    **kwargs,
) -> Plan:
    """:func:`plan` for nodes reproducing a UR5e demonstration (from :func:`elmap_cvx.datasets.ur5e`).

    Parameters
    ----------
    nodes : (N, 3) array_like, Reproduction or OrientationReproduction
        The reproduction's nodes [m].
    demo : Demonstration
        The demonstration (its ``extras``: quaternions, joint angles).
    model : RobotModel, optional
        The arm; default :class:`UR5e`.
    orientation : str, OrientationLike or None
        ``"monotone"`` (default, the paper's method), ``"nearest"`` or ``"phase"`` (recorded quaternions
        Slerp-ed at the matched times, see :mod:`elmap_cvx.robot.orientation`), ``"map"`` (the node
        orientations of an orientation elastic map, ``nodes`` from
        :func:`elmap_cvx.core.orientation_map.fit_orientation_map`), a fixed orientation (quaternion xyzw,
        rotation matrix, ``Rotation``) or per-node orientations, or None (position-only IK).
    q_seed : (n,) array_like, optional
        The IK seed [rad]; default the demonstration's first recorded joint angles
        ``extras["joint_positions"][0]``.
    q_start : "demonstration", (n,) array_like or None
        The robot's current joints for the approach move: ``"demonstration"`` (default: the recording's first
        joint sample, when it has one), joints [rad], or None (no approach).
    **kwargs
        Other keyword arguments of :func:`plan`.

    Returns
    -------
    Plan

    Raises
    ------
    ValueError
        No recorded joint angles and no ``q_seed``, an unknown ``orientation`` or ``q_start``, ``"map"``
        without map orientations; and everything :func:`plan` raises.
    """
    Y = _nodes_of(nodes)
    if q_seed is None:
        if "joint_positions" not in demo.extras:
            raise ValueError(f"demonstration {demo.name!r} has no recorded joint_positions; give q_seed")
        q_seed = np.asarray(demo.extras["joint_positions"][0], dtype=float)
    if isinstance(q_start, str):
        if q_start != "demonstration":
            raise ValueError(f'q_start must be "demonstration", joint angles or None, got {q_start!r}')
        q_start = (
            np.asarray(demo.extras["joint_positions"][0], dtype=float) if "joint_positions" in demo.extras else None
        )
    ori: NodeOrientations | OrientationLike
    if isinstance(orientation, str) and orientation == "map":
        quats = getattr(nodes, "quaternions_xyzw", None)
        if quats is None:
            raise ValueError(
                'orientation="map" needs nodes from fit_orientation_map (a map with orientations); '
                f"got {type(nodes).__name__}"
            )
        ori = NodeOrientations(continuous_quaternions(np.asarray(quats, dtype=float)), method="map")
    elif isinstance(orientation, str):
        if orientation not in MATCH_METHODS:
            raise ValueError(
                f'orientation {orientation!r}: expected one of {", ".join(MATCH_METHODS)}, "map", '
                f"an orientation array or None"
            )
        ori = orientations_from_demonstration(Y, demo, cast(MatchMethod, orientation))
    else:
        ori = orientation  # None (position only), one orientation or one per node: plan() handles them
    return plan(Y, ori, q_seed, model, q_start=q_start, **kwargs)
