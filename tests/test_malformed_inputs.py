"""A catalogue of malformed task inputs: each case asserts the exact error type, the key path the
message starts with and a fragment naming the cause, and that nothing was written to the output folder.

Every case starts from a small valid task (a 3-D demonstration in ``demo3.npy`` next to the task file)
and breaks one thing. The cases run through ``Task.from_file(path).run(out)``, the path the CLI takes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from elmap_cvx import solvers
from elmap_cvx.constraints import InfeasibleConstraints
from elmap_cvx.solvers.base import SolverNotFound, UnsupportedConstraint
from elmap_cvx.tasks import Task
from elmap_cvx.tasks import (
    ConstraintConflict,
    DataError,
    MissingFileError,
    RobotError,
    RobotModelError,
    SolverUnavailable,
    SolverUnsupported,
    TaskError,
    TaskFileError,
    UnreachableError,
    to_toml,
)

# a UR5e-reachable 3-D curve [m] and a 2-D one
S = np.linspace(0.0, 1.0, 200)
CURVE3 = np.column_stack([0.30 + 0.20 * S, -0.30 + 0.10 * np.sin(3 * S), 0.30 - 0.10 * S**2])
CURVE2 = CURVE3[:, :2].copy()


def base_task() -> dict:
    return {"name": "t", "demonstrations": {"files": ["demo3.npy"]}, "map": {"n_nodes": 30}}


@dataclass
class Case:
    id: str
    mutate: Callable  # (task dict, folder) -> None or str (raw TOML text to write instead)
    error: type
    key: str  # the message starts with this key path
    fragment: str  # a regular expression the message must contain


def _set(section: str, **values):
    def mutate(d, root):
        d.setdefault(section, {}).update(values)

    return mutate


def _constraints(*items):
    def mutate(d, root):
        d["constraints"] = list(items)

    return mutate


def _raw(text: str):
    return lambda d, root: text


def _data(filename: str, write: Callable[[Path], None], **demonstrations):
    def mutate(d, root):
        write(root / filename)
        d["demonstrations"] = {"files": [filename], **demonstrations}

    return mutate


def _robot(**values):
    def mutate(d, root):
        d["robot"] = {"q_seed": [0.0, -1.57, 1.57, -1.57, -1.57, 0.0], "orientation": "position-only", **values}

    return mutate


def _urdf(text: str, **values):
    def mutate(d, root):
        (root / "arm.urdf").write_text(text)
        _robot(model="urdf", urdf="arm.urdf", **values)(d, root)

    return mutate


def _ur5e_urdf() -> str:
    from elmap_cvx.robot import ur5e_urdf

    return ur5e_urdf()


def _both(*mutations):
    def mutate(d, root):
        out = None
        for m in mutations:
            out = m(d, root) or out
        return out

    return mutate


def _nan_in_middle(p: Path) -> None:
    X = CURVE3.copy()
    X[50, 1] = np.nan
    np.save(p, X)


def _csv_with_nan(p: Path) -> None:
    rows = ["x,y,z"] + [f"{a},{b},{c}" for a, b, c in CURVE3[:20]]
    rows[10] = "0.3,nan,0.2"
    p.write_text("\n".join(rows) + "\n")


VIA0 = {"type": "via-point", "position": [0.3, -0.3, 0.3], "node": 0}

CASES = [
    # --- the task file itself
    Case("empty task file", _raw(""), TaskFileError, "task.toml", r"is empty"),
    Case(
        "whitespace-only task file",
        _raw("\n   \n# only a comment\n"),
        TaskError,
        "demonstrations",
        r"required table is missing",
    ),
    Case("invalid TOML", _raw("[map]\nlam = = 0.1\n"), TaskFileError, "task.toml", r"is not valid TOML"),
    Case("not UTF-8", _raw("\udcff"), TaskFileError, "task.toml", r"not UTF-8"),
    Case("unknown top-level key", _set("maps", n_nodes=10), TaskError, "maps", r'unknown key; did you mean "map"\?'),
    Case("unknown key in [map]", _set("map", lamda=0.1), TaskError, "map.lamda", r'unknown key; did you mean "lam"\?'),
    Case("unknown key in [robot]", _robot(velocity=0.5), TaskError, "robot.velocity", r"unknown key"),
    Case(
        "name with a path separator",
        lambda d, r: d.update(name="a/b"),
        TaskError,
        "name",
        r"must not contain path separators",
    ),
    Case(
        "missing [demonstrations]",
        lambda d, r: d.pop("demonstrations"),
        TaskError,
        "demonstrations",
        r"required key is missing",
    ),
    # --- map settings
    Case(
        "lambda as a string",
        _set("map", lam="0.1"),
        TaskError,
        "map.lam",
        r'^map\.lam: must be a non-negative number, got "0\.1"$',
    ),
    Case("negative mu", _set("map", mu=-1.0), TaskError, "map.mu", r"must be a non-negative number, got -1\.0"),
    Case(
        "n_nodes as a float", _set("map", n_nodes=30.0), TaskError, "map.n_nodes", r"must be an integer >= 2, got 30\.0"
    ),
    Case("n_nodes as a boolean", _set("map", n_nodes=True), TaskError, "map.n_nodes", r"got true"),
    Case(
        "n_nodes above M",
        _set("map", n_nodes=500),
        TaskError,
        "map.n_nodes",
        r"500 nodes exceed the number of data points M = 200",
    ),
    Case(
        "per-edge lambda of the wrong length",
        _set("map", lam=[0.1, 0.2]),
        TaskError,
        "map.lam",
        r"one value per edge \(N - 1 = 29",
    ),
    Case("unknown init", _set("map", init="random"), TaskError, "map.init", r'must be one of "distance"'),
    Case(
        "curvature weights on a straight line",
        _data("line.npy", lambda p: np.save(p, np.column_stack([S, 2 * S, 0 * S + 0.3]))),
        TaskError,
        "map.weights",
        r"all weights are zero",
    ),
    # --- demonstration files
    Case(
        "missing data file",
        _set("demonstrations", files=["nowhere.h5"]),
        MissingFileError,
        "demonstrations.files[0]",
        r"no such file: .*nowhere\.h5",
    ),
    Case(
        "unknown LASA shape",
        _set("demonstrations", files=["lasa:Circle"]),
        DataError,
        "demonstrations.files[0]",
        r"unknown LASA shape 'Circle'; valid shapes: Angle",
    ),
    Case(
        "files given as a string",
        _set("demonstrations", files="demo3.npy"),
        TaskError,
        "demonstrations.files",
        r'must be an array of paths.*write files = \["demo3\.npy"\]',
    ),
    Case(
        "empty data file",
        _data("empty.csv", lambda p: p.write_text("")),
        DataError,
        "demonstrations.files[0]",
        r"empty file",
    ),
    Case(
        "csv with a header only (zero-length demo)",
        _data("hdr.csv", lambda p: p.write_text("x,y,z\n")),
        DataError,
        "demonstrations.files[0]",
        r"has a header but no samples",
    ),
    Case(
        "zero-length npy (0, 3)",
        _data("zero.npy", lambda p: np.save(p, np.zeros((0, 3)))),
        DataError,
        "demonstrations.files[0]",
        r"is empty \(shape \(0, 3\)\)",
    ),
    Case(
        "demo of 2 samples",
        _data("two.npy", lambda p: np.save(p, CURVE3[:2])),
        DataError,
        "demonstrations.files[0]",
        r"needs at least 3 samples, got T=2",
    ),
    Case(
        "wrong array shape (4-D)",
        _data("four.npy", lambda p: np.save(p, np.zeros((2, 3, 4, 5)))),
        DataError,
        "demonstrations.files[0]",
        r"expected an array of shape \(T, d\) or \(m, T, d\)",
    ),
    Case(
        "wrong array shape (1-D)",
        _data("one.npy", lambda p: np.save(p, S)),
        DataError,
        "demonstrations.files[0]",
        r"expected an array of shape \(T, d\)",
    ),
    Case(
        "NaN in the middle of a demo (npy)",
        _data("nan.npy", _nan_in_middle),
        DataError,
        "demonstrations.files[0]",
        r"NaN or inf \(first at sample 50\)",
    ),
    Case(
        "NaN in the middle of a demo (csv)",
        _data("nan.csv", _csv_with_nan),
        DataError,
        "demonstrations.files[0]",
        r"line 11 \(sample 9\), column 2: non-finite value 'nan'",
    ),
    Case(
        "demo that does not move",
        _data("still.npy", lambda p: np.save(p, np.ones((50, 3)))),
        DataError,
        "demonstrations.files[0]",
        r"does not move \(all 50 samples coincide\)",
    ),
    Case(
        "corrupt HDF5 file",
        _data("bad.h5", lambda p: p.write_bytes(b"\x00garbage" * 10)),
        DataError,
        "demonstrations.files[0]",
        r"not a readable HDF5 file",
    ),
    Case(
        "format that does not match the file",
        _set("demonstrations", format="ur5e"),
        DataError,
        "demonstrations.files[0]",
        r'format "ur5e" needs a \.h5 or \.hdf5 file',
    ),
    Case(
        "unknown format",
        _set("demonstrations", format="matlab"),
        TaskError,
        "demonstrations.format",
        r'must be one of "auto"',
    ),
    Case(
        "writing_kind on a non-writing file",
        _set("demonstrations", writing_kind="smoothed"),
        TaskError,
        "demonstrations.writing_kind",
        r"applies to writing \.h5 files only",
    ),
    Case(
        "demos index out of range",
        _set("demonstrations", demos=[0, 3]),
        TaskError,
        "demonstrations.demos[1]",
        r"index 3 is out of range: the files hold 1 demonstration",
    ),
    Case(
        "mixed dimensions",
        lambda d, r: (np.save(r / "demo2.npy", CURVE2), d["demonstrations"].update(files=["demo3.npy", "demo2.npy"]))[
            -1
        ],
        DataError,
        "demonstrations",
        r"different dimensions \(files\[1\] has d = 2, files\[0\] has d = 3\)",
    ),
    # --- constraints
    Case(
        "[constraints] written as a table",
        lambda d, r: d.update(constraints={"type": "box"}),
        TaskError,
        "constraints",
        r"write \[\[constraints\]\]",
    ),
    Case(
        "unknown constraint type",
        _constraints({"type": "sphere"}),
        TaskError,
        "constraints[0].type",
        r'must be one of "via-point", "presses", "box", "half-space", "tube", "keep-out", got "sphere"',
    ),
    Case(
        "via-point at node N",
        _constraints({**VIA0, "node": 30}),
        TaskError,
        "constraints[0].node",
        r"node 30 is out of range for a map of 30 nodes \(valid: 0\.\.29",
    ),
    Case(
        "via-point with 2 coordinates in 3-D data",
        _constraints({**VIA0, "position": [0.3, -0.3]}),
        TaskError,
        "constraints[0].position",
        r"has 2 coordinates but the data is 3-D",
    ),
    Case(
        "via-point phase above 1",
        _constraints({"type": "via-point", "position": "end", "phase": 1.5}),
        TaskError,
        "constraints[0].phase",
        r"must be a number in \[0, 1\], got 1\.5",
    ),
    Case(
        "via-point with node and phase",
        _constraints({**VIA0, "phase": 0.5}),
        TaskError,
        "constraints[0].phase",
        r"give node or phase, not both",
    ),
    Case(
        "via-point position as a string",
        _constraints({**VIA0, "position": "middle"}),
        TaskError,
        "constraints[0].position",
        r'must be one of "start", "end"',
    ),
    Case(
        "soft via-point with a radius",
        _constraints({**VIA0, "soft": True, "radius": 0.01}),
        TaskError,
        "constraints[0].radius",
        r"a soft via-point has no radius",
    ),
    Case(
        "weight on a hard via-point",
        _constraints({**VIA0, "weight": 5.0}),
        TaskError,
        "constraints[0].weight",
        r"applies to soft constraints only",
    ),
    Case(
        "soft box",
        _constraints({"type": "box", "lower": [0, 0, 0], "upper": [1, 1, 1], "soft": True}),
        TaskError,
        "constraints[0].soft",
        r"a box is always a hard constraint",
    ),
    Case(
        "two via-points pin one node to different places",
        _constraints({**VIA0, "node": 5}, {**VIA0, "node": 5, "position": [0.4, -0.3, 0.3]}),
        ConstraintConflict,
        "constraints[1]",
        r"conflicts with constraints\[0\]: two via-points pin node 5 to different positions",
    ),
    Case(
        "via-point outside a box",
        _constraints({"type": "box", "lower": [0.0, -1.0, 0.0], "upper": [0.25, 1.0, 1.0]}, VIA0),
        ConstraintConflict,
        "constraints[1]",
        r"conflicts with constraints\[0\]: via-point on node 0 lies outside "
        r"the box",
    ),
    Case(
        "via-point below a table half-space",
        _constraints(VIA0, {"type": "half-space", "normal": [0, 0, -1], "offset": -0.35}),
        ConstraintConflict,
        "constraints[1]",
        r"conflicts with constraints\[0\]: via-point on node 0 lies outside "
        r"the half-space",
    ),
    Case(
        "empty box (lower > upper)",
        _constraints({"type": "box", "lower": [0, 1, 0], "upper": [1, 0, 1]}),
        ConstraintConflict,
        "constraints[0]",
        r"lower > upper in coordinate 1 \(1 > 0\)",
    ),
    Case(
        "box and half-space that do not intersect (found by the solver set-up)",
        _constraints(
            {"type": "box", "lower": [-1, -1, 0.0], "upper": [1, 1, 0.1]},
            {"type": "half-space", "normal": [0, 0, -1], "offset": -0.2},
        ),
        ConstraintConflict,
        "constraints[1]",
        r"conflicts with constraints\[0\]: the bounds and half-spaces on "
        r"node 0 do not intersect",
    ),
    Case(
        "box with too few entries",
        _constraints({"type": "box", "lower": [0, 0], "upper": [1, 1]}),
        TaskError,
        "constraints[0].lower",
        r"has 2 entries but the data is 3-D",
    ),
    Case(
        "box node out of range",
        _constraints({"type": "box", "lower": [-1, -1, -1], "upper": [1, 1, 1], "nodes": [3, 200]}),
        TaskError,
        "constraints[0].nodes[1]",
        r"node 200 is out of range",
    ),
    Case(
        "node slice that selects nothing",
        _constraints({"type": "box", "lower": [-1, -1, -1], "upper": [1, 1, 1], "nodes": "40:50"}),
        TaskError,
        "constraints[0].nodes",
        r'the slice "40:50" selects no node of a map of 30 nodes',
    ),
    Case(
        "half-space with a zero normal",
        _constraints({"type": "half-space", "normal": [0, 0, 0], "offset": 1}),
        TaskError,
        "constraints[0].normal",
        r"must not be the zero vector",
    ),
    Case(
        "tube reference file missing",
        _constraints({"type": "tube", "reference": "ref.csv", "radius": 0.01}),
        MissingFileError,
        "constraints[0].reference",
        r"no such file: .*ref\.csv",
    ),
    Case(
        "tube reference of another dimension",
        _both(
            lambda d, r: np.save(r / "ref2.npy", CURVE2),
            _constraints({"type": "tube", "reference": "ref2.npy", "radius": 0.01}),
        ),
        TaskError,
        "constraints[0].reference",
        r"the reference is 2-D but the data is 3-D",
    ),
    Case(
        "tube with zero radius",
        _constraints({"type": "tube", "reference": "demonstration", "radius": 0}),
        TaskError,
        "constraints[0].radius",
        r"must be a positive number, got 0",
    ),
    Case(
        "keep-out without a shape",
        _constraints({"type": "keep-out", "radius": 0.1}),
        TaskError,
        "constraints[0].shape",
        r"required key is missing \(one of sphere, capsule, box\)",
    ),
    Case(
        "keep-out sphere given a box's key",
        _constraints({"type": "keep-out", "shape": "sphere", "centre": [0, 0, 0], "radius": 0.1, "lower": [0, 0, 0]}),
        TaskError,
        "constraints[0].lower",
        r"unknown key .*centre, radius",
    ),
    Case(
        "keep-out sphere centre with 2 entries in 3-D data",
        _constraints({"type": "keep-out", "shape": "sphere", "centre": [0.3, 0.3], "radius": 0.1}),
        TaskError,
        "constraints[0].centre",
        r"has 2 entries but the data is 3-D",
    ),
    Case(
        "keep-out box without volume",
        _constraints({"type": "keep-out", "shape": "box", "lower": [0, 0, 0], "upper": [1, 0, 1]}),
        TaskError,
        "constraints[0].upper",
        r"must exceed lower in every coordinate",
    ),
    Case(
        "keep-out with a negative margin",
        _constraints(
            {"type": "keep-out", "shape": "capsule", "a": [0, 0, 0], "b": [1, 0, 0], "radius": 0.1, "margin": -0.01}
        ),
        TaskError,
        "constraints[0].margin",
        r"must be a non-negative number, got -0\.01",
    ),
    Case(
        "via-point inside a keep-out sphere",
        _constraints(VIA0, {"type": "keep-out", "shape": "sphere", "centre": [0.3, -0.3, 0.31], "radius": 0.05}),
        ConstraintConflict,
        "constraints[1]",
        r"conflicts with constraints\[0\]: via-point on node 0 lies inside "
        r"the keep-out region",
    ),
    Case(
        "active-set with a keep-out",
        _both(
            _set("solver", name="active-set"),
            _constraints({"type": "keep-out", "shape": "sphere", "centre": [5.0, 5.0, 5.0], "radius": 0.05}),
        ),
        SolverUnsupported,
        "solver.name",
        r"cannot enforce the tangent half-spaces of keep-out constraints",
    ),
    Case(
        "presses: none stand out",
        _constraints({"type": "presses", "prominence": 0.5}),
        TaskError,
        "constraints[0]",
        r"no presses found: no local minimum of z",
    ),
    Case(
        "presses: axis beyond the data",
        _both(_data("d2.npy", lambda p: np.save(p, CURVE2)), _constraints({"type": "presses", "axis": "z"})),
        TaskError,
        "constraints[0].axis",
        r"axis 2 does not exist in 2-D data",
    ),
    Case(
        "more nearest-node via-points than nodes",
        _both(
            _set("map", n_nodes=2),
            _constraints(*[{"type": "via-point", "position": list(CURVE3[k])} for k in (0, 50, 100)]),
        ),
        TaskError,
        "constraints[2]",
        r"more via-points than the 2 nodes of the map",
    ),
    # --- solver
    Case(
        "unknown solver",
        _set("solver", name="gurobi"),
        SolverUnavailable,
        "solver.name",
        r"unknown solver 'gurobi'; available: ",
    ),
    Case(
        "solver that cannot enforce a box",
        _both(_set("solver", name="kkt"), _constraints({"type": "box", "lower": [-1, -1, -1], "upper": [1, 1, 1]})),
        SolverUnsupported,
        "solver.name",
        r"solver 'kkt' cannot enforce Box\(.*\) as a hard constraint.*"
        r"\[constraints\[0\]\].*active-set",
    ),
    Case(
        "QP solver given a tube",
        _both(
            _set("solver", name="osqp"), _constraints({"type": "tube", "reference": "demonstration", "radius": 0.01})
        ),
        SolverUnsupported,
        "solver.name",
        r"solver 'osqp' cannot enforce Tube\(.*\[constraints\[0\]\]",
    ),
    Case(
        "active-set with a tilted half-space",
        _both(
            _set("solver", name="active-set"), _constraints({"type": "half-space", "normal": [0, 1, 1], "offset": 5.0})
        ),
        SolverUnsupported,
        "solver.name",
        r"handles only axis-aligned half-spaces.*\[constraints\[0\]\]",
    ),
    Case(
        "unknown solver option",
        _set("solver", name="kkt", options={"tolerance": 1e-9}),
        TaskError,
        "solver.options.tolerance",
        r"not accepted by solver 'kkt' \(accepted: none\)",
    ),
    Case(
        "solver options with name = auto",
        _set("solver", options={"max_active_set_iter": 5}),
        TaskError,
        "solver.options",
        r"need an explicit solver\.name",
    ),
    # --- solver settings the backend does not know, or values it refuses (issue 15, class 5)
    Case(
        "osqp setting typo",
        _both(
            _set("solver", name="osqp", options={"settings": {"eps_abss": 1e-6}}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"'eps_abss'.*did you mean 'eps_abs'",
    ),
    Case(
        "osqp negative tolerance",
        _both(
            _set("solver", name="osqp", options={"settings": {"eps_abs": -1}}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"'eps_abs'.*non-negative number, got -1",
    ),
    Case(
        "osqp iteration cap zero",
        _both(
            _set("solver", name="osqp", options={"settings": {"max_iter": 0}}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"'max_iter'.*positive integer",
    ),
    Case(
        "cvxpy CLARABEL setting typo",
        _both(
            _set("solver", name="cvxpy:CLARABEL", options={"settings": {"max_iterr": 5}}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"'max_iterr'.*did you mean 'max_iter'",
    ),
    Case(
        "qpsolvers clarabel setting typo",
        _both(
            _set("solver", name="qpsolvers:clarabel", options={"settings": {"tol_feass": 1e-9}}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"'tol_feass'.*did you mean 'tol_feas'",
    ),
    Case(
        "piqp setting typo",
        _both(
            _set("solver", name="piqp", options={"settings": {"eps_abz": 1e-9}}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"'eps_abz'.*did you mean 'eps_abs'",
    ),
    Case(
        "solver settings not a table",
        _both(
            _set("solver", name="osqp", options={"settings": [1, 2]}),
            _constraints({"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}),
        ),
        TaskError,
        "solver.options",
        r"must be a dict",
    ),
    Case(
        "solver given as a string",
        lambda d, r: d.update(solver="kkt"),
        TaskError,
        "solver",
        r'must be a table; write \[solver\] name = "kkt"',
    ),
    # --- robot
    Case(
        "robot on 2-D data",
        _both(_data("d2.npy", lambda p: np.save(p, CURVE2)), _robot()),
        TaskError,
        "robot",
        r"the robot step needs 3-D task-space data.*the demonstrations are 2-D",
    ),
    Case(
        "URDF file missing",
        _robot(model="urdf", urdf="nowhere.urdf"),
        MissingFileError,
        "robot.urdf",
        r"no such URDF file",
    ),
    Case(
        "URDF without the named tool frame",
        lambda d, r: _urdf(_ur5e_urdf(), tool_frame="tool1")(d, r),
        RobotModelError,
        "robot.tool_frame",
        r"tool_frame 'tool1' is not a frame of the model \(frames: .*tool0",
    ),
    Case(
        "URDF without the named base frame",
        lambda d, r: _urdf(_ur5e_urdf(), base_frame="world")(d, r),
        RobotModelError,
        "robot.base_frame",
        r"base_frame 'world' is not a frame of the model",
    ),
    Case("URDF that is not XML", _urdf("this is not a robot"), RobotModelError, "robot.urdf", r"not a valid URDF"),
    Case(
        "frames given for the built-in UR5e",
        _robot(tool_frame="flange"),
        TaskError,
        "robot.tool_frame",
        r'applies to model = "urdf" only',
    ),
    Case(
        "seed of the wrong length",
        _robot(q_seed=[0.0, 0.0, 0.0]),
        TaskError,
        "robot.q_seed",
        r"has 3 entries but the model has 6 joints",
    ),
    Case(
        "seed outside the joint limits",
        _robot(q_seed=[0.0, 0.0, 4.0, 0.0, 0.0, 0.0]),
        TaskError,
        "robot.q_seed",
        r"joint 2 \(elbow_joint\) = 4 rad lies outside its limits",
    ),
    Case(
        "seed from a demonstration without joint angles",
        _robot(q_seed="demonstration"),
        TaskError,
        "robot.q_seed",
        r"has no recorded joint angles",
    ),
    Case(
        "Slerp without recorded quaternions",
        _robot(orientation="slerp"),
        TaskError,
        "robot.orientation",
        r'"slerp" needs recorded quaternions',
    ),
    Case(
        "fixed orientation without a quaternion",
        _robot(orientation="fixed"),
        TaskError,
        "robot.quaternion_xyzw",
        r'required with orientation = "fixed"',
    ),
    Case(
        "zero quaternion",
        _robot(orientation="fixed", quaternion_xyzw=[0, 0, 0, 0]),
        TaskError,
        "robot.quaternion_xyzw",
        r"must not be the zero quaternion",
    ),
    Case(
        "velocity scale above 1",
        _robot(velocity_scale=1.5),
        TaskError,
        "robot.velocity_scale",
        r"must be a number in \(0, 1\], got 1\.5",
    ),
    Case(
        "zero acceleration scale",
        _robot(acceleration_scale=0),
        TaskError,
        "robot.acceleration_scale",
        r"must be a number in \(0, 1\], got 0",
    ),
    Case(
        "via-point the arm cannot reach",
        _both(_robot(), _constraints({**VIA0, "position": [2.0, 0.0, 0.5]})),
        UnreachableError,
        "constraints[0].position",
        r"\[2\.0, 0\.0, 0\.5\] m is 2\.\d+ m from the arm's first "
        r"joint, beyond its reach",
    ),
    Case(
        "demonstration the arm cannot reach (found by IK while running)",
        _both(_data("far.npy", lambda p: np.save(p, CURVE3 + [2.0, 0.0, 0.0])), _robot()),
        UnreachableError,
        "robot",
        r"IK: node 0: target position .* beyond the arm's reach",
    ),
    # --- outputs
    Case(
        "trajectory without a robot step",
        _set("outputs", trajectory="traj.csv"),
        TaskError,
        "outputs.trajectory",
        r"needs the robot step",
    ),
    Case(
        "output with a wrong extension",
        _set("outputs", nodes="nodes.txt"),
        TaskError,
        "outputs.nodes",
        r'must end in \.csv or \.npy, got "nodes\.txt"',
    ),
    Case(
        "output outside the output folder",
        _set("outputs", figure="../fit.png"),
        TaskError,
        "outputs.figure",
        r"must be a file name inside the output folder",
    ),
    Case(
        "two outputs to one file",
        _set("outputs", figure="x.png", summary="x.png"),
        TaskError,
        "outputs.summary",
        r'writes to "x\.png" like outputs\.figure',
    ),
    Case(
        "output switched on with true",
        _set("outputs", report=True),
        TaskError,
        "outputs.report",
        r"must be a file name or false, got true",
    ),
    # --- orientation maps (map.orientations, tool-axis-within, orientation-via-point, robot.orientation = "map")
    Case(
        "tool-axis cone of 0 deg",
        _both(_set("map", orientations=True), _constraints({"type": "tool-axis-within", "max_angle": 0})),
        TaskError,
        "constraints[0].max_angle",
        r"must be a number in \(0, 180\), got 0",
    ),
    Case(
        "tool-axis cone of 180 deg",
        _both(_set("map", orientations=True), _constraints({"type": "tool-axis-within", "max_angle": 180})),
        TaskError,
        "constraints[0].max_angle",
        r"must be a number in \(0, 180\), got 180",
    ),
    Case(
        "tool-axis cone without max_angle",
        _both(_set("map", orientations=True), _constraints({"type": "tool-axis-within"})),
        TaskError,
        "constraints[0].max_angle",
        r"required key is missing",
    ),
    Case(
        "tool-axis cone around the zero direction",
        _both(
            _set("map", orientations=True),
            _constraints({"type": "tool-axis-within", "max_angle": 5, "direction": [0, 0, 0]}),
        ),
        TaskError,
        "constraints[0].direction",
        r"must not be the zero vector",
    ),
    Case(
        "tool-axis cone with a zero tool axis",
        _both(
            _set("map", orientations=True),
            _constraints({"type": "tool-axis-within", "max_angle": 5, "tool_axis": [0, 0, 0]}),
        ),
        TaskError,
        "constraints[0].tool_axis",
        r"must not be the zero vector",
    ),
    Case(
        "tool-axis cone with a 2-vector direction",
        _both(
            _set("map", orientations=True),
            _constraints({"type": "tool-axis-within", "max_angle": 5, "direction": [0, -1]}),
        ),
        TaskError,
        "constraints[0].direction",
        r"3",
    ),
    Case(
        "tool-axis cone at an unknown place",
        _both(
            _set("map", orientations=True), _constraints({"type": "tool-axis-within", "max_angle": 5, "at": "corners"})
        ),
        TaskError,
        "constraints[0].at",
        r'"corners"',
    ),
    Case(
        "tool-axis cone with a misspelt key",
        _both(_set("map", orientations=True), _constraints({"type": "tool-axis-within", "max_angle": 5, "nodes": [3]})),
        TaskError,
        "constraints[0].nodes",
        r"unknown key",
    ),
    Case(
        "tool-axis cone without an orientation map",
        _constraints({"type": "tool-axis-within", "max_angle": 5}),
        TaskError,
        "constraints[0].type",
        r"needs an orientation map \(set map\.orientations = true\)",
    ),
    Case(
        "orientation via-point without an orientation map",
        _constraints({"type": "orientation-via-point", "node": 0, "quaternion_xyzw": [0, 0, 0, 1]}),
        TaskError,
        "constraints[0].type",
        r"needs an orientation map",
    ),
    Case(
        "orientation via-point with the zero quaternion",
        _both(
            _set("map", orientations=True),
            _constraints({"type": "orientation-via-point", "node": 0, "quaternion_xyzw": [0, 0, 0, 0]}),
        ),
        TaskError,
        "constraints[0].quaternion_xyzw",
        r"must not be the zero quaternion",
    ),
    Case(
        "orientation via-point without a node",
        _both(
            _set("map", orientations=True),
            _constraints({"type": "orientation-via-point", "quaternion_xyzw": [0, 0, 0, 1]}),
        ),
        TaskError,
        "constraints[0].node",
        r"required key is missing",
    ),
    Case(
        "length scale without an orientation map",
        _set("map", length_scale=0.1),
        TaskError,
        "map.length_scale",
        r"applies to orientation maps only \(set map\.orientations = true\)",
    ),
    Case(
        "lam_rot without an orientation map",
        _set("map", lam_rot=0.1),
        TaskError,
        "map.lam_rot",
        r"applies to orientation maps only",
    ),
    Case(
        "estep without an orientation map",
        _set("map", estep="position"),
        TaskError,
        "map.estep",
        r"applies to orientation maps only",
    ),
    Case(
        "zero length scale",
        _set("map", orientations=True, length_scale=0),
        TaskError,
        "map.length_scale",
        r"must be a positive number, got 0",
    ),
    Case(
        "negative mu_rot",
        _set("map", orientations=True, mu_rot=-1.0),
        TaskError,
        "map.mu_rot",
        r"must be a non-negative number",
    ),
    Case("unknown E-step", _set("map", orientations=True, estep="nearest"), TaskError, "map.estep", r'"nearest"'),
    Case("orientations as a string", _set("map", orientations="yes"), TaskError, "map.orientations", r'"yes"'),
    Case(
        "orientation map with the printed bending",
        _set("map", orientations=True, bending="printed"),
        TaskError,
        "map.bending",
        r'uses bending = "eq3"',
    ),
    Case(
        "orientation map with the energy stopping rule",
        _set("map", orientations=True, stop="energy"),
        TaskError,
        "map.stop",
        r'stop = "assignment" only',
    ),
    Case(
        "orientation map of data without orientations",
        _set("map", orientations=True),
        TaskError,
        "map.orientations",
        r"has no recorded orientations",
    ),
    Case(
        "orientation map with a soft via-point",
        _both(_set("map", orientations=True), _constraints({**VIA0, "soft": True})),
        TaskError,
        "constraints[0].soft",
        r"hard position constraints only",
    ),
    Case(
        "orientation map with a keep-out",
        _both(
            _set("map", orientations=True),
            _constraints({"type": "keep-out", "shape": "sphere", "centre": [0.4, -0.3, 0.3], "radius": 0.01}),
        ),
        TaskError,
        "constraints[0].type",
        r"keep-out is not available with map\.orientations = true",
    ),
    Case(
        "orientation map with solver options",
        _both(_set("map", orientations=True), _set("solver", name="osqp", options={"eps_abs": 1e-6})),
        TaskError,
        "solver.options",
        r"takes no solver options",
    ),
    Case(
        "robot orientation from a map without an orientation map",
        _robot(orientation="map"),
        TaskError,
        "robot.orientation",
        r'"map" takes the node orientations of an orientation map',
    ),
    Case(
        "robot orientation from a map with a match method",
        _both(_set("map", orientations=True), _robot(orientation="map", match="nearest")),
        TaskError,
        "robot.match",
        r'applies to orientation = "slerp" only, got orientation = "map"',
    ),
]

NO_CONIC_SOLVER = [
    Case(
        "tube that no installed solver can enforce",
        _constraints({"type": "tube", "reference": "demonstration", "radius": 0.01}),
        SolverUnsupported,
        "constraints[0]",
        r"no installed M-step solver can enforce Tube\(reference of 200 points, radius=0\.01\)",
    ),
    Case(
        "via-point ball that no installed solver can enforce",
        _constraints({**VIA0, "radius": 0.01}),
        SolverUnsupported,
        "constraints[0]",
        r"no installed M-step solver can enforce ViaPoint.*radius=0\.01.*use soft = true",
    ),
]


def _prepare(tmp_path: Path, case: Case) -> Path:
    np.save(tmp_path / "demo3.npy", CURVE3)
    d = base_task()
    raw = case.mutate(d, tmp_path)
    path = tmp_path / "task.toml"
    if isinstance(raw, str):
        path.write_bytes(raw.encode("utf-8", "surrogateescape"))
    else:
        path.write_text(to_toml(d))
    return path


def _assert_case(tmp_path: Path, case: Case) -> TaskError:
    path = _prepare(tmp_path, case)
    out = tmp_path / "out"
    with pytest.raises(Exception) as info:
        Task.from_file(path).run(out)
    err = info.value
    assert type(err) is case.error, f"{type(err).__name__}: {err}"
    msg = str(err)
    expected_key = str(path) if case.key == "task.toml" else case.key  # file-level errors name the file
    assert msg.startswith(expected_key + ": "), msg
    assert err.key == expected_key
    assert re.search(case.fragment, msg), msg
    assert isinstance(err, TaskError) and isinstance(err, ValueError)
    assert not out.exists(), "nothing may be written when a task fails"
    return err


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_malformed_input(tmp_path, case):
    _assert_case(tmp_path, case)


@pytest.mark.parametrize("case", NO_CONIC_SOLVER, ids=[c.id for c in NO_CONIC_SOLVER])
def test_malformed_input_unsupported_by_every_solver(tmp_path, case, monkeypatch):
    """With no conic (cvxpy) backend installed, tubes and via-point balls cannot be hard constraints."""
    conic = {n for n in solvers.available() if {"tubes", "balls"} & set(solvers.get(n).supports)}
    rest = [n for n in solvers.available() if n not in conic]
    monkeypatch.setattr(solvers, "available", lambda: list(rest))
    _assert_case(tmp_path, case)


def test_catalogue_size():
    assert len(CASES) >= 25
    assert len({c.id for c in CASES}) == len(CASES)


def test_missing_task_file(tmp_path):
    with pytest.raises(MissingFileError, match=r"nowhere\.toml: no such task file"):
        Task.from_file(tmp_path / "nowhere.toml")


def test_task_file_that_is_a_folder(tmp_path):
    with pytest.raises(TaskFileError, match="is a folder"):
        Task.from_file(tmp_path)


def test_error_types_are_also_the_library_errors(tmp_path):
    """Code that catches the library's own errors catches the task errors too."""
    for sub in "abcd":
        (tmp_path / sub).mkdir()
    conflict = _assert_case(tmp_path / "a", next(c for c in CASES if c.id.startswith("two via-points")))
    assert isinstance(conflict, InfeasibleConstraints)
    missing = _assert_case(tmp_path / "b", next(c for c in CASES if c.id == "missing data file"))
    assert isinstance(missing, FileNotFoundError)
    unknown = _assert_case(tmp_path / "c", next(c for c in CASES if c.id == "unknown solver"))
    assert isinstance(unknown, SolverNotFound)
    unsupported = _assert_case(tmp_path / "d", next(c for c in CASES if c.id.startswith("solver that cannot")))
    assert isinstance(unsupported, UnsupportedConstraint)


def test_infeasible_constraints_found_while_fitting(tmp_path):
    """A tilted half-space against a box: not a cheap conflict, the QP solver finds it during the fit;
    still nothing is written."""
    np.save(tmp_path / "demo3.npy", CURVE3)
    d = base_task()
    d["constraints"] = [
        {"type": "box", "lower": [-1, -1, 0.0], "upper": [1, 1, 0.1]},
        {"type": "half-space", "normal": [0, 1, -1], "offset": -2.0},
    ]
    (tmp_path / "task.toml").write_text(to_toml(d))
    task = Task.from_file(tmp_path / "task.toml")
    assert task.check().solver == "osqp"
    with pytest.raises(ConstraintConflict, match=r"^constraints: solver 'osqp' found the hard constraints infeasible"):
        task.run(tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_failed_run_keeps_an_existing_output_folder(tmp_path):
    """A run that fails validation leaves earlier outputs in the folder exactly as they were."""
    np.save(tmp_path / "demo3.npy", CURVE3)
    d = base_task()
    (tmp_path / "task.toml").write_text(to_toml(d))
    out = tmp_path / "out"
    Task.from_file(tmp_path / "task.toml").run(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    d["constraints"] = [{**VIA0, "node": 99}]
    (tmp_path / "task.toml").write_text(to_toml(d))
    with pytest.raises(TaskError, match=r"^constraints\[0\]\.node"):
        Task.from_file(tmp_path / "task.toml").run(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_robot_error_while_running(tmp_path, monkeypatch):
    """IK failures other than reach are RobotError naming the robot step."""
    from elmap_cvx import robot

    np.save(tmp_path / "demo3.npy", CURVE3)
    d = base_task()
    _robot()(d, tmp_path)
    (tmp_path / "task.toml").write_text(to_toml(d))

    def failing(*args, **kwargs):
        raise robot.IKError("node 7: IK did not reach the tolerance in 100 iterations", 7)

    monkeypatch.setattr(robot, "plan_demonstration", failing)
    with pytest.raises(RobotError, match=r"^robot: node 7: IK did not reach the tolerance"):
        Task.from_file(tmp_path / "task.toml").run(tmp_path / "out")
    assert not (tmp_path / "out").exists()


# --- duplicate consecutive points: accepted and handled ------------------------------------------

DUP = np.repeat(CURVE3, [4 if i % 7 == 0 else 1 for i in range(len(CURVE3))], axis=0)


@pytest.mark.parametrize("init", ["distance", "distance-interpolated", "naive", "douglas-peucker", "cloud"])
@pytest.mark.parametrize("weights", ["curvature", "uniform", "jerk", "jerk-published"])
def test_duplicate_consecutive_points_are_accepted(tmp_path, init, weights):
    """Repeated samples (a demonstrator who dwells) make zero-length segments; initialisation, weights,
    the fit and every metric of the report must stay finite."""
    np.save(tmp_path / "dup.npy", DUP)
    d = {
        "name": "dup",
        "demonstrations": {"files": ["dup.npy"]},
        "map": {"n_nodes": 40, "init": init, "weights": weights},
        "constraints": [
            {"type": "via-point", "position": "start"},
            {"type": "via-point", "position": "end"},
            {"type": "via-point", "position": list(DUP[150])},
        ],
        "outputs": {"figure": False, "summary": False},
    }
    result = Task.from_dict(d, tmp_path).run(tmp_path / "out")
    assert np.isfinite(result.nodes).all()
    m = result.metrics
    for key in ("energy_final", "frechet_to_reference", "path_length", "max_constraint_violation"):
        assert m[key] is not None and np.isfinite(m[key]), key
    assert m["max_via_point_residual"] == 0.0


# =====================================================================================================
# Issue 15: files under every loader, the API, the command line. Each case names the expected error.
# =====================================================================================================

import subprocess  # noqa: E402
import sys  # noqa: E402

from elmap_cvx import datasets  # noqa: E402
from elmap_cvx.cli import main as cli_main  # noqa: E402


def _good_bytes(ext: str, root: Path) -> bytes:
    """A valid file of each format (for its truncated and appended-to variants)."""
    import h5py
    import scipy.io

    p = root / f"good{ext}"
    if ext == ".npy":
        np.save(p, CURVE3)
    elif ext == ".npz":
        np.savez(p, a=CURVE3, b=CURVE3 + 0.01)
    elif ext == ".csv":
        np.savetxt(p, CURVE3, delimiter=",", header="x,y,z", comments="")
    elif ext == ".mat":
        scipy.io.savemat(p, {"demos": np.array([{"pos": CURVE3[:, :2].T, "t": S}], dtype=object)})
    elif ext in (".h5", ".hdf5"):
        with h5py.File(p, "w") as f:
            f["normalized/0/t"] = S
            f["normalized/0/x"] = CURVE3[:, 0]
            f["normalized/0/y"] = CURVE3[:, 1]
    elif ext == ".toml":
        p.write_text(to_toml(base_task()))
    return p.read_bytes()


BAD_CONTENTS = {
    "garbage": lambda good: bytes(range(256)) * 3,
    "empty": lambda good: b"",
    "truncated": lambda good: good[: len(good) // 2],
    "head-only": lambda good: good[:16],
    "text": lambda good: b"hello, world\nthis is not data\n",
    "zeros": lambda good: b"\0" * 512,
}
LOADER_EXTS = (".mat", ".h5", ".hdf5", ".csv", ".npy", ".npz")
FILE_CASES = [
    (ext, kind) for ext in LOADER_EXTS for kind in BAD_CONTENTS if not (ext == ".csv" and kind == "truncated")
]  # half a CSV can be a valid shorter CSV


def _bad_file(root: Path, ext: str, kind: str) -> Path:
    good = _good_bytes(ext, root)
    p = root / f"{kind}{ext}"
    p.write_bytes(BAD_CONTENTS[kind](good))
    return p


def test_the_good_files_load(tmp_path):
    """The truncated cases start from files that do load (else they would test nothing)."""
    for ext in LOADER_EXTS:
        assert datasets.load(_good_bytes(ext, tmp_path) and tmp_path / f"good{ext}")


@pytest.mark.parametrize("ext, kind", FILE_CASES, ids=[f"{k}{e}" for e, k in FILE_CASES])
def test_bad_file_is_a_named_value_error(tmp_path, ext, kind):
    p = _bad_file(tmp_path, ext, kind)
    with pytest.raises(Exception) as info:
        datasets.load(p)
    assert type(info.value) is ValueError, f"{type(info.value).__module__}.{type(info.value).__name__}: {info.value}"
    assert str(p) in str(info.value)


@pytest.mark.parametrize("ext, kind", FILE_CASES, ids=[f"{k}{e}" for e, k in FILE_CASES])
def test_bad_file_on_the_command_line_is_one_line_exit_2(tmp_path, ext, kind, capsys):
    p = _bad_file(tmp_path, ext, kind)
    out = tmp_path / "nodes.csv"
    assert cli_main(["fit", str(p), "--nodes", "10", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("elmap-cvx: error: ") and str(p) in err and "\n" not in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("kind", sorted(BAD_CONTENTS))
def test_bad_task_file_is_a_task_file_error(tmp_path, kind, capsys):
    good = _good_bytes(".toml", tmp_path)
    p = tmp_path / f"{kind}.toml"
    p.write_bytes(BAD_CONTENTS[kind](good))
    with pytest.raises(TaskError) as info:
        Task.from_file(p).check()
    assert str(p) in str(info.value)
    for cmd in (["check", str(p)], ["run", str(p), "--out", str(tmp_path / "o")]):
        assert cli_main(cmd) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("elmap-cvx: error: ") and "\n" not in err
    assert not (tmp_path / "o").exists()


# --- the API: arguments named, inputs never modified ------------------------------------------------


def _fit(data, **kw):
    from elmap_cvx import fit

    return fit(data, **{"n_nodes": 10, **kw})


X2 = CURVE3[:, :2].copy()
API_CASES = [
    ("ragged nested list", lambda: _fit([[1, 2], [3]]), r"^demos: rows of different lengths"),
    ("ragged rows deeper", lambda: _fit([[1, 2], [3, 4], [5, 6, 7]]), r"^demos: rows of different lengths"),
    ("strings in a list", lambda: _fit([[1, 2], [3, "a"], [5, 6]]), r"^demos: must be a numeric"),
    ("a dict", lambda: _fit({"x": 1}), r"^demos: expected a Demonstration"),
    ("None", lambda: _fit(None), r"^demos: expected a Demonstration"),
    ("empty list", lambda: _fit([]), r"^demos: no demonstrations given"),
    ("complex data", lambda: _fit(X2 * 1j), r"complex"),
    ("NaN data", lambda: _fit(np.where(np.arange(X2.size).reshape(X2.shape) == 9, np.nan, X2)), r"NaN or inf"),
    ("inf data", lambda: _fit(np.where(np.arange(X2.size).reshape(X2.shape) == 9, np.inf, X2)), r"NaN or inf"),
    ("4-D array", lambda: _fit(np.zeros((2, 2, 2, 2))), r"must be a 2-D \(T, d\) array, got ndim=4"),
    ("no coordinates", lambda: _fit(np.zeros((10, 0))), r"no coordinates"),
    ("two samples", lambda: _fit(X2[:2]), r"at least 3 samples"),
    ("n_nodes 1", lambda: _fit(X2, n_nodes=1), r"n_nodes"),
    ("n_nodes float", lambda: _fit(X2, n_nodes=2.5), r"n_nodes"),
    ("n_nodes string", lambda: _fit(X2, n_nodes="10"), r"n_nodes"),
    ("n_nodes above M", lambda: _fit(X2, n_nodes=10_000), r"n_nodes"),
    ("lam negative", lambda: _fit(X2, lam=-1.0), r"lam"),
    ("lam NaN", lambda: _fit(X2, lam=float("nan")), r"lam"),
    ("lam string", lambda: _fit(X2, lam="0.1"), r"lam"),
    ("mu negative", lambda: _fit(X2, mu=-1e-3), r"mu"),
    ("mu inf", lambda: _fit(X2, mu=float("inf")), r"mu"),
    ("unknown init", lambda: _fit(X2, init="random"), r"init"),
    ("unknown weights", lambda: _fit(X2, weights="curvy"), r"weight"),
    ("weights of wrong length", lambda: _fit(X2, weights=np.ones(5)), r"weight"),
    ("negative weights", lambda: _fit(X2, weights=-np.ones(len(X2))), r"non-negative"),
    ("unknown solver", lambda: _fit(X2, solver="gurobi"), r"gurobi"),
    (
        "solver option not accepted",
        lambda: _fit(X2, solver="kkt", solver_options={"tolerance": 1}),
        r"not accepted by solver 'kkt'",
    ),
    (
        "osqp setting typo",
        lambda: _fit(X2, solver="osqp", solver_options={"settings": {"eps_abss": 1e-6}}),
        r"did you mean 'eps_abs'",
    ),
    (
        "osqp negative eps",
        lambda: _fit(X2, solver="osqp", solver_options={"settings": {"eps_abs": -1}}),
        r"\['eps_abs'\]: a tolerance must be a non-negative number",
    ),
    (
        "osqp string tolerance",
        lambda: _fit(X2, solver="osqp", solver_options={"settings": {"eps_rel": "x"}}),
        r"\['eps_rel'\]: a tolerance",
    ),
    (
        "osqp max_iter float",
        lambda: _fit(X2, solver="osqp", solver_options={"settings": {"max_iter": 2.5}}),
        r"\['max_iter'\]: an iteration cap",
    ),
    (
        "clarabel typo via cvxpy",
        lambda: _fit(X2, solver="cvxpy:CLARABEL", solver_options={"settings": {"max_iterr": 5}}),
        r"did you mean 'max_iter'",
    ),
    (
        "clarabel negative tol via cvxpy",
        lambda: _fit(X2, solver="cvxpy:CLARABEL", solver_options={"settings": {"tol_gap_abs": -1e-9}}),
        r"\['tol_gap_abs'\]: a tolerance",
    ),
    (
        "clarabel typo via qpsolvers",
        lambda: _fit(X2, solver="qpsolvers:clarabel", solver_options={"settings": {"tol_feass": 1e-9}}),
        r"did you mean 'tol_feas'",
    ),
    (
        "piqp typo",
        lambda: _fit(X2, solver="piqp", solver_options={"settings": {"eps_abz": 1e-9}}),
        r"did you mean 'eps_abs'",
    ),
    ("settings not a dict", lambda: _fit(X2, solver="osqp", solver_options={"settings": 3}), r"must be a dict"),
    ("unknown stop rule", lambda: _fit(X2, stop="never"), r"stop"),
    ("curvature weights far from the origin", lambda: _fit(X2 + 1e13), r"too far from the origin for its size"),
]


@pytest.mark.parametrize("name, call, pattern", API_CASES, ids=[c[0] for c in API_CASES])
def test_api_bad_input_is_a_value_error_naming_the_cause(name, call, pattern):
    if "osqp" in name and not {"osqp"} & set(solvers.available()):
        pytest.skip("osqp not installed")
    with pytest.raises(ValueError, match=pattern):
        call()


def test_api_solver_refusing_a_value_names_the_settings():
    with pytest.raises(solvers.SolverError, match=r"rho=-1.*refused"):
        from elmap_cvx.constraints import ViaPoint

        _fit(X2, solver="osqp", constraints=[ViaPoint(X2[0], 0)], solver_options={"settings": {"rho": -1.0}})


def test_api_far_from_the_origin_fits_the_shape():
    """fit(X + 1e9) with curvature weights: the weights come from centred data (issue 15, class 7)."""
    t = np.linspace(0.0, 3.0, 200)
    X = np.column_stack([t, np.sin(t)])
    ref = _fit(X, n_nodes=20)
    far = _fit(X + 1e9, n_nodes=20)
    assert np.abs(far.nodes - 1e9 - ref.nodes).max() < 1e-4


NO_WRITE_KWARGS = [
    {"n_nodes": 1},
    {"lam": -1.0},
    {"mu": float("nan")},
    {"init": "random"},
    {"weights": "curvy"},
    {"weights": np.ones(3)},
    {"solver": "gurobi"},
    {"stop": "never"},
    {"solver": "kkt", "solver_options": {"tolerance": 1}},
    {"solver": "osqp", "solver_options": {"settings": {"eps_abss": 1}}},
    {"n_nodes": 10_000},
    {"max_iter": 0},
]


@pytest.mark.parametrize("kwargs", NO_WRITE_KWARGS, ids=[repr(k) for k in NO_WRITE_KWARGS])
def test_api_failure_modifies_no_input(kwargs):
    data = X2.copy()
    data.setflags(write=False)  # a write in place would raise instead of the ValueError
    with pytest.raises(ValueError):
        _fit(data, **kwargs)
    assert np.array_equal(data, X2)


# --- the command line: outputs checked before anything is written, formats real ---------------------


def _demo_csv(root: Path) -> Path:
    p = root / "demo.csv"
    np.savetxt(p, X2, delimiter=",")
    return p


CLI_OUTPUT_CASES = [
    # (id, extra args (with {d} the folder), expected message fragment)
    (
        "plot format xyz",
        ["--out", "{d}/po.csv", "--plot", "{d}/po.xyz"],
        r"--plot .*po\.xyz: unknown extension '\.xyz'",
    ),
    (
        "plot into a folder below a file",
        ["--out", "{d}/keep2.csv", "--plot", "{d}/keep.csv/nodir/p.png"],
        r"--plot .*keep\.csv is not a folder",
    ),
    ("nodes as .txt", ["--out", "{d}/nodes.txt"], r"--out .*extension '\.txt'.*\.csv, \.npy, \.npz"),
    ("nodes without extension", ["--out", "{d}/nodes"], r"--out .*no extension"),
    ("nodes as .json", ["--out", "{d}/nodes.json"], r"extension '\.json'"),
    ("nodes into a missing folder, bad extension", ["--out", "{d}/missing/n.txt"], r"--out .*missing/n\.txt: .*txt"),
    ("nodes onto a folder", ["--out", "{d}/sub.csv"], r"is a folder, not a file"),
    ("nodes below a file", ["--out", "{d}/keep.csv/n.csv"], r"is not a folder"),
    ("plot as .jpg", ["--plot", "{d}/p.jpg"], r"--plot .*extension '\.jpg'"),
    ("plot as .csv", ["--plot", "{d}/p.csv"], r"--plot .*extension '\.csv'"),
    (
        "out and plot one file (refused by the plot's format)",
        ["--out", "{d}/same.csv", "--plot", "{d}/same.csv"],
        r"--plot .*extension '\.csv'",
    ),
    ("plot over an existing folder", ["--plot", "{d}/subp.png"], r"--plot .*subp\.png: is a folder, not a file"),
]


@pytest.mark.parametrize("case_id, extra, pattern", CLI_OUTPUT_CASES, ids=[c[0] for c in CLI_OUTPUT_CASES])
def test_cli_fit_checks_every_output_before_writing(tmp_path, capsys, case_id, extra, pattern):
    src = _demo_csv(tmp_path)
    (tmp_path / "keep.csv").write_text("keep\n")
    (tmp_path / "sub.csv").mkdir()
    (tmp_path / "subp.png").mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    argv = ["fit", str(src), "--nodes", "10"] + [a.format(d=tmp_path) for a in extra]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert re.search(pattern, err), err
    assert err.startswith("elmap-cvx: error: ") and "\n" not in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == before, "a file was written or removed"
    assert (tmp_path / "keep.csv").read_text() == "keep\n"


EXECUTE_OUTPUT_CASES = [
    ("trajectory with plot xyz", ["--out", "{d}/ex2.csv", "--plot", "{d}/ex2.xyz"], r"--plot .*extension"),
    ("trajectory as .txt", ["--out", "{d}/t.txt"], r"--out .*extension '\.txt'"),
    ("trajectory into a folder below a file", ["--out", "{d}/rec.h5/none/t.csv"], r"rec\.h5 is not a folder"),
    ("plot below a file", ["--out", "{d}/t.csv", "--plot", "{d}/rec.h5/none/p.png"], r"rec\.h5 is not a folder"),
    ("trajectory and plot one file", ["--out", "{d}/t.png", "--plot", "{d}/t.png"], r"--out .*extension"),
    ("script options on a csv", ["--out", "{d}/t.csv", "--payload", "1.0"], r"URScript export"),
]


@pytest.mark.parametrize("case_id, extra, pattern", EXECUTE_OUTPUT_CASES, ids=[c[0] for c in EXECUTE_OUTPUT_CASES])
def test_cli_execute_checks_every_output_before_loading(tmp_path, capsys, case_id, extra, pattern):
    """The outputs are checked first: the recording (here garbage) is not even read."""
    src = tmp_path / "rec.h5"
    src.write_bytes(b"not read")
    argv = ["execute", str(src)] + [a.format(d=tmp_path) for a in extra]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert re.search(pattern, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.h5"]


@pytest.mark.parametrize("ext", [".csv", ".npy", ".npz"])
def test_cli_fit_writes_the_format_of_the_extension(tmp_path, ext):
    src, out = _demo_csv(tmp_path), tmp_path / f"nodes{ext}"
    assert cli_main(["fit", str(src), "--nodes", "12", "--weights", "uniform", "--out", str(out)]) == 0
    if ext == ".csv":
        nodes = np.loadtxt(out, delimiter=",", skiprows=1)
    elif ext == ".npy":
        nodes = np.load(out)
    else:
        with np.load(out) as z:
            assert z.files == ["nodes"]
            nodes = z["nodes"]
    assert nodes.shape == (12, 2)
    assert [p.name for p in tmp_path.iterdir() if ".tmp" in p.name] == []


def test_cli_failed_plot_keeps_the_previous_nodes(tmp_path, capsys, monkeypatch):
    """The plot fails while drawing: the nodes written in the same batch do not replace the old file."""
    import elmap_cvx.plotting as plotting

    src, out, png = _demo_csv(tmp_path), tmp_path / "nodes.csv", tmp_path / "p.png"
    out.write_text("old\n")
    monkeypatch.setattr(plotting, "save_reproduction", lambda *a, **k: (_ for _ in ()).throw(OSError("disk full")))
    assert cli_main(["fit", str(src), "--nodes", "10", "--out", str(out), "--plot", str(png)]) == 2
    assert out.read_text() == "old\n" and not png.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.csv", "nodes.csv"]
    assert "disk full" in capsys.readouterr().err


# --- task outputs through a symlink (issue 15, class 4) ---------------------------------------------


def test_task_output_through_a_symlinked_subfolder_is_refused(tmp_path):
    np.save(tmp_path / "demo3.npy", CURVE3)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "sub").symlink_to(elsewhere)
    d = base_task()
    d["outputs"] = {"nodes": "sub/nodes.csv", "figure": False, "summary": False}
    (tmp_path / "task.toml").write_text(to_toml(d))
    with pytest.raises(TaskError, match=r"^outputs\.nodes: sub/nodes\.csv leads out of the output folder"):
        Task.from_file(tmp_path / "task.toml").run(out)
    assert list(elsewhere.iterdir()) == [] and sorted(p.name for p in out.iterdir()) == ["sub"]


def test_task_output_that_is_a_symlink_is_refused(tmp_path):
    np.save(tmp_path / "demo3.npy", CURVE3)
    victim = tmp_path / "victim.csv"
    victim.write_text("mine\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "nodes.csv").symlink_to(victim)
    d = base_task()
    d["outputs"] = {"figure": False, "summary": False}
    (tmp_path / "task.toml").write_text(to_toml(d))
    with pytest.raises(TaskError, match=r"^outputs\.nodes: .*(leads out of the output folder|is a symlink)"):
        Task.from_file(tmp_path / "task.toml").run(out)
    assert victim.read_text() == "mine\n"


def test_task_output_folder_may_itself_be_a_symlink(tmp_path):
    np.save(tmp_path / "demo3.npy", CURVE3)
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    d = base_task()
    d["outputs"] = {"figure": False, "summary": False, "nodes": "sub/n.csv"}
    (tmp_path / "task.toml").write_text(to_toml(d))
    Task.from_file(tmp_path / "task.toml").run(tmp_path / "link")
    assert (real / "sub" / "n.csv").exists()


# --- exit codes, the same for every subcommand (issue 15, class 8) ----------------------------------

EXIT_CASES = [
    ("no subcommand", [], 2),
    ("unknown subcommand", ["frobnicate"], 2),
    ("fit without input", ["fit"], 2),
    ("fit with a non-integer --nodes", ["fit", "lasa:Angle", "--nodes", "ten"], 2),
    ("fit unknown option", ["fit", "lasa:Angle", "--nodez", "3"], 2),
    ("fit missing file", ["fit", "{d}/missing.csv"], 2),
    ("fit unknown extension", ["fit", "{d}/demo.xyz"], 2),
    ("fit folder as input", ["fit", "{d}"], 2),
    ("fit unknown LASA shape", ["fit", "lasa:Nope"], 2),
    ("fit --demos garbage", ["fit", "{d}/demo.csv", "--demos", "a,b"], 2),
    ("fit --max-iter 0", ["fit", "{d}/demo.csv", "--max-iter", "0"], 2),
    ("execute missing file", ["execute", "{d}/missing.h5"], 2),
    ("execute garbage recording", ["execute", "{d}/demo.xyz"], 2),
    ("execute bad --via", ["execute", "{d}/demo.xyz", "--via", "1,2"], 2),
    ("execute velocity scale 0", ["execute", "{d}/demo.xyz", "--velocity-scale", "0"], 2),
    ("execute bad --timing", ["execute", "{d}/demo.xyz", "--timing", "fast"], 2),
    ("run missing task", ["run", "{d}/missing.toml"], 2),
    ("run task that is a folder", ["run", "{d}"], 2),
    ("check missing task", ["check", "{d}/missing.toml"], 2),
    ("check garbage task", ["check", "{d}/demo.xyz"], 2),
    ("demo unknown shape", ["demo", "--out", "{d}/o", "--shapes", "Nope", "--quiet"], 2),
    ("help", ["--help"], 0),
    ("fit help", ["fit", "--help"], 0),
]


@pytest.mark.parametrize("case_id, argv, code", EXIT_CASES, ids=[c[0] for c in EXIT_CASES])
def test_cli_exit_codes(tmp_path, capsys, case_id, argv, code):
    _demo_csv(tmp_path)
    (tmp_path / "demo.xyz").write_bytes(b"\x00garbage")
    assert cli_main([a.format(d=tmp_path) for a in argv]) == code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code == 2 and argv and argv[0] in ("run", "check", "fit", "execute", "demo") and "--help" not in argv:
        assert err.strip().splitlines()[-1].startswith(("elmap-cvx: error: ", "elmap-cvx "))


def test_cli_internal_error_is_exit_1_with_a_hint(monkeypatch, capsys):
    import elmap_cvx.cli.fit_command as cli

    monkeypatch.setattr(cli, "fit", lambda *a, **k: (_ for _ in ()).throw(TypeError("a bug")))
    assert cli_main(["fit", "lasa:Angle", "--demos", "0"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("elmap-cvx: internal error: TypeError: a bug") and "--debug" in err and "report" in err
    assert "\n" not in err


def test_cli_debug_shows_the_traceback_and_keeps_the_exit_status(monkeypatch, capsys):
    import elmap_cvx.cli.fit_command as cli

    monkeypatch.setattr(cli, "fit", lambda *a, **k: (_ for _ in ()).throw(TypeError("a bug")))
    assert cli_main(["--debug", "fit", "lasa:Angle"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "TypeError: a bug" in err and "internal error" in err
    assert cli_main(["fit", "lasa:NoSuchShape", "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "NoSuchShape" in err


def test_cli_debug_in_a_subprocess_prints_a_traceback():
    r = subprocess.run(
        [sys.executable, "-m", "elmap_cvx.cli", "fit", "lasa:Nope", "--debug"], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" in r.stderr and "Nope" in r.stderr


def test_tasks_module_entry_point_has_the_same_codes(tmp_path, capsys):
    from elmap_cvx.tasks import main as tasks_main

    assert tasks_main(["check", str(tmp_path / "missing.toml")]) == 2
    assert tasks_main([]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_check_reports_a_solver_setting_typo(tmp_path, capsys):
    np.save(tmp_path / "demo3.npy", CURVE3)
    d = base_task()
    d["solver"] = {"name": "cvxpy:CLARABEL", "options": {"settings": {"max_iterr": 5}}}
    d["constraints"] = [{"type": "via-point", "node": 0, "position": [0.3, -0.3, 0.3]}]
    (tmp_path / "t.toml").write_text(to_toml(d))
    assert cli_main(["check", str(tmp_path / "t.toml")]) == 2
    err = capsys.readouterr().err
    assert "solver.options" in err and "did you mean 'max_iter'" in err and "Traceback" not in err


def test_issue15_catalogue_size():
    """At least 200 malformed-input cases over the API, files, the CLI and task files."""
    n = (
        len(CASES)
        + len(NO_CONIC_SOLVER)
        + 2 * len(FILE_CASES)
        + len(BAD_CONTENTS)
        + len(API_CASES)
        + len(CLI_OUTPUT_CASES)
        + len(EXECUTE_OUTPUT_CASES)
        + len(EXIT_CASES)
        + 3
        + len(NO_WRITE_KWARGS)
    )
    assert n >= 200, n
