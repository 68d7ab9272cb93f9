"""Robot execution: a task-space reproduction (N nodes, metres) -> a time-parameterised joint trajectory.

Steps, one module each:

* :mod:`~elmap_cvx.robot.model`: the UR5e (or any URDF arm) in Pinocchio; FK of ``tool0`` in the DH
  ``base`` frame, joint limits (acceleration limits are a parameter).
* :mod:`~elmap_cvx.robot.orientation`: node orientations, fixed or Slerp-ed from a demonstration's
  recorded quaternions at matched times.
* :mod:`~elmap_cvx.robot.ik`: damped-least-squares IK on SE(3) along the path, warm-started node to node.
* :mod:`~elmap_cvx.robot.timing`: TOPP-RA under joint velocity/acceleration limits, sampled at 500 Hz
  (:class:`JointTrajectory`, CSV/NPZ).
* :mod:`~elmap_cvx.robot.jerk`: jerk-limited timing (continuous acceleration, rest at both ends), TOPP-RA
  as its time-optimal reference.
* :mod:`~elmap_cvx.robot.approach`: the joint-space approach / retreat move and joining trajectories.
* :mod:`~elmap_cvx.robot.guards`: joint step between nodes, path tolerance, singularity warning, errors
  naming the via-point.
* :mod:`~elmap_cvx.robot.orientation_limits`: "tool pointing down within N degrees" (a cone on the tool axis).
* :mod:`~elmap_cvx.robot.export`: URScript, ROS 2 JointTrajectory (YAML, MCAP), by extension.
* :mod:`~elmap_cvx.robot.collision`: self-collision and table/box checks (Pinocchio geometry + coal).
* :mod:`~elmap_cvx.robot.checks`: limits, sample jumps, finite-difference jerk and FK-vs-nodes checks.
* :mod:`~elmap_cvx.robot.pipeline`: :func:`plan` / :func:`plan_demonstration`, all of the above.

    from elmap_cvx import robot
    arm = robot.UR5e()
    p, quat_xyzw = arm.fk(q)
    result = robot.plan(nodes, quat_xyzw, q_seed, arm)     # result.trajectory.t, .q, .qd, .qdd

Importing this package imports Pinocchio; ``import elmap_cvx`` alone does not import it.
"""

from .checks import TrajectoryCheckError, TrajectoryReport, check_trajectory, polyline_distance
from .ik import IKError, IKResult, UnreachablePoseError, solve_path
from .model import UR5E_ACCELERATION_LIMIT, UR5E_JOINT_NAMES, JointLimits, RobotModel, UR5e, ur5e_urdf
from .orientation import (
    MATCH_METHODS,
    NodeOrientations,
    fixed_orientation,
    match_times,
    orientations_from_demonstration,
    slerp_quaternions,
)
from .approach import concatenate, joint_move
from .guards import SingularityWarning
from .jerk import DEFAULT_JERK_LIMIT, jerk_limited
from .orientation_limits import OrientationLimitError, ToolAxisCone
from .pipeline import TIMINGS, Plan, plan, plan_demonstration
from .timing import MAX_SAMPLES, SAMPLE_RATE, JointTrajectory, TimeParameterizationError, time_parameterize

__all__ = [
    "UR5e",
    "RobotModel",
    "JointLimits",
    "ur5e_urdf",
    "UR5E_JOINT_NAMES",
    "UR5E_ACCELERATION_LIMIT",
    "NodeOrientations",
    "MATCH_METHODS",
    "match_times",
    "slerp_quaternions",
    "orientations_from_demonstration",
    "fixed_orientation",
    "solve_path",
    "IKResult",
    "IKError",
    "UnreachablePoseError",
    "time_parameterize",
    "JointTrajectory",
    "TimeParameterizationError",
    "SAMPLE_RATE",
    "check_trajectory",
    "TrajectoryReport",
    "TrajectoryCheckError",
    "polyline_distance",
    "plan",
    "plan_demonstration",
    "Plan",
    "TIMINGS",
    "jerk_limited",
    "DEFAULT_JERK_LIMIT",
    "joint_move",
    "concatenate",
    "SingularityWarning",
    "MAX_SAMPLES",
    "ToolAxisCone",
    "OrientationLimitError",
]
