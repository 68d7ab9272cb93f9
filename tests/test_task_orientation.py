"""Task files with orientation elastic maps (issue 17): ``map.orientations = true`` and its keys, the
``tool-axis-within`` and ``orientation-via-point`` constraints, and ``robot.orientation = "map"``.

The data are a synthetic UR5e-format recording (positions, quaternions, joint angles in an HDF5 file
of the layout ``elmap_cvx.datasets.ur5e`` reads). The references are independent of the task code:
the library call ``fit_orientation_map`` with the same arguments (the task must reach it unchanged),
angles recomputed here from the rotation matrices with ``arccos``, quaternions turned into matrices
by SciPy, and the stated invariance that ``estep = "position"`` gives the positions of ``elmap_cvx.fit``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import elmap_cvx as em
from elmap_cvx.constraints import ViaPoint
from elmap_cvx.tasks import ConstraintConflict, SolverUnsupported, Task, TaskError

T = 300
S = np.linspace(0.0, 1.0, T)
POSITIONS = np.column_stack([0.30 + 0.20 * S, -0.30 + 0.10 * np.sin(3 * S), 0.30 - 0.10 * S**2])
# tool z down (180 deg about x), turning about the vertical and tilting by up to 0.3 rad (17 deg)
ROTATIONS = (
    Rotation.from_euler("z", 0.5 * S[:, None])
    * Rotation.from_euler("y", 0.3 * np.sin(3 * S)[:, None])
    * Rotation.from_euler("x", np.pi)
)
QUATS = ROTATIONS.as_quat()
Q_SEED = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
DOWN = [1.0, 0.0, 0.0, 0.0]  # xyzw: 180 deg about x, tool z pointing down


def _write_ur5e(path: Path) -> None:
    import h5py

    with h5py.File(path, "w") as h5:
        g = h5.create_group("demo1")
        g["tf_info/pos_rot_data"] = np.vstack([POSITIONS.T, QUATS.T])
        t = np.linspace(0.0, 3.0, T)
        g["time_info/time_data"] = np.vstack([np.floor(t), np.round((t - np.floor(t)) * 1e9)])
        g["joint_state_info/joint_positions"] = np.tile(np.array(Q_SEED)[:, None], (1, T))


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    _write_ur5e(tmp_path / "demo.h5")
    return tmp_path


def _task(folder: Path, constraints=(), robot=None, **map_keys) -> Task:
    d = {
        "name": "ori",
        "demonstrations": {"files": ["demo.h5"]},
        "map": {"n_nodes": 30, "orientations": True, **map_keys},
        "constraints": list(constraints),
        "outputs": {"figure": False, "summary": False},
    }
    if robot is not None:
        d["robot"] = robot
    return Task.from_dict(d, folder)


VIA_START = {"type": "via-point", "position": "start"}
CONE = {"type": "tool-axis-within", "max_angle": 5.0, "at": [10, 15, 20]}
PIN = {"type": "orientation-via-point", "node": 25, "quaternion_xyzw": DOWN}


def _axis_angles_deg(R: np.ndarray, tool_axis, direction) -> np.ndarray:
    a = R @ (np.asarray(tool_axis) / np.linalg.norm(tool_axis))
    d = np.asarray(direction) / np.linalg.norm(direction)
    return np.degrees(np.arccos(np.clip(a @ d, -1.0, 1.0)))


def test_the_task_fits_an_orientation_map_with_the_library_arguments(folder):
    task = _task(folder, [VIA_START, CONE, PIN], length_scale=0.2, lam_rot=0.05, mu_rot=0.5)
    result = task.run(folder / "out")
    rep = result.reproduction
    assert isinstance(rep, em.OrientationReproduction)
    demo = em.datasets.ur5e(folder / "demo.h5")[0]
    ref = em.fit_orientation_map(
        demo,
        n_nodes=30,
        length_scale=0.2,
        lam_rot=0.05,
        mu_rot=0.5,
        constraints=[ViaPoint(POSITIONS[0], node=0)],
        orientation_constraints=[
            em.ToolAxisWithin(5.0, nodes=[10, 15, 20]),
            em.OrientationViaPoint(np.array(DOWN), node=25),
        ],
        max_iter=1000,
    )
    np.testing.assert_array_equal(rep.nodes, ref.nodes)
    np.testing.assert_array_equal(rep.rotations, ref.rotations)
    written = np.loadtxt(folder / "out" / "nodes.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(written, rep.nodes)


def test_orientation_constraints_hold_on_the_result(folder):
    result = _task(folder, [VIA_START, CONE, PIN]).run(folder / "out")
    R = result.reproduction.rotations
    ang = _axis_angles_deg(R[[10, 15, 20]], (0, 0, 1), (0, 0, -1))
    assert np.all(ang <= 5.0 + 1e-7), ang
    free = _axis_angles_deg(
        _task(folder, [VIA_START]).run(folder / "free").reproduction.rotations[[10, 15, 20]], (0, 0, 1), (0, 0, -1)
    )
    assert free.max() > 6.0, "the cone must be active for this test to mean anything"
    np.testing.assert_allclose(R[25], Rotation.from_quat(DOWN).as_matrix(), atol=1e-12)
    np.testing.assert_array_equal(result.nodes[0], POSITIONS[0])
    rows = {r["key"]: r for r in result.metrics["orientation_map"]["orientation_constraints"]}
    assert rows["constraints[1]"]["nodes"] == [10, 15, 20]
    assert rows["constraints[1]"]["achieved_max_angle_deg"] == pytest.approx(ang.max(), abs=1e-6)
    assert rows["constraints[2]"]["node"] == 25 and rows["constraints[2]"]["angle_error_deg"] < 1e-6
    assert result.metrics["max_constraint_violation"] == 0.0


def test_position_estep_gives_the_positions_of_the_ordinary_fit(folder):
    """estep = "position" is the paper's E-step: the positions are those of elmap_cvx.fit, for any
    orientation stiffness (stated in elmap_cvx/core/orientation_map.py)."""
    a = _task(folder, [VIA_START], estep="position", lam_rot=0.3, mu_rot=3.0).run(folder / "a")
    d = {
        "name": "pos",
        "demonstrations": {"files": ["demo.h5"]},
        "map": {"n_nodes": 30},
        "constraints": [VIA_START],
        "outputs": {"figure": False, "summary": False},
    }
    b = Task.from_dict(d, folder).run(folder / "b")
    np.testing.assert_allclose(a.nodes, b.nodes, atol=1e-10)
    assert a.metrics["map"]["n_nodes"] == 30 and "orientation_map" not in b.metrics


def test_cones_at_the_presses_use_the_press_nodes(folder):
    z = POSITIONS[:, 2].copy()
    pressed = POSITIONS.copy()
    pressed[:, 2] = z - 0.05 * np.exp(-(((S - 0.5) / 0.03) ** 2))  # one press at mid-way
    import h5py

    with h5py.File(folder / "demo.h5", "r+") as h5:
        h5["demo1/tf_info/pos_rot_data"][:3] = pressed.T
    task = _task(
        folder,
        [
            {"type": "presses", "prominence": 0.02, "expect": 1},
            {"type": "tool-axis-within", "max_angle": 2.0, "at": "presses"},
        ],
    )
    checked = task.check()
    node = checked.constraints[0].node_index(30)
    assert checked.orientation_constraints[0].nodes == (node,)
    rep = task.run(folder / "out").reproduction
    assert _axis_angles_deg(rep.rotations[node][None], (0, 0, 1), (0, 0, -1))[0] <= 2.0 + 1e-7


@pytest.mark.parametrize(
    "constraints, error, key, pattern",
    [
        (
            [{"type": "tool-axis-within", "max_angle": 5.0, "at": "presses"}],
            TaskError,
            "constraints[0].at",
            r'"presses" needs a presses constraint',
        ),
        (
            [{"type": "tool-axis-within", "max_angle": 5.0, "at": [3, 30]}],
            TaskError,
            "constraints[0].at[1]",
            r"node 30 is out of range for a map of 30 nodes",
        ),
        (
            [{"type": "orientation-via-point", "node": -31, "quaternion_xyzw": DOWN}],
            TaskError,
            "constraints[0].node",
            r"node -31 is out of range",
        ),
        (
            [PIN, {**PIN, "quaternion_xyzw": [0, 1, 0, 0]}],
            ConstraintConflict,
            "constraints[1]",
            r"conflicts with constraints\[0\]: both fix node 25",
        ),
        (
            [
                {**PIN, "quaternion_xyzw": Rotation.from_euler("y", 0.2).as_quat().tolist()},
                {"type": "tool-axis-within", "max_angle": 5.0, "at": [25]},
            ],
            ConstraintConflict,
            "constraints[1]",
            r"fixes node 25 with the tool axis 168\.5\d* deg from the direction",
        ),
    ],
)
def test_orientation_constraint_errors_name_the_key(folder, constraints, error, key, pattern):
    with pytest.raises(TaskError) as info:
        _task(folder, constraints).check()
    assert type(info.value) is error and info.value.key == key, str(info.value)
    assert re.search(pattern, str(info.value)), str(info.value)
    assert not (folder / "out").exists()


def test_a_named_solver_must_take_the_cone_m_steps(folder):
    d = {
        "name": "ori",
        "demonstrations": {"files": ["demo.h5"]},
        "map": {"n_nodes": 30, "orientations": True},
        "constraints": [VIA_START, CONE],
        "solver": {"name": "kkt"},
    }
    with pytest.raises(SolverUnsupported) as info:
        Task.from_dict(d, folder).check()
    assert info.value.key == "solver.name" and "constraints[1]" in str(info.value)
    d["solver"] = {"name": "osqp"}
    if "osqp" in em.solvers.available():
        Task.from_dict(d, folder).check()


def test_robot_step_follows_the_map_orientations(folder):
    task = _task(
        folder,
        [VIA_START, {"type": "tool-axis-within", "max_angle": 10.0}],
        robot={"orientation": "map", "q_seed": Q_SEED, "from_joints": "none"},
    )
    assert task.check().orientation == "map"
    result = task.run(folder / "out")
    rep, plan = result.reproduction, result.plan
    _, q_fk = result.checked.model.fk_batch(plan.ik.q)  # quaternions xyzw, one per node
    R_fk = Rotation.from_quat(q_fk).as_matrix()
    assert R_fk.shape == rep.rotations.shape
    err = np.degrees([math.acos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)) for a, b in zip(R_fk, rep.rotations)])
    assert err.max() < 1e-3, err.max()
    assert result.metrics["robot"]["orientation"] == "map" and result.metrics["robot"]["checks"] == "passed"
    assert (folder / "out" / "trajectory.csv").is_file()


def test_check_summary_and_readme_name_the_orientation_keys(folder):
    text = _task(folder, [VIA_START, CONE]).check().summary()
    assert "orientations: fitted (length scale 0.1 m/rad" in text and "1 orientation constraint(s)" in text
    readme = (Path(__file__).resolve().parents[1] / "examples" / "README.md").read_text()
    for key in (
        "orientations",
        "length_scale",
        "lam_rot",
        "mu_rot",
        "estep",
        "tool-axis-within",
        "orientation-via-point",
        "max_angle",
        "direction",
        "tool_axis",
        "at",
        "quaternion_xyzw",
    ):
        assert f"`{key}`" in readme or f'`"{key}"`' in readme, key
    assert '`"map"`' in readme


def test_pressing_orientation_example_points_down_at_the_presses(shared_data, tmp_path):
    """examples/pressing_orientation.toml: the tool's +y axis within 3 deg of vertical at both press nodes,
    recomputed from the node rotations, and the IK follows the map's orientations."""
    root = Path(__file__).resolve().parents[1]
    result = Task.from_file(root / "examples" / "pressing_orientation.toml").run(tmp_path / "out")
    rep = result.reproduction
    assert result.metrics["presses"]["constraints[1]"] == [1584, 3038]
    nodes = [
        o.node_index(rep.n_nodes)
        for o, k in zip(result.checked.constraints, result.checked.constraint_keys)
        if "(press" in k
    ]
    assert len(nodes) == 2
    ang = _axis_angles_deg(rep.rotations[nodes], (0, 1, 0), (0, 0, -1))
    assert np.all(ang <= 3.0 + 1e-7), ang
    assert result.metrics["robot"]["orientation"] == "map"
    assert result.metrics["robot"]["node_orientation_error"] < 1e-4
