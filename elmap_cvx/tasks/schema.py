"""The task-file schema: typed specifications, their defaults, and the errors a task can raise.

A task file is TOML; :func:`parse_task` turns its table (a ``dict``) into the frozen dataclasses below,
checking every key and value that can be checked without touching the file system: types, ranges,
choices, mutually exclusive keys, output names. Unknown keys are errors, never ignored. Checks that
need the data (files exist, dimensions, node indices, solver support, robot frames) are done by
:meth:`elmap_cvx.tasks.Task.check`.

Every error is a :class:`TaskError` (a ``ValueError``) whose message starts with the key path of the
cause, e.g. ``map.lam: must be a non-negative number, got "0.1"`` or
``constraints[2].position: has 2 coordinates but the data is 3-D``. Subclasses tell the kind of
failure apart and also derive from the library's own error where there is one (a
:class:`ConstraintConflict` is an :class:`~elmap_cvx.constraints.InfeasibleConstraints`, a
:class:`SolverUnsupported` an :class:`~elmap_cvx.solvers.base.UnsupportedConstraint`, ...), so code
that catches the library errors catches these too. The full schema with defaults is documented in
``examples/README.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any, Mapping, Optional, Union

from .errors import ConstraintConflict, TaskError
from .robot_setup import (  # noqa: F401 - the [robot] spec and the orientation-map constraints live there
    MATCH_METHODS,
    ORIENTATION_CONSTRAINT_KEYS,
    ORIENTATION_TYPES,
    ORIENTATIONS,
    ROBOT_MODELS,
    _ROBOT_KEYS,
    OrientationViaPointSpec,
    RobotSpec,
    ToolAxisWithinSpec,
    _check_orientation_use,
    _parse_orientation_constraint,
    _parse_robot,
)
from .values import (
    _boolean,
    _check_keys,
    _integer,
    _item,
    _join,
    _nodes,
    _number,
    _number_or_vector,
    _relative_path,
    _string,
    _table,
    _vector,
    show,
)

FORMATS = ("auto", "ur5e", "writing", "rail", "lasa", "csv", "npy", "npz")
WRITING_KINDS = ("normalized", "smoothed", "unsmoothed")
INIT_METHODS = ("distance", "distance-interpolated", "naive", "douglas-peucker", "cloud")
WEIGHT_METHODS = ("curvature", "uniform", "jerk", "jerk-published")
BENDING = ("eq3", "printed")
STOP_RULES = ("assignment", "movement", "energy")
POSITION_TYPES = ("via-point", "presses", "box", "half-space", "tube", "keep-out")
CONSTRAINT_TYPES = POSITION_TYPES + ORIENTATION_TYPES   # the orientation types need map.orientations = true
ESTEPS = ("combined", "position")
KEEP_OUT_SHAPES = {"sphere": ("centre", "radius"), "capsule": ("a", "b", "radius"), "box": ("lower", "upper")}
AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class DemonstrationsSpec:
    """``[demonstrations]``: files (as written), sources (resolved paths or ``lasa:`` names), format,
    demos (indices into all loaded demonstrations, None: all), writing_kind, reference (index into the
    selected demonstrations: gives "start"/"end", presses, the tube reference, orientations, IK seed)."""

    files: tuple
    sources: tuple
    format: str = "auto"
    demos: Optional[tuple] = None
    writing_kind: Optional[str] = None
    reference: int = 0


@dataclass(frozen=True)
class MapSpec:
    """``[map]``: the elastic map and EM settings of :func:`elmap_cvx.fit`."""

    n_nodes: int = 100
    lam: Union[float, tuple] = 0.01
    mu: Union[float, tuple] = 0.001
    init: str = "distance"
    weights: str = "curvature"
    bending: str = "eq3"
    stop: str = "assignment"
    tol: float = 1e-9
    max_iter: int = 1000
    orientations: bool = False   # true: elmap_cvx.fit_orientation_map (positions and orientations)
    length_scale: float = 0.1    # s [m/rad]: 1 rad of orientation counts as s metres
    lam_rot: Union[None, float, tuple] = None   # None: lam
    mu_rot: Union[None, float, tuple] = None    # None: mu
    estep: str = "combined"
    assignment: str = "nearest"  # the E-step: "nearest" (the paper) or "monotone" (order-preserving)


@dataclass(frozen=True)
class ViaPointSpec:
    """``type = "via-point"``: position (coordinates, or "start"/"end" of the reference demonstration)
    on node ``node``, at ``phase``, or (neither given) on the nearest free node of the initial map."""

    key: str
    position: Union[tuple, str]
    node: Optional[int] = None
    phase: Optional[float] = None
    radius: float = 0.0
    soft: bool = False
    weight: Optional[float] = None
    type: str = "via-point"


@dataclass(frozen=True)
class PressesSpec:
    """``type = "presses"``: one via-point per press of the reference demonstration (local minima of
    coordinate ``axis`` standing out by ``prominence``), each on the nearest free node."""

    key: str
    axis: int = 2
    prominence: float = 0.02
    expect: Optional[int] = None
    radius: float = 0.0
    soft: bool = False
    weight: Optional[float] = None
    type: str = "presses"


@dataclass(frozen=True)
class BoxSpec:
    """``type = "box"``: lower <= y_i <= upper coordinate-wise [data units] on ``nodes`` (None: all)."""

    key: str
    lower: tuple
    upper: tuple
    nodes: Union[None, tuple, str] = None
    type: str = "box"


@dataclass(frozen=True)
class HalfSpaceSpec:
    """``type = "half-space"``: normal . y_i <= offset on ``nodes`` (None: all), e.g. a table plane."""

    key: str
    normal: tuple
    offset: float
    nodes: Union[None, tuple, str] = None
    type: str = "half-space"


@dataclass(frozen=True)
class TubeSpec:
    """``type = "tube"``: reference "demonstration" (the reference demonstration) or a file (first
    demonstration in it, or ``reference_demo``), resampled to N points by arc length."""

    key: str
    reference: str
    radius: float
    reference_demo: int = 0
    nodes: Union[None, tuple, str] = None
    type: str = "tube"


@dataclass(frozen=True)
class KeepOutSpec:
    """``type = "keep-out"``: nodes and segments stay ``margin`` outside a ``shape`` = "sphere" (centre,
    radius), "capsule" (a, b, radius) or "box" (lower, upper, finite), in data units."""

    key: str
    shape: str
    centre: Optional[tuple] = None
    radius: Optional[float] = None
    a: Optional[tuple] = None
    b: Optional[tuple] = None
    lower: Optional[tuple] = None
    upper: Optional[tuple] = None
    margin: float = 0.0
    type: str = "keep-out"


@dataclass(frozen=True)
class SolverSpec:
    """``[solver]``: the M-step backend ``name`` (a name of elmap_cvx.solvers.available(), or "auto") and
    its ``options``."""

    name: str = "auto"
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class OutputsSpec:
    """``[outputs]``: folder and file names (None: not written)."""

    dir: Optional[str] = None
    nodes: Optional[str] = "nodes.csv"
    figure: Optional[str] = "fit.png"
    summary: Optional[str] = "summary.png"
    report: Optional[str] = "report.json"
    trajectory: Optional[str] = None
    robot_figure: Optional[str] = None

    def files(self) -> dict:
        """Output name -> file name of the outputs that are written."""
        names = ("nodes", "figure", "summary", "report", "trajectory", "robot_figure")
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}


@dataclass(frozen=True)
class TaskSpec:
    """A whole task file, parsed and checked for form: name, description and one spec per table."""

    name: str
    description: str
    demonstrations: DemonstrationsSpec
    map: MapSpec
    constraints: tuple
    solver: SolverSpec
    robot: Optional[RobotSpec]
    outputs: OutputsSpec



TOP_KEYS = ("name", "description", "demonstrations", "map", "constraints", "solver", "robot", "outputs")


def parse_task(data: Any, base_dir: Path, default_name: str = "task") -> TaskSpec:
    """Validate a task table (as read from TOML) into a :class:`TaskSpec`; raises :class:`TaskError`."""
    top = _table(data, "")
    if not top:
        raise TaskError("demonstrations", "required table is missing (the task is empty)")
    _check_keys(top, "", TOP_KEYS, required=("demonstrations",))
    name = _string(top["name"], "name") if "name" in top else default_name
    if any(c in name for c in "/\\") or name in (".", ".."):
        raise TaskError("name", f"must not contain path separators, got {show(name)}")
    description = top.get("description", "")
    if not isinstance(description, str):
        raise TaskError("description", f"must be a string, got {show(description)}")
    demos = _parse_demonstrations(top["demonstrations"], base_dir)
    map_spec = _parse_map(top.get("map", {}))
    constraints = _parse_constraints(top.get("constraints", []), base_dir)
    solver = _parse_solver(top.get("solver", {}))
    robot = _parse_robot(top["robot"], base_dir) if "robot" in top else None
    if robot is not None and not robot.enabled:
        robot = None
    _check_orientation_use(map_spec, constraints, solver, robot)
    outputs = _parse_outputs(top.get("outputs", {}), base_dir, robot is not None)
    return TaskSpec(name, description.strip(), demos, map_spec, constraints, solver, robot, outputs)


def _parse_demonstrations(value: Any, base_dir: Path) -> DemonstrationsSpec:
    key = "demonstrations"
    t = _table(value, key)
    _check_keys(t, key, ("files", "format", "demos", "writing_kind", "reference"), required=("files",))
    files = t["files"]
    if isinstance(files, str):
        raise TaskError(_join(key, "files"), f"must be an array of paths, got the string {show(files)} "
                                             f"(write files = [{show(files)}])")
    if not isinstance(files, (list, tuple)) or not files:
        raise TaskError(_join(key, "files"), f"must be a non-empty array of paths or \"lasa:<shape>\" names, "
                                             f"got {show(files)}")
    written, sources = [], []
    for i, f in enumerate(files):
        k = _item(_join(key, "files"), i)
        text = _string(f, k, what='a path or a "lasa:<shape>" name')
        written.append(text)
        if text.startswith("lasa:"):
            if not text[len("lasa:"):].strip():
                raise TaskError(k, 'a LASA source needs a shape name, e.g. "lasa:Angle"')
            sources.append(text)
        else:
            sources.append(str(_relative_path(text, k, base_dir)))
    fmt = _string(t.get("format", "auto"), _join(key, "format"), FORMATS)
    if fmt == "lasa" and any(not s.startswith("lasa:") and not s.lower().endswith(".mat") for s in sources):
        raise TaskError(_join(key, "format"), '"lasa" reads "lasa:<shape>" names and LASA-format .mat files only')
    demos = None
    if "demos" in t:
        v = t["demos"]
        if v != "all":
            if not isinstance(v, (list, tuple)) or not v:
                raise TaskError(_join(key, "demos"), f'must be "all" or a non-empty array of indices, got {show(v)}')
            demos = tuple(_integer(x, _item(_join(key, "demos"), i), minimum=0) for i, x in enumerate(v))
            if len(set(demos)) != len(demos):
                dup = next(x for x in demos if demos.count(x) > 1)
                raise TaskError(_join(key, "demos"), f"index {dup} is listed twice")
    kind = None
    if "writing_kind" in t:
        kind = _string(t["writing_kind"], _join(key, "writing_kind"), WRITING_KINDS)
        if fmt not in ("auto", "writing"):
            raise TaskError(_join(key, "writing_kind"), f'applies to writing files only, but format = "{fmt}"')
    reference = _integer(t.get("reference", 0), _join(key, "reference"), minimum=0)
    return DemonstrationsSpec(tuple(written), tuple(sources), fmt, demos, kind, reference)


def _parse_map(value: Any) -> MapSpec:
    key = "map"
    t = _table(value, key)
    names = ("n_nodes", "lam", "mu", "init", "weights", "bending", "stop", "tol", "max_iter",
             "assignment") + _ORIENTATION_MAP_KEYS
    _check_keys(t, key, names)
    d = MapSpec()
    n_nodes = _integer(t.get("n_nodes", d.n_nodes), _join(key, "n_nodes"), minimum=2)
    lam = _number_or_vector(t.get("lam", d.lam), _join(key, "lam"), minimum=0)
    mu = _number_or_vector(t.get("mu", d.mu), _join(key, "mu"), minimum=0)
    orientations = _boolean(t.get("orientations", False), _join(key, "orientations"))
    for name in _ORIENTATION_MAP_KEYS[1:]:
        if name in t and not orientations:
            raise TaskError(_join(key, name), "applies to orientation maps only (set map.orientations = true)")
    length_scale = _number(t.get("length_scale", d.length_scale), _join(key, "length_scale"), minimum=0,
                           open_min=True)
    lam_rot = _number_or_vector(t["lam_rot"], _join(key, "lam_rot"), minimum=0) if "lam_rot" in t else None
    mu_rot = _number_or_vector(t["mu_rot"], _join(key, "mu_rot"), minimum=0) if "mu_rot" in t else None
    estep = _string(t.get("estep", d.estep), _join(key, "estep"), ESTEPS)
    for name, v, n in (("lam", lam, n_nodes - 1), ("mu", mu, n_nodes - 2), ("lam_rot", lam_rot, n_nodes - 1),
                       ("mu_rot", mu_rot, n_nodes - 2)):
        if isinstance(v, tuple) and len(v) != n:
            what = "edges" if name.startswith("lam") else "ribs"
            raise TaskError(_join(key, name), f"an array needs one value per {what[:-1]} "
                                              f"(N - {1 if what == 'edges' else 2} = {n} for n_nodes = {n_nodes}), "
                                              f"got {len(v)}")
    init = _string(t.get("init", d.init), _join(key, "init"), INIT_METHODS)
    weights = _string(t.get("weights", d.weights), _join(key, "weights"), WEIGHT_METHODS)
    bending = _string(t.get("bending", d.bending), _join(key, "bending"), BENDING)
    stop = _string(t.get("stop", d.stop), _join(key, "stop"), STOP_RULES)
    tol = _number(t.get("tol", d.tol), _join(key, "tol"), minimum=0)
    max_iter = _integer(t.get("max_iter", d.max_iter), _join(key, "max_iter"), minimum=1)
    assignment = _string(t.get("assignment", d.assignment), _join(key, "assignment"), ("nearest", "monotone"))
    if orientations and assignment != "nearest":
        raise TaskError(_join(key, "assignment"), 'an orientation map uses the nearest-node E-step')
    if orientations and bending != "eq3":
        raise TaskError(_join(key, "bending"), 'an orientation map uses bending = "eq3" (fit_orientation_map has '
                                               'no printed variant)')
    if orientations and stop != "assignment":
        raise TaskError(_join(key, "stop"), 'an orientation map stops when the assignment is unchanged and no '
                                            'orientation moves (stop = "assignment" only)')
    return MapSpec(n_nodes, lam, mu, init, weights, bending, stop, tol, max_iter, orientations, length_scale,
                   lam_rot, mu_rot, estep, assignment)


_ORIENTATION_MAP_KEYS = ("orientations", "length_scale", "lam_rot", "mu_rot", "estep")


_CONSTRAINT_KEYS = {
    "via-point": ("type", "position", "node", "phase", "radius", "soft", "weight"),
    "presses": ("type", "axis", "prominence", "expect", "radius", "soft", "weight"),
    "box": ("type", "lower", "upper", "nodes"),
    "half-space": ("type", "normal", "offset", "nodes"),
    "tube": ("type", "reference", "reference_demo", "radius", "nodes"),
    "keep-out": ("type", "shape", "centre", "radius", "a", "b", "lower", "upper", "margin"),
    **ORIENTATION_CONSTRAINT_KEYS,
}


def _parse_constraints(value: Any, base_dir: Path) -> tuple:
    key = "constraints"
    if isinstance(value, Mapping):
        raise TaskError(key, "must be an array of tables: write [[constraints]] (double brackets) "
                             "for each constraint")
    if not isinstance(value, (list, tuple)):
        raise TaskError(key, f"must be an array of tables ([[constraints]]), got {show(value)}")
    return tuple(_parse_constraint(c, _item(key, i), base_dir) for i, c in enumerate(value))


def _soft_options(t: dict, key: str) -> tuple:
    radius = _number(t.get("radius", 0.0), _join(key, "radius"), minimum=0)
    soft = _boolean(t.get("soft", False), _join(key, "soft"))
    weight = None
    if "weight" in t:
        if not soft:
            raise TaskError(_join(key, "weight"), "applies to soft constraints only (set soft = true)")
        weight = _number(t["weight"], _join(key, "weight"), minimum=0, open_min=True)
    if soft and radius > 0:
        raise TaskError(_join(key, "radius"), "a soft via-point has no radius (it is a weighted data point); "
                                              "use radius with a hard via-point")
    return radius, soft, weight


def _constraint_type(value: Any, key: str) -> str:
    try:
        return _string(value, key, POSITION_TYPES)
    except TaskError as exc:
        raise TaskError(key, f'{exc.problem}; with map.orientations = true also "tool-axis-within" or '
                             f'"orientation-via-point"') from None


def _parse_constraint(value: Any, key: str, base_dir: Path):
    t = _table(value, key)
    if "type" not in t:
        raise TaskError(_join(key, "type"), f"required key is missing (one of {', '.join(CONSTRAINT_TYPES)})")
    ctype = t["type"] if t["type"] in ORIENTATION_TYPES else _constraint_type(t["type"], _join(key, "type"))
    allowed = _CONSTRAINT_KEYS[ctype]
    for name in t:
        if name not in allowed and name in ("soft", "weight"):
            raise TaskError(_join(key, name), f"a {ctype} is always a hard constraint (only via-points "
                                              f"and presses can be soft)")
    _check_keys(t, key, allowed)
    if ctype in ORIENTATION_TYPES:
        return _parse_orientation_constraint(t, key, ctype, _CONSTRAINT_KEYS[ctype])
    if ctype == "via-point":
        if "position" not in t:
            raise TaskError(_join(key, "position"), 'required key is missing (coordinates, "start" or "end")')
        pos = t["position"]
        position: str | tuple
        if isinstance(pos, str):
            position = _string(pos, _join(key, "position"), ("start", "end"))
        else:
            position = _vector(pos, _join(key, "position"))
        if "node" in t and "phase" in t:
            raise TaskError(_join(key, "phase"), "give node or phase, not both (neither: the nearest node "
                                                 "of the initial map)")
        node = _integer(t["node"], _join(key, "node")) if "node" in t else None
        phase = _number(t["phase"], _join(key, "phase"), minimum=0, maximum=1) if "phase" in t else None
        if isinstance(position, str) and node is None and phase is None:
            node = 0 if position == "start" else -1
        radius, soft, weight = _soft_options(t, key)
        return ViaPointSpec(key, position, node, phase, radius, soft, weight)
    if ctype == "presses":
        axis_v = t.get("axis", "z")
        if isinstance(axis_v, str):
            axis = AXES[_string(axis_v, _join(key, "axis"), tuple(AXES))]
        else:
            axis = _integer(axis_v, _join(key, "axis"), minimum=0)
        prominence = _number(t.get("prominence", 0.02), _join(key, "prominence"), minimum=0, open_min=True)
        expect = _integer(t["expect"], _join(key, "expect"), minimum=1) if "expect" in t else None
        radius, soft, weight = _soft_options(t, key)
        return PressesSpec(key, axis, prominence, expect, radius, soft, weight)
    if ctype == "box":
        _check_keys(t, key, allowed, required=("lower", "upper"))
        lower = _vector(t["lower"], _join(key, "lower"), allow_inf=True)
        upper = _vector(t["upper"], _join(key, "upper"), allow_inf=True)
        if len(lower) != len(upper):
            raise TaskError(_join(key, "upper"), f"has {len(upper)} entries but lower has {len(lower)}")
        for j, (lo, hi) in enumerate(zip(lower, upper)):
            if lo > hi:
                raise ConstraintConflict(key, f"lower > upper in coordinate {j} ({lo:g} > {hi:g}): the box is empty")
        nodes = _nodes(t["nodes"], _join(key, "nodes")) if "nodes" in t else None
        return BoxSpec(key, lower, upper, nodes)
    if ctype == "half-space":
        _check_keys(t, key, allowed, required=("normal", "offset"))
        normal = _vector(t["normal"], _join(key, "normal"))
        if not any(normal):
            raise TaskError(_join(key, "normal"), "must not be the zero vector")
        offset = _number(t["offset"], _join(key, "offset"))
        nodes = _nodes(t["nodes"], _join(key, "nodes")) if "nodes" in t else None
        return HalfSpaceSpec(key, normal, offset, nodes)
    if ctype == "keep-out":
        if "shape" not in t:
            raise TaskError(_join(key, "shape"), f"required key is missing (one of {', '.join(KEEP_OUT_SHAPES)})")
        shape = _string(t["shape"], _join(key, "shape"), tuple(KEEP_OUT_SHAPES))
        needed = KEEP_OUT_SHAPES[shape]
        _check_keys(t, key, ("type", "shape", "margin") + needed, required=needed)
        vec = {n: _vector(t[n], _join(key, n)) for n in needed if n != "radius"}
        if len(set(len(v) for v in vec.values())) > 1:
            raise TaskError(_join(key, needed[1]), f"has {len(vec[needed[1]])} entries but {needed[0]} has "
                                                   f"{len(vec[needed[0]])}")
        if shape == "box" and any(lo >= hi for lo, hi in zip(vec["lower"], vec["upper"])):
            raise TaskError(_join(key, "upper"), "must exceed lower in every coordinate (a keep-out box has volume)")
        radius = (_number(t["radius"], _join(key, "radius"), minimum=0, open_min=True) if "radius" in needed
                  else None)
        margin = _number(t.get("margin", 0.0), _join(key, "margin"), minimum=0)
        return KeepOutSpec(key, shape, centre=vec.get("centre"), radius=radius, a=vec.get("a"), b=vec.get("b"),
                           lower=vec.get("lower"), upper=vec.get("upper"), margin=margin)
    # tube
    _check_keys(t, key, allowed, required=("reference", "radius"))
    ref_v = t["reference"]
    ref_text = _string(ref_v, _join(key, "reference"), what='"demonstration" or a path')
    reference = (ref_text if ref_text == "demonstration"
                 else str(_relative_path(ref_text, _join(key, "reference"), base_dir)))
    ref_demo = _integer(t.get("reference_demo", 0), _join(key, "reference_demo"), minimum=0)
    if "reference_demo" in t and ref_text == "demonstration":
        raise TaskError(_join(key, "reference_demo"), 'applies to a reference file; with reference = '
                                                      '"demonstration" the tube follows demonstrations.reference')
    radius = _number(t["radius"], _join(key, "radius"), minimum=0, open_min=True)
    nodes = _nodes(t["nodes"], _join(key, "nodes")) if "nodes" in t else None
    return TubeSpec(key, reference, radius, ref_demo, nodes)


def _plain(value: Any, key: str) -> Any:
    """Solver options as plain Python values (TOML dates are refused)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{key}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, _item(key, i)) for i, v in enumerate(value)]
    if isinstance(value, (bool, int, float, str)):
        return value
    raise TaskError(key, f"must be a number, string, boolean, array or table, got {show(value)}")


def _parse_solver(value: Any) -> SolverSpec:
    key = "solver"
    if isinstance(value, str):
        raise TaskError(key, f'must be a table; write [solver] name = {show(value)}')
    t = _table(value, key)
    _check_keys(t, key, ("name", "options"))
    name = _string(t.get("name", "auto"), _join(key, "name"), what='a solver name or "auto"')
    options = _table(t.get("options", {}), _join(key, "options"))
    return SolverSpec(name.strip(), _plain(options, _join(key, "options")))


_OUTPUT_SUFFIXES = {
    "nodes": (".csv", ".npy"),
    "figure": (".png", ".pdf", ".svg"),
    "summary": (".png", ".pdf", ".svg"),
    "report": (".json",),
    "trajectory": (".csv", ".npz"),
    "robot_figure": (".png", ".pdf", ".svg"),
}


def _output_name(value: Any, key: str, suffixes: tuple) -> Optional[str]:
    if value is False:
        return None
    if not isinstance(value, str) or not value.strip():
        raise TaskError(key, f"must be a file name or false, got {show(value)}")
    for pure in (PurePosixPath(value), PureWindowsPath(value)):
        if pure.is_absolute() or ".." in pure.parts or pure.drive:
            raise TaskError(key, f"must be a file name inside the output folder (no absolute path, no ..), "
                                 f"got {show(value)}")
    if PurePosixPath(value).name in ("", ".") or value.endswith(("/", "\\")):
        raise TaskError(key, f"must name a file, got {show(value)}")
    if PurePosixPath(value).suffix.lower() not in suffixes:
        raise TaskError(key, f"must end in {' or '.join(suffixes)}, got {show(value)}")
    return value


def _parse_outputs(value: Any, base_dir: Path, robot: bool) -> OutputsSpec:
    key = "outputs"
    t = _table(value, key)
    _check_keys(t, key, ("dir",) + tuple(_OUTPUT_SUFFIXES))
    d = OutputsSpec()
    out_dir = str(_relative_path(t["dir"], _join(key, "dir"), base_dir)) if "dir" in t else None
    defaults = {"nodes": d.nodes, "figure": d.figure, "summary": d.summary, "report": d.report,
                "trajectory": "trajectory.csv" if robot else False, "robot_figure": "robot.png" if robot else False}
    names = {}
    for name, suffixes in _OUTPUT_SUFFIXES.items():
        if name in ("trajectory", "robot_figure") and not robot and name in t and t[name] is not False:
            raise TaskError(_join(key, name), "needs the robot step: add a [robot] table (with enabled = true), "
                                              "or set this output to false")
        names[name] = _output_name(t.get(name, defaults[name]), _join(key, name), suffixes)
    seen: dict = {}
    for name, fname in names.items():
        if fname is None:
            continue
        norm = PurePosixPath(fname.replace("\\", "/")).as_posix().lower()
        if norm in seen:
            raise TaskError(_join(key, name), f"writes to {show(fname)} like outputs.{seen[norm]}; "
                                              f"give each output its own file")
        seen[norm] = name
    return OutputsSpec(out_dir, **names)
