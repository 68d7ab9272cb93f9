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
from elmap_cvx.tasks import (ConstraintConflict, DataError, MissingFileError, RobotError, RobotModelError,
                             SolverUnavailable, SolverUnsupported, TaskError, TaskFileError, UnreachableError,
                             to_toml)

# a UR5e-reachable 3-D curve [m] and a 2-D one
S = np.linspace(0.0, 1.0, 200)
CURVE3 = np.column_stack([0.30 + 0.20 * S, -0.30 + 0.10 * np.sin(3 * S), 0.30 - 0.10 * S ** 2])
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
    Case("whitespace-only task file", _raw("\n   \n# only a comment\n"), TaskError, "demonstrations",
         r"required table is missing"),
    Case("invalid TOML", _raw("[map]\nlam = = 0.1\n"), TaskFileError, "task.toml", r"is not valid TOML"),
    Case("not UTF-8", _raw("\udcff"), TaskFileError, "task.toml", r"not UTF-8"),
    Case("unknown top-level key", _set("maps", n_nodes=10), TaskError, "maps",
         r'unknown key; did you mean "map"\?'),
    Case("unknown key in [map]", _set("map", lamda=0.1), TaskError, "map.lamda",
         r'unknown key; did you mean "lam"\?'),
    Case("unknown key in [robot]", _robot(velocity=0.5), TaskError, "robot.velocity", r"unknown key"),
    Case("name with a path separator", lambda d, r: d.update(name="a/b"), TaskError, "name",
         r"must not contain path separators"),
    Case("missing [demonstrations]", lambda d, r: d.pop("demonstrations"), TaskError, "demonstrations",
         r"required key is missing"),
    # --- map settings
    Case("lambda as a string", _set("map", lam="0.1"), TaskError, "map.lam",
         r'^map\.lam: must be a non-negative number, got "0\.1"$'),
    Case("negative mu", _set("map", mu=-1.0), TaskError, "map.mu", r"must be a non-negative number, got -1\.0"),
    Case("n_nodes as a float", _set("map", n_nodes=30.0), TaskError, "map.n_nodes",
         r"must be an integer >= 2, got 30\.0"),
    Case("n_nodes as a boolean", _set("map", n_nodes=True), TaskError, "map.n_nodes", r"got true"),
    Case("n_nodes above M", _set("map", n_nodes=500), TaskError, "map.n_nodes",
         r"500 nodes exceed the number of data points M = 200"),
    Case("per-edge lambda of the wrong length", _set("map", lam=[0.1, 0.2]), TaskError, "map.lam",
         r"one value per edge \(N - 1 = 29"),
    Case("unknown init", _set("map", init="random"), TaskError, "map.init", r'must be one of "distance"'),
    Case("curvature weights on a straight line",
         _data("line.npy", lambda p: np.save(p, np.column_stack([S, 2 * S, 0 * S + 0.3]))),
         TaskError, "map.weights", r"all weights are zero"),
    # --- demonstration files
    Case("missing data file", _set("demonstrations", files=["nowhere.h5"]), MissingFileError,
         "demonstrations.files[0]", r"no such file: .*nowhere\.h5"),
    Case("unknown LASA shape", _set("demonstrations", files=["lasa:Circle"]), DataError, "demonstrations.files[0]",
         r"unknown LASA shape 'Circle'; valid shapes: Angle"),
    Case("files given as a string", _set("demonstrations", files="demo3.npy"), TaskError,
         "demonstrations.files", r'must be an array of paths.*write files = \["demo3\.npy"\]'),
    Case("empty data file", _data("empty.csv", lambda p: p.write_text("")), DataError,
         "demonstrations.files[0]", r"empty file"),
    Case("csv with a header only (zero-length demo)", _data("hdr.csv", lambda p: p.write_text("x,y,z\n")),
         DataError, "demonstrations.files[0]", r"has a header but no samples"),
    Case("zero-length npy (0, 3)", _data("zero.npy", lambda p: np.save(p, np.zeros((0, 3)))), DataError,
         "demonstrations.files[0]", r"is empty \(shape \(0, 3\)\)"),
    Case("demo of 2 samples", _data("two.npy", lambda p: np.save(p, CURVE3[:2])), DataError,
         "demonstrations.files[0]", r"needs at least 3 samples, got T=2"),
    Case("wrong array shape (4-D)", _data("four.npy", lambda p: np.save(p, np.zeros((2, 3, 4, 5)))), DataError,
         "demonstrations.files[0]", r"expected an array of shape \(T, d\) or \(m, T, d\)"),
    Case("wrong array shape (1-D)", _data("one.npy", lambda p: np.save(p, S)), DataError,
         "demonstrations.files[0]", r"expected an array of shape \(T, d\)"),
    Case("NaN in the middle of a demo (npy)", _data("nan.npy", _nan_in_middle), DataError,
         "demonstrations.files[0]", r"NaN or inf \(first at sample 50\)"),
    Case("NaN in the middle of a demo (csv)", _data("nan.csv", _csv_with_nan), DataError,
         "demonstrations.files[0]", r"line 11 \(sample 9\), column 2: non-finite value 'nan'"),
    Case("demo that does not move", _data("still.npy", lambda p: np.save(p, np.ones((50, 3)))), DataError,
         "demonstrations.files[0]", r"does not move \(all 50 samples coincide\)"),
    Case("corrupt HDF5 file", _data("bad.h5", lambda p: p.write_bytes(b"\x00garbage" * 10)), DataError,
         "demonstrations.files[0]", r"not a readable HDF5 file"),
    Case("format that does not match the file", _set("demonstrations", format="ur5e"), DataError,
         "demonstrations.files[0]", r'format "ur5e" needs a \.h5 or \.hdf5 file'),
    Case("unknown format", _set("demonstrations", format="matlab"), TaskError, "demonstrations.format",
         r'must be one of "auto"'),
    Case("writing_kind on a non-writing file", _set("demonstrations", writing_kind="smoothed"), TaskError,
         "demonstrations.writing_kind", r"applies to writing \.h5 files only"),
    Case("demos index out of range", _set("demonstrations", demos=[0, 3]), TaskError,
         "demonstrations.demos[1]", r"index 3 is out of range: the files hold 1 demonstration"),
    Case("mixed dimensions", lambda d, r: (np.save(r / "demo2.npy", CURVE2),
                                          d["demonstrations"].update(files=["demo3.npy", "demo2.npy"]))[-1],
         DataError, "demonstrations", r"different dimensions \(files\[1\] has d = 2, files\[0\] has d = 3\)"),
    # --- constraints
    Case("[constraints] written as a table", lambda d, r: d.update(constraints={"type": "box"}), TaskError,
         "constraints", r"write \[\[constraints\]\]"),
    Case("unknown constraint type", _constraints({"type": "sphere"}), TaskError, "constraints[0].type",
         r'must be one of "via-point", "presses", "box", "half-space", "tube", got "sphere"'),
    Case("via-point at node N", _constraints({**VIA0, "node": 30}), TaskError, "constraints[0].node",
         r"node 30 is out of range for a map of 30 nodes \(valid: 0\.\.29"),
    Case("via-point with 2 coordinates in 3-D data", _constraints({**VIA0, "position": [0.3, -0.3]}), TaskError,
         "constraints[0].position", r"has 2 coordinates but the data is 3-D"),
    Case("via-point phase above 1", _constraints({"type": "via-point", "position": "end", "phase": 1.5}),
         TaskError, "constraints[0].phase", r"must be a number in \[0, 1\], got 1\.5"),
    Case("via-point with node and phase", _constraints({**VIA0, "phase": 0.5}), TaskError,
         "constraints[0].phase", r"give node or phase, not both"),
    Case("via-point position as a string", _constraints({**VIA0, "position": "middle"}), TaskError,
         "constraints[0].position", r'must be one of "start", "end"'),
    Case("soft via-point with a radius", _constraints({**VIA0, "soft": True, "radius": 0.01}), TaskError,
         "constraints[0].radius", r"a soft via-point has no radius"),
    Case("weight on a hard via-point", _constraints({**VIA0, "weight": 5.0}), TaskError,
         "constraints[0].weight", r"applies to soft constraints only"),
    Case("soft box", _constraints({"type": "box", "lower": [0, 0, 0], "upper": [1, 1, 1], "soft": True}),
         TaskError, "constraints[0].soft", r"a box is always a hard constraint"),
    Case("two via-points pin one node to different places",
         _constraints({**VIA0, "node": 5}, {**VIA0, "node": 5, "position": [0.4, -0.3, 0.3]}),
         ConstraintConflict, "constraints[1]",
         r"conflicts with constraints\[0\]: two via-points pin node 5 to different positions"),
    Case("via-point outside a box",
         _constraints({"type": "box", "lower": [0.0, -1.0, 0.0], "upper": [0.25, 1.0, 1.0]}, VIA0),
         ConstraintConflict, "constraints[1]", r"conflicts with constraints\[0\]: via-point on node 0 lies outside "
                                               r"the box"),
    Case("via-point below a table half-space",
         _constraints(VIA0, {"type": "half-space", "normal": [0, 0, -1], "offset": -0.35}),
         ConstraintConflict, "constraints[1]", r"conflicts with constraints\[0\]: via-point on node 0 lies outside "
                                               r"the half-space"),
    Case("empty box (lower > upper)", _constraints({"type": "box", "lower": [0, 1, 0], "upper": [1, 0, 1]}),
         ConstraintConflict, "constraints[0]", r"lower > upper in coordinate 1 \(1 > 0\)"),
    Case("box and half-space that do not intersect (found by the solver set-up)",
         _constraints({"type": "box", "lower": [-1, -1, 0.0], "upper": [1, 1, 0.1]},
                      {"type": "half-space", "normal": [0, 0, -1], "offset": -0.2}),
         ConstraintConflict, "constraints[1]", r"conflicts with constraints\[0\]: the bounds and half-spaces on "
                                               r"node 0 do not intersect"),
    Case("box with too few entries", _constraints({"type": "box", "lower": [0, 0], "upper": [1, 1]}), TaskError,
         "constraints[0].lower", r"has 2 entries but the data is 3-D"),
    Case("box node out of range", _constraints({"type": "box", "lower": [-1, -1, -1], "upper": [1, 1, 1],
                                                "nodes": [3, 200]}),
         TaskError, "constraints[0].nodes[1]", r"node 200 is out of range"),
    Case("node slice that selects nothing",
         _constraints({"type": "box", "lower": [-1, -1, -1], "upper": [1, 1, 1], "nodes": "40:50"}), TaskError,
         "constraints[0].nodes", r'the slice "40:50" selects no node of a map of 30 nodes'),
    Case("half-space with a zero normal", _constraints({"type": "half-space", "normal": [0, 0, 0], "offset": 1}),
         TaskError, "constraints[0].normal", r"must not be the zero vector"),
    Case("tube reference file missing", _constraints({"type": "tube", "reference": "ref.csv", "radius": 0.01}),
         MissingFileError, "constraints[0].reference", r"no such file: .*ref\.csv"),
    Case("tube reference of another dimension",
         _both(lambda d, r: np.save(r / "ref2.npy", CURVE2),
               _constraints({"type": "tube", "reference": "ref2.npy", "radius": 0.01})),
         TaskError, "constraints[0].reference", r"the reference is 2-D but the data is 3-D"),
    Case("tube with zero radius", _constraints({"type": "tube", "reference": "demonstration", "radius": 0}),
         TaskError, "constraints[0].radius", r"must be a positive number, got 0"),
    Case("presses: none stand out", _constraints({"type": "presses", "prominence": 0.5}), TaskError,
         "constraints[0]", r"no presses found: no local minimum of z"),
    Case("presses: axis beyond the data",
         _both(_data("d2.npy", lambda p: np.save(p, CURVE2)), _constraints({"type": "presses", "axis": "z"})),
         TaskError, "constraints[0].axis", r"axis 2 does not exist in 2-D data"),
    Case("more nearest-node via-points than nodes",
         _both(_set("map", n_nodes=2), _constraints(*[{"type": "via-point", "position": list(CURVE3[k])}
                                                       for k in (0, 50, 100)])),
         TaskError, "constraints[2]", r"more via-points than the 2 nodes of the map"),
    # --- solver
    Case("unknown solver", _set("solver", name="gurobi"), SolverUnavailable, "solver.name",
         r"unknown solver 'gurobi'; available: "),
    Case("solver that cannot enforce a box", _both(_set("solver", name="kkt"),
                                                  _constraints({"type": "box", "lower": [-1, -1, -1],
                                                                "upper": [1, 1, 1]})),
         SolverUnsupported, "solver.name", r"solver 'kkt' cannot enforce Box\(.*\) as a hard constraint.*"
                                           r"\[constraints\[0\]\].*active-set"),
    Case("QP solver given a tube", _both(_set("solver", name="osqp"),
                                         _constraints({"type": "tube", "reference": "demonstration",
                                                       "radius": 0.01})),
         SolverUnsupported, "solver.name", r"solver 'osqp' cannot enforce Tube\(.*\[constraints\[0\]\]"),
    Case("active-set with a tilted half-space", _both(_set("solver", name="active-set"),
                                                      _constraints({"type": "half-space", "normal": [0, 1, 1],
                                                                    "offset": 5.0})),
         SolverUnsupported, "solver.name", r"handles only axis-aligned half-spaces.*\[constraints\[0\]\]"),
    Case("unknown solver option", _set("solver", name="kkt", options={"tolerance": 1e-9}), TaskError,
         "solver.options.tolerance", r"not accepted by solver 'kkt' \(accepted: none\)"),
    Case("solver options with name = auto", _set("solver", options={"max_active_set_iter": 5}), TaskError,
         "solver.options", r"need an explicit solver\.name"),
    Case("solver given as a string", lambda d, r: d.update(solver="kkt"), TaskError, "solver",
         r'must be a table; write \[solver\] name = "kkt"'),
    # --- robot
    Case("robot on 2-D data", _both(_data("d2.npy", lambda p: np.save(p, CURVE2)), _robot()), TaskError, "robot",
         r"the robot step needs 3-D task-space data.*the demonstrations are 2-D"),
    Case("URDF file missing", _robot(model="urdf", urdf="nowhere.urdf"), MissingFileError, "robot.urdf",
         r"no such URDF file"),
    Case("URDF without the named tool frame", lambda d, r: _urdf(_ur5e_urdf(), tool_frame="tool1")(d, r),
         RobotModelError, "robot.tool_frame", r"tool_frame 'tool1' is not a frame of the model \(frames: .*tool0"),
    Case("URDF without the named base frame", lambda d, r: _urdf(_ur5e_urdf(), base_frame="world")(d, r),
         RobotModelError, "robot.base_frame", r"base_frame 'world' is not a frame of the model"),
    Case("URDF that is not XML", _urdf("this is not a robot"), RobotModelError, "robot.urdf",
         r"not a valid URDF"),
    Case("frames given for the built-in UR5e", _robot(tool_frame="flange"), TaskError, "robot.tool_frame",
         r'applies to model = "urdf" only'),
    Case("seed of the wrong length", _robot(q_seed=[0.0, 0.0, 0.0]), TaskError, "robot.q_seed",
         r"has 3 entries but the model has 6 joints"),
    Case("seed outside the joint limits", _robot(q_seed=[0.0, 0.0, 4.0, 0.0, 0.0, 0.0]), TaskError, "robot.q_seed",
         r"joint 2 \(elbow_joint\) = 4 rad lies outside its limits"),
    Case("seed from a demonstration without joint angles", _robot(q_seed="demonstration"), TaskError,
         "robot.q_seed", r"has no recorded joint angles"),
    Case("Slerp without recorded quaternions", _robot(orientation="slerp"), TaskError, "robot.orientation",
         r'"slerp" needs recorded quaternions'),
    Case("fixed orientation without a quaternion", _robot(orientation="fixed"), TaskError,
         "robot.quaternion_xyzw", r'required with orientation = "fixed"'),
    Case("zero quaternion", _robot(orientation="fixed", quaternion_xyzw=[0, 0, 0, 0]), TaskError,
         "robot.quaternion_xyzw", r"must not be the zero quaternion"),
    Case("velocity scale above 1", _robot(velocity_scale=1.5), TaskError, "robot.velocity_scale",
         r"must be a number in \(0, 1\], got 1\.5"),
    Case("zero acceleration scale", _robot(acceleration_scale=0), TaskError, "robot.acceleration_scale",
         r"must be a number in \(0, 1\], got 0"),
    Case("via-point the arm cannot reach", _both(_robot(), _constraints({**VIA0, "position": [2.0, 0.0, 0.5]})),
         UnreachableError, "constraints[0].position", r"\[2\.0, 0\.0, 0\.5\] m is 2\.\d+ m from the arm's first "
                                                      r"joint, beyond its reach"),
    Case("demonstration the arm cannot reach (found by IK while running)",
         _both(_data("far.npy", lambda p: np.save(p, CURVE3 + [2.0, 0.0, 0.0])), _robot()),
         UnreachableError, "robot", r"IK: node 0: target position .* beyond the arm's reach"),
    # --- outputs
    Case("trajectory without a robot step", _set("outputs", trajectory="traj.csv"), TaskError, "outputs.trajectory",
         r"needs the robot step"),
    Case("output with a wrong extension", _set("outputs", nodes="nodes.txt"), TaskError, "outputs.nodes",
         r'must end in \.csv or \.npy, got "nodes\.txt"'),
    Case("output outside the output folder", _set("outputs", figure="../fit.png"), TaskError, "outputs.figure",
         r"must be a file name inside the output folder"),
    Case("two outputs to one file", _set("outputs", figure="x.png", summary="x.png"), TaskError, "outputs.summary",
         r'writes to "x\.png" like outputs\.figure'),
    Case("output switched on with true", _set("outputs", report=True), TaskError, "outputs.report",
         r"must be a file name or false, got true"),
]

NO_CONIC_SOLVER = [
    Case("tube that no installed solver can enforce",
         _constraints({"type": "tube", "reference": "demonstration", "radius": 0.01}),
         SolverUnsupported, "constraints[0]",
         r"no installed M-step solver can enforce Tube\(reference of 200 points, radius=0\.01\)"),
    Case("via-point ball that no installed solver can enforce", _constraints({**VIA0, "radius": 0.01}),
         SolverUnsupported, "constraints[0]",
         r"no installed M-step solver can enforce ViaPoint.*radius=0\.01.*use soft = true"),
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
    d["constraints"] = [{"type": "box", "lower": [-1, -1, 0.0], "upper": [1, 1, 0.1]},
                        {"type": "half-space", "normal": [0, 1, -1], "offset": -2.0}]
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


@pytest.mark.parametrize("init", ["distance", "distance-interpolated", "naive", "douglas-peucker"])
@pytest.mark.parametrize("weights", ["curvature", "uniform", "jerk", "jerk-published"])
def test_duplicate_consecutive_points_are_accepted(tmp_path, init, weights):
    """Repeated samples (a demonstrator who dwells) make zero-length segments; initialisation, weights,
    the fit and every metric of the report must stay finite."""
    np.save(tmp_path / "dup.npy", DUP)
    d = {"name": "dup", "demonstrations": {"files": ["dup.npy"]},
         "map": {"n_nodes": 40, "init": init, "weights": weights},
         "constraints": [{"type": "via-point", "position": "start"}, {"type": "via-point", "position": "end"},
                         {"type": "via-point", "position": list(DUP[150])}],
         "outputs": {"figure": False, "summary": False}}
    result = Task.from_dict(d, tmp_path).run(tmp_path / "out")
    assert np.isfinite(result.nodes).all()
    m = result.metrics
    for key in ("energy_final", "frechet_to_reference", "path_length", "max_constraint_violation"):
        assert m[key] is not None and np.isfinite(m[key]), key
    assert m["max_via_point_residual"] == 0.0
