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

from .constraint_specs import (  # noqa: F401 - the position constraints' specs and parser live there
    AXES,
    CONSTRAINT_TYPES,
    KEEP_OUT_SHAPES,
    POSITION_TYPES,
    BoxSpec,
    HalfSpaceSpec,
    KeepOutSpec,
    PressesSpec,
    TubeSpec,
    ViaPointSpec,
    _CONSTRAINT_KEYS,
    _parse_constraints,
)
from ..core.acceleration import DEFAULTS as _ACCELERATION_DEFAULTS
from ..core.acceleration import METHODS as _ACCELERATION_METHODS
from ..core.monotone import KINDS as MONOTONE_KINDS
from .errors import TaskError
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
    _number,
    _number_or_vector,
    _relative_path,
    _string,
    _table,
    show,
)

FORMATS = ("auto", "ur5e", "writing", "rail", "lasa", "csv", "npy", "npz")
WRITING_KINDS = ("normalized", "smoothed", "unsmoothed")
INIT_METHODS = ("distance", "distance-interpolated", "naive", "douglas-peucker", "cloud")
WEIGHT_METHODS = ("curvature", "uniform", "jerk", "jerk-published")
BENDING = ("eq3", "printed")
STOP_RULES = ("assignment", "movement", "energy")
#: map.assignment: the paper's nearest-node E-step or an order-preserving one (elmap_cvx.core.monotone)
ASSIGNMENTS = ("nearest",) + MONOTONE_KINDS
ESTEPS = ("combined", "position")
#: map.acceleration_method: fit's acceleration methods (elmap_cvx.core.acceleration), fit's default first
DEFAULT_ACCELERATION_METHOD = _ACCELERATION_DEFAULTS["method"]
ACCELERATION_METHODS = (DEFAULT_ACCELERATION_METHOD,) + tuple(
    m for m in _ACCELERATION_METHODS if m != DEFAULT_ACCELERATION_METHOD
)


@dataclass(frozen=True)
class DemonstrationsSpec:
    """``[demonstrations]`` (keys: examples/README.md).

    Attributes
    ----------
    files : tuple of str
        The files, as written.
    sources : tuple
        Resolved paths or ``lasa:`` names.
    format : str
        The file format (``"auto"``: by extension).
    demos : tuple of int or None
        Indices into all loaded demonstrations (None: all).
    writing_kind : str or None
        Group of a writing ``.h5`` file.
    reference : int
        Index into the selected demonstrations: gives "start"/"end", presses, the tube reference,
        orientations, IK seed.
    """

    files: tuple
    sources: tuple
    format: str = "auto"
    demos: Optional[tuple] = None
    writing_kind: Optional[str] = None
    reference: int = 0


@dataclass(frozen=True)
class MapSpec:
    """``[map]``: the elastic map and EM settings of :func:`elmap_cvx.fit` (keys: examples/README.md).

    Attributes
    ----------
    n_nodes : int
        Number of nodes N.
    lam : float or tuple of float
        Stretching stiffness lambda (per edge if N - 1 numbers).
    mu : float or tuple of float
        Bending stiffness mu (per rib if N - 2 numbers).
    init : str
        Initial map.
    weights : str
        Data weights.
    bending : str
        ``"eq3"`` (mu D2^T D2) or ``"printed"`` (the printed mu/4).
    stop : str
        EM stopping rule: ``"assignment"``, ``"movement"`` or ``"energy"``.
    tol : float
        Node movement for ``stop = "movement"`` [data units].
    max_iter : int
        Largest number of EM iterations.
    orientations : bool
        Fit an orientation map (:func:`elmap_cvx.fit_orientation_map`: positions and orientations).
    length_scale : float
        s [m/rad]: 1 rad of orientation counts as s metres.
    lam_rot : float or tuple of float or None
        Stretching stiffness of the orientations (None: ``lam``).
    mu_rot : float or tuple of float or None
        Bending stiffness of the orientations (None: ``mu``).
    estep : str
        Orientation-map E-step: ``"combined"`` or ``"position"``.
    assignment : str
        The E-step: ``"nearest"`` (the paper) or an order-preserving kind.
    accelerate : bool
        Safeguarded acceleration of EM (``fit(accelerate=True)``); False (the default) is the published
        iteration.
    acceleration_method : str
        Its method (``acceleration_options={"method": ...}``): ``"squarem"`` (fit's default),
        ``"overrelax"`` or ``"anderson"``.
    """

    n_nodes: int = 100
    lam: Union[float, tuple] = 0.01
    mu: Union[float, tuple] = 0.001
    init: str = "distance"
    weights: str = "curvature"
    bending: str = "eq3"
    stop: str = "assignment"
    tol: float = 1e-9
    max_iter: int = 1000
    orientations: bool = False  # true: elmap_cvx.fit_orientation_map (positions and orientations)
    length_scale: float = 0.1  # s [m/rad]: 1 rad of orientation counts as s metres
    lam_rot: Union[None, float, tuple] = None  # None: lam
    mu_rot: Union[None, float, tuple] = None  # None: mu
    estep: str = "combined"
    assignment: str = "nearest"  # the E-step: "nearest" (the paper) or an order-preserving kind (ASSIGNMENTS)
    accelerate: bool = False  # true: fit(accelerate=True), as fit off by default
    acceleration_method: str = DEFAULT_ACCELERATION_METHOD  # acceleration_options={"method": ...}


@dataclass(frozen=True)
class SolverSpec:
    """``[solver]``: the M-step backend.

    Attributes
    ----------
    name : str
        A name of ``elmap_cvx.solvers.available()``, or ``"auto"``.
    options : dict
        Its options.
    """

    name: str = "auto"
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class OutputsSpec:
    """``[outputs]``: folder and file names (None: not written).

    Attributes
    ----------
    dir : str or None
        The output folder.
    nodes : str or None
        The nodes (CSV).
    figure : str or None
        The fit's figure.
    summary : str or None
        The summary figure.
    report : str or None
        The JSON report.
    trajectory : str or None
        The joint trajectory (with a robot step).
    robot_figure : str or None
        The robot figure (with a robot step).
    """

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
    """A whole task file, parsed and checked for form (:func:`parse_task`).

    Attributes
    ----------
    name, description : str
        The task's name and description.
    demonstrations : DemonstrationsSpec
        ``[demonstrations]``.
    map : MapSpec
        ``[map]``.
    constraints : tuple
        The ``[[constraints]]`` entries (:mod:`elmap_cvx.tasks.constraint_specs`), in file order.
    solver : SolverSpec
        ``[solver]``.
    robot : RobotSpec or None
        ``[robot]`` (None without one).
    outputs : OutputsSpec
        ``[outputs]``.
    """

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
    """Validate a task table (as read from TOML) into a :class:`TaskSpec`.

    Parameters
    ----------
    data : Any
        The task table, as read from TOML (a dict).
    base_dir : Path
        The folder relative paths of the task (data, tube references, URDF, outputs) are resolved against.
    default_name : str
        The task's name when the table has no ``name`` key.

    Returns
    -------
    TaskSpec
        The validated task.

    Raises
    ------
    TaskError
        For an unknown key, a wrong type or value, a missing required key (message: key path, problem).
    """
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
    _check_acceleration_use(map_spec, constraints)
    outputs = _parse_outputs(top.get("outputs", {}), base_dir, robot is not None)
    return TaskSpec(name, description.strip(), demos, map_spec, constraints, solver, robot, outputs)


def _parse_demonstrations(value: Any, base_dir: Path) -> DemonstrationsSpec:
    key = "demonstrations"
    t = _table(value, key)
    _check_keys(t, key, ("files", "format", "demos", "writing_kind", "reference"), required=("files",))
    files = t["files"]
    if isinstance(files, str):
        raise TaskError(
            _join(key, "files"),
            f"must be an array of paths, got the string {show(files)} (write files = [{show(files)}])",
        )
    if not isinstance(files, (list, tuple)) or not files:
        raise TaskError(
            _join(key, "files"), f'must be a non-empty array of paths or "lasa:<shape>" names, got {show(files)}'
        )
    written, sources = [], []
    for i, f in enumerate(files):
        k = _item(_join(key, "files"), i)
        text = _string(f, k, what='a path or a "lasa:<shape>" name')
        written.append(text)
        if text.startswith("lasa:"):
            if not text[len("lasa:") :].strip():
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
    _check_keys(t, key, MAP_KEYS)
    d = MapSpec()
    n_nodes = _integer(t.get("n_nodes", d.n_nodes), _join(key, "n_nodes"), minimum=2)
    lam = _number_or_vector(t.get("lam", d.lam), _join(key, "lam"), minimum=0)
    mu = _number_or_vector(t.get("mu", d.mu), _join(key, "mu"), minimum=0)
    orientations = _boolean(t.get("orientations", False), _join(key, "orientations"))
    for name in _ORIENTATION_MAP_KEYS[1:]:
        if name in t and not orientations:
            raise TaskError(_join(key, name), "applies to orientation maps only (set map.orientations = true)")
    length_scale = _number(t.get("length_scale", d.length_scale), _join(key, "length_scale"), minimum=0, open_min=True)
    lam_rot = _number_or_vector(t["lam_rot"], _join(key, "lam_rot"), minimum=0) if "lam_rot" in t else None
    mu_rot = _number_or_vector(t["mu_rot"], _join(key, "mu_rot"), minimum=0) if "mu_rot" in t else None
    estep = _string(t.get("estep", d.estep), _join(key, "estep"), ESTEPS)
    for name, v, n in (
        ("lam", lam, n_nodes - 1),
        ("mu", mu, n_nodes - 2),
        ("lam_rot", lam_rot, n_nodes - 1),
        ("mu_rot", mu_rot, n_nodes - 2),
    ):
        if isinstance(v, tuple) and len(v) != n:
            what = "edges" if name.startswith("lam") else "ribs"
            raise TaskError(
                _join(key, name),
                f"an array needs one value per {what[:-1]} "
                f"(N - {1 if what == 'edges' else 2} = {n} for n_nodes = {n_nodes}), "
                f"got {len(v)}",
            )
    init = _string(t.get("init", d.init), _join(key, "init"), INIT_METHODS)
    weights = _string(t.get("weights", d.weights), _join(key, "weights"), WEIGHT_METHODS)
    bending = _string(t.get("bending", d.bending), _join(key, "bending"), BENDING)
    stop = _string(t.get("stop", d.stop), _join(key, "stop"), STOP_RULES)
    tol = _number(t.get("tol", d.tol), _join(key, "tol"), minimum=0)
    if "tol" in t and stop != "movement":  # the only rule that reads it: refused rather than ignored
        advice = (  # an orientation map has no movement rule (refused below): do not suggest it
            'an orientation map has no stop = "movement" (it stops when the assignment is unchanged): leave tol out'
            if orientations
            else 'set stop = "movement", or leave tol out'
        )
        raise TaskError(
            _join(key, "tol"),
            f'is the node movement of stop = "movement", and the rule is stop = {show(stop)}: {advice}',
        )
    max_iter = _integer(t.get("max_iter", d.max_iter), _join(key, "max_iter"), minimum=1)
    assignment = _string(t.get("assignment", d.assignment), _join(key, "assignment"), ASSIGNMENTS)
    if orientations and assignment != "nearest":
        raise TaskError(_join(key, "assignment"), "an orientation map uses the nearest-node E-step")
    if orientations and bending != "eq3":
        raise TaskError(
            _join(key, "bending"),
            'an orientation map uses bending = "eq3" (fit_orientation_map has no printed variant)',
        )
    if orientations and stop != "assignment":
        raise TaskError(
            _join(key, "stop"),
            "an orientation map stops when the assignment is unchanged and no "
            'orientation moves (stop = "assignment" only)',
        )
    accelerate, method = _parse_acceleration(t, assignment, orientations)
    return MapSpec(
        n_nodes,
        lam,
        mu,
        init,
        weights,
        bending,
        stop,
        tol,
        max_iter,
        orientations,
        length_scale,
        lam_rot,
        mu_rot,
        estep,
        assignment,
        accelerate,
        method,
    )


_ORIENTATION_MAP_KEYS = ("orientations", "length_scale", "lam_rot", "mu_rot", "estep")
#: every key of [map] (examples/README.md documents each)
MAP_KEYS = (
    "n_nodes",
    "lam",
    "mu",
    "init",
    "weights",
    "bending",
    "stop",
    "tol",
    "max_iter",
    "assignment",
    "accelerate",
    "acceleration_method",
) + _ORIENTATION_MAP_KEYS


def _parse_acceleration(t: Mapping, assignment: str, orientations: bool) -> tuple:
    """``map.accelerate`` and ``map.acceleration_method``, refusing what fit refuses with them (an
    order-preserving assignment) and the orientation map (fit_orientation_map has no acceleration)."""
    key = "map"
    accelerate = _boolean(t.get("accelerate", False), _join(key, "accelerate"))
    method = _string(
        t.get("acceleration_method", DEFAULT_ACCELERATION_METHOD),
        _join(key, "acceleration_method"),
        ACCELERATION_METHODS,
    )
    if "acceleration_method" in t and not accelerate:
        raise TaskError(
            _join(key, "acceleration_method"),
            f"chooses the method of map.accelerate: set map.accelerate = true, or leave "
            f"acceleration_method = {show(method)} out",
        )
    if accelerate and orientations:
        raise TaskError(
            _join(key, "accelerate"),
            "an orientation map runs the plain EM (fit_orientation_map has no acceleration): "
            "leave map.accelerate or map.orientations out",
        )
    if accelerate and assignment != "nearest":
        raise TaskError(
            _join(key, "accelerate"),
            f"does not combine with map.assignment = {show(assignment)} (the acceleration runs with the "
            'nearest-node E-step): leave one of them out, or set assignment = "nearest"',
        )
    return accelerate, method


def _check_acceleration_use(m: MapSpec, constraints: tuple) -> None:
    """``map.accelerate = true`` with a keep-out constraint: refused before any data is read, as fit refuses
    ``accelerate=True`` with KeepOut constraints (their M-steps are sequential convex programs)."""
    if not m.accelerate:
        return
    for c in constraints:
        if isinstance(c, KeepOutSpec):
            raise TaskError(
                "map.accelerate",
                f"does not combine with the keep-out constraint {c.key} (fit refuses accelerate=True with "
                "KeepOut constraints): leave map.accelerate out, or the keep-out",
            )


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
        raise TaskError(key, f"must be a table; write [solver] name = {show(value)}")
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
            raise TaskError(
                key, f"must be a file name inside the output folder (no absolute path, no ..), got {show(value)}"
            )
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
    defaults = {
        "nodes": d.nodes,
        "figure": d.figure,
        "summary": d.summary,
        "report": d.report,
        "trajectory": "trajectory.csv" if robot else False,
        "robot_figure": "robot.png" if robot else False,
    }
    names = {}
    for name, suffixes in _OUTPUT_SUFFIXES.items():
        if name in ("trajectory", "robot_figure") and not robot and name in t and t[name] is not False:
            raise TaskError(
                _join(key, name),
                "needs the robot step: add a [robot] table (with enabled = true), or set this output to false",
            )
        names[name] = _output_name(t.get(name, defaults[name]), _join(key, name), suffixes)
    seen: dict = {}
    for name, fname in names.items():
        if fname is None:
            continue
        norm = PurePosixPath(fname.replace("\\", "/")).as_posix().lower()
        if norm in seen:
            raise TaskError(
                _join(key, name), f"writes to {show(fname)} like outputs.{seen[norm]}; give each output its own file"
            )
        seen[norm] = name
    return OutputsSpec(out_dir, **names)
