"""elmap_cvx.robot.collision: the UR5e envelope against itself, the table and boxes (Pinocchio + coal)."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import datasets, robot
from elmap_cvx.constraints import HalfSpace
from elmap_cvx.core.keypoints import via_points_at_positions
from elmap_cvx.robot.approach import joint_move
from elmap_cvx.robot.collision import DEFAULT_TABLE_Z, CollisionChecker, CollisionError, Environment, ObstacleBox


@pytest.fixture(scope="module")
def arm():
    return robot.UR5e()


@pytest.fixture(scope="module")
def checker(arm):
    return CollisionChecker(arm)


@pytest.mark.parametrize("name", ["pressing", "pushing_1", "pushing_2", "pushing_3"])
def test_recorded_configurations_are_collision_free(shared_data, checker, name):
    """The real arm did not collide: every recorded joint sample passes the envelope and the default table."""
    demo = datasets.ur5e(shared_data / "ur5e" / f"{name}.h5")[0]
    assert checker.check_configurations(demo.extras["joint_positions"]) is None


def test_pairs_are_non_adjacent_and_environment(checker):
    for a, b in checker.pairs:
        assert a != b
    assert ("upper_arm", "forearm") not in checker.pairs and ("wrist_2", "wrist_3") not in checker.pairs
    assert ("base", "wrist_1") in checker.pairs and ("wrist_3", "table") in checker.pairs
    assert ("base", "table") not in checker.pairs


def test_table_distance_is_the_height_above_the_plane(arm, checker):
    """Independent reference: the wrist_3 cylinder's lowest point, from FK, against the plane."""
    q = np.array([0.3, -1.4, 1.5, -1.7, -1.5, 0.2])
    d = checker.distances(q)[("wrist_3", "table")]
    # the cylinder runs from the wrist_2 joint origin to the wrist_3 joint origin (d6), radius 0.045:
    # its lowest point is the lower end minus the radius times the axis' horizontal part
    import pinocchio as pin

    pin.forwardKinematics(arm.model, arm.data, q)
    a, b = (arm._R_bo @ arm.data.oMi[j].translation + arm._p_bo for j in (5, 6))
    axis = (b - a) / np.linalg.norm(b - a)
    radial = 0.045 * np.sqrt(max(0.0, 1.0 - axis[2] ** 2))
    lowest = min(a[2], b[2]) - radial
    assert d == pytest.approx(lowest - DEFAULT_TABLE_Z, abs=1e-6)


def test_self_collision_case_is_refused(arm, checker):
    """Folding the elbow to 2.9 rad drives the forearm into the base."""
    home = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    folded = np.array([0.0, -1.57, 2.9, 0.0, 0.0, 0.0])
    assert checker.colliding_pair(home) is None
    assert checker.colliding_pair(folded) == ("base", "forearm")
    move = joint_move(home, folded, arm)
    with pytest.raises(
        CollisionError, match=r"collision at t = \d+\.\d+ s.*: (base|shoulder) hits (forearm|wrist_\d)"
    ) as info:
        checker.check_trajectory(move)
    assert set(info.value.bodies) <= set(checker.bodies) and 0 < info.value.time <= move.duration
    k = int(round(info.value.time / 0.002))
    assert checker.colliding_pair(move.q[k]) == info.value.bodies and checker.check_configurations(move.q[:k]) is None


def test_box_obstacle(arm):
    q = np.array([0.3, -1.4, 1.5, -1.7, -1.5, 0.2])
    p = arm.fk(q)[0]
    box = ObstacleBox(p - 0.02, p + 0.02, "fixture")
    cc = CollisionChecker(arm, Environment(table_z=None, boxes=(box,)))
    assert cc.colliding_pair(q)[1] == "fixture"
    away = CollisionChecker(arm, Environment(table_z=None, boxes=(ObstacleBox(p + 0.3, p + 0.4),)))
    assert away.colliding_pair(q) is None
    with pytest.raises(ValueError, match="upper .* must exceed lower"):
        ObstacleBox(p, p - 0.1)


def test_via_point_below_the_table_is_refused_naming_it(shared_data, arm):
    """Issue 13: `execute pressing.h5 --via 0.0,-0.6,-0.25` passed every check; now it is a collision."""
    demo = datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    below = np.array([0.0, -0.6, -0.25])
    vias = via_points_at_positions(demo, below[None], 100, with_ends=True)
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01, constraints=vias, solver="kkt")
    idx = next(i for i, v in enumerate(vias) if np.allclose(v.position, below))
    with pytest.raises(CollisionError, match=rf"caused by via-point {idx} at \[0.0, -0.6, -0.25\] m .* hits table"):
        robot.plan_demonstration(rep, demo, arm, via_points=vias, collision=Environment(), timing="jerk-limited")


def test_table_half_space_in_the_fit_keeps_the_path_above_the_table(shared_data, arm):
    """The same plane, as a hard HalfSpace on the tool path (-z <= -z_min), keeps every node above it."""
    demo = datasets.ur5e(shared_data / "ur5e" / "pushing_1.h5")[0]
    z_table = 0.03  # above the recording's lowest tool height (0.0132 m): the constraint is active
    vias = via_points_at_positions(demo, np.zeros((0, 3)), 100, with_ends=False)
    free = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01)
    held = em.fit(
        demo, n_nodes=100, lam=0.01, mu=0.01, constraints=[HalfSpace([0.0, 0.0, -1.0], -z_table)], solver="active-set"
    )
    assert free.nodes[:, 2].min() < z_table - 5e-3
    assert held.nodes[:, 2].min() >= z_table - 1e-9
    assert vias == []


@pytest.mark.parametrize("name", ["pressing", "pushing_3"])
def test_planned_recordings_pass_the_collision_check(shared_data, arm, name):
    demo = datasets.ur5e(shared_data / "ur5e" / f"{name}.h5")[0]
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01)
    p = robot.plan_demonstration(rep, demo, arm, timing="jerk-limited", collision=Environment())
    assert p.collisions is not None and p.collisions.samples == p.trajectory.n_samples
    assert p.collisions.min_distance > 0
    assert "none in" in p.summary()


def test_a_urdf_with_collision_geometry_is_used():
    from elmap_cvx.robot import RobotModel, ur5e_urdf

    col = (
        '<link name="{n}"><collision><origin xyz="{x}" rpy="0 0 0"/><geometry><sphere radius="0.05"/>'
        "</geometry></collision></link>"
    )
    u = ur5e_urdf()
    for link, xyz in (("forearm_link", "-0.2 0 0"), ("wrist_3_link", "0 0 0"), ("shoulder_link", "0 0 0")):
        u = u.replace(f'<link name="{link}"/>', col.format(n=link, x=xyz))
    arm = RobotModel(u)
    cc = CollisionChecker(arm, Environment(table_z=0.0))
    assert set(cc.bodies) == {"shoulder_link_0", "forearm_link_0", "wrist_3_link_0"}
    q = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    assert cc.colliding_pair(q) is None
    # the wrist sphere (radius 5 cm at the flange) against the table: distance = flange z - 0.05
    p = arm.fk(q)[0]
    assert cc.distances(q)[("wrist_3_link_0", "table")] == pytest.approx(p[2] - 0.05, abs=1e-9)
    with pytest.raises(ValueError, match="no <collision> geometry"):
        CollisionChecker(RobotModel(ur5e_urdf()))
