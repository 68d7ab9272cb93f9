"""Keep-out regions as obstacles for the UR5e's links (robot/collision.py, Environment(regions=...))."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import elmap_cvx as em
from elmap_cvx import robot
from elmap_cvx.robot.collision import CollisionChecker, Environment, ObstacleBox

Q = np.array([0.3, -1.4, 1.5, -1.7, -1.5, 0.2])


@pytest.fixture(scope="module")
def arm():
    return robot.UR5e()


def _wrist3_axis(arm, q):
    """The wrist_3 cylinder's end points in the base frame (the wrist_2 and wrist_3 joint origins)."""
    pin.forwardKinematics(arm.model, arm.data, q)
    return [arm._R_bo @ arm.data.oMi[j].translation + arm._p_bo for j in (5, 6)]


def test_sphere_on_the_tool_collides_and_a_far_one_does_not(arm):
    p = arm.fk(Q)[0]
    near = CollisionChecker(arm, Environment(table_z=None, regions=(em.KeepOut(em.Sphere(p, 0.02), 0.005),)))
    assert near.colliding_pair(Q)[1] == "keep-out[0]"
    assert near.inside_obstacle(p) == "keep-out[0]" and near.inside_obstacle(p + 1.0) is None
    far = CollisionChecker(arm, Environment(table_z=None, regions=(em.Sphere(p + [0.0, 0.0, 1.5], 0.02),)))
    assert far.colliding_pair(Q) is None


def test_sphere_distance_matches_the_wrist_cylinder_geometry(arm):
    """Independent reference: a sphere beside the middle of the wrist_3 cylinder, off its axis by D,
    is D - 0.045 - r from it (0.045 m the cylinder's radius)."""
    a, b = _wrist3_axis(arm, Q)
    axis = (b - a) / np.linalg.norm(b - a)
    side = np.cross(axis, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    centre = 0.5 * (a + b) + 0.2 * side
    cc = CollisionChecker(arm, Environment(table_z=None, regions=(em.Sphere(centre, 0.05),)))
    d = cc.distances(Q)[("wrist_3", "keep-out[0]")]
    assert d == pytest.approx(0.2 - 0.045 - 0.05, abs=1e-6)
    # growing the sphere by 1 cm brings every body exactly 1 cm closer (when still apart)
    cc2 = CollisionChecker(arm, Environment(table_z=None, regions=(em.Sphere(centre, 0.06),)))
    d1, d2 = cc.distances(Q), cc2.distances(Q)
    for pair in d1:
        if "keep-out[0]" in pair and d1[pair] > 0.02:
            assert d2[pair] == pytest.approx(d1[pair] - 0.01, abs=1e-6)


def test_box_region_equals_the_obstacle_box_and_capsule_reaches_further(arm):
    p = arm.fk(Q)[0]
    lo, hi = p + [0.1, 0.1, -0.05], p + [0.2, 0.25, 0.05]
    as_region = CollisionChecker(arm, Environment(table_z=None, regions=(em.Box(lo, hi),))).distances(Q)
    as_box = CollisionChecker(arm, Environment(table_z=None, boxes=(ObstacleBox(lo, hi, "keep-out[0]"),))).distances(Q)
    assert as_region.keys() == as_box.keys()
    for pair in as_region:
        assert as_region[pair] == pytest.approx(as_box[pair], abs=1e-9)
    c = 0.5 * (lo + hi)
    sphere = CollisionChecker(arm, Environment(table_z=None, regions=(em.Sphere(c, 0.03),))).distances(Q)
    capsule = CollisionChecker(arm, Environment(table_z=None, regions=(em.Capsule(c, c + [0, 0, 0.3], 0.03),)))
    cap = capsule.distances(Q)
    assert all(cap[k] <= sphere[k] + 1e-9 for k in sphere)  # the capsule contains the sphere
    assert any(cap[k] < sphere[k] - 1e-3 for k in sphere if "keep-out[0]" in k)


def test_regions_must_be_3d(arm):
    with pytest.raises(ValueError, match="3-D"):
        Environment(regions=(em.Sphere([0.0, 0.0], 0.1),))
    with pytest.raises(ValueError, match="3-D"):
        Environment(regions=("sphere",))
