"""The robot step of a task: the model (built-in UR5e or a URDF), the seed joints, the orientation
argument, and the reach of every via-point, checked before anything is fitted; and the parsing of the
[robot] keys for timing, approach/retreat, guards and collisions (used by ``schema``).
"""

from __future__ import annotations

from typing import (
    TYPE_CHECKING,
    Any,
)

import numpy as np

from ..constraints import ViaPoint
from ..core.demonstration import Demonstration
from .errors import ConstraintConflict, MissingFileError, RobotModelError, TaskError, UnreachableError
from .values import _boolean, _check_keys, _join, _number, _number_or_vector, _string, _table, _vector

ROBOT_TIMINGS = ("jerk-limited", "toppra")

if TYPE_CHECKING:
    from .task import Task


def _build_robot(task: Task, ref: Demonstration, dim: int, objs, keys) -> tuple:
    spec = task.robot
    if spec is None:
        raise TaskError("robot", "the task has no [robot] table")
    if dim != 3:
        raise TaskError("robot", f"the robot step needs 3-D task-space data (x, y, z in metres), the "
                                 f"demonstrations are {dim}-D; remove the [robot] table or set enabled = false")
    from .. import robot as robot_pkg

    acc: float | tuple[float, ...] = (tuple(float(a) for a in spec.acceleration_limit)
                                      if isinstance(spec.acceleration_limit, tuple) else float(spec.acceleration_limit))
    model: robot_pkg.RobotModel
    try:
        if spec.model == "ur5e":
            model = robot_pkg.UR5e(acc)
        else:
            if spec.urdf is None:
                raise TaskError("robot.urdf", 'give the URDF file of model = "urdf"')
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
    # a hard via-point inside the table or an obstacle: the tool would have to be there (cheap, before fitting)
    if spec.collision_check is not False:
        for obj, key in zip(objs, keys):
            if not isinstance(obj, ViaPoint) or obj.soft:
                continue
            p = np.asarray(obj.position, dtype=float)
            label = key if "(press" in key else f"{key}.position"
            if spec.table_z is not None and p[2] + obj.radius < spec.table_z:
                raise ConstraintConflict(label, f"{np.round(p, 4).tolist()} m lies below the table plane z = "
                                                f"{spec.table_z:g} m (robot.table_z): the tool would be inside "
                                                f"the table")
            for i, (lo, hi, name) in enumerate(spec.obstacles):
                if obj.radius == 0 and np.all(p >= np.asarray(lo)) and np.all(p <= np.asarray(hi)):
                    raise ConstraintConflict(label, f"{np.round(p, 4).tolist()} m lies inside obstacle {name!r} "
                                                    f"(robot.obstacles[{i}])")
    return model, q_seed, orientation


def _off_or_number(t: dict, name: str, key: str, default, **limits):
    """A number, or false to switch the guard off (None)."""
    v = t.get(name, default)
    if v is False:
        return None
    return _number(v, _join(key, name), **limits)


def _parse_robot_motion(t: dict, key: str, d) -> dict:
    """The [robot] keys of timing, approach/retreat, guards and collisions (issue 13)."""
    out: dict = {}
    out["timing"] = _string(t.get("timing", d.timing), _join(key, "timing"), ROBOT_TIMINGS)
    out["jerk_limit"] = _number_or_vector(t.get("jerk_limit", d.jerk_limit), _join(key, "jerk_limit"),
                                          minimum=0, open_min=True)
    out["jerk_scale"] = _number(t.get("jerk_scale", 1.0), _join(key, "jerk_scale"), minimum=0, maximum=1,
                                open_min=True)
    if out["timing"] == "toppra":
        for name in ("jerk_limit", "jerk_scale"):
            if name in t:
                raise TaskError(_join(key, name), 'applies to timing = "jerk-limited" only')
    fj = t.get("from_joints", d.from_joints)
    if isinstance(fj, str):
        out["from_joints"] = _string(fj, _join(key, "from_joints"), ("demonstration", "none"))
    else:
        out["from_joints"] = _vector(fj, _join(key, "from_joints"))
    out["retreat"] = _boolean(t.get("retreat", False), _join(key, "retreat"))
    if out["retreat"] and out["from_joints"] == "none":
        raise TaskError(_join(key, "retreat"), 'moves back to from_joints, which is "none"')
    out["max_node_step"] = _off_or_number(t, "max_node_step", key, d.max_node_step, minimum=0, open_min=True)
    out["path_tolerance"] = _off_or_number(t, "path_tolerance", key, d.path_tolerance, minimum=0, open_min=True)
    out["collision_check"] = (_boolean(t["collision_check"], _join(key, "collision_check"))
                              if "collision_check" in t else None)
    if out["collision_check"] is False:
        for name in ("table_z", "obstacles", "tool_length"):
            if name in t:
                raise TaskError(_join(key, name), "needs collision_check = true")
    out["table_z"] = _off_or_number(t, "table_z", key, d.table_z)
    out["tool_length"] = _number(t.get("tool_length", 0.0), _join(key, "tool_length"), minimum=0)
    obstacles = t.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise TaskError(_join(key, "obstacles"), f"must be an array of tables {{lower = [x, y, z], upper = "
                                                 f"[x, y, z]}}, got {type(obstacles).__name__}")
    boxes = []
    for i, ob in enumerate(obstacles):
        k = f"{_join(key, 'obstacles')}[{i}]"
        ot = _table(ob, k)
        _check_keys(ot, k, ("lower", "upper", "name"), ("lower", "upper"))
        lo = _vector(ot["lower"], _join(k, "lower"), length=3)
        hi = _vector(ot["upper"], _join(k, "upper"), length=3)
        bad = [j for j in range(3) if hi[j] <= lo[j]]
        if bad:
            raise TaskError(_join(k, "upper"), f"must exceed lower in every coordinate, got upper {list(hi)} "
                                               f"and lower {list(lo)}")
        name = _string(ot.get("name", f"obstacles[{i}]"), _join(k, "name"))
        boxes.append((lo, hi, name))
    out["obstacles"] = tuple(boxes)
    out["tool_down_within"] = (None if "tool_down_within" not in t else
                               _number(t["tool_down_within"], _join(key, "tool_down_within"), minimum=0,
                                       maximum=180, open_max=True))
    return out
