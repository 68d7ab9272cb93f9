"""Defects a new user met in a first session (the audit of 2026-12-24): README.md, docs/getting-started.md and
examples/README.md followed literally, then every subcommand and ``fit`` with wrong inputs.

Each test failed before its fix: ``execute`` read the recording before it checked ``--nodes``, ``--lam``,
``--mu`` and ``--solver`` and then named fit's arguments instead of its options; it fitted for seconds before
finding a via-point 2 m from the arm; ``fit --energy-tol`` without ``--stop energy`` was ignored; a keep-out
region's own error did not name ``--keep-out``; ``fit(lam=True)`` fitted with lambda = 1; the fit's weight
errors said ``weights: weights:``; the summary line did not say how many coordinates a file was read with;
examples/README.md gave TOPP-RA durations for tasks whose default timing is jerk-limited."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.cli import main

from conftest import wavy_curve

ROOT = Path(__file__).resolve().parents[1]


def _error(capsys) -> str:
    """The one stderr line of a failed command (no traceback)."""
    err = capsys.readouterr().err.strip()
    assert err.startswith("elmap-cvx: error:"), err
    assert "\n" not in err and "Traceback" not in err, err
    return err


# --- elmap-cvx execute: the fit's numbers are checked first, under the options' names ---------------------


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--nodes", "1"], "--nodes"),
        (["--nodes", "-3"], "--nodes"),
        (["--lam", "-1"], "--lam"),
        (["--mu", "nan"], "--mu"),
        (["--solver", "kktt"], "--solver: unknown solver 'kktt' (did you mean 'kkt'?)"),
        (["--via", "0,0,nan"], "--via"),
    ],
)
def test_execute_checks_its_fit_options_before_reading_the_recording(extra, needle, tmp_path, capsys):
    """A typo in an option costs no loading: the error names the option even when the input is missing."""
    assert main(["execute", str(tmp_path / "missing.h5"), *extra]) == 2
    err = _error(capsys)
    assert needle in err
    assert "no such file" not in err


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--payload", "-3"], "--payload must be in [0, 5] kg"),
        (["--payload", "nan"], "--payload must be in [0, 5] kg"),
        (["--tcp", "0,0,0.1,nan,0,0"], "--tcp must be 6 finite numbers"),
    ],
)
def test_execute_checks_the_urscript_options_before_anything_is_computed(extra, needle, tmp_path, capsys):
    """A bad --payload was refused only when the .script was written, after the fit, IK and timing (seconds);
    README: execute checks every output option before it loads or computes anything."""
    argv = ["execute", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "t.script"), *extra]
    assert main(argv) == 2
    err = _error(capsys)
    assert needle in err and "no such file" not in err


def test_execute_on_a_file_that_is_not_a_ur5e_recording_says_what_it_takes(tmp_path, capsys):
    """execute demo.csv said only "not a readable HDF5 file (OSError: Unable to synchronously open file (file
    signature not found))"; a writing .h5 said "no demoN groups"."""
    src = tmp_path / "demo.csv"
    np.savetxt(src, wavy_curve(50, 3), delimiter=",")
    assert main(["execute", str(src)]) == 2
    err = _error(capsys)
    assert str(src) in err and "execute takes a UR5e .h5 recording" in err


def test_execute_nodes_beyond_the_recording_name_the_option(shared_data, capsys):
    assert main(["execute", str(shared_data / "ur5e" / "pressing.h5"), "--nodes", "7000"]) == 2
    err = _error(capsys)
    assert "--nodes" in err and "6121" in err


def test_execute_refuses_a_via_point_beyond_reach_before_fitting(shared_data, tmp_path, capsys):
    """[2, 0, 0.5] m is 2.03 m from the UR5e's first joint (reach 1.04 m): refused before EM, naming the via-point
    and its own distance (the check ``elmap-cvx check`` makes for task files)."""
    from elmap_cvx import robot

    arm = robot.UR5e()
    dist = float(np.linalg.norm(np.array([2.0, 0.0, 0.5]) - arm.first_joint_position()))
    out = tmp_path / "t.csv"
    argv = ["execute", str(shared_data / "ur5e" / "pressing.h5"), "--via", "2,0,0.5", "--out", str(out)]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "EM iterations" not in captured.out  # no fit was run
    err = captured.err.strip()
    assert err.startswith("elmap-cvx: error: --via 0") and "\n" not in err
    assert f"{dist:.3f} m" in err and f"{arm.reach:.3f} m" in err and "reach" in err
    assert not out.exists()


def test_demo_refuses_a_shape_listed_twice(tmp_path, capsys):
    """demo --shapes Angle,Angle fitted and drew Angle twice (fit --demos 0,0 is refused as listed twice)."""
    assert main(["demo", "--shapes", "Angle,Sine,Angle", "--out", str(tmp_path / "d"), "--quiet"]) == 2
    err = _error(capsys)
    assert "--shapes" in err and "'Angle' is listed twice" in err
    assert not (tmp_path / "d").exists()


# --- elmap-cvx fit ---------------------------------------------------------------------------------------


def test_fit_energy_tol_without_stop_energy_is_refused(capsys):
    """--energy-tol only acts with --stop energy (as --acceleration-method only with --accelerate)."""
    assert main(["fit", "lasa:Angle", "--demos", "0", "--energy-tol", "1e-3"]) == 2
    err = _error(capsys)
    assert "--energy-tol" in err and "--stop energy" in err


def test_fit_energy_tol_reaches_fit_with_stop_energy(tmp_path):
    """The refusal above leaves the documented use intact: the nodes equal fit's with the same options."""
    out = tmp_path / "n.npy"
    argv = ["fit", "lasa:Angle", "--demos", "0", "--stop", "energy", "--energy-tol", "1e-3", "--out", str(out)]
    assert main(argv) == 0
    demo = em.datasets.lasa("Angle")[0]
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.001, stop="energy", energy_tol=1e-3)
    np.testing.assert_array_equal(np.load(out), rep.nodes)


@pytest.mark.parametrize(
    "spec, needle",
    [
        ("sphere:-20,20,-1", "radius"),
        ("capsule:0,0,1,1,0", "radius"),
        ("box:1,1,0,0", "lower"),
        ("sphere:-20,20,1,-0.5", "margin"),
    ],
)
def test_fit_keep_out_region_errors_name_the_option(spec, needle, capsys):
    assert main(["fit", "lasa:Angle", "--demos", "0", "--keep-out", spec]) == 2
    err = _error(capsys)
    assert err.startswith(f"elmap-cvx: error: --keep-out {spec!r}: ") and needle in err


@pytest.mark.parametrize("name", ["N.NPY", "N.NPZ", "N.Npz", "n.npy", "n.npz"])
def test_fit_writes_upper_case_extensions_as_their_format(name, tmp_path, capsys):
    """--out N.NPZ printed "nodes written to N.NPZ" and left it empty: numpy appended ".npz" to the temporary file
    (its suffix test is case-sensitive), so the empty temporary was renamed into place and a stray
    ".N.NPZ.xxxx.tmp.NPZ.npz" stayed in the folder. The format check itself takes any case."""
    src = tmp_path / "demo.csv"
    X = wavy_curve(200)
    np.savetxt(src, X, delimiter=",")
    out = tmp_path / "out" / name
    out.parent.mkdir()
    assert main(["fit", str(src), "--nodes", "20", "--out", str(out)]) == 0
    loaded = np.load(out)
    nodes = loaded["nodes"] if name.lower().endswith(".npz") else loaded
    np.testing.assert_array_equal(nodes, em.fit(X, n_nodes=20, lam=0.01, mu=0.001).nodes)
    assert sorted(p.name for p in out.parent.iterdir()) == [name]  # no temporary file left


@pytest.mark.parametrize("d", [1, 4])
def test_fit_says_how_many_coordinates_it_read(d, tmp_path, capsys):
    """A 1- or 4-column file is a d = 1 or d = 4 demonstration (elastic maps take any d); the summary line says
    so, so that a file read with a time column or one coordinate short is not taken for a 2-D fit."""
    src = tmp_path / "demo.csv"
    np.savetxt(src, wavy_curve(200, d), delimiter=",")
    assert main(["fit", str(src), "--nodes", "20", "--weights", "uniform"]) == 0
    assert f"1 demonstration(s) in {d}-D, M=200 points" in capsys.readouterr().out


@pytest.mark.parametrize("where", ["before", "after"])
def test_tasks_module_takes_debug_before_or_after_the_subcommand(where, tmp_path, capsys):
    """``python -m elmap_cvx.tasks check T.toml --debug`` said "unrecognized arguments: --debug", where
    ``elmap-cvx check T.toml --debug`` (README: before or after the subcommand) works."""
    from elmap_cvx.tasks.commands import main as tasks_main

    task = tmp_path / "t.toml"
    task.write_text('[demonstrations]\nfiles = ["lasa:Angle"]\ndemos = [0]\n')
    argv = ["--debug", "check", str(task)] if where == "before" else ["check", str(task), "--debug"]
    assert tasks_main(argv) == 0
    assert ": OK" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["check", "run"])
def test_run_and_check_debug_print_the_traceback(command, tmp_path, capsys):
    """README: "--debug (before or after the subcommand) also prints the Python traceback; the exit status is
    the same". fit and execute did; run and check printed the one line only."""
    task = tmp_path / "t.toml"
    task.write_text('[demonstrations]\nfiles = ["lasa:Angle"]\n\n[map]\nn_nodes = 0\n')
    argv = [command, str(task), "--out", str(tmp_path / "out")] if command == "run" else [command, str(task)]
    assert main([*argv, "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "TaskError" in err
    assert err.strip().splitlines()[-1] == "elmap-cvx: error: map.n_nodes: must be an integer >= 2, got 0"
    assert main(argv) == 2  # without --debug: the one line
    assert capsys.readouterr().err == "elmap-cvx: error: map.n_nodes: must be an integer >= 2, got 0\n"


@pytest.mark.parametrize(
    "first_line, encoding",
    [
        ("t,x,y", "utf-8-sig"),  # Excel's "CSV UTF-8" starts with a byte-order mark
        ('"t","x","y"', "utf-8"),  # quoted names (pandas' quoting=QUOTE_ALL, many spreadsheet exports)
        ("t [s],x,y", "utf-8"),
        ("Time (s);x;y", "utf-8"),
    ],
)
def test_csv_time_column_is_found_in_common_exports(first_line, encoding, tmp_path):
    """The time column was recognised only as a bare t or time: with a byte-order mark, quotes or a unit it was
    read as a coordinate, and the fit ran silently in 3-D on (t, x, y)."""
    X = wavy_curve(50)
    t = np.linspace(0.0, 4.9, 50)
    sep = ";" if ";" in first_line else ","
    rows = "\n".join(sep.join(repr(float(v)) for v in (ti, *xi)) for ti, xi in zip(t, X))
    path = tmp_path / "demo.csv"
    path.write_text(first_line + "\n" + rows + "\n", encoding=encoding)
    (demo,) = em.datasets.load(path)
    np.testing.assert_array_equal(demo.positions, X)
    np.testing.assert_array_equal(demo.times, t)


def test_csv_byte_order_mark_without_a_header_keeps_the_first_sample(tmp_path):
    """With a byte-order mark, a header-less file's first row did not parse as numbers: it became a header and
    the first sample was lost."""
    X = wavy_curve(50)
    path = tmp_path / "demo.csv"
    path.write_text("\n".join(",".join(repr(float(v)) for v in r) for r in X) + "\n", encoding="utf-8-sig")
    (demo,) = em.datasets.load(path)
    np.testing.assert_array_equal(demo.positions, X)


@pytest.mark.parametrize("first_line", ["temperature,x,y", "tx,x,y", "times_x,x,y"])
def test_csv_other_first_names_stay_coordinates(first_line, tmp_path):
    X = wavy_curve(50, 3)
    path = tmp_path / "demo.csv"
    path.write_text(first_line + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in X) + "\n")
    (demo,) = em.datasets.load(path)
    np.testing.assert_array_equal(demo.positions, X)


@pytest.mark.parametrize("d, projection, shown", [(4, "3d", "1-3"), (5, None, "1-2")])
def test_figure_of_a_map_in_more_dimensions_says_which_coordinates_it_shows(d, projection, shown):
    """fit four_col.csv --plot p.png drew coordinates 1-3 of 4 without saying so (the docstring said 1-2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from elmap_cvx.plotting import draw_reproduction

    X = wavy_curve(60, d)
    fig = plt.figure()
    ax = fig.add_subplot(projection=projection)
    draw_reproduction(ax, [em.Demonstration(X)], X[::6], title="demo.csv")
    assert ax.get_title() == f"demo.csv (coordinates {shown} of {d})"
    plt.close(fig)


@pytest.mark.parametrize("stop", ["assignment", "energy"])
def test_task_tol_without_stop_movement_is_refused(stop):
    """map.tol is the node movement of stop = "movement"; with another rule it was accepted and ignored (as
    map.acceleration_method without map.accelerate is refused, and fit's --energy-tol without --stop energy)."""
    from elmap_cvx.tasks import Task, TaskError

    table = {"demonstrations": {"files": ["lasa:Angle"], "demos": [0]}, "map": {"stop": stop, "tol": 1e-3}}
    with pytest.raises(TaskError) as info:
        Task.from_dict(table)
    assert info.value.key == "map.tol" and 'stop = "movement"' in str(info.value)
    table["map"]["stop"] = "movement"
    assert Task.from_dict(table).map.tol == 1e-3


def test_a_transposed_array_gets_a_hint(tmp_path, capsys):
    """A (2, 1000) array said only "needs at least 3 samples, got T=2"; a (3, 1000) one was read as 3 samples in
    1000-D. Both now say that a sample is a row."""
    X = wavy_curve(300)
    with pytest.raises(ValueError, match=r"got T=2 \(shape \(2, 300\): one sample a row; transposed\? pass X\.T\)"):
        em.fit(X.T)
    src = tmp_path / "t.npy"
    np.save(src, wavy_curve(300, 3).T)
    assert main(["fit", str(src)]) == 2
    err = _error(capsys)
    assert "3 samples in 300-D" in err and "one sample a row; transposed?" in err


def test_fit_file_with_mixed_dimensions_names_the_file(tmp_path, capsys):
    src = tmp_path / "m.npz"
    X = wavy_curve(100)
    np.savez(src, a=X, b=np.hstack([X, X[:, :1]]))
    assert main(["fit", str(src)]) == 2
    err = _error(capsys)
    assert err.startswith(f"elmap-cvx: error: {src}: ") and "2-D" in err and "3-D" in err


def test_warnings_of_run_are_one_line_in_the_command_s_words(tmp_path, capsys):
    """elmap-cvx run printed Python's warning format: "/.../robot/pipeline.py:519: SingularityWarning: ..." and
    then the source line "return plan(Y, ori, q_seed, model, ...)". fit printed "elmap-cvx: warning: ..."."""
    import warnings

    s = np.linspace(0.0, 1.0, 200)
    np.save(tmp_path / "demo.npy", np.column_stack([0.30 + 0.20 * s, -0.30 + 0.10 * np.sin(3 * s), 0.30 - 0.10 * s**2]))
    task = tmp_path / "t.toml"
    task.write_text(
        '[demonstrations]\nfiles = ["demo.npy"]\n[map]\nn_nodes = 25\n[robot]\n'
        'q_seed = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]\norientation = "position-only"\n'
    )
    with warnings.catch_warnings():
        warnings.simplefilter("default")  # as outside pytest, which records warnings instead of showing them
        assert main(["run", str(task), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert "elmap-cvx: warning: node 5: the tool Jacobian's smallest singular value is" in err
    assert "pipeline.py" not in err and "return plan(" not in err and "SingularityWarning" not in err


# --- the Python API --------------------------------------------------------------------------------------


def _polyline_distance(p: np.ndarray, Y: np.ndarray) -> float:
    """Distance from the point p to the polyline through the rows of Y (brute force over its segments)."""
    A, B = Y[:-1], Y[1:]
    AB = B - A
    t = np.clip(((p - A) * AB).sum(1) / np.maximum((AB * AB).sum(1), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(A + t[:, None] * AB - p, axis=1).min())


def test_elmap_baseline_samples_visit_every_node_of_its_map():
    """baselines.make("elmap").reproduce() skipped whole stretches of its own map: node phases (mean times of
    their clusters) made non-decreasing by a running maximum have flat runs where a 7-demonstration map goes
    back in time, and interpolating over a flat run jumps from its first node to the one after it (Angle:
    nodes 9 % of the shape's extent off the samples, at any number of samples)."""
    demos = em.datasets.lasa("Angle")
    from elmap_cvx import baselines

    model = baselines.make("elmap").fit(demos)
    extent = np.ptp(np.vstack([d.positions for d in demos]), axis=0).max()
    Y = model.reproduce(n_samples=20000)
    worst = max(_polyline_distance(node, Y) for node in model.nodes_)
    assert worst < 1e-3 * extent, worst / extent
    assert np.all(np.diff(model.phases_) > 0)  # strictly increasing: no node is skipped by the interpolation


def test_elmap_baseline_reproduction_passes_its_hard_via_point():
    """reproduce(via_points=[(0.5, p)]) pins node 50 to p (residual 0), but the samples missed p by 4 mm
    (nodes 45-53 shared phase 0.5)."""
    demos = em.datasets.lasa("Angle")
    from elmap_cvx import baselines

    model = baselines.make("elmap").fit(demos)
    p = np.array([-30.0, 30.0])
    Y = model.reproduce(n_samples=20000, via_points=[(0.5, p)])
    np.testing.assert_array_equal(model.last_reproduction_.nodes[50], p)
    extent = np.ptp(np.vstack([d.positions for d in demos]), axis=0).max()
    assert _polyline_distance(p, Y) < 1e-4 * extent  # a corner cut by one chord of 20000 samples: 0.003 mm


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(lam=True), "lam"),
        (dict(mu=True), "mu"),
        (dict(lam=np.True_), "lam"),
        (dict(mu=np.ones(48, dtype=bool)), "mu"),
    ],
)
def test_fit_refuses_boolean_stiffness(kwargs, name):
    """fit(n_nodes=True) is refused; fit(lam=True) fitted with lambda = 1. Both are refused now."""
    with pytest.raises(ValueError, match=rf"^{name} must be a number or an array of numbers, got a boolean"):
        em.fit(wavy_curve(200), n_nodes=50, **kwargs)


def test_fit_acceleration_options_without_accelerate_are_refused():
    """fit(acceleration_options={"method": "anderson"}) without accelerate=True fitted plain EM and ignored them
    (--acceleration-method without --accelerate, and map.acceleration_method without map.accelerate, are refused)."""
    X = wavy_curve(200)
    with pytest.raises(ValueError, match=r"^acceleration_options: .*accelerate=True"):
        em.fit(X, n_nodes=20, acceleration_options={"method": "anderson"})
    plain = em.fit(X, n_nodes=20)
    np.testing.assert_array_equal(em.fit(X, n_nodes=20, acceleration_options=None).nodes, plain.nodes)
    np.testing.assert_array_equal(em.fit(X, n_nodes=20, acceleration_options={}).nodes, plain.nodes)


def test_fit_weight_errors_name_the_argument_once():
    X = wavy_curve(200)
    with pytest.raises(ValueError) as info:
        em.fit(X, n_nodes=20, weights=np.ones(5))
    assert str(info.value).startswith("weights: array must have shape (M,) = (200,)")
    with pytest.raises(ValueError) as info:
        em.fit(X, n_nodes=20, weights=-np.ones(200))
    assert str(info.value).startswith("weights: weights must be non-negative, got -1.0 at index 0")
    assert "weights: weights: " not in str(info.value)


@pytest.mark.parametrize(
    "value, what",
    [
        (em.ViaPoint([0.0, 0.0], node=0), "ViaPoint"),
        (5, "int"),
        ("via", "str"),
    ],
)
def test_fit_constraints_must_be_a_list(value, what):
    """fit(constraints=ViaPoint(...)) raised Python's "TypeError: 'ViaPoint' object is not iterable" (and a string
    was split into characters); the error now names the argument and the fix."""
    with pytest.raises(ValueError, match=rf"^constraints: expected a list of constraints, got {what} "):
        em.fit(wavy_curve(200), n_nodes=20, constraints=value)


def test_fit_orientation_map_constraints_must_be_a_list():
    from conftest import wavy_curve as curve

    demo = em.Demonstration(curve(200, 3), extras={"quaternion_xyzw": np.tile([0.0, 0.0, 0.0, 1.0], (200, 1))})
    with pytest.raises(ValueError, match=r"^constraints: expected a list of constraints, got ViaPoint "):
        em.fit_orientation_map(demo, n_nodes=20, constraints=em.ViaPoint([0.0, 0.0, 0.0], node=0))


def test_keep_out_with_too_few_nodes_says_so():
    """3 nodes, only the middle one inside a 3 mm disc: the error said "the whole initial map lies in" the
    region, which is false (the detour needs more nodes than the map has)."""
    X = em.datasets.lasa("Angle")[0].positions
    Y0 = em.core.initialisation.initial_nodes("distance", X, 3)
    inside = np.linalg.norm(Y0 - [-25.0, 38.0], axis=1) < 3.0
    assert inside.tolist() == [False, True, False]  # the premise, computed independently of keepout.py
    with pytest.raises(em.KeepOutError) as info:
        em.fit(X, n_nodes=3, constraints=[em.KeepOut(em.Sphere([-25.0, 38.0], 3.0))])
    message = str(info.value)
    assert "lies in" not in message
    assert "has too few nodes (3) to go around: use more nodes" in message
    with pytest.raises(em.KeepOutError, match="the whole initial map lies in"):  # the true case keeps its words
        em.fit(X, n_nodes=3, constraints=[em.KeepOut(em.Sphere([-22.0, 20.0], 60.0))])


@pytest.mark.parametrize("name", ["lam_rot", "mu_rot"])
def test_fit_orientation_map_names_the_rotation_stiffness_it_refuses(name):
    """fit_orientation_map(lam_rot=-1) said "lam must be non-negative": the position stiffness, not the one given."""
    X = wavy_curve(100, 3)
    demo = em.Demonstration(X, extras={"quaternion_xyzw": np.tile([0.0, 0.0, 0.0, 1.0], (100, 1))})
    with pytest.raises(ValueError, match=rf"^{name} must be non-negative, got -1"):
        em.fit_orientation_map(demo, n_nodes=20, **{name: -1.0})


def test_constraints_compare_without_raising():
    """``a == b`` (and so ``a in constraints``) raised 'The truth value of an array ... is ambiguous'."""
    a, b = em.ViaPoint([1.0, 2.0], node=0), em.ViaPoint([1.0, 2.0], node=0)
    assert a == b and a in [b] and hash(a) == hash(b)  # frozen: hashable, as a frozen dataclass promises
    assert em.Box([0, 0], [1, 1]) == em.Box([0, 0], [1, 1])
    assert em.HalfSpace([1, 0], 1.0) != em.HalfSpace([0, 1], 1.0)


# --- a URDF that does not parse ------------------------------------------------------------------------


def test_an_invalid_urdf_is_one_line_without_the_parser_s_own_output(tmp_path, capfd):
    """``execute --urdf garbage.urdf`` printed urdfdom's two lines ("Error:   Error=XML_ERROR_PARSING_TEXT ...
    at line 103 in /project/urdfdom/urdf_parser/src/model.cpp") on the process's stderr before the error;
    the parser's words now go into the one error line."""
    from elmap_cvx.robot.model import RobotModel

    path = tmp_path / "garbage.urdf"
    path.write_text("garbage\n")
    with pytest.raises(ValueError) as info:
        RobotModel.from_urdf(path)
    message = str(info.value)
    assert message.startswith(f"{path}: not a valid URDF (") and "\n" not in message
    assert "XML_ERROR_PARSING_TEXT" in message  # the parser's reason, kept
    assert capfd.readouterr().err == ""


def test_a_valid_urdf_loads_as_before(capfd):
    from elmap_cvx import robot

    arm = robot.RobotModel(robot.UR5e().urdf, source="UR5e")
    assert arm.n_joints == 6 and arm.reach == pytest.approx(robot.UR5e().reach)
    assert capfd.readouterr().err == ""


# --- examples/run_on_ur5e.py ---------------------------------------------------------------------------


def _run_on_ur5e():
    import importlib.util

    spec = importlib.util.spec_from_file_location("run_on_ur5e", ROOT / "examples" / "run_on_ur5e.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("kind", ["missing", "empty", "nodes", "script"])
def test_run_on_ur5e_bad_trajectory_file_is_one_line(kind, tmp_path, capsys):
    """A missing file, an empty one, a nodes.csv of ``fit`` and a URScript export gave Python tracebacks."""
    path = tmp_path / {"missing": "t.npz", "empty": "t.csv", "nodes": "nodes.csv", "script": "t.script"}[kind]
    if kind == "empty":
        path.write_text("")
    elif kind == "nodes":
        path.write_text("x,y\n0,0\n1,1\n")
    elif kind == "script":
        path.write_text("def program():\nend\n")
    assert _run_on_ur5e().main([str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and str(path) in err and "\n" not in err


def test_run_on_ur5e_host_without_ur_rtde_is_one_line(tmp_path, capsys, monkeypatch):
    """--host without the ur_rtde package raised ModuleNotFoundError; it is not a dependency of elmap_cvx."""
    import sys

    from elmap_cvx import robot

    Q = np.array([[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], [0.3, -1.4, 1.5, -1.7, -1.5, 0.2]])
    path = robot.jerk_limited(Q, robot.UR5e()).save(tmp_path / "t.npz")
    monkeypatch.setitem(sys.modules, "rtde_receive", None)  # importing it fails, as without the package
    monkeypatch.setitem(sys.modules, "rtde_control", None)
    assert _run_on_ur5e().main([str(path), "--host", "127.0.0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --host needs the ur_rtde package") and "pip install ur_rtde" in err


# --- examples/README.md: the robot rows give what a run prints ------------------------------------------


def _readme_row(name: str) -> str:
    text = (ROOT / "examples" / "README.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith(f"| [`{name}.toml`]")]
    assert len(rows) == 1, name
    return rows[0]


@pytest.mark.parametrize("name", ["pressing", "pushing", "rail_reaching", "pressing_orientation"])
def test_examples_readme_rows_give_the_run_s_numbers(name, shared_data, tmp_path):
    """The rows said 5.80 s / 4.37 s / 1.09 s, TOPP-RA's durations, for tasks whose default timing became
    jerk-limited (8.35 s / 5.98 s / 1.56 s), and 117 EM iterations where the orientation task takes 123."""
    from elmap_cvx.tasks import Task

    result = Task.from_file(ROOT / "examples" / f"{name}.toml").run(tmp_path / "out")
    m = result.metrics
    row = _readme_row(name)
    assert re.search(rf"\| {m['iterations']} iterations", row), (m["iterations"], row)
    robot = m["robot"]
    assert robot["timing"] == "jerk-limited"
    expected = f"{robot['duration']:.2f} s jerk-limited trajectory (TOPP-RA {robot['toppra_duration']:.2f} s"
    assert expected in row, (expected, row)
