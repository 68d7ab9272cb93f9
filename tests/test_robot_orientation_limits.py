"""Orientation constraints: the tool pointing down within N degrees (a cone), and a fixed orientation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import elmap_cvx as em
from elmap_cvx import datasets, robot
from elmap_cvx.robot.orientation_limits import OrientationLimitError, ToolAxisCone


def test_projection_is_the_smallest_rotation_into_the_cone():
    rng = np.random.default_rng(3)
    R = Rotation.random(200, random_state=rng).as_matrix()
    cone = ToolAxisCone(15.0)
    P = cone.project(R)
    ang_before, ang_after = cone.angles(R), cone.angles(P)
    inside = ang_before <= 15.0
    np.testing.assert_array_equal(P[inside], R[inside])  # unchanged inside
    np.testing.assert_allclose(ang_after[~inside], 15.0, atol=1e-9)  # onto the boundary
    # the correction turns by exactly the excess angle, about an axis perpendicular to the tool axis
    rel = Rotation.from_matrix(np.einsum("nij,nkj->nik", P, R))
    np.testing.assert_allclose(np.degrees(rel.magnitude())[~inside], ang_before[~inside] - 15.0, atol=1e-7)
    axes = rel.as_rotvec()[~inside]
    tool = (R @ [0, 0, 1.0])[~inside]
    assert np.abs(np.einsum("ij,ij->i", axes, tool)).max() < 1e-9


def test_bad_cones():
    for kw in (dict(max_angle=-1), dict(max_angle=180), dict(max_angle=10, direction=(0, 0, 0)), dict(max_angle=True)):
        with pytest.raises(ValueError):
            ToolAxisCone(**kw)


@pytest.mark.parametrize("deg", [10.0, 45.0])
def test_tool_pointing_down_within_n_degrees_on_a_recording(shared_data, deg):
    """pushing_2 is recorded with the tool 79-88 deg from down; planned within N deg, every sample of the
    path (FK of the samples, an independent measurement) stays within N + 0.5 deg."""
    arm = robot.UR5e()
    demo = datasets.ur5e(shared_data / "ur5e" / "pushing_2.h5")[0]
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01)
    p = robot.plan_demonstration(rep, demo, arm, timing="jerk-limited", orientation_limit=ToolAxisCone(deg))
    tr = p.trajectory
    window = (tr.t >= p.path_start) & (tr.t <= p.path_end + 0.002)
    Rs, P = arm.rotations_batch(tr.q[window])
    down = np.degrees(np.arccos(np.clip(-Rs[:, 2, 2], -1, 1)))
    assert down.max() <= deg + 0.5
    assert p.report.ok and p.report.node_position_error < 1e-3


def test_cone_violation_is_named(shared_data):
    arm = robot.UR5e()
    q0 = np.array([0.3, -1.4, 1.5, -1.7, -1.5, 0.2])
    traj = robot.joint_move(q0, q0 + [0, 0, 0, 0.8, 0, 0], arm)
    ang0 = ToolAxisCone(5.0).angles(arm.pose(q0)[0])[0]
    with pytest.raises(OrientationLimitError, match=r"the tool axis is \d+\.\d+ deg from \[0.0, 0.0, -1.0\] at t = "):
        ToolAxisCone(max(ang0 - 1.0, 0.0)).check(traj, arm)


def test_fixed_orientation_holds_on_every_node(shared_data):
    arm = robot.UR5e()
    demo = datasets.ur5e(shared_data / "ur5e" / "pushing_2.h5")[0]
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01)
    quat = demo.extras["quaternion_xyzw"][0]  # the start orientation, held along the whole path
    p = robot.plan_demonstration(rep, demo, arm, orientation=quat, timing="jerk-limited")
    qw = p.trajectory.state_at(p.trajectory.waypoint_times)[0]
    Rs, _ = arm.rotations_batch(qw)
    err = Rotation.from_matrix(Rs).inv() * Rotation.from_quat(quat)
    assert np.degrees(err.magnitude()).max() < 0.01
