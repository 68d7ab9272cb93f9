"""Tests written for the mutants of the elmap_cvx/constraints/ package (elmap_cvx/constraints.py until 33b3911)
that survived the mutmut run (issue 18, tests/MUTANTS.md): validation messages that name the argument, boundary
cases of the cheap infeasibility check, and the projections of ``make_feasible`` against their closed forms."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.constraints import (
    ConstraintSet,
    InfeasibleConstraints,
    compile_constraints,
    insert_soft,
    published_soft_weight,
)

# ------------------------------------------------------------------------------------------------
# construction: every bad input is rejected with a message that names the argument (case-sensitive)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: em.ViaPoint("ab", node=0), "ViaPoint: position must be a numeric vector, got the string 'ab'"),
        (lambda: em.ViaPoint([1.0, np.inf], node=0), "ViaPoint: position must be a non-empty finite vector"),
        (lambda: em.Box([0.0, np.nan], [1.0, 1.0]), "Box: lower must be a non-empty non-NaN vector"),
        (lambda: em.HalfSpace([0.0, np.inf], 1.0), "HalfSpace: normal must be a non-empty finite vector"),
        (lambda: em.ViaPoint([1, 2]), "ViaPoint: give exactly one of node=k or phase=s"),
        (lambda: em.ViaPoint([1, 2], phase=-0.5), "ViaPoint: phase must be a finite number >= 0"),
        (lambda: em.ViaPoint([1, 2], phase="0.5"), "ViaPoint: phase must be a number"),
        (lambda: em.ViaPoint([1, 2], node=0, radius=-1.0), "ViaPoint: radius must be a finite number >= 0"),
        (lambda: em.ViaPoint([1, 2], node=0, radius=None), "ViaPoint: radius must be a number, got None"),
        (lambda: em.ViaPoint([1, 2], node=0, radius=[1.0]), "ViaPoint: radius must be a number"),
        (
            lambda: em.ViaPoint([1, 2], node=0, weight=3.0),
            "ViaPoint: weight only applies to soft constraints (soft=True)",
        ),
        (lambda: em.ViaPoint([1, 2], node=0, soft=True, weight=0.0), "ViaPoint: weight must be a finite number > 0"),
        (lambda: em.ViaPoint([1, 2], node=0, soft=True, weight=-2.0), "ViaPoint: weight must be a finite number > 0"),
        (lambda: em.ViaPoint([1, 2], node=0, soft=True, radius=1.0), "ViaPoint: a soft via-point has no radius"),
        (lambda: em.Box([0, 0], [1, 1], nodes=[0.5]), "Box: nodes must be None, a slice or a non-empty list"),
        (lambda: em.Box([0, 0], [1, 1], nodes=[[1], [1, 2]]), "Box: nodes must be None, a slice or integer indices"),
        (lambda: em.HalfSpace([0, 0], 1.0), "HalfSpace: normal must not be the zero vector"),
        (lambda: em.HalfSpace([0, 1], np.nan), "HalfSpace: offset must be a finite number"),
        (lambda: em.HalfSpace([0, 1], 1.0, nodes=["a"]), "HalfSpace: nodes must be None"),
        (lambda: em.Tube(np.zeros((5, 2)), 0.0), "Tube: radius must be a finite number > 0"),
    ],
)
def test_bad_input_messages_name_the_argument(make, message):
    with pytest.raises(ValueError) as info:
        make()
    assert str(info.value).startswith(message)


def test_box_with_crossed_bounds_names_the_coordinate():
    with pytest.raises(InfeasibleConstraints, match=r"coordinate 2 \(3 > 2\)"):
        em.Box([0.0, 2.0, 3.0], [1.0, 2.0, 2.0])  # coordinate 1 is flat (2 = 2), not crossed


def test_a_box_may_be_flat_in_a_coordinate():
    box = em.Box([0.0, 2.0], [1.0, 2.0])  # lower == upper: y_2 fixed at 2
    np.testing.assert_array_equal(box.upper, [1.0, 2.0])


def test_constructed_values_are_normalised_read_only_copies():
    v = em.ViaPoint([[1, 2]], node=0, radius=1, soft=False)
    assert v.position.shape == (2,) and v.position.dtype == float and not v.position.flags.writeable
    assert type(v.radius) is float and v.radius == 1.0
    s = em.ViaPoint([1, 2], node=0, soft=True, weight=np.float32(2.0))
    assert type(s.weight) is float and s.weight == 2.0
    h = em.HalfSpace([0, 2], 3, nodes=[1, 2])
    assert type(h.offset) is float and h.offset == 3.0
    for c in (em.Box([0, 0], [1, 1], nodes=[[1, 2]]), h):
        assert isinstance(c.nodes, np.ndarray) and c.nodes.shape == (2,)
        assert not c.nodes.flags.writeable
        np.testing.assert_array_equal(c.nodes, [1, 2])


def test_node_selections_at_their_limits():
    N = 5
    assert em.Box([0], [1], nodes=slice(0, 1)).node_indices(N).tolist() == [0]  # one node is a selection
    assert em.Box([0], [1], nodes=[-N]).node_indices(N).tolist() == [0]  # -N is the first node
    assert em.HalfSpace([1], 1.0, nodes=[-N, N - 1]).node_indices(N).tolist() == [0, N - 1]
    assert em.ViaPoint([0], node=-N).node_index(N) == 0
    with pytest.raises(ValueError, match=r"the slice slice\(5, None, None\) selects no node of a map of 5"):
        em.Box([0], [1], nodes=slice(5, None)).node_indices(N)


@pytest.mark.parametrize(
    "make, label",
    [
        (lambda: em.Box([0], [1], nodes=[7]), "Box([0.0], [1.0], nodes=[7])"),
        (lambda: em.HalfSpace([1], 1.0, nodes=[7]), "HalfSpace([1.0], 1, nodes=[7])"),
    ],
)
def test_out_of_range_nodes_name_the_constraint_and_the_valid_range(make, label):
    with pytest.raises(ValueError) as info:
        make().node_indices(5)
    assert str(info.value) == (
        f"{label}: node 7 is out of range for a map of 5 nodes (valid: 0..4, or negative from the end)"
    )
    with pytest.raises(ValueError, match=r"valid: 0\.\.4, or negative"):
        em.ViaPoint([0], node=5).node_index(5)


def test_tube_centres_of_an_uneven_reference_by_brute_force_arc_length():
    ref = np.array([[0.0, 0.0], [3.0, -4.0], [3.0, -12.0], [-1.0, -9.0]])  # segments 5, 8, 5 (length 18)
    tube = em.Tube(ref, 1.0)
    n = 10
    got = tube.centres(n)
    for i, s in enumerate(np.linspace(0.0, 18.0, n)):  # walk along the polyline to arc length s
        for a, b, length in ((0, 1, 5.0), (1, 2, 8.0), (2, 3, 5.0)):
            if s <= length + 1e-12:
                expected = ref[a] + (s / length) * (ref[b] - ref[a])
                break
            s -= length
        np.testing.assert_allclose(got[i], expected, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# compiled form


def test_kinds_and_the_compiled_lists():
    func = em.CvxpyConstraint(lambda Y: [], name="none")
    cons = [
        em.ViaPoint([9, 9], node=0, soft=True),
        em.ViaPoint([1, 1], node=2, radius=0.5),
        em.ViaPoint([0, 0], node=1),
        em.HalfSpace([0, 1], 5.0),
        em.Tube([[0, 0], [4, 0]], 2.0),
        func,
    ]
    cs = compile_constraints(cons, 5, 2)  # the soft one first: the hard ones after it still count
    assert cs.kinds() == {"pins", "balls", "halfspaces", "tubes", "custom"}
    assert len(cs.balls) == 1 and cs.balls[0][0] == 2 and cs.balls[0][2] == 0.5
    np.testing.assert_array_equal(cs.balls[0][1], [1, 1])
    assert cs.custom == [func]
    assert list(cs.pins) == [1]
    for one, kind in (
        (em.HalfSpace([0, 1], 5.0), "halfspaces"),
        (em.Tube([[0, 0], [4, 0]], 2.0), "tubes"),
        (func, "custom"),
        (em.Box([0, 0], [1, np.inf]), "bounds"),
    ):
        assert compile_constraints([one], 5, 2).kinds() == {kind}
    assert compile_constraints([], 5, 2).kinds() == set()


def test_compile_names_the_wrong_type():
    with pytest.raises(ValueError, match="got str"):
        compile_constraints(["box"], 5, 2)


def test_halfspace_rows_by_brute_force():
    h1 = em.HalfSpace([1.0, 2.0], 3.0, nodes=[0, 4])
    h2 = em.HalfSpace([0.0, -1.0], -0.5, nodes=slice(1, 4))
    cs = compile_constraints([h1, h2], 6, 2)
    nodes, normals, offsets = cs.halfspace_rows()
    rows = [(k, [1.0, 2.0], 3.0) for k in (0, 4)] + [(k, [0.0, -1.0], -0.5) for k in (1, 2, 3)]
    assert nodes.tolist() == [r[0] for r in rows]
    np.testing.assert_array_equal(normals, [r[1] for r in rows])
    np.testing.assert_array_equal(offsets, [r[2] for r in rows])
    assert normals.shape == (5, 2) and offsets.shape == (5,)


def test_pins_merge_within_1e_12_relative_and_conflict_beyond():
    def pins(a, b):
        return compile_constraints([em.ViaPoint(a, node=1), em.ViaPoint(b, node=1)], 4, 2)

    assert list(pins([5.0, 5.0], [5.0, 5.0]).pins) == [1]  # identical pins merge
    assert list(pins([0.0, 0.0], [0.5e-12, 0.0]).pins) == [1]  # within 1e-12 (1 + 0)
    assert list(pins([1000.0, 0.0], [1000.0 + 1e-10, 0.0]).pins) == [1]  # within 1e-12 (1 + 1000)
    for a, b in (([0.0, 0.0], [1.5e-12, 0.0]), ([0.0, 0.0], [1e-9, 0.0]), ([1000.0, 0.0], [1000.001, 0.0])):
        with pytest.raises(InfeasibleConstraints, match="two via-points pin node 1 to different positions"):
            pins(a, b)


# ------------------------------------------------------------------------------------------------
# the cheap infeasibility check at its boundaries


@pytest.mark.parametrize(
    "cons",
    [
        [em.Box([0, 0], [1, 1]), em.Box([1, 0], [2, 1])],  # boxes touch in x = 1
        [em.Box([0, 0], [1, 1]), em.ViaPoint([0.0, 1.0], node=2)],  # pin on the box's faces
        [em.HalfSpace([0.0, 10.0], 10.0), em.ViaPoint([0.0, 1.05], node=2, radius=0.1)],  # |normal| = 10
        [em.HalfSpace([0.0, 1.0], 1.0), em.ViaPoint([0.0, 1.0], node=2)],  # pin on the plane
        [em.Tube([[0, 0], [4, 0]], 1.0), em.ViaPoint([2.0, 1.0], node=2)],  # pin on the tube wall
        [em.Tube([[0, 0], [4, 0]], 1.0), em.ViaPoint([2.0, 1.3], node=2, radius=0.5)],  # ball reaches in
        [em.Box([0, 0], [1, 1]), em.ViaPoint([0.5, -1.0], node=2, radius=1.0)],  # ball touches the box
        [em.ViaPoint([10.0, 0.0], node=2, radius=0.5), em.ViaPoint([10.5, 0.0], node=2, radius=0.5)],
        [em.ViaPoint([0.0, 0.0], node=2, radius=1.0), em.ViaPoint([2.0, 0.0], node=2, radius=1.0)],  # touching
    ],
)
def test_precheck_accepts_constraints_that_just_hold(cons):
    cs = compile_constraints(cons, 5, 2)  # no InfeasibleConstraints
    assert cs.n_nodes == 5


@pytest.mark.parametrize(
    "cons, match",
    [
        (
            [em.Box([0, 0], [1, 1], nodes=[3]), em.Box([0, 2], [1, 3], nodes=[3])],
            "the boxes on node 3 do not intersect",
        ),
        ([em.Box([0, 0], [1, 1]), em.ViaPoint([0.0, -1e-6], node=2)], "via-point on node 2 lies outside the box"),
        ([em.Box([0, 0], [1, 1]), em.ViaPoint([-1e-6, 0.5], node=2)], "via-point on node 2 lies outside the box"),
        ([em.Box([0, 0], [1, 1]), em.ViaPoint([0.5, -5.0], node=2, radius=1.0)], "ball on node 2 does not meet"),
        ([em.ViaPoint([0.0, 0.0], node=2), em.ViaPoint([5.0, 0.0], node=2, radius=1.0)], "cannot both hold"),
        ([em.ViaPoint([5.0, 0.0], node=2, radius=0.5), em.ViaPoint([0.0, 0.0], node=2)], "cannot both hold"),
        ([em.ViaPoint([0.0, 0.0], node=2, radius=0.5), em.ViaPoint([5.0, 0.0], node=2)], "cannot both hold"),
    ],
)
def test_precheck_rejects_constraints_that_cannot_hold(cons, match):
    with pytest.raises(InfeasibleConstraints, match=match):
        compile_constraints(cons, 5, 2)


def test_precheck_names_the_conflicting_pair_in_the_users_order():
    a = em.ViaPoint([0.0, 0.0], node=2, radius=0.5)
    b = em.ViaPoint([5.0, 0.0], node=2, radius=0.5)
    c = em.ViaPoint([9.0, 9.0], node=4)
    with pytest.raises(InfeasibleConstraints) as info:
        compile_constraints([a, b, c], 5, 2)
    assert str(info.value).endswith(f"{a!r} and {b!r}")


# ------------------------------------------------------------------------------------------------
# make_feasible: each projection against its closed form, and the combinations


def _set(**kw) -> ConstraintSet:
    return ConstraintSet(4, 2, **kw)


def test_make_feasible_projects_on_a_half_space_exactly():
    normal, offset = np.array([3.0, 4.0]), 10.0  # 3x + 4y <= 10, |normal| = 5
    cs = _set(halfspaces=[(np.array([1, 2]), normal, offset)])
    Y = np.array([[9.0, 9.0], [6.0, 8.0], [0.0, 0.0], [-7.0, 1.0]])
    Y0 = Y.copy()
    Z, ok = cs.make_feasible(Y)
    np.testing.assert_array_equal(Y, Y0)  # the input is not modified
    assert ok
    excess = (Y[1] @ normal - offset) / 25.0  # node 1 is outside: 50 - 10 = 40
    np.testing.assert_allclose(Z[1], Y[1] - excess * normal, atol=1e-12)
    assert Z[1] @ normal == pytest.approx(offset, abs=1e-12)
    np.testing.assert_array_equal(Z[[0, 2, 3]], Y[[0, 2, 3]])  # inside or not selected: unchanged


def test_make_feasible_projects_on_a_ball_exactly():
    centre = np.array([1.0, -2.0])
    cs = _set(balls=[(3, centre, 2.0)])
    Y = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [7.0, 6.0]])  # 10 from the centre
    Z, ok = cs.make_feasible(Y)
    assert ok
    np.testing.assert_allclose(Z[3], centre + 0.2 * (Y[3] - centre), atol=1e-12)
    inside = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.5, -1.0]])
    np.testing.assert_array_equal(cs.make_feasible(inside)[0], inside)


def test_make_feasible_projects_on_a_tube_exactly():
    centres = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    cs = _set(tubes=[(np.array([0, 1, 2]), centres, 0.5)])
    Y = np.array([[0.0, 3.0], [1.0, 0.2], [-2.0, -4.0], [9.0, 9.0]])
    Z, ok = cs.make_feasible(Y)
    assert ok
    np.testing.assert_allclose(Z[0], [0.0, 0.5], atol=1e-12)
    np.testing.assert_array_equal(Z[1], Y[1])
    np.testing.assert_allclose(
        Z[2], centres[2] + 0.5 * (Y[2] - centres[2]) / np.linalg.norm(Y[2] - centres[2]), atol=1e-12
    )
    np.testing.assert_array_equal(Z[3], Y[3])


def test_make_feasible_alternates_with_the_box_until_both_hold():
    # box 0 <= y <= 1 and the half-space y <= x - 1 (normal (-1, 1)): projecting (0.2, 0.5) on the
    # half-space alone leaves the box (y < 0), so it takes several sweeps of both projections
    lower = np.full((4, 2), -np.inf)
    upper = np.full((4, 2), np.inf)
    lower[:, 1], upper[:, 1] = 0.0, 1.0
    upper[:, 0] = 1.2
    cs = _set(lower=lower, upper=upper, halfspaces=[(np.arange(4), np.array([-1.0, 1.0]), -1.0)])
    Y = np.array([[0.2, 0.5], [1.0, 0.9], [1.1, 0.05], [-3.0, 3.0]])  # node 1 is pushed past x = 1.2
    Z, ok = cs.make_feasible(Y)
    assert ok
    assert np.all(Z[:, 1] >= -1e-9) and np.all(Z[:, 1] <= 1.0 + 1e-9) and np.all(Z[:, 0] <= 1.2 + 1e-9)
    assert np.all(Z[:, 1] - Z[:, 0] <= -1.0 + 1e-9)


def test_make_feasible_of_an_integer_input_and_of_far_coordinates():
    cs = _set(balls=[(0, np.array([0.0, 0.0]), 0.5)])
    Z, ok = cs.make_feasible(np.array([[3, 4], [1, 1], [2, 2], [3, 3]]))
    assert ok and Z.dtype == float
    np.testing.assert_allclose(Z[0], [0.3, 0.4], atol=1e-12)
    far = np.array([1e6, -2e6])
    cs = _set(balls=[(0, far, 0.3)], halfspaces=[(np.array([1]), np.array([1.0, 1.0]), -1e6 + 0.1)])
    Y = np.tile(far, (4, 1)) + np.array([[0.7, 0.9], [0.5, 0.5], [0.0, 0.0], [0.0, 0.0]])
    Z, ok = cs.make_feasible(Y)
    assert ok and cs.violation(Z) <= 1e-9 * (1 + 2e6)


def test_make_feasible_reports_what_it_cannot_reach():
    # the same node in a ball round (5, 0) and the half-space x <= 0: no point is in both
    cs = _set(balls=[(1, np.array([5.0, 0.0]), 1.0)], halfspaces=[(np.array([1]), np.array([1.0, 0.0]), 0.0)])
    Z, ok = cs.make_feasible(np.zeros((4, 2)))
    assert not ok
    custom = _set(custom=[em.CvxpyConstraint(lambda Y: [])])
    assert custom.make_feasible(np.zeros((4, 2)))[1] is False


def test_violation_of_each_kind_by_hand():
    Y = np.array([[0.0, 0.0], [3.0, 4.0], [1.0, 1.0], [2.0, -1.0]])
    ball = _set(balls=[(1, np.array([0.0, 0.0]), 2.0)])
    assert ball.violation(Y) == pytest.approx(3.0)  # |(3, 4)| - 2
    pin_and_ball = _set(pins={0: np.array([0.0, 1.5])}, balls=[(1, np.array([0.0, 0.0]), 4.5)])
    assert pin_and_ball.violation(Y) == pytest.approx(1.5)  # the pin's 1.5 beats the ball's 0.5
    lower = np.full((4, 2), -np.inf)
    lower[3, 1] = 0.5
    assert _set(lower=lower).violation(Y) == pytest.approx(1.5)
    upper = np.full((4, 2), np.inf)
    upper[1, 0] = 2.0
    assert _set(upper=upper).violation(Y) == pytest.approx(1.0)
    half = _set(halfspaces=[(np.array([1, 3]), np.array([0.0, 2.0]), 2.0)])  # 2y <= 2, |normal| = 2
    assert half.violation(Y) == pytest.approx(3.0)  # (8 - 2) / 2
    assert _set().violation(Y) == 0.0


# ------------------------------------------------------------------------------------------------
# soft via-points as data


def test_published_soft_weight_is_m_plus_n_times_d():
    assert published_soft_weight(1000, 1, 2) == 2002.0
    assert published_soft_weight(1000, 3, 3) == 3009.0


def test_insert_soft_resolves_nodes_points_and_weights():
    cons = [
        em.ViaPoint([1.0, 2.0], node=-1, soft=True),
        em.ViaPoint([3.0, 4.0], phase=0.5, soft=True, weight=7.0),
        em.ViaPoint([5.0, 6.0], node=0, soft=True),
    ]
    ins = insert_soft(cons, 11, 1000, 2)
    assert ins.nodes.tolist() == [10, 5, 0] and ins.nodes.dtype.kind == "i"
    np.testing.assert_array_equal(ins.points, [[1, 2], [3, 4], [5, 6]])
    np.testing.assert_array_equal(ins.weights, [(1000 + 1) * 2, 7.0, (1000 + 3) * 2])
    none = insert_soft([], 11, 1000, 3)
    assert none.nodes.shape == (0,) and none.nodes.dtype.kind == "i"
    assert none.points.shape == (0, 3) and none.weights.shape == (0,)


# --- the keep-out regions (Sphere, Capsule, KeepOut): the rerun at 0ecd139 found them tested only by
# test_keepout.py, outside this module's selection


def _nearest_on_segment_by_sampling(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ts = np.linspace(0.0, 1.0, 20001)
    pts = a + ts[:, None] * (b - a)
    return pts[np.argmin(np.linalg.norm(pts - x, axis=1))]


def test_capsule_axis_points_against_sampling_the_segment():
    a, b = np.array([1.0, -2.0]), np.array([4.0, 2.0])
    cap = em.Capsule(a, b, 0.5)
    X = np.array([[-3.0, -5.0], [9.0, 8.0], [2.0, 0.5], [4.0, -2.0], [1.0, -2.0]])  # before a, beyond b, inside
    got = cap.axis_points(X)
    for x, g in zip(X, got):
        np.testing.assert_allclose(g, _nearest_on_segment_by_sampling(x, a, b), atol=5e-4)
    point = em.Capsule([2.0, 3.0, 1.0], [2.0, 3.0, 1.0], 1.0)  # a == b: a ball
    np.testing.assert_array_equal(
        point.axis_points(np.array([[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]])), [[2.0, 3.0, 1.0]] * 2
    )
    np.testing.assert_allclose(point.signed_distance(np.array([[2.0, 3.0, 4.0]])), [2.0])


def test_box_keep_out_clearance_against_a_brute_force_distance():
    box = em.Box(lower=[1.0, 2.0], upper=[4.0, 3.0])
    ko = em.KeepOut(box, margin=0.25)
    rng = np.random.default_rng(4)
    X = rng.uniform(-2.0, 7.0, size=(200, 2))
    for x, c in zip(X, ko.clearance(X)):
        inside = np.all(x >= box.lower) and np.all(x <= box.upper)
        outside_gap = np.linalg.norm(np.maximum(np.maximum(box.lower - x, x - box.upper), 0.0))
        depth = min(np.min(x - box.lower), np.min(box.upper - x))
        want = (-depth if inside else outside_gap) - 0.25
        assert c == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: em.Sphere([np.nan, 0.0], 1.0), "Sphere: centre"),
        (lambda: em.Sphere([0.0, 0.0], 0.0), "Sphere: radius"),
        (lambda: em.Sphere([0.0, 0.0], "1"), "Sphere: radius"),
        (lambda: em.Capsule([np.inf, 0.0], [1.0, 0.0], 1.0), "Capsule: a"),
        (lambda: em.Capsule([0.0, 0.0], [np.nan, 0.0], 1.0), "Capsule: b"),
        (lambda: em.Capsule([0.0, 0.0], [1.0, 0.0, 0.0], 1.0), "Capsule: a and b have different lengths (2 and 3)"),
        (lambda: em.Capsule([0.0, 0.0], [1.0, 0.0], 0.0), "Capsule: radius"),
        (lambda: em.Capsule([0.0, 0.0], [1.0, 0.0], -1.0), "Capsule: radius"),
        (lambda: em.KeepOut(object()), "KeepOut: region must be a Sphere, Capsule or Box, got object"),
        (lambda: em.KeepOut(em.Sphere([0.0, 0.0], 1.0), margin=-0.1), "KeepOut: margin"),
        (lambda: em.KeepOut(em.Box(lower=[0.0, 0.0], upper=[1.0, 1.0], nodes=[2])), "KeepOut: a Box region"),
        (lambda: em.KeepOut(em.Box(lower=[0.0, -np.inf], upper=[1.0, 1.0])), "KeepOut: a Box region"),
        (lambda: em.KeepOut(em.Box(lower=[0.0, 0.0], upper=[1.0, np.inf])), "KeepOut: a Box region"),
        (lambda: em.KeepOut(em.Box(lower=[0.0, 1.0], upper=[1.0, 1.0])), "KeepOut: a Box region"),
    ],
)
def test_bad_keep_out_regions_are_named(make, message):
    with pytest.raises(ValueError) as info:
        make()
    assert str(info.value).startswith(message)


def test_keep_out_regions_store_floats_and_print_six_decimals():
    s = em.Sphere([0.1234567, 1], 2)
    assert type(s.radius) is float and s.centre.dtype == float
    assert repr(s) == "Sphere([0.123457, 1.0], 2)"
    c = em.Capsule([0.1234567, 0], [1, 0.7654321], np.float32(0.5))
    assert type(c.radius) is float
    assert repr(c) == "Capsule([0.123457, 0.0], [1.0, 0.765432], 0.5)"
    ko = em.KeepOut(s, margin=np.int64(1))
    assert type(ko.margin) is float and ko.margin == 1.0
    em.KeepOut(em.Box(lower=[0.0, 0.0], upper=[1.0, 2.0]))  # a bounded box without nodes is accepted


def test_via_point_inside_a_keep_out_region_at_the_tolerance():
    region = em.KeepOut(em.Sphere([1000.0, 0.0], 2.0))
    for inside, refused in ((1e-8, True), (1e-10, False)):  # the tolerance is 1e-12 (1 + |p|) ~ 1e-9 here
        pin = em.ViaPoint(node=3, position=[1000.0, 2.0 - inside])
        if refused:
            with pytest.raises(InfeasibleConstraints) as info:
                compile_constraints([pin, region], 10, 2)
            assert str(info.value) == f"via-point on node 3 lies inside the keep-out region: {pin!r} and {region!r}"
        else:
            compile_constraints([pin, region], 10, 2)
    near_origin = em.KeepOut(em.Sphere([0.0, 0.0], 2.0))
    compile_constraints([em.ViaPoint(node=1, position=[0.0, 2.0 - 1e-12]), near_origin], 10, 2)  # within 3e-12
    with pytest.raises(InfeasibleConstraints):
        compile_constraints([em.ViaPoint(node=1, position=[0.0, 2.0 - 1e-11]), near_origin], 10, 2)
    # a ball via-point that reaches out of the region by part of its radius can hold; one deeper cannot
    compile_constraints([em.ViaPoint(node=2, position=[0.0, 1.7], radius=0.5), near_origin], 10, 2)
    with pytest.raises(InfeasibleConstraints):
        compile_constraints([em.ViaPoint(node=2, position=[0.0, 1.2], radius=0.5), near_origin], 10, 2)
