"""The robot step of a task: the ``[robot]`` spec and its parser (used by ``schema``: timing,
approach/retreat, guards, collisions, orientation); the tool-orientation constraints of orientation
maps (``tool-axis-within``, ``orientation-via-point``: specs, parser, where they apply); the model
(built-in UR5e or a URDF), the seed joints, the orientation argument, and the reach of every via-point,
checked before anything is fitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import (
    TYPE_CHECKING,
    Any,
    Optional,
    Union,
)

import numpy as np

from ..constraints import ViaPoint
from ..core.demonstration import Demonstration
from .errors import ConstraintConflict, MissingFileError, RobotModelError, TaskError, UnreachableError
from .values import (
    _boolean,
    _check_keys,
    _integer,
    _item,
    _join,
    _number,
    _number_or_vector,
    _relative_path,
    _string,
    _table,
    _vector,
    show,
)

ROBOT_TIMINGS = ("jerk-limited", "toppra")
ROBOT_MODELS = ("ur5e", "urdf")
ORIENTATIONS = ("slerp", "fixed", "position-only", "map")
MATCH_METHODS = ("monotone", "nearest", "phase")

ORIENTATION_TYPES = ("tool-axis-within", "orientation-via-point")  # constraints of node orientations
ORIENTATION_CONSTRAINT_KEYS = {
    "tool-axis-within": ("type", "max_angle", "direction", "tool_axis", "at"),
    "orientation-via-point": ("type", "node", "quaternion_xyzw"),
}

if TYPE_CHECKING:
    from .schema import MapSpec, SolverSpec
    from .task import Task


@dataclass(frozen=True)
class RobotSpec:
    """``[robot]``: model, frames, limits, seed, orientation (keys: examples/README.md).

    Attributes
    ----------
    enabled : bool
        False keeps the table but skips the step.
    model : str
        ``"ur5e"`` (built in) or ``"urdf"``.
    urdf : str or None
        The URDF file (``model = "urdf"``).
    base_frame : str
        Base frame of the URDF.
    tool_frame : str
        Tool frame of the URDF.
    acceleration_limit : float or tuple of float
        Joint acceleration limit(s) [rad/s^2].
    velocity_scale : float
        Fraction of the velocity limits, in (0, 1].
    acceleration_scale : float
        Fraction of the acceleration limits, in (0, 1].
    q_seed : str or tuple of float
        IK seed [rad], or ``"demonstration"`` (the first recorded joints).
    orientation : str
        ``"slerp"``, ``"fixed"``, ``"position-only"`` or ``"map"``.
    match : str
        How nodes are matched to recorded times: ``"monotone"``, ``"nearest"``, ``"phase"``.
    quaternion_xyzw : tuple of float or None
        The tool orientation of ``"fixed"``.
    check : bool
        Check the trajectory (limits, jumps, jerk, rest at the ends, FK within 1 mm of the nodes).
    timing : str
        ``"jerk-limited"`` or ``"toppra"`` (time-optimal).
    jerk_limit : float or tuple of float
        Joint jerk limit(s) [rad/s^3] (``jerk-limited`` only).
    jerk_scale : float
        Fraction of the jerk limit, in (0, 1].
    from_joints : str or tuple of float
        The current joints [rad] the approach move starts from, ``"demonstration"`` or ``"none"``.
    retreat : bool
        End with the move back to ``from_joints``.
    max_node_step : float or None
        Largest joint change between consecutive nodes [rad] (None: unchecked).
    path_tolerance : float or None
        Largest distance of the sampled tool path from the node polyline [m] (None: unchecked).
    collision_check : bool or None
        Collision check (None: on for the UR5e and for a URDF with collision geometry).
    table_z : float or None
        The table plane z [m] in the base frame (None: no table).
    obstacles : tuple
        Axis-aligned box obstacles [m].
    tool_length : float
        Length of a tool cylinder along the tool z [m], in the collision check.
    tool_down_within : float or None
        Keep the tool axis within this many degrees of straight down on the path [deg].
    keep_out_links : bool
        The task's 3-D keep-out regions are also obstacles for the arm's links.
    """

    enabled: bool = True
    model: str = "ur5e"
    urdf: Optional[str] = None
    base_frame: str = "base"
    tool_frame: str = "tool0"
    acceleration_limit: Union[float, tuple] = 5.0
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    q_seed: Union[str, tuple] = "demonstration"
    orientation: str = "slerp"
    match: str = "monotone"
    quaternion_xyzw: Optional[tuple] = None
    check: bool = True
    timing: str = "jerk-limited"
    jerk_limit: Union[float, tuple] = 50.0
    jerk_scale: float = 1.0
    from_joints: Union[str, tuple] = "demonstration"
    retreat: bool = False
    max_node_step: Optional[float] = 0.5
    path_tolerance: Optional[float] = 0.01
    collision_check: Optional[bool] = None  # None: on for the UR5e and for a URDF with <collision> geometry
    table_z: Optional[float] = -0.05
    obstacles: tuple = ()
    tool_length: float = 0.0
    tool_down_within: Optional[float] = None
    keep_out_links: bool = False  # true: the task's 3-D keep-out regions are also obstacles for the arm's links


_ROBOT_KEYS = (
    "enabled",
    "model",
    "urdf",
    "base_frame",
    "tool_frame",
    "acceleration_limit",
    "velocity_scale",
    "acceleration_scale",
    "q_seed",
    "orientation",
    "match",
    "quaternion_xyzw",
    "check",
    "timing",
    "jerk_limit",
    "jerk_scale",
    "from_joints",
    "retreat",
    "max_node_step",
    "path_tolerance",
    "collision_check",
    "table_z",
    "obstacles",
    "tool_length",
    "tool_down_within",
    "keep_out_links",
)


def _parse_robot(value: Any, base_dir: Path) -> RobotSpec:
    key = "robot"
    t = _table(value, key)
    _check_keys(t, key, _ROBOT_KEYS)
    d = RobotSpec()
    enabled = _boolean(t.get("enabled", True), _join(key, "enabled"))
    model = _string(t.get("model", "urdf" if "urdf" in t else "ur5e"), _join(key, "model"), ROBOT_MODELS)
    urdf = None
    if model == "urdf":
        if "urdf" not in t:
            raise TaskError(_join(key, "urdf"), 'required with model = "urdf" (a path to the URDF file)')
        urdf = str(_relative_path(t["urdf"], _join(key, "urdf"), base_dir))
    elif "urdf" in t:
        raise TaskError(_join(key, "urdf"), 'applies to model = "urdf" only (the built-in UR5e needs no file)')
    for name in ("base_frame", "tool_frame"):
        if name in t and model == "ur5e":
            raise TaskError(
                _join(key, name), 'applies to model = "urdf" only (the UR5e\'s frames are "base" and "tool0")'
            )
    base_frame = _string(t.get("base_frame", d.base_frame), _join(key, "base_frame"))
    tool_frame = _string(t.get("tool_frame", d.tool_frame), _join(key, "tool_frame"))
    acc = _number_or_vector(
        t.get("acceleration_limit", d.acceleration_limit), _join(key, "acceleration_limit"), minimum=0, open_min=True
    )
    vs = _number(t.get("velocity_scale", 1.0), _join(key, "velocity_scale"), minimum=0, maximum=1, open_min=True)
    acs = _number(
        t.get("acceleration_scale", 1.0), _join(key, "acceleration_scale"), minimum=0, maximum=1, open_min=True
    )
    q_seed_v = t.get("q_seed", "demonstration")
    q_seed: str | tuple
    if isinstance(q_seed_v, str):
        q_seed = _string(q_seed_v, _join(key, "q_seed"), ("demonstration",))
    else:
        q_seed = _vector(q_seed_v, _join(key, "q_seed"))
    orientation = _string(t.get("orientation", d.orientation), _join(key, "orientation"), ORIENTATIONS)
    match = d.match
    if "match" in t:
        if orientation != "slerp":
            raise TaskError(
                _join(key, "match"), f'applies to orientation = "slerp" only, got orientation = "{orientation}"'
            )
        match = _string(t["match"], _join(key, "match"), MATCH_METHODS)
    quat = None
    if orientation == "fixed":
        if "quaternion_xyzw" not in t:
            raise TaskError(
                _join(key, "quaternion_xyzw"),
                'required with orientation = "fixed" (the tool orientation [x, y, z, w] in the base frame)',
            )
        quat = _vector(t["quaternion_xyzw"], _join(key, "quaternion_xyzw"), length=4)
        if math.sqrt(sum(q * q for q in quat)) < 1e-9:
            raise TaskError(_join(key, "quaternion_xyzw"), "must not be the zero quaternion")
    elif "quaternion_xyzw" in t:
        raise TaskError(
            _join(key, "quaternion_xyzw"), f'applies to orientation = "fixed" only, got orientation = "{orientation}"'
        )
    check = _boolean(t.get("check", True), _join(key, "check"))
    return RobotSpec(
        enabled,
        model,
        urdf,
        base_frame,
        tool_frame,
        acc,
        vs,
        acs,
        q_seed,
        orientation,
        match,
        quat,
        check,
        **_parse_robot_motion(t, key, d),
    )


@dataclass(frozen=True)
class ToolAxisWithinSpec:
    """``type = "tool-axis-within"``: the tool axis R_k t within ``max_angle`` of ``direction`` at the
    nodes ``at``.

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    max_angle : float
        The cone's half angle [deg], in (0, 180).
    direction : tuple of float
        The cone's axis in the base frame.
    tool_axis : tuple of float
        t, in the tool frame.
    at : str or tuple of int
        ``"all"``, ``"presses"`` (the nodes of the presses) or node indices.
    type : str
        ``"tool-axis-within"``.
    """

    key: str
    max_angle: float
    direction: tuple = (0.0, 0.0, -1.0)
    tool_axis: tuple = (0.0, 0.0, 1.0)
    at: Union[str, tuple] = "all"
    type: str = "tool-axis-within"


@dataclass(frozen=True)
class OrientationViaPointSpec:
    """``type = "orientation-via-point"``: node ``node`` has exactly the orientation ``quaternion_xyzw``.

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    node : int
        Node k (negative from the end).
    quaternion_xyzw : tuple of float
        The orientation [x, y, z, w] in the base frame (normalised).
    type : str
        ``"orientation-via-point"``.
    """

    key: str
    node: int
    quaternion_xyzw: tuple
    type: str = "orientation-via-point"


def _parse_orientation_constraint(t: dict, key: str, ctype: str, allowed: tuple):
    """``tool-axis-within`` and ``orientation-via-point`` (node orientations of an orientation map)."""
    if ctype == "orientation-via-point":
        _check_keys(t, key, allowed, required=("node", "quaternion_xyzw"))
        node = _integer(t["node"], _join(key, "node"))
        quat = _vector(t["quaternion_xyzw"], _join(key, "quaternion_xyzw"), length=4)
        if math.sqrt(sum(q * q for q in quat)) < 1e-9:
            raise TaskError(_join(key, "quaternion_xyzw"), "must not be the zero quaternion")
        return OrientationViaPointSpec(key, node, quat)
    _check_keys(t, key, allowed, required=("max_angle",))
    max_angle = _number(t["max_angle"], _join(key, "max_angle"), minimum=0, maximum=180, open_min=True, open_max=True)
    d = ToolAxisWithinSpec(key, max_angle)
    vecs = {}
    for name in ("direction", "tool_axis"):
        v = _vector(t[name], _join(key, name), length=3) if name in t else getattr(d, name)
        if math.sqrt(sum(x * x for x in v)) < 1e-12:
            raise TaskError(_join(key, name), "must not be the zero vector")
        vecs[name] = v
    at: Union[str, tuple] = "all"
    if "at" in t:
        v = t["at"]
        if isinstance(v, str):
            at = _string(v, _join(key, "at"), ("all", "presses"))
        elif isinstance(v, (list, tuple)) and v:
            at = tuple(_integer(x, _item(_join(key, "at"), i)) for i, x in enumerate(v))
        else:
            raise TaskError(
                _join(key, "at"), f'must be "all", "presses" or a non-empty array of node indices, got {show(v)}'
            )
    return ToolAxisWithinSpec(key, max_angle, vecs["direction"], vecs["tool_axis"], at)


def _check_orientation_use(m: MapSpec, constraints: tuple, solver: SolverSpec, robot: RobotSpec | None) -> None:
    """Orientation constraints and robot.orientation = "map" need map.orientations = true; an
    orientation map takes hard position constraints without keep-outs, and no solver options."""
    for c in constraints:
        if c.type in ORIENTATION_TYPES and not m.orientations:
            raise TaskError(
                _join(c.key, "type"), f"a {c.type} constraint needs an orientation map (set map.orientations = true)"
            )
        if m.orientations and getattr(c, "soft", False):
            raise TaskError(
                _join(c.key, "soft"),
                "an orientation map takes hard position constraints only (fit_orientation_map has no soft via-points)",
            )
        if m.orientations and c.type == "keep-out":
            raise TaskError(
                _join(c.key, "type"),
                "a keep-out is not available with map.orientations = true "
                "(fit_orientation_map has no tangent half-space updates)",
            )
    if robot is not None and robot.orientation == "map" and not m.orientations:
        raise TaskError(
            "robot.orientation",
            '"map" takes the node orientations of an orientation map: set map.orientations = true, or use "slerp"',
        )
    if m.orientations and solver.options:
        raise TaskError("solver.options", "fit_orientation_map takes no solver options (map.orientations = true)")


def _build_robot(task: Task, ref: Demonstration, dim: int, objs, keys) -> tuple:
    spec = task.robot
    if spec is None:
        raise TaskError("robot", "the task has no [robot] table")
    if dim != 3:
        raise TaskError(
            "robot",
            f"the robot step needs 3-D task-space data (x, y, z in metres), the "
            f"demonstrations are {dim}-D; remove the [robot] table or set enabled = false",
        )
    from .. import robot as robot_pkg

    acc: float | tuple[float, ...] = (
        tuple(float(a) for a in spec.acceleration_limit)
        if isinstance(spec.acceleration_limit, tuple)
        else float(spec.acceleration_limit)
    )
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
            raise TaskError(
                "robot.q_seed",
                f"the reference demonstration {ref.name!r} has no recorded joint "
                f"angles; give q_seed = [{', '.join(['...'] * model.n_joints)}] "
                f"({model.n_joints} joint angles in rad)",
            )
        q_seed = np.asarray(ref.extras["joint_positions"][0], dtype=float)
        if q_seed.shape != (model.n_joints,):
            raise TaskError(
                "robot.q_seed",
                f"the recorded joint angles have {q_seed.size} entries but the model has {model.n_joints} joints",
            )
    else:
        q_seed = np.array(spec.q_seed, dtype=float)
        if q_seed.shape != (model.n_joints,):
            raise TaskError(
                "robot.q_seed",
                f"has {q_seed.size} entries but the model has {model.n_joints} joints ({', '.join(model.joint_names)})",
            )
    outside = model.limits.violation(q_seed)
    if np.any(outside > 1e-12):
        j = int(np.argmax(outside))
        raise TaskError(
            "robot.q_seed",
            f"joint {j} ({model.joint_names[j]}) = {q_seed[j]:.6g} rad lies outside "
            f"its limits [{model.limits.lower[j]:.6g}, {model.limits.upper[j]:.6g}]",
        )
    # orientation
    if spec.orientation == "slerp":
        if "quaternion_xyzw" not in ref.extras:
            raise TaskError(
                "robot.orientation",
                f'"slerp" needs recorded quaternions, and the reference '
                f"demonstration {ref.name!r} has none; use orientation = "
                f'"fixed" with quaternion_xyzw, or "position-only"',
            )
        orientation: Any = spec.match
    elif spec.orientation == "fixed":
        q = np.array(spec.quaternion_xyzw, dtype=float)
        orientation = q / np.linalg.norm(q)
    elif spec.orientation == "map":
        orientation = "map"  # the node orientations of the orientation elastic map (map.orientations = true)
    else:
        orientation = None
    # reach of every via-point
    from ..robot.guards import beyond_reach

    for obj, key in zip(objs, keys):
        if isinstance(obj, ViaPoint):
            why = beyond_reach(model, obj.position, obj.radius)
            if why is not None:
                raise UnreachableError(key if "(press" in key else f"{key}.position", why)
    # a hard via-point inside the table or an obstacle: the tool would have to be there (cheap, before fitting)
    if spec.collision_check is not False:
        for obj, key in zip(objs, keys):
            if not isinstance(obj, ViaPoint) or obj.soft:
                continue
            p = np.asarray(obj.position, dtype=float)
            label = key if "(press" in key else f"{key}.position"
            if spec.table_z is not None and p[2] + obj.radius < spec.table_z:
                raise ConstraintConflict(
                    label,
                    f"{np.round(p, 4).tolist()} m lies below the table plane z = "
                    f"{spec.table_z:g} m (robot.table_z): the tool would be inside "
                    f"the table",
                )
            for i, (lo, hi, name) in enumerate(spec.obstacles):
                if obj.radius == 0 and np.all(p >= np.asarray(lo)) and np.all(p <= np.asarray(hi)):
                    raise ConstraintConflict(
                        label, f"{np.round(p, 4).tolist()} m lies inside obstacle {name!r} (robot.obstacles[{i}])"
                    )
    if spec.keep_out_links:
        from ..constraints import KeepOut

        if not any(isinstance(obj, KeepOut) for obj in objs):
            raise TaskError(
                "robot.keep_out_links",
                'is true but the task has no keep-out constraint ([[constraints]] type = "keep-out")',
            )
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
    out["jerk_limit"] = _number_or_vector(
        t.get("jerk_limit", d.jerk_limit), _join(key, "jerk_limit"), minimum=0, open_min=True
    )
    out["jerk_scale"] = _number(t.get("jerk_scale", 1.0), _join(key, "jerk_scale"), minimum=0, maximum=1, open_min=True)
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
    out["collision_check"] = (
        _boolean(t["collision_check"], _join(key, "collision_check")) if "collision_check" in t else None
    )
    if out["collision_check"] is False:
        for name in ("table_z", "obstacles", "tool_length", "keep_out_links"):
            if name in t:
                raise TaskError(_join(key, name), "needs collision_check = true")
    out["table_z"] = _off_or_number(t, "table_z", key, d.table_z)
    out["tool_length"] = _number(t.get("tool_length", 0.0), _join(key, "tool_length"), minimum=0)
    obstacles = t.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise TaskError(
            _join(key, "obstacles"),
            f"must be an array of tables {{lower = [x, y, z], upper = [x, y, z]}}, got {type(obstacles).__name__}",
        )
    boxes = []
    for i, ob in enumerate(obstacles):
        k = f"{_join(key, 'obstacles')}[{i}]"
        ot = _table(ob, k)
        _check_keys(ot, k, ("lower", "upper", "name"), ("lower", "upper"))
        lo = _vector(ot["lower"], _join(k, "lower"), length=3)
        hi = _vector(ot["upper"], _join(k, "upper"), length=3)
        bad = [j for j in range(3) if hi[j] <= lo[j]]
        if bad:
            raise TaskError(
                _join(k, "upper"), f"must exceed lower in every coordinate, got upper {list(hi)} and lower {list(lo)}"
            )
        name = _string(ot.get("name", f"obstacles[{i}]"), _join(k, "name"))
        boxes.append((lo, hi, name))
    out["obstacles"] = tuple(boxes)
    out["keep_out_links"] = _boolean(t.get("keep_out_links", False), _join(key, "keep_out_links"))
    out["tool_down_within"] = (
        None
        if "tool_down_within" not in t
        else _number(t["tool_down_within"], _join(key, "tool_down_within"), minimum=0, maximum=180, open_max=True)
    )
    return out
