"""Defects a second review of the new-user audit's fixes found (2026-12-24): each test failed before its fix."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from elmap_cvx.cli import main
from elmap_cvx.tasks import Task, TaskError

LASA = {"demonstrations": {"files": ["lasa:Angle"], "demos": [0]}}


def test_map_tol_on_an_orientation_task_does_not_advise_the_refused_movement_rule():
    with pytest.raises(TaskError) as info:
        Task.from_dict({**LASA, "map": {"orientations": True, "tol": 1e-3}})
    message = str(info.value)
    assert "map.tol" in message and "leave tol out" in message
    assert 'set stop = "movement"' not in message
    # without orientations the movement rule is still the advice
    with pytest.raises(TaskError, match='set stop = "movement", or leave tol out'):
        Task.from_dict({**LASA, "map": {"tol": 1e-3}})


def _recording(path, pos_rot_rows: int) -> None:
    T = 20
    with h5py.File(path, "w") as h5:
        g = h5.create_group("demo0")
        g.create_dataset("tf_info/pos_rot_data", data=np.zeros((pos_rot_rows, T)))
        g.create_dataset("time_info/time_data", data=np.vstack([np.arange(T), np.zeros(T)]))


def test_execute_keeps_a_recordings_own_message_without_the_not_a_recording_hint(tmp_path, capsys):
    src = tmp_path / "bad.h5"
    _recording(src, pos_rot_rows=6)  # a UR5e recording whose pose rows are short: a content problem
    assert main(["execute", str(src)]) == 2
    err = capsys.readouterr().err
    assert "tf_info/pos_rot_data must be (7, T), got (6, 20)" in err
    assert "execute takes a UR5e .h5 recording" not in err


def test_execute_still_says_what_it_takes_for_an_hdf5_file_without_demo_groups(tmp_path, capsys):
    src = tmp_path / "other.h5"
    with h5py.File(src, "w") as h5:
        h5.create_dataset("x", data=np.zeros(3))
    assert main(["execute", str(src)]) == 2
    err = capsys.readouterr().err
    assert "no demoN groups" in err and "execute takes a UR5e .h5 recording" in err


@pytest.mark.parametrize("soft", ["no", "False", 0, 1, None, np.array([True])])
def test_via_point_soft_must_be_a_boolean(soft):
    # ViaPoint(soft="no") was truthy, so the via-point became soft (heavy-weight data, met only approximately)
    from elmap_cvx.constraints import ViaPoint

    with pytest.raises(ValueError, match="ViaPoint: soft must be True or False"):
        ViaPoint([0.0, 0.0], node=0, soft=soft)


def test_via_point_soft_accepts_numpy_booleans_as_python_ones():
    from elmap_cvx.constraints import ViaPoint

    via = ViaPoint([0.0, 0.0], node=0, soft=np.bool_(True))
    assert via.soft is True and via == ViaPoint([0.0, 0.0], node=0, soft=True)
    assert ViaPoint([0.0, 0.0], node=0, soft=np.False_).soft is False


def test_beyond_reach_is_the_distance_to_the_first_joint_against_reach_plus_radius():
    # one check for task files (robot_setup) and execute, which had each its own copy
    from elmap_cvx import robot
    from elmap_cvx.robot.guards import beyond_reach

    arm = robot.UR5e()
    centre, reach = arm.first_joint_position(), arm.reach
    out = centre + np.array([reach + 0.1, 0.0, 0.0])
    assert beyond_reach(arm, centre) is None
    assert beyond_reach(arm, centre + np.array([0.0, reach, 0.0])) is None  # on the bound: not refused
    assert beyond_reach(arm, out, radius=0.1) is None  # a ball via-point with a point in reach
    why = beyond_reach(arm, out, radius=0.05)
    assert why == (
        f"{np.round(out, 4).tolist()} m is {reach + 0.1:.3f} m from the arm's first joint, "
        f"beyond its reach of {reach:.3f} m"
    )
