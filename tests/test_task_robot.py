"""Task files: the [robot] keys of issue 13 (timing, approach/retreat, guards, collisions)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from elmap_cvx.robot import JointTrajectory
from elmap_cvx.tasks import Task
from elmap_cvx.tasks.errors import ConstraintConflict, RobotError, TaskError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "pushing_table.toml"


def _task(tmp_path: Path, robot_lines: str, constraints: str = "", shared=None) -> Path:
    data = (shared / "ur5e" / "pushing_1.h5").as_posix()
    text = f"""name = "t"
[demonstrations]
files = ["{data}"]
[map]
n_nodes = 100
lam = 0.01
mu = 0.01
[[constraints]]
type = "via-point"
position = "start"
{constraints}
[robot]
{robot_lines}
[outputs]
figure = false
summary = false
robot_figure = false
"""
    p = tmp_path / "t.toml"
    p.write_text(text)
    return p


def test_table_example_keeps_the_map_above_the_table_and_the_arm_clear(shared_data, tmp_path):
    result = Task.from_file(EXAMPLE).run(tmp_path / "out")
    report = json.loads((tmp_path / "out" / "report.json").read_text())["robot"]
    assert result.nodes[:, 2].min() >= 0.03 - 1e-9
    assert report["timing"] == "jerk-limited" and report["checks"] == "passed"
    assert report["toppra_duration"] < report["path_duration"]
    assert report["approach_duration"] > 0 and report["retreat_duration"] > 0
    assert report["collision_clearance"] > 0 and report["jerk_ratio"] <= 1.02
    traj = JointTrajectory.load(tmp_path / "out" / "trajectory.npz")
    home = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
    np.testing.assert_allclose(traj.q[0], home, atol=1e-12)
    np.testing.assert_allclose(traj.q[-1], home, atol=1e-12)
    np.testing.assert_allclose(traj.jerk_limit, 50.0)


def test_without_the_half_space_the_arm_hits_the_table(shared_data, tmp_path):
    p = _task(tmp_path, 'table_z = -0.02\nfrom_joints = "none"', shared=shared_data)
    with pytest.raises(RobotError, match=r"^robot: collision at t = .* hits table"):
        Task.from_file(p).run(tmp_path / "out")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_via_point_below_the_table_is_refused_by_check(shared_data, tmp_path):
    below = """[[constraints]]
type = "via-point"
position = [0.0, -0.6, -0.25]
"""
    p = _task(tmp_path, 'timing = "toppra"', below, shared=shared_data)
    with pytest.raises(
        ConstraintConflict,
        match=r"^constraints\[1\]\.position: \[0.0, -0.6, -0.25\] m lies below "
        r"the table plane z = -0.05 m \(robot.table_z\)",
    ):
        Task.from_file(p).check()
    boxed = _task(
        tmp_path,
        "obstacles = [{ lower = [-0.1, -0.7, -0.3], upper = [0.1, -0.5, 0.0], name = 'bin' }]",
        below.replace("-0.25", "-0.02"),
        shared=shared_data,
    )
    with pytest.raises(ConstraintConflict, match=r"inside obstacle 'bin' \(robot.obstacles\[0\]\)"):
        Task.from_file(boxed).check()


def test_a_collision_near_a_via_point_is_named_by_its_key(shared_data, tmp_path):
    """Above the table plane, but the wrist housing (45 mm) reaches into it: refused while running."""
    low = """[[constraints]]
type = "via-point"
position = [0.0, -0.6, -0.03]
"""
    p = _task(tmp_path, 'timing = "toppra"', low, shared=shared_data)
    with pytest.raises(
        RobotError,
        match=r"^constraints\[1\]: collision at t = .* caused by constraints\[1\] at "
        r"\[0.0, -0.6, -0.03\] m \(node \d+\): \w+ hits table",
    ):
        Task.from_file(p).run(tmp_path / "out")


@pytest.mark.parametrize(
    "line,key,message",
    [
        ("jerk_scale = 1.5", "robot.jerk_scale", r"must be a number in \(0, 1\]"),
        ("velocity_scale = 3.0", "robot.velocity_scale", r"must be a number in \(0, 1\]"),
        ('timing = "fast"', "robot.timing", r'must be one of "jerk-limited", "toppra"'),
        ('timing = "toppra"\njerk_limit = 10.0', "robot.jerk_limit", r'applies to timing = "jerk-limited" only'),
        ('from_joints = "home"', "robot.from_joints", r'must be one of "demonstration", "none"'),
        ('from_joints = "none"\nretreat = true', "robot.retreat", r'moves back to from_joints, which is "none"'),
        ("max_node_step = 0", "robot.max_node_step", r"must be a positive number"),
        ("collision_check = false\ntable_z = 0.0", "robot.table_z", r"needs collision_check = true"),
        ("obstacles = [{ lower = [0, 0, 0], upper = [1, 1] }]", "robot.obstacles[0].upper", r"must have 3 entries"),
        ("obstacles = [{ lower = [0, 0, 0], upper = [1, -1, 1] }]", "robot.obstacles[0].upper", r"must exceed lower"),
        (
            "obstacles = [{ lower = [0, 0, 0], upper = [1, 1, 1], colour = 2 }]",
            "robot.obstacles[0].colour",
            r"unknown key",
        ),
    ],
)
def test_malformed_robot_keys(shared_data, tmp_path, line, key, message):
    p = _task(tmp_path, line, shared=shared_data)
    with pytest.raises(TaskError) as info:
        Task.from_file(p)
    assert str(info.value).startswith(key + ":"), str(info.value)
    assert re.search(message, str(info.value)), str(info.value)


def test_from_joints_with_the_wrong_length(shared_data, tmp_path):
    p = _task(tmp_path, "from_joints = [0.0, 1.0]", shared=shared_data)
    with pytest.raises(TaskError, match=r"^robot.from_joints: has 2 entries but the model has 6 joints"):
        Task.from_file(p).run(tmp_path / "out")


def test_tool_down_within_key(shared_data, tmp_path):
    p = _task(tmp_path, 'tool_down_within = 30.0\nfrom_joints = "none"', shared=shared_data)
    result = Task.from_file(p).run(tmp_path / "out")
    Rs, _ = result.checked.model.rotations_batch(result.plan.trajectory.q)
    assert np.degrees(np.arccos(np.clip(-Rs[:, 2, 2], -1, 1))).max() <= 30.5
    bad = _task(tmp_path, "tool_down_within = 190", shared=shared_data)
    with pytest.raises(TaskError, match=r"^robot.tool_down_within: must be a number in \[0, 180\)"):
        Task.from_file(bad)
