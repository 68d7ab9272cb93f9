"""Constraint objects: validation on construction, compilation for N nodes, cheap infeasibility checks."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints


def test_via_point_resolves_nodes_and_phases():
    assert em.ViaPoint([1, 2], node=-1).node_index(10) == 9
    assert em.ViaPoint([1, 2], phase=0.5).node_index(11) == 5
    assert em.ViaPoint([1, 2], phase=1.0).node_index(100) == 99
    with pytest.raises(ValueError, match="out of range"):
        em.ViaPoint([1, 2], node=10).node_index(10)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: em.ViaPoint([1, np.nan], node=0), "position"),
        (lambda: em.ViaPoint([1, 2]), "exactly one"),
        (lambda: em.ViaPoint([1, 2], node=0, phase=0.5), "exactly one"),
        (lambda: em.ViaPoint([1, 2], phase=1.5), "phase"),
        (lambda: em.ViaPoint([1, 2], node=1.5), "integer"),
        (lambda: em.ViaPoint([1, 2], node=0, radius=-1), "radius"),
        (lambda: em.ViaPoint([1, 2], node=0, weight=3.0), "soft"),
        (lambda: em.ViaPoint([1, 2], node=0, soft=True, radius=1.0), "radius"),
        (lambda: em.Box([0, 0], [1]), "lengths"),
        (lambda: em.Box([0, 2], [1, 1]), "lower > upper"),
        (lambda: em.Box([0, "a"], [1, 1]), "lower"),
        (lambda: em.Box([0, 0], [1, 1], nodes=[]), "nodes"),
        (lambda: em.HalfSpace([0, 0], 1.0), "zero vector"),
        (lambda: em.HalfSpace([0, 1], "1"), "offset"),
        (lambda: em.Tube(np.zeros((1, 2)), 1.0), "reference"),
        (lambda: em.Tube(np.zeros((5, 2)), 0.0), "radius"),
        (lambda: em.CvxpyConstraint(3), "callable"),
    ],
)
def test_bad_constraints_are_rejected_on_construction(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_compile_intersects_boxes_and_merges_pins():
    cons = [
        em.Box([-5, -5], [5, 5]),
        em.Box([-1, -10], [10, 1], nodes=slice(2, 4)),
        em.ViaPoint([0, 0], node=3),
        em.ViaPoint([0, 0], node=3),
        em.ViaPoint([9, 9], node=0, soft=True),
    ]
    cs = compile_constraints(cons, 6, 2)
    np.testing.assert_array_equal(cs.lower[2], [-1, -5])
    np.testing.assert_array_equal(cs.upper[3], [5, 1])
    np.testing.assert_array_equal(cs.lower[0], [-5, -5])
    assert list(cs.pins) == [3]
    assert cs.kinds() == {"pins", "bounds"}
    Y = np.zeros((6, 2))
    assert cs.violation(Y) == 0.0
    Y[2] = [-3.0, 0.0]
    assert cs.violation(Y) == pytest.approx(2.0)


def test_tube_centres_follow_the_reference_by_arc_length():
    ref = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    tube = em.Tube(ref, 1.0)
    np.testing.assert_allclose(tube.centres(5), [[0, 0], [5, 0], [10, 0], [10, 5], [10, 10]])
    cs = compile_constraints([tube], 5, 2)
    assert cs.violation(tube.centres(5) + [0.0, 1.5]) == pytest.approx(0.5)


@pytest.mark.parametrize(
    "cons, match",
    [
        ([em.ViaPoint([0, 0], node=2), em.ViaPoint([1, 0], node=2)], "pin node 2"),
        ([em.ViaPoint([0, 0], node=-1), em.ViaPoint([1, 0], phase=1.0)], "pin node 9"),
        ([em.ViaPoint([6, 0], node=1), em.Box([-5, -5], [5, 5])], "outside the box"),
        ([em.Box([0, 0], [1, 1], nodes=[1]), em.Box([2, 2], [3, 3], nodes=[1, 2])], "do not intersect"),
        ([em.ViaPoint([0, 0], node=4), em.HalfSpace([0, -1], -1.0)], "half-space"),
        ([em.ViaPoint([0, 5], node=4), em.Tube(np.zeros((3, 2)), 1.0)], "tube"),
        ([em.ViaPoint([0, 5], node=4, radius=1.0), em.ViaPoint([0, 0], node=4, radius=1.0)], "both hold"),
        ([em.ViaPoint([0, 5], node=4, radius=1.0), em.Box([-1, -1], [1, 1])], "ball"),
    ],
)
def test_cheap_infeasibility_names_both_constraints(cons, match):
    with pytest.raises(em.InfeasibleConstraints, match=match) as info:
        compile_constraints(cons, 10, 2)
    assert all(repr(c) in str(info.value) for c in cons[:2])


def test_wrong_dimension_type_and_node_range():
    with pytest.raises(ValueError, match="dimension"):
        compile_constraints([em.Box([0, 0, 0], [1, 1, 1])], 10, 2)
    with pytest.raises(ValueError, match="expected ViaPoint"):
        compile_constraints(["box"], 10, 2)
    with pytest.raises(ValueError, match="out of range"):
        compile_constraints([em.HalfSpace([0, 1], 0.0, nodes=[10])], 10, 2)


def test_constraint_arrays_are_copies():
    p = np.array([1.0, 2.0])
    v = em.ViaPoint(p, node=0)
    p[0] = 99.0
    assert v.position[0] == 1.0
    with pytest.raises(ValueError):
        v.position[0] = 5.0


# ------------------------------------------------------------------------------------------------ keep-out


def test_keep_out_regions_signed_distances_against_closed_forms():
    """Sphere: |x - c| - r; capsule: distance to the axis segment - r (a point beyond an end: distance to
    that end); box: outside the Euclidean distance to the clamp, inside minus the depth to the nearest face."""
    s = em.KeepOut(em.Sphere([1.0, 2.0, 0.0], 0.5), margin=0.1)
    np.testing.assert_allclose(s.clearance([[1.0, 2.0, 2.0], [1.0, 2.0, 0.0]]), [2.0 - 0.6, -0.6])
    c = em.KeepOut(em.Capsule([0.0, 0.0], [4.0, 0.0], 1.0))
    np.testing.assert_allclose(c.clearance([[2.0, 3.0], [7.0, 4.0], [2.0, 0.5]]), [2.0, 4.0, -0.5])
    b = em.KeepOut(em.Box([0.0, 0.0], [2.0, 1.0]), margin=0.25)
    np.testing.assert_allclose(
        b.clearance([[3.0, 2.0], [1.0, -0.5], [1.0, 0.75]]), [np.sqrt(2.0) - 0.25, 0.5 - 0.25, -0.25 - 0.25]
    )


def test_keep_out_compiles_as_half_spaces_and_counts_in_the_violation():
    keep = em.KeepOut(em.Sphere([0.0, 0.0], 1.0), margin=0.5)
    cs = compile_constraints([keep, em.ViaPoint([3.0, 0.0], node=0)], 5, 2)
    assert cs.keep_outs == [keep] and cs.halfspaces == [] and cs.kinds() == {"halfspaces", "pins"}
    Y = np.array([[3.0, 0.0], [1.2, 0.0], [0.0, 2.0], [0.0, 3.0], [5.0, 5.0]])
    assert cs.violation(Y) == pytest.approx(0.3)  # node 1: 1.2 from the centre, 1.5 needed
    assert cs.violation(Y, keep_out=False) == 0.0
    Z, ok = cs.make_feasible(Y)  # the convex part only: keep-outs untouched
    assert ok and np.array_equal(Z, Y)


def test_keep_out_reprs_and_read_only_copies():
    centre = np.array([1.0, 2.0])
    s = em.Sphere(centre, 0.5)
    centre[0] = 99.0
    assert s.centre[0] == 1.0
    with pytest.raises(ValueError):
        s.centre[0] = 5.0
    assert repr(em.KeepOut(s, 0.1)) == "KeepOut(Sphere([1.0, 2.0], 0.5), margin=0.1)"
    assert repr(em.Capsule([0, 0], [1, 0], 0.2)) == "Capsule([0.0, 0.0], [1.0, 0.0], 0.2)"
    assert repr(em.KeepOut(em.Box([0, 0], [1, 1]))) == "KeepOut(Box([0.0, 0.0], [1.0, 1.0]), margin=0)"
