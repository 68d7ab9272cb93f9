"""Task files: the examples end to end, the schema and its defaults, constraint resolution, solver choice,
outputs (atomic, deterministic), the CLI entry points and the documentation of the schema."""

from __future__ import annotations

import io
import json
import os
import pickle
import re
import stat
from pathlib import Path

import numpy as np
import pytest

from elmap_cvx import solvers
from elmap_cvx.tasks.atomic import AtomicBatch, atomic_open, atomic_path, atomic_write
from elmap_cvx.constraints import Box, HalfSpace, Tube, ViaPoint
from elmap_cvx.tasks import ERROR_TYPES, Task, cli_check, cli_run, main
from elmap_cvx.tasks import ConstraintConflict, TaskError, UnreachableError, to_toml
from elmap_cvx.tasks.schema import (
    MAP_KEYS,
    TOP_KEYS,
    MapSpec,
    OutputsSpec,
    RobotSpec,
    _CONSTRAINT_KEYS,
    _OUTPUT_SUFFIXES,
    _ROBOT_KEYS,
)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
TASKS = sorted(EXAMPLES.glob("*.toml"))
README = EXAMPLES / "README.md"

S = np.linspace(0.0, 1.0, 200)
CURVE3 = np.column_stack([0.30 + 0.20 * S, -0.30 + 0.10 * np.sin(3 * S), 0.30 - 0.10 * S**2])
SEED = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]


def assert_constraints_met(checked, Y: np.ndarray, tol: float = 1e-9) -> None:
    """Check every hard constraint on the nodes directly (not through the library's violation())."""
    N = Y.shape[0]
    scale = 1.0 + float(np.abs(Y).max())
    for obj, key in zip(checked.constraints, checked.constraint_keys):
        if isinstance(obj, ViaPoint):
            if not obj.soft:
                dist = np.linalg.norm(Y[obj.node_index(N)] - obj.position)
                assert dist <= obj.radius + tol * scale, (key, dist)
        elif isinstance(obj, Box):
            idx = obj.node_indices(N)
            assert np.all(Y[idx] >= obj.lower - tol * scale), key
            assert np.all(Y[idx] <= obj.upper + tol * scale), key
        elif isinstance(obj, HalfSpace):
            idx = obj.node_indices(N)
            assert np.all(Y[idx] @ obj.normal <= obj.offset + tol * scale * np.linalg.norm(obj.normal)), key
        elif isinstance(obj, Tube):
            idx = obj.node_indices(N)
            assert np.all(np.linalg.norm(Y[idx] - obj.centres(N)[idx], axis=1) <= obj.radius + tol * scale), key


def read_nodes(path: Path) -> np.ndarray:
    if path.suffix == ".npy":
        return np.load(path)
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


# ----------------------------------------------------------------------------------------------
# the examples
# ----------------------------------------------------------------------------------------------


def test_there_are_examples():
    names = {p.stem for p in TASKS}
    assert {"pressing", "pushing", "writing_box", "rail_reaching"} <= names


@pytest.fixture(scope="module")
def run_example(tmp_path_factory, shared_data):
    """Run an example once per test module into a temporary folder: stem -> (result, output folder)."""
    cache: dict = {}

    def run(stem: str):
        if stem not in cache:
            out = tmp_path_factory.mktemp("examples") / stem
            cache[stem] = (Task.from_file(EXAMPLES / f"{stem}.toml").run(out), out)
        return cache[stem]

    return run


@pytest.mark.parametrize("path", TASKS, ids=[p.stem for p in TASKS])
def test_example_runs(path, run_example):
    """Every examples/*.toml runs into a temporary folder, writes each declared output, meets its constraints."""
    task = Task.from_file(path)
    result, out = run_example(path.stem)
    declared = task.outputs.files()
    assert set(result.files) == set(declared)
    for name, fname in declared.items():
        f = out / fname
        assert f.is_file() and f.stat().st_size > 0, name
    assert not [p for p in out.iterdir() if p.name.startswith(".")], "no temporary files may remain"
    Y = read_nodes(out / declared["nodes"])
    np.testing.assert_array_equal(Y, result.nodes)
    assert_constraints_met(result.checked, Y)
    report = json.loads((out / declared["report"]).read_text())
    assert report["max_constraint_violation"] <= 1e-9
    assert report["converged"] and report["iterations"] >= 1
    assert report["energy_final"] <= report["energy_initial"] or any(
        isinstance(c, (Box, HalfSpace)) for c in result.checked.constraints
    )
    if task.robot is not None:
        from elmap_cvx.robot import JointTrajectory

        traj = JointTrajectory.load(out / declared["trajectory"])
        assert traj.duration > 0 and traj.n_joints == 6
        assert report["robot"]["checks"] == "passed"
        assert report["robot"]["node_position_error"] < 1e-3
        # forward kinematics of the trajectory passes through every hard via-point
        p, _ = result.checked.model.fk_batch(result.plan.ik.q)
        for obj in result.checked.constraints:
            if isinstance(obj, ViaPoint) and not obj.soft:
                assert np.linalg.norm(p[obj.node_index(len(Y))] - obj.position) < 1e-5
    # its expected figure is committed next to it
    assert (EXAMPLES / f"{path.stem}.png").is_file()


def test_pressing_example_numbers(run_example):
    result, _ = run_example("pressing")
    presses = result.metrics["presses"]["constraints[1]"]
    assert presses == [1584, 3038]  # the two deep minima in z of pressing.h5
    vias = [c for c in result.checked.constraints if isinstance(c, ViaPoint)]
    assert len(vias) == 4 and [v.node_index(100) for v in vias][0] == 0 and vias[-1].node_index(100) == 99
    assert result.checked.solver == "kkt"


def test_pushing_example_respects_table_and_box(run_example):
    result, _ = run_example("pushing")
    Y = result.nodes
    assert Y[:, 2].min() >= 0.010 - 1e-12
    assert Y[:, 1].min() >= -0.72 - 1e-12
    assert result.checked.reference.positions[:, 1].min() < -0.72  # the box is active: the demo leaves it
    assert result.checked.solver == "active-set"


def test_writing_example_keeps_the_corners(run_example):
    result, _ = run_example("writing_box")
    corners = np.array([[0.4742, 0.3589], [0.9939, 0.3275], [0.9797, 0.7388]])
    for c in corners:
        assert np.min(np.linalg.norm(result.nodes - c, axis=1)) < 1e-12
    assert len(result.checked.demos) == 5 and result.checked.dim == 2


def test_rail_example_starts_at_the_new_point(run_example):
    result, _ = run_example("rail_reaching")
    np.testing.assert_allclose(result.nodes[0], [0.55, -0.25, 0.38], atol=1e-12)
    assert np.linalg.norm(result.checked.reference.positions[0] - result.nodes[0]) > 0.1


@pytest.mark.parametrize("path", TASKS, ids=[p.stem for p in TASKS])
def test_example_check_is_quick_and_writes_nothing(path, tmp_path, shared_data, monkeypatch):
    monkeypatch.chdir(tmp_path)
    checked = Task.from_file(path).check()
    assert "OK" in checked.summary()
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------------------------
# schema and defaults
# ----------------------------------------------------------------------------------------------


@pytest.fixture
def demo3(tmp_path) -> Path:
    p = tmp_path / "demo.npy"
    np.save(p, CURVE3)
    return p


def test_defaults(demo3):
    task = Task.from_dict({"demonstrations": {"files": [demo3.name]}}, demo3.parent)
    assert task.name == "task"
    assert task.map == MapSpec()
    assert task.map.n_nodes == 100 and task.map.lam == 0.01 and task.map.mu == 0.001
    assert task.map.init == "distance" and task.map.weights == "curvature"
    assert task.solver.name == "auto" and task.solver.options == {}
    assert task.robot is None
    assert task.outputs == OutputsSpec()
    assert task.outputs.files() == {
        "nodes": "nodes.csv",
        "figure": "fit.png",
        "summary": "summary.png",
        "report": "report.json",
    }
    assert task.demonstrations.sources == (str(demo3),)


def test_robot_defaults(demo3):
    task = Task.from_dict({"demonstrations": {"files": [demo3.name]}, "robot": {}}, demo3.parent)
    assert task.robot == RobotSpec()
    assert task.outputs.trajectory == "trajectory.csv" and task.outputs.robot_figure == "robot.png"
    off = Task.from_dict({"demonstrations": {"files": [demo3.name]}, "robot": {"enabled": False}}, demo3.parent)
    assert off.robot is None and off.outputs.trajectory is None


def test_relative_paths_follow_the_task_file(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    (tmp_path / "tasks").mkdir()
    np.save(tmp_path / "data" / "demo.npy", CURVE3)
    (tmp_path / "tasks" / "t.toml").write_text(
        to_toml(
            {"demonstrations": {"files": ["../data/demo.npy"]}, "map": {"n_nodes": 20}, "outputs": {"dir": "results"}}
        )
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    task = Task.from_file("../tasks/t.toml")
    assert task.name == "t"
    assert task.output_dir() == (tmp_path / "tasks" / "results").resolve()
    result = task.run()
    assert (tmp_path / "tasks" / "results" / "nodes.csv").is_file()
    assert result.out_dir == task.output_dir()
    assert list(elsewhere.iterdir()) == []


def test_default_output_folder_is_out_slash_name_in_the_current_folder(demo3, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    task = Task.from_dict({"name": "abc", "demonstrations": {"files": [str(demo3)]}})
    assert task.output_dir() == tmp_path / "out" / "abc"
    assert task.output_dir("x") == Path("x")


@pytest.mark.parametrize(
    "constraints, solver",
    [
        ([], "closed-form"),
        ([{"type": "via-point", "position": "start"}], "kkt"),
        ([{"type": "via-point", "position": "start", "soft": True}], "closed-form"),
        ([{"type": "box", "lower": [-1, -1, 0.25], "upper": [1, 1, 1]}], "active-set"),
        ([{"type": "half-space", "normal": [0, 0, -1], "offset": -0.25}], "active-set"),
        ([{"type": "half-space", "normal": [0, 1, -1], "offset": 0.0}], "osqp"),
    ],
)
def test_auto_solver_is_the_cheapest_that_enforces_everything(demo3, constraints, solver):
    task = Task.from_dict(
        {"demonstrations": {"files": [demo3.name]}, "map": {"n_nodes": 30}, "constraints": constraints}, demo3.parent
    )
    checked = task.check()
    assert checked.solver == solver and checked.solver_auto
    result = task.run(demo3.parent / "out")
    assert_constraints_met(checked, result.nodes, tol=1e-7)


def test_explicit_solver_and_options(demo3):
    task = Task.from_dict(
        {
            "demonstrations": {"files": [demo3.name]},
            "map": {"n_nodes": 30},
            "constraints": [{"type": "box", "lower": [-1, -1, 0.25], "upper": [1, 1, 1]}],
            "solver": {"name": "active-set", "options": {"max_active_set_iter": 20}},
        },
        demo3.parent,
    )
    checked = task.check()
    assert checked.solver == "active-set" and not checked.solver_auto
    result = task.run(demo3.parent / "out")
    assert result.nodes[:, 2].min() >= 0.25 - 1e-12


def test_via_points_by_node_phase_and_nearest_node(demo3):
    X = CURVE3
    task = Task.from_dict(
        {
            "demonstrations": {"files": [demo3.name]},
            "map": {"n_nodes": 41},
            "constraints": [
                {"type": "via-point", "position": "start"},
                {"type": "via-point", "position": list(X[100] + [0, 0, 0.01]), "phase": 0.5},
                {"type": "via-point", "position": list(X[150])},
                {"type": "via-point", "position": list(X[151])},
                {"type": "via-point", "position": "end"},
            ],
        },
        demo3.parent,
    )
    checked = task.check()
    nodes = [c.node_index(41) for c in checked.constraints]
    assert nodes[0] == 0 and nodes[1] == 20 and nodes[4] == 40
    Y0 = checked.initial_nodes
    nearest = int(np.argmin(np.linalg.norm(Y0 - X[150], axis=1)))
    assert nodes[2] == nearest
    assert nodes[3] != nodes[2]  # the next one takes the nearest *free* node
    result = task.run(demo3.parent / "out")
    for c, k in zip(checked.constraints, nodes):
        np.testing.assert_allclose(result.nodes[k], c.position, atol=1e-12)


def test_soft_via_points_are_inserted_as_data(demo3):
    task = Task.from_dict(
        {
            "demonstrations": {"files": [demo3.name]},
            "map": {"n_nodes": 30},
            "constraints": [
                {"type": "via-point", "position": [0.3, -0.28, 0.31], "node": 0, "soft": True, "weight": 1e4}
            ],
        },
        demo3.parent,
    )
    result = task.run(demo3.parent / "out")
    assert result.checked.solver == "closed-form"
    row = result.metrics["constraints"][0]
    assert row["type"] == "soft via-point" and row["violation"] is None and 0 < row["residual"] < 5e-3


def test_presses_found_in_synthetic_data(tmp_path):
    t = np.linspace(0, 1, 400)
    z = 0.3 - 0.1 * np.exp(-(((t - 0.3) / 0.03) ** 2)) - 0.12 * np.exp(-(((t - 0.7) / 0.03) ** 2))
    X = np.column_stack([0.3 + 0.2 * t, -0.3 + 0 * t, z])
    np.save(tmp_path / "press.npy", X)
    task = Task.from_dict(
        {
            "demonstrations": {"files": ["press.npy"]},
            "map": {"n_nodes": 50},
            "constraints": [{"type": "presses", "expect": 2}],
        },
        tmp_path,
    )
    checked = task.check()
    samples = checked.presses["constraints[0]"]
    assert np.allclose(samples, [120, 279], atol=1)
    result = task.run(tmp_path / "out")
    for c in checked.constraints:
        assert np.linalg.norm(result.nodes[c.node_index(50)] - c.position) == 0.0
    assert "press at sample" in checked.constraint_keys[0]


def test_box_on_some_nodes_only(demo3):
    task = Task.from_dict(
        {
            "demonstrations": {"files": [demo3.name]},
            "map": {"n_nodes": 30},
            "constraints": [{"type": "box", "lower": [-1, -1, 0.28], "upper": [1, 1, 1], "nodes": "0:10"}],
        },
        demo3.parent,
    )
    result = task.run(demo3.parent / "out")
    assert result.nodes[:10, 2].min() >= 0.28 - 1e-12
    assert result.nodes[10:, 2].min() < 0.28


_TUBE_SOLVERS = [n for n in solvers.available() if "tubes" in solvers.get(n).supports]


@pytest.mark.skipif(not _TUBE_SOLVERS, reason="no installed M-step solver enforces tubes")
def test_tube_around_a_reference_file(tmp_path):
    np.save(tmp_path / "demo.npy", CURVE3)
    ref = CURVE3 + [0.0, 0.0, 0.005]  # the tube (radius 1 cm) is active on part of the map
    np.savetxt(tmp_path / "ref.csv", ref, delimiter=",", header="x,y,z", comments="")
    task = Task.from_dict(
        {
            "demonstrations": {"files": ["demo.npy"]},
            "map": {"n_nodes": 30},
            "constraints": [{"type": "tube", "reference": "ref.csv", "radius": 0.01}],
        },
        tmp_path,
    )
    checked = task.check()
    assert checked.solver in _TUBE_SOLVERS
    result = task.run(tmp_path / "out")
    assert_constraints_met(checked, result.nodes, tol=1e-6)


def test_robot_step_with_a_urdf_file(tmp_path):
    from elmap_cvx.robot import ur5e_urdf

    np.save(tmp_path / "demo.npy", CURVE3)
    (tmp_path / "arm.urdf").write_text(ur5e_urdf())
    task = Task.from_dict(
        {
            "demonstrations": {"files": ["demo.npy"]},
            "map": {"n_nodes": 30},
            "constraints": [{"type": "via-point", "position": "start"}],
            "robot": {
                "model": "urdf",
                "urdf": "arm.urdf",
                "base_frame": "base",
                "tool_frame": "tool0",
                "q_seed": SEED,
                "orientation": "fixed",
                "quaternion_xyzw": [1, 0, 0, 0],
                "acceleration_limit": [4, 4, 4, 6, 6, 6],
                "velocity_scale": 0.5,
            },
            "outputs": {"trajectory": "traj.npz"},
        },
        tmp_path,
    )
    result = task.run(tmp_path / "out")
    from elmap_cvx.robot import JointTrajectory

    traj = JointTrajectory.load(tmp_path / "out" / "traj.npz")
    assert np.all(np.abs(traj.qd) <= 0.5 * np.pi * 1.01 + 1e-9)
    assert result.metrics["robot"]["checks"] == "passed"


# ----------------------------------------------------------------------------------------------
# outputs: which, formats, determinism, atomicity
# ----------------------------------------------------------------------------------------------


def test_outputs_can_be_chosen(demo3):
    task = Task.from_dict(
        {
            "demonstrations": {"files": [demo3.name]},
            "map": {"n_nodes": 20},
            "outputs": {"nodes": "sub/nodes.npy", "figure": False, "summary": "summary.pdf", "report": False},
        },
        demo3.parent,
    )
    out = demo3.parent / "out"
    result = task.run(out)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == [
        "sub/nodes.npy",
        "summary.pdf",
    ]
    np.testing.assert_array_equal(np.load(out / "sub" / "nodes.npy"), result.nodes)
    assert (out / "summary.pdf").read_bytes()[:4] == b"%PDF"


def test_runs_are_deterministic(demo3):
    d = {
        "demonstrations": {"files": [demo3.name]},
        "map": {"n_nodes": 30},
        "constraints": [
            {"type": "via-point", "position": "start"},
            {"type": "box", "lower": [-1, -1, 0.22], "upper": [1, 1, 1]},
        ],
    }
    a = Task.from_dict(d, demo3.parent).run(demo3.parent / "a")
    b = Task.from_dict(d, demo3.parent).run(demo3.parent / "b")
    for name in ("nodes.csv", "report.json", "summary.png", "fit.png"):
        assert (a.out_dir / name).read_bytes() == (b.out_dir / name).read_bytes(), name


def _temporaries(folder: Path) -> list:
    return [p for p in folder.rglob("*") if p.name.startswith(".") and ".tmp" in p.name]


def test_failure_while_writing_outputs_keeps_every_old_file(tmp_path, monkeypatch):
    """A robot task is run once; the second run fails while writing the trajectory (half of it written):
    every old output must be intact and no temporary file may remain."""
    from elmap_cvx.robot import JointTrajectory

    np.save(tmp_path / "demo.npy", CURVE3)
    d = {
        "demonstrations": {"files": ["demo.npy"]},
        "map": {"n_nodes": 25},
        "robot": {"q_seed": SEED, "orientation": "position-only"},
    }
    out = tmp_path / "out"
    Task.from_dict(d, tmp_path).run(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"nodes.csv", "fit.png", "summary.png", "report.json", "trajectory.csv", "robot.png"}

    def half_then_fail(self, path):
        Path(path).write_text("t,q_a\n0.0,")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(JointTrajectory, "save", half_then_fail)
    d["map"]["n_nodes"] = 26  # different results
    with pytest.raises(TaskError, match=r"^outputs\.dir: cannot write the outputs .*No space left"):
        Task.from_dict(d, tmp_path).run(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _temporaries(out) == []


def test_failure_while_rendering_writes_nothing(demo3, monkeypatch):
    import elmap_cvx.tasks.runner as task_mod

    d = {"demonstrations": {"files": [demo3.name]}, "map": {"n_nodes": 20}}
    out = demo3.parent / "out"
    Task.from_dict(d, demo3.parent).run(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(fobj, *args):
        fobj.write(b"\x89PNG half")
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(task_mod, "_summary_figure", broken)
    d["map"]["n_nodes"] = 21
    with pytest.raises(
        TaskError,
        match=r"^outputs\.summary: the figure could not be drawn \(RuntimeError: "
        r"renderer crashed\); set outputs\.summary = false",
    ):
        Task.from_dict(d, demo3.parent).run(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    fresh = demo3.parent / "fresh"
    with pytest.raises(TaskError):
        Task.from_dict(d, demo3.parent).run(fresh)
    assert not fresh.exists()


def test_one_dimensional_task(tmp_path):
    X = np.sin(np.linspace(0, 3, 120))[:, None]
    np.save(tmp_path / "x.npy", X)
    task = Task.from_dict(
        {
            "demonstrations": {"files": ["x.npy"]},
            "map": {"n_nodes": 20},
            "constraints": [
                {"type": "via-point", "position": [0.5], "node": 3},
                {"type": "box", "lower": [-0.5], "upper": [0.9]},
            ],
            "outputs": {"figure": False},
        },
        tmp_path,
    )
    result = task.run(tmp_path / "out")
    assert (tmp_path / "out" / "summary.png").is_file()
    assert result.nodes[3, 0] == 0.5 and result.nodes.max() <= 0.9 + 1e-12


def test_fit_figure_of_one_dimensional_data_with_via_points(tmp_path):
    import elmap_cvx as em
    from elmap_cvx.plotting import save_reproduction

    X = np.sin(np.linspace(0, 3, 100))[:, None]
    via = em.ViaPoint([0.5], node=3)
    rep = em.fit(X, n_nodes=20, constraints=[via], solver="kkt")
    save_reproduction(str(tmp_path / "fit.png"), [em.Demonstration(X)], rep.nodes, [via])
    assert (tmp_path / "fit.png").stat().st_size > 1000


def test_output_folder_that_is_a_file(demo3):
    (demo3.parent / "taken").write_text("x")
    with pytest.raises(TaskError, match=r"^outputs\.dir: .*taken exists and is not a folder"):
        Task.from_dict({"demonstrations": {"files": [demo3.name]}, "map": {"n_nodes": 20}}, demo3.parent).run(
            demo3.parent / "taken"
        )


# --- atomic.py -----------------------------------------------------------------------------------


def test_atomic_write_creates_and_replaces(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write(p, "one")
    assert p.read_text() == "one"
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~_umask()
    os.chmod(p, 0o600)
    atomic_write(p, b"two")
    assert p.read_bytes() == b"two"
    assert stat.S_IMODE(p.stat().st_mode) == 0o600  # an existing file keeps its mode
    assert _temporaries(tmp_path) == []


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def test_atomic_write_failing_midway_keeps_the_old_file(tmp_path):
    p = tmp_path / "nodes.csv"
    p.write_text("old content\n")
    with pytest.raises(RuntimeError, match="disk gone"):
        with atomic_open(p, "w") as fh:
            fh.write("new content that is only half")
            fh.flush()
            raise RuntimeError("disk gone")
    assert p.read_text() == "old content\n"
    assert _temporaries(tmp_path) == []


def test_atomic_replace_failing_keeps_the_old_file(tmp_path, monkeypatch):
    p = tmp_path / "fig.png"
    p.write_bytes(b"old")

    def no_replace(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "replace", no_replace)
    with pytest.raises(PermissionError):
        atomic_write(p, b"new")
    assert p.read_bytes() == b"old"
    assert _temporaries(tmp_path) == []


def test_atomic_path_keeps_the_extension(tmp_path):
    with atomic_path(tmp_path / "fit.png") as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp.name.startswith(".fit.png.")
        tmp.write_bytes(b"png")
    assert (tmp_path / "fit.png").read_bytes() == b"png"


def test_atomic_batch_all_or_nothing(tmp_path):
    (tmp_path / "a").write_text("old a")
    with pytest.raises(ValueError):
        with AtomicBatch() as batch:
            batch.write(tmp_path / "a", "new a")
            batch.write(tmp_path / "b", "new b")
            raise ValueError("second writer failed")
    assert (tmp_path / "a").read_text() == "old a" and not (tmp_path / "b").exists()
    with AtomicBatch() as batch:
        batch.write(tmp_path / "a", "new a")
        batch.write(tmp_path / "b", "new b")
    assert (tmp_path / "a").read_text() == "new a" and (tmp_path / "b").read_text() == "new b"
    assert _temporaries(tmp_path) == []


def test_atomic_batch_rejects_a_writer_that_wrote_nothing(tmp_path):
    with pytest.raises(FileNotFoundError, match="did not write"):
        with AtomicBatch() as batch:
            os.unlink(batch.path(tmp_path / "x.csv"))
    assert not (tmp_path / "x.csv").exists()


def test_atomic_write_into_a_missing_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        atomic_write(tmp_path / "nope" / "a.txt", "x")


# ----------------------------------------------------------------------------------------------
# errors and the command line
# ----------------------------------------------------------------------------------------------


def test_task_error_message_and_attributes():
    e = TaskError("map.lam", 'must be a non-negative number, got "0.1"')
    assert str(e) == 'map.lam: must be a non-negative number, got "0.1"'
    assert e.key == "map.lam" and isinstance(e, ValueError)
    for err in (e, ConstraintConflict("constraints[1]", "x"), UnreachableError("robot", "far", 3)):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)
    assert pickle.loads(pickle.dumps(UnreachableError("robot", "far", 3))).node == 3


def test_cli_check(tmp_path, demo3, capsys):
    p = tmp_path / "t.toml"
    p.write_text(
        to_toml(
            {
                "demonstrations": {"files": [demo3.name]},
                "map": {"n_nodes": 20},
                "constraints": [{"type": "via-point", "position": "start"}],
            }
        )
    )
    assert cli_check(p) == 0
    out = capsys.readouterr().out
    assert "OK" in out and "solver: kkt (auto)" in out and "hard via-point: 1" in out
    p.write_text(to_toml({"demonstrations": {"files": [demo3.name]}, "map": {"lam": "0.1"}}))
    assert cli_check(p) == 2
    err = capsys.readouterr().err
    assert err == 'elmap-cvx: error: map.lam: must be a non-negative number, got "0.1"\n'


def test_cli_run(tmp_path, demo3, capsys):
    p = tmp_path / "t.toml"
    p.write_text(to_toml({"demonstrations": {"files": [demo3.name]}, "map": {"n_nodes": 20}}))
    assert cli_run(p, tmp_path / "o") == 0
    out = capsys.readouterr().out
    assert "EM iterations" in out and "nodes written to" in out
    assert (tmp_path / "o" / "nodes.csv").is_file()
    assert cli_run(tmp_path / "missing.toml") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("elmap-cvx: error: ") and "no such task file" in err


def test_module_main(tmp_path, demo3, capsys):
    p = tmp_path / "t.toml"
    p.write_text(to_toml({"demonstrations": {"files": [demo3.name]}, "map": {"n_nodes": 20}}))
    assert main(["check", str(p)]) == 0
    assert main(["run", str(p), "--out", str(tmp_path / "m")]) == 0
    assert (tmp_path / "m" / "summary.png").is_file()


def test_cli_streams_can_be_given(tmp_path):
    out, err = io.StringIO(), io.StringIO()
    assert cli_check(tmp_path / "none.toml", stdout=out, stderr=err) == 2
    assert out.getvalue() == "" and "no such task file" in err.getvalue()


def test_to_toml_round_trip():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    d = {
        "name": "x",
        "demonstrations": {"files": ["a.npy"], "demos": [0, 2]},
        "constraints": [{"type": "box", "lower": [-float("inf"), 0.0], "upper": [1.0, 2.0], "nodes": "0:5"}],
        "solver": {"name": "osqp", "options": {"settings": {"eps_abs": 1e-5}}},
        "robot": {"enabled": False},
    }
    assert tomllib.loads(to_toml(d)) == d


# ----------------------------------------------------------------------------------------------
# the documentation stays in step with the schema
# ----------------------------------------------------------------------------------------------


def test_readme_documents_every_key_and_error_type():
    text = README.read_text()
    keys = set(TOP_KEYS) | set(_ROBOT_KEYS) | set(_OUTPUT_SUFFIXES) | {"dir"}
    keys |= {k for ks in _CONSTRAINT_KEYS.values() for k in ks}
    keys |= set(MAP_KEYS) | {"files", "format", "demos", "writing_kind", "reference", "name", "options"}
    missing = sorted(k for k in keys if f"`{k}`" not in text)
    assert not missing, f"keys not documented in examples/README.md: {missing}"
    for cls, _ in ERROR_TYPES:
        assert f"`{cls.__name__}`" in text, cls.__name__


def test_readme_shows_every_example_and_its_figure():
    text = README.read_text()
    for p in TASKS:
        assert f"{p.stem}.toml" in text and f"{p.stem}.png" in text, p.stem
    # the complete task file shown in the README is the committed one
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    assert block == (EXAMPLES / "pressing.toml").read_text()


def test_task_files_take_the_cloud_init_and_the_energy_rule(tmp_path):
    """map.init = "cloud" and map.stop = "energy" reach elmap_cvx.fit (issue 14)."""
    from elmap_cvx.core.initialisation import initial_nodes
    from elmap_cvx.tasks import Task

    rng = np.random.default_rng(0)
    s = rng.permutation(np.linspace(0.0, 1.0, 800))
    cloud = np.c_[np.cos(3 * s), np.sin(3 * s)] + 0.01 * rng.standard_normal((800, 2))
    np.save(tmp_path / "cloud.npy", cloud)
    d = {
        "name": "cloud",
        "demonstrations": {"files": ["cloud.npy"]},
        "map": {"n_nodes": 30, "init": "cloud", "weights": "uniform", "stop": "energy"},
        "outputs": {"figure": False, "summary": False},
    }
    result = Task.from_dict(d, tmp_path).run(tmp_path / "out")
    assert result.reproduction.stop_reason in ("assignment", "energy")
    np.testing.assert_array_equal(result.reproduction.initial_nodes, initial_nodes("cloud", cloud, 30))


def test_map_assignment_monotone_reaches_fit_and_bad_values_are_named(tmp_path):
    """map.assignment = "monotone": every demonstration's points are assigned to nodes in order."""
    from elmap_cvx.tasks import Task
    from elmap_cvx.tasks.errors import TaskError

    t = np.linspace(0.0, 1.0, 300)
    demos = np.stack([np.c_[t, np.sin(6 * t) + 0.05 * k] for k in range(3)])
    np.save(tmp_path / "d.npy", demos)
    d = {
        "name": "m",
        "demonstrations": {"files": ["d.npy"]},
        "map": {"n_nodes": 30, "assignment": "monotone"},
        "outputs": {"figure": False, "summary": False},
    }
    rep = Task.from_dict(d, tmp_path).run(tmp_path / "out").reproduction
    labels = rep.assignment[: 3 * 300].reshape(300, 3)  # G interleaves the demonstrations
    assert np.all(np.diff(labels, axis=0) >= 0)
    d["map"]["assignment"] = "sideways"
    with pytest.raises(TaskError, match=r"map\.assignment"):
        Task.from_dict(d, tmp_path)
    d["map"]["assignment"] = "monotone-shared"  # one assignment for every demonstration
    rep = Task.from_dict(d, tmp_path).run(tmp_path / "out2").reproduction
    labels = rep.assignment[: 3 * 300].reshape(300, 3)
    assert np.all(np.diff(labels, axis=0) >= 0) and np.all(labels == labels[:, :1])
    d["map"].update(assignment="monotone-onto", n_nodes=400)  # 300 samples per demonstration cannot cover 400 nodes
    with pytest.raises(TaskError, match=r"map\.assignment: .* \(300\) as nodes \(map\.n_nodes = 400\)"):
        Task.from_dict(d, tmp_path).check()
