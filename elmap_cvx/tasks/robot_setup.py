"""The robot step of a task: the model (built-in UR5e or a URDF), the seed joints, the orientation
argument, and the reach of every via-point, checked before anything is fitted.
"""

from __future__ import annotations

from typing import (
    TYPE_CHECKING,
    Any,
)

import numpy as np

from ..constraints import ViaPoint
from ..core.demonstration import Demonstration
from .errors import MissingFileError, RobotModelError, TaskError, UnreachableError

if TYPE_CHECKING:
    from .task import Task


def _build_robot(task: Task, ref: Demonstration, dim: int, objs, keys) -> tuple:
    spec = task.robot
    if dim != 3:
        raise TaskError("robot", f"the robot step needs 3-D task-space data (x, y, z in metres), the "
                                 f"demonstrations are {dim}-D; remove the [robot] table or set enabled = false")
    from .. import robot as robot_pkg

    acc = np.array(spec.acceleration_limit, dtype=float) if isinstance(spec.acceleration_limit, tuple) \
        else float(spec.acceleration_limit)
    try:
        if spec.model == "ur5e":
            model = robot_pkg.UR5e(acc)
        else:
            model = robot_pkg.RobotModel.from_urdf(spec.urdf, spec.base_frame, spec.tool_frame, acc)
    except FileNotFoundError as exc:
        raise MissingFileError("robot.urdf", str(exc)) from None
    except ValueError as exc:
        msg = str(exc)
        if "base_frame" in msg or "base frame" in msg:
            key = "robot.base_frame"
        elif "tool_frame" in msg or "tool frame" in msg:
            key = "robot.tool_frame"
        elif "acceleration_limits" in msg:
            key = "robot.acceleration_limit"
        else:
            key = "robot.urdf"
        raise RobotModelError(key, msg) from None
    # seed
    if spec.q_seed == "demonstration":
        if "joint_positions" not in ref.extras:
            raise TaskError("robot.q_seed", f"the reference demonstration {ref.name!r} has no recorded joint "
                                            f"angles; give q_seed = [{', '.join(['...'] * model.n_joints)}] "
                                            f"({model.n_joints} joint angles in rad)")
        q_seed = np.asarray(ref.extras["joint_positions"][0], dtype=float)
        if q_seed.shape != (model.n_joints,):
            raise TaskError("robot.q_seed", f"the recorded joint angles have {q_seed.size} entries but the "
                                            f"model has {model.n_joints} joints")
    else:
        q_seed = np.array(spec.q_seed, dtype=float)
        if q_seed.shape != (model.n_joints,):
            raise TaskError("robot.q_seed", f"has {q_seed.size} entries but the model has {model.n_joints} "
                                            f"joints ({', '.join(model.joint_names)})")
    outside = model.limits.violation(q_seed)
    if np.any(outside > 1e-12):
        j = int(np.argmax(outside))
        raise TaskError("robot.q_seed", f"joint {j} ({model.joint_names[j]}) = {q_seed[j]:.6g} rad lies outside "
                                        f"its limits [{model.limits.lower[j]:.6g}, {model.limits.upper[j]:.6g}]")
    # orientation
    if spec.orientation == "slerp":
        if "quaternion_xyzw" not in ref.extras:
            raise TaskError("robot.orientation", f'"slerp" needs recorded quaternions, and the reference '
                                                 f"demonstration {ref.name!r} has none; use orientation = "
                                                 f'"fixed" with quaternion_xyzw, or "position-only"')
        orientation: Any = spec.match
    elif spec.orientation == "fixed":
        q = np.array(spec.quaternion_xyzw, dtype=float)
        orientation = q / np.linalg.norm(q)
    else:
        orientation = None
    # reach of every via-point
    centre, reach = model.first_joint_position(), model.reach
    for obj, key in zip(objs, keys):
        if isinstance(obj, ViaPoint):
            dist = float(np.linalg.norm(obj.position - centre))
            if dist > reach + obj.radius:
                label = key if "(press" in key else f"{key}.position"
                raise UnreachableError(label, f"{np.round(obj.position, 4).tolist()} m is {dist:.3f} m from the "
                                              f"arm's first joint, beyond its reach of {reach:.3f} m")
    return model, q_seed, orientation
