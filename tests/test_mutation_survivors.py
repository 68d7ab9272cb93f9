"""Tests that fail when the code is wrong (issue 18): one test per hand-made mutation that survived the
suite or was caught only indirectly, each checked against that mutation applied by hand in a scratch
copy of the package (see tests/MUTANTS.md). Each docstring names the mutation it kills.

Every test asserts a property of the code as documented (not the code's own output), so a mutation
that breaks the property fails the test directly, without relying on an end-to-end example.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import solvers
from elmap_cvx.constraints import Box, HalfSpace, InfeasibleConstraints, Tube, ViaPoint, compile_constraints
from elmap_cvx.core.model import ElasticMap
from elmap_cvx.solvers.base import MStepProblem

# ------------------------------------------------------------------------------------------------
# active-set: a positive-normal half-space merged into a tighter box bound


def _pulled_up_mstep(constraints, N=12, target_y=8.0):
    """An M-step whose unconstrained minimiser has every node at y = target_y (data units)."""
    band = ElasticMap.create(N, 0.01, 0.001).stiffness_band()
    v = np.ones(N)
    c = np.column_stack([np.linspace(0.0, 1.0, N), np.full(N, target_y)])  # c = v * g, g at y = 8
    problem = MStepProblem(band, 2, compile_constraints(constraints, N, 2))
    return problem, v, c, np.zeros((N, 2))


def test_active_set_keeps_the_tighter_box_bound_under_a_looser_positive_half_space():
    """Kills: active_set.py ``upper[nodes, k] = np.minimum(upper[nodes, k], bound)`` replaced by
    ``upper[nodes, k] = bound`` (the half-space y <= 10 then overwrites the box's y <= 5; the mutated
    solver returns nodes above y = 5)."""
    cons = [Box([-100.0, -100.0], [100.0, 5.0]), HalfSpace([0.0, 1.0], 10.0)]
    problem, v, c, y0 = _pulled_up_mstep(cons)
    solver = solvers.get("active-set")(problem)
    np.testing.assert_array_equal(solver.upper[:, 1], 5.0)
    Y = solver.solve(v, c, y0)
    assert Y[:, 1].max() <= 5.0 + 1e-9
    np.testing.assert_allclose(Y[:, 1], 5.0, atol=1e-9)  # the data pull every node above the bound
    # and the order does not matter: a half-space tighter than the box wins
    cons = [Box([-100.0, -100.0], [100.0, 10.0]), HalfSpace([0.0, 2.0], 10.0)]  # 2 y <= 10
    problem, v, c, y0 = _pulled_up_mstep(cons)
    Y = solvers.get("active-set")(problem).solve(v, c, y0)
    np.testing.assert_allclose(Y[:, 1], 5.0, atol=1e-9)


def test_active_set_fit_with_a_positive_half_space_and_a_tighter_box_stays_in_the_box():
    """Kills the same active-set mutation end to end. The certificate (solvers/certificate.py) repairs the
    mutated solver's infeasible answers by its polish, so the nodes alone stay in the box under the
    mutation; what shows it is that an exact backend's answers needed polishing. The unmutated active-set
    solves these M-steps exactly (no polish)."""
    s = np.linspace(0.0, 1.0, 100)
    X = np.column_stack([s, 8.0 * np.sin(np.pi * s)])  # up to y = 8
    cons = [Box([-1.0, -1.0], [2.0, 5.0]), HalfSpace([0.0, 1.0], 10.0)]
    rep = em.fit(X, n_nodes=20, constraints=cons, solver="active-set")
    assert rep.nodes[:, 1].max() <= 5.0 + 1e-9
    assert rep.nodes[:, 1].max() >= 5.0 - 1e-6  # the bound is active
    assert rep.m_steps and not any(m.polished for m in rep.m_steps)


# ------------------------------------------------------------------------------------------------
# the infeasibility pre-check's tolerance (constraints._check_cheap_infeasibility, tol = 1e-12)

_OUT = 1e-6  # [data units] how far outside: far above the 1e-12 tolerance, far below a loosened 1e-3


def _tube_reference(N=10):
    return np.column_stack([np.linspace(0.0, 1.0, N), np.zeros(N)])


PRECHECK_CASES = {
    "pin outside a box": [ViaPoint([0.5, 1.0 + _OUT], node=3), Box([0.0, 0.0], [1.0, 1.0])],
    "pin outside a half-space": [ViaPoint([0.5, 1.0 + _OUT], node=3), HalfSpace([0.0, 1.0], 1.0)],
    "pin outside a tube": [ViaPoint([1 / 3, 0.2 + _OUT], node=3), Tube(_tube_reference(), 0.2)],
    "via-point ball not meeting a box": [ViaPoint([0.5, 1.1 + _OUT], node=3, radius=0.1), Box([0.0, 0.0], [1.0, 1.0])],
    "two via-points on one node": [
        ViaPoint([0.0, 0.0], node=3, radius=0.1),
        ViaPoint([0.0, 0.3 + _OUT], node=3, radius=0.2),
    ],
}


@pytest.mark.parametrize("case", sorted(PRECHECK_CASES))
def test_precheck_rejects_a_via_point_just_outside(case):
    """Kills: constraints/precheck.py ``_check_cheap_infeasibility`` with ``tol = 1e-12`` loosened to 1e-3 (or any
    tolerance >= 1e-6): a via-point 1e-6 outside a box, a half-space, a tube, a ball 1e-6 from a box or two
    via-point balls 1e-6 apart must be reported as InfeasibleConstraints when compiled."""
    with pytest.raises(InfeasibleConstraints):
        compile_constraints(PRECHECK_CASES[case], 10, 2)


@pytest.mark.parametrize("case", sorted(PRECHECK_CASES))
def test_precheck_accepts_the_same_via_point_just_inside(case):
    """The control of the test above (kills a tolerance made negative, or a flipped comparison): the same
    constraints with the via-point moved 1e-6 inside compile without error."""
    inside = []
    for c in PRECHECK_CASES[case]:
        if isinstance(c, ViaPoint) and c.position[1] > 0:
            c = ViaPoint(c.position - [0.0, 2 * _OUT], node=c.node, radius=c.radius)
        inside.append(c)
    compile_constraints(inside, 10, 2)


# ------------------------------------------------------------------------------------------------
# the movement stopping rule (core/em.py): the largest node movement, not the mean


def _movements(X, n_nodes, **kw):
    """Fit with stop="movement", tol=0 and record the largest and mean node movement of each M-step."""
    largest, mean = [], []

    def record(k, V, C, Y, Y_new):
        d = np.sqrt(np.sum((Y_new - Y) ** 2, axis=1))
        largest.append(d.max())
        mean.append(d.mean())

    rep = em.fit(X, n_nodes=n_nodes, stop="movement", tol=0.0, callback=record, **kw)
    return rep, np.array(largest), np.array(mean)


def test_movement_rule_uses_the_largest_node_movement(curve2d):
    """Kills: core/em.py ``moved = sqrt(max(sum((Y_new - Y)^2, axis=1)))`` with ``np.max`` replaced by
    ``np.mean`` (or by np.min / np.median): with tol between the first step's mean and largest node
    movement, the fit must not stop on "movement" after that step."""
    rep0, largest, mean = _movements(curve2d, 40, init="douglas-peucker")
    assert rep0.iterations >= 3 and largest[0] > 2.0 * mean[0]
    tol = 0.5 * (mean[0] + largest[0])
    rep = em.fit(curve2d, n_nodes=40, init="douglas-peucker", stop="movement", tol=tol)
    # the rule: stop after the first M-step whose largest movement is <= tol
    expected = int(np.flatnonzero(largest <= tol)[0]) + 1
    assert expected > 1
    assert rep.iterations == min(expected, rep0.iterations)
    if rep.stop_reason == "movement":
        assert largest[rep.iterations - 1] <= tol


# ------------------------------------------------------------------------------------------------
# the trajectory check's joint-position tolerance (robot/checks.py, 1e-9 rad)


@pytest.fixture(scope="module")
def arm():
    from elmap_cvx.robot import UR5e

    return UR5e()


def _resting(arm, q):
    """A trajectory that holds q for 1 s at 500 Hz (no velocity, no acceleration)."""
    from elmap_cvx.robot import JointTrajectory

    t = np.arange(501) / 500.0
    Q = np.tile(q, (t.size, 1))
    return JointTrajectory(t, Q, np.zeros_like(Q), np.zeros_like(Q), 1.0)


@pytest.mark.parametrize("excess", [1e-3, 1e-6])
def test_trajectory_check_rejects_a_joint_just_outside_its_limit(arm, excess):
    """Kills: robot/checks.py ``if pos_violation > 1e-9`` loosened to 1e-2 rad (1e-3 rad outside is then
    accepted) or to 1e-5 (1e-6 rad outside): a trajectory that rests with a joint ``excess`` rad above its
    upper limit fails the check, and the same trajectory at the limit passes."""
    from elmap_cvx.robot import check_trajectory

    q = 0.5 * (arm.limits.lower + arm.limits.upper)
    q[2] = arm.limits.upper[2]
    assert check_trajectory(_resting(arm, q), arm).ok
    q[2] += excess
    report = check_trajectory(_resting(arm, q), arm)
    assert not report.ok
    assert any("leave their limits" in f for f in report.failures)
    q[2] = arm.limits.lower[2] - excess
    assert not check_trajectory(_resting(arm, q), arm).ok


# ------------------------------------------------------------------------------------------------
# IK: the sign of the damping in the damped least-squares step (robot/ik.py)


@pytest.mark.parametrize("damping", [0.3, 1.0])
def test_ik_with_strong_damping_still_converges(arm, damping):
    """Kills: robot/ik.py ``A = J @ J.T + lam2 * eye_r`` with the damping's sign flipped
    (``- lam2 * eye_r``): J J^T - lambda^2 I is then indefinite, the step climbs the error along the
    Jacobian's small singular directions and IK fails to reach a target 3.5 cm away in 300 iterations.
    The damped least-squares step with lambda^2 > 0 is always a descent step: it converges, only slower
    for a larger damping."""
    from elmap_cvx.robot import solve_path

    q0 = np.array([0.3, -1.2, 1.4, -1.6, 1.2, 0.4])
    R0, p0 = arm.pose(q0)
    target = p0 + np.array([0.02, -0.02, 0.02])
    res = solve_path(arm, target, R0, q0, damping=damping, max_iter=300)
    assert res.max_position_error <= 1e-6
    R, p = arm.pose(res.q[0])
    assert np.linalg.norm(p - target) <= 1e-6
    light = solve_path(arm, target, R0, q0, damping=1e-3, max_iter=300)
    assert res.iterations[0] >= light.iterations[0]  # damping shortens the steps, never lengthens them


# ------------------------------------------------------------------------------------------------
# TOPP-RA: the acceleration limit it plans with, and the cap on the grid refinement (robot/timing.py)


def _joint_path(arm, n=30):
    """A smooth joint path inside the limits (rad)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    q0 = np.array([0.3, -1.2, 1.4, -1.6, 1.2, 0.4])
    return (
        q0
        + np.array([1.0, 0.6, -0.8, 0.9, -0.7, 1.2]) * np.sin(np.pi * s) ** 2
        + np.array([0.4, 0.0, 0.3, 0.0, 0.5, 0.0]) * s
    )


def test_toppra_plans_with_the_scaled_acceleration_limit(arm):
    """Kills: robot/timing.py ``JointAccelerationConstraint(scaled.acceleration, ...)`` given a limit 1.5x
    too large: TOPP-RA's profile then breaks the limit everywhere it accelerates, refinement cannot repair
    that, and the profile ends slowed uniformly (or the refinement runs to its cap). A time-optimal profile
    at the true limit reaches it (ratio close to 1), is not slowed and needs few refinements."""
    from elmap_cvx.robot import check_trajectory, time_parameterize

    Q = _joint_path(arm)
    traj = time_parameterize(Q, arm, acceleration_scale=0.5, max_gridpoints=5000)
    a_ratio = (np.abs(traj.qdd) / traj.acceleration_limit).max()
    np.testing.assert_allclose(traj.acceleration_limit, 0.5 * arm.limits.acceleration)
    assert 0.97 <= a_ratio <= 1.01
    assert not traj.info["slowed_uniformly"]
    assert traj.info["max_interior_ratio"] <= 1.0 + 0.005
    assert traj.info["gridpoints"] < 5000
    assert check_trajectory(traj, arm).ok


def test_grid_refinement_is_bounded_by_max_gridpoints(arm):
    """The bounded-resource guard, tested directly. Kills: the ``gs.size + ... > max_gridpoints`` condition
    dropped from the refinement loop (or MAX_GRIDPOINTS raised without bound, or max_gridpoints no longer
    the default): with a refine_tol no grid meets, the loop must stop at the cap, not at max_refinements."""
    from elmap_cvx.robot import check_trajectory, time_parameterize
    from elmap_cvx.robot.timing import MAX_GRIDPOINTS, _time_parameterize

    assert inspect.signature(_time_parameterize).parameters["max_gridpoints"].default == MAX_GRIDPOINTS
    assert 1_000 <= MAX_GRIDPOINTS <= 1_000_000
    Q = _joint_path(arm)
    traj = time_parameterize(Q, arm, grid_points=50, refine_tol=1e-9, max_refinements=6, max_gridpoints=300)
    assert traj.info["gridpoints"] <= 300
    assert traj.info["refinements"] < 6
    assert check_trajectory(traj, arm).ok


# ------------------------------------------------------------------------------------------------
# the task schema: unknown top-level keys (tasks/schema.py)


def test_task_schema_rejects_an_unknown_top_level_key(tmp_path):
    """Kills: tasks/schema.py ``_check_keys(top, "", TOP_KEYS, ...)`` removed from parse_task, or an
    extra name accepted in TOP_KEYS: a top-level key "maps" is a TaskError naming it (with the hint)
    and a task without [demonstrations] is a TaskError, not a KeyError."""
    from elmap_cvx.tasks.errors import TaskError
    from elmap_cvx.tasks.schema import TOP_KEYS, parse_task

    assert set(TOP_KEYS) == {
        "name",
        "description",
        "demonstrations",
        "map",
        "constraints",
        "solver",
        "robot",
        "outputs",
    }
    demos = {"files": ["lasa:Angle"]}
    spec = parse_task({"demonstrations": demos, "map": {"n_nodes": 10}}, tmp_path)
    assert spec.map.n_nodes == 10
    for key in ("maps", "robots", "constraint", "extra"):
        with pytest.raises(TaskError) as info:
            parse_task({"demonstrations": demos, key: {}}, tmp_path)
        assert info.value.key == key and "unknown key" in info.value.problem
    with pytest.raises(TaskError) as info:
        parse_task({"demonstrations": demos, "maps": {"n_nodes": 10}}, tmp_path)
    assert 'did you mean "map"' in info.value.problem
    with pytest.raises(TaskError) as info:
        parse_task({"map": {"n_nodes": 10}}, tmp_path)
    assert info.value.key == "demonstrations"


# ------------------------------------------------------------------------------------------------
# mutmut survivors in elmap_cvx/metrics.py (tests/MUTANTS.md, run of 2026-12-15); mutmut's names


def test_metric_messages_name_the_argument_and_its_points():
    """Kills mutmut's metrics mutants x_frechet_curvature__mutmut_9, x_resample_arclength__mutmut_8,
    x_resample_index__mutmut_8,
    x_rmse__mutmut_43/48/49 (the name "n_samples" in the message changed), x_total_jerk__mutmut_8 (the list
    of stencils joined with another separator), x_max_constraint_error__mutmut_13/18/19/39/69 (the name
    "points", the node_indices message, the index of the first bad entry)."""
    from elmap_cvx import metrics as M

    with pytest.raises(ValueError, match=r"^curve: needs at least 3 points, got n=2$"):
        M.curvature(np.zeros((2, 2)))
    for call in (
        lambda: M.frechet_curvature(np.eye(3, 2), np.eye(3, 2), 2),
        lambda: M.resample_arclength(np.eye(3, 2), 1),
        lambda: M.resample_index(np.eye(3, 2), 1),
        lambda: M.rmse(np.eye(3, 2), np.eye(3, 2), 1),
    ):
        with pytest.raises(ValueError, match=r"^n_samples must be an integer >= \d, got"):
            call()
    with pytest.raises(ValueError, match=r"^stencil must be one of 'published', 'printed', 'third-difference'; "):
        M.total_jerk(np.zeros((9, 2)), "x")
    nodes = np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"^points\b"):
        M.max_constraint_error(nodes, np.full((1, 2), np.nan), [0])
    with pytest.raises(ValueError, match=r"^node_indices must be a 1-D integer array \("):
        M.max_constraint_error(nodes, np.zeros((2, 2)), [[0, 1], [2]])
    with pytest.raises(ValueError, match=r"entry 1 is 5$"):
        M.max_constraint_error(nodes, np.zeros((2, 2)), [0, 5])


def test_metric_counts_accept_their_minimum():
    """Kills x__as_count__mutmut_6 (``value < minimum`` -> ``<=``), x_frechet_curvature__mutmut_11,
    x_resample_arclength__mutmut_10, x_resample_index__mutmut_10, x_rmse__mutmut_50 (minimum raised by
    one), x_curvature__mutmut_7 (curvature of 2 points accepted) and x_max_constraint_error__mutmut_10
    (a single node rejected): each documented minimum is accepted, one below is rejected."""
    from elmap_cvx import metrics as M

    line = np.column_stack([np.linspace(0, 1, 5), np.zeros(5)])
    np.testing.assert_allclose(M.resample_arclength(line, 2), line[[0, -1]])
    np.testing.assert_allclose(M.resample_index(line, 2), line[[0, -1]])
    assert M.rmse(line, line + [0.0, 0.5], 2) == pytest.approx(0.5)
    assert M.frechet_curvature(line, line, 3) == 0.0
    assert M.curvature(line[:3]).shape == (1,)
    with pytest.raises(ValueError):
        M.curvature(line[:2])
    assert M.max_constraint_error(np.array([[1.0, 2.0]]), np.array([[1.0, 5.0]]), [0]) == pytest.approx(3.0)


def test_resample_index_of_one_and_two_points():
    """Kills x_resample_index__mutmut_24 (``if n == 1`` -> ``n == 2``): one point gives copies of it,
    two points their linear interpolation."""
    from elmap_cvx import metrics as M

    np.testing.assert_array_equal(M.resample_index(np.array([[1.0, 2.0]]), 4), np.tile([1.0, 2.0], (4, 1)))
    two = np.array([[0.0, 0.0], [3.0, 6.0]])
    np.testing.assert_allclose(M.resample_index(two, 4), [[0, 0], [1, 2], [2, 4], [3, 6]])


def test_rmse_default_samples_is_the_longer_curve():
    """Kills x_rmse__mutmut_39/40 (``max(a.shape[0], b.shape[0])`` with a shape[1]): the default
    n_samples is the number of points of the longer curve, not the dimension."""
    from elmap_cvx import metrics as M

    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((7, 2)), rng.standard_normal((11, 2))
    assert M.rmse(a, b) == M.rmse(a, b, 11) != M.rmse(a, b, 2)
    assert M.rmse(b, a) == M.rmse(b, a, 11)


def test_frechet_curvature_default_and_sample_positions():
    """Kills x_frechet_curvature__mutmut_1 (default n_samples 200 -> 201) and _56/_57 (the arc-length
    coordinate ``linspace(0, 1)`` of the curvature profile changed): the value is the docstring's steps
    1-4 done here with the public functions (resample_arclength, curvature, frechet), 200 samples by
    default, for two curves whose curvature peaks at different arc lengths."""
    from elmap_cvx import metrics as M

    s = np.linspace(0.0, 1.0, 400)
    P = np.column_stack([s, np.exp(-(((s - 0.3) / 0.05) ** 2)) * 0.05])  # a bump at s = 0.3
    Q = np.column_stack([s, np.exp(-(((s - 0.7) / 0.05) ** 2)) * 0.05])  # the same bump at s = 0.7

    def by_hand(n):
        t = np.arange(1, n - 1) / (n - 1)
        profile = [np.column_stack([t, M.curvature(M.resample_arclength(c, n))]) for c in (P, Q)]
        return M.frechet(*profile)

    assert M.frechet_curvature(P, Q) == pytest.approx(by_hand(200), rel=1e-12)
    assert M.frechet_curvature(P, Q, 57) == pytest.approx(by_hand(57), rel=1e-12)
    assert by_hand(200) != pytest.approx(by_hand(201), rel=1e-9)
    assert M.frechet_curvature(P, P) == 0.0


def test_frechet_numpy_recurrence_matches_the_brute_force():
    """Kills x__frechet_from_distances__mutmut_83 (the anti-diagonal slice end ``k*m - lo*step + 1`` with
    ``+``): the NumPy recurrence (used when Numba is off or the input is out of the compiled kernel's
    range) on distance matrices with n > m, so that diagonals start below row 0, equals the brute force."""
    from scipy.spatial.distance import cdist

    from elmap_cvx import metrics as M

    rng = np.random.default_rng(5)
    for n, m in ((6, 2), (9, 4), (13, 13), (20, 7)):
        P, Q = rng.standard_normal((n, 2)), rng.standard_normal((m, 2))
        D = np.ascontiguousarray(cdist(P, Q))
        assert M._frechet_from_distances(D) == M.frechet_bruteforce(P, Q)


def test_angular_dissimilarity_three_points_and_antiparallel_round_off():
    """Kills x_angular_dissimilarity__mutmut_57 (``if n > 2`` -> ``n > 3``: the interior point of a 3-point
    reproduction is then never matched) and _129/_135 (the clip of the cosine's lower end removed or moved
    to -2: antiparallel segments whose computed cosine is -1 - 2e-16 then give NaN), and _107/_109
    (``invalid="ignore"`` dropped: a zero-length segment then warns)."""
    import warnings

    from elmap_cvx import metrics as M

    demo = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 0.0]])
    repro = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 0.0]])
    # R_1 = (1, 1) matches D_1; segments (1,1)/(1,1) and (2,-1)/(2,-1): both parallel
    assert M.angular_dissimilarity(demo, repro) <= 1e-7
    r, e = np.array([1.493, -1.259]), np.array([-0.6569200000000001, 0.55396])
    assert (r @ e) / (np.linalg.norm(r) * np.linalg.norm(e)) < -1.0  # the round-off this case needs
    assert M.angular_dissimilarity(np.array([[0.0, 0.0], e]), np.array([[0.0, 0.0], r])) == 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        zero = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
        assert M.angular_dissimilarity(zero, zero) == 0.0


# ------------------------------------------------------------------------------------------------
# mutmut survivors in elmap_cvx/constraints.py, now the package elmap_cvx/constraints/ (tests/MUTANTS.md, partial
# run of 2026-12-15)


def test_constraint_reprs():
    """Kills mutmut's constraints mutants xǁViaPointǁ__repr____mutmut_1..19 (node/phase, radius, soft and
    the 6-digit rounding), xǁTubeǁ__repr____mutmut_1/2, xǁCvxpyConstraintǁ__repr____mutmut_1..11 and
    x__conflict__mutmut_4/5 (" and " between the conflicting objects): the reprs name the constraints in
    every error message, so they are part of the interface."""
    from elmap_cvx.constraints import CvxpyConstraint

    assert repr(ViaPoint([1, 2], node=3)) == "ViaPoint([1.0, 2.0], node=3)"
    assert repr(ViaPoint([1, 2], node=3, radius=0.25)) == "ViaPoint([1.0, 2.0], node=3, radius=0.25)"
    assert repr(ViaPoint([1.23456789, 0], phase=0.5, soft=True)) == "ViaPoint([1.234568, 0.0], phase=0.5, soft)"
    ref = np.column_stack([np.linspace(0, 1, 5), np.zeros(5)])
    assert repr(Tube(ref, 0.1, nodes=[1, 2])) == "Tube(reference of 5 points, radius=0.1, nodes=[1, 2])"

    def keep_out(Y):
        return []

    class Callable:
        def __call__(self, Y):
            return []

    assert repr(CvxpyConstraint(keep_out)) == "CvxpyConstraint(keep_out)"
    assert repr(CvxpyConstraint(keep_out, name="n")) == "CvxpyConstraint(n)"
    assert repr(CvxpyConstraint(Callable())) == "CvxpyConstraint(function)"
    with pytest.raises(ValueError):
        CvxpyConstraint("not callable")
    with pytest.raises(
        InfeasibleConstraints,
        match=r"^via-point on node 3 lies outside the box: "
        r"ViaPoint\(\[0\.5, 2\.0\], node=3\) and Box\(\[0\.0, 0\.0\], \[1\.0, 1\.0\]\)$",
    ):
        compile_constraints([ViaPoint([0.5, 2.0], node=3), Box([0.0, 0.0], [1.0, 1.0])], 10, 2)


def test_tube_normalises_and_protects_its_reference():
    """Kills xǁTubeǁ__post_init____mutmut_2/8/9 (a Demonstration's positions not taken), _12/_15 (float
    dtype), _13/_17 (the copy), _18-_21 (the message), _27/_28 (two reference points rejected), _32/_33 (the
    read-only flag), _40/_41 (reference not stored), _48/_49 (radius not stored as float), _56/_57 (the
    radius message), _62/_66/_67/_68 (nodes dropped or left as given) and _69/_72-_74 (the nodes message), and
    xǁTubeǁnode_indices__mutmut_1/3/7 (the node selection and its error naming the tube)."""
    src = np.array([[0, 0], [1, 0], [2, 1]])  # integers
    tube = Tube(src, 1)
    assert tube.reference.dtype == float and tube.reference.shape == (3, 2)
    assert isinstance(tube.radius, float) and tube.radius == 1.0
    assert not tube.reference.flags.writeable
    floats = src.astype(float)
    tube = Tube(floats, 0.5)
    floats[0, 0] = 9.0
    assert tube.reference[0, 0] == 0.0  # its own copy
    demo = em.Demonstration(np.column_stack([np.linspace(0, 1, 4), np.zeros(4)]))
    np.testing.assert_array_equal(Tube(demo, 0.1).reference, demo.positions)
    assert Tube([[0.0, 0.0], [1.0, 0.0]], 0.1).reference.shape == (2, 2)
    with pytest.raises(ValueError, match=r"^Tube: reference must be an \(R, d\) array of points$"):
        Tube([[0.0, 0.0], [1.0]], 0.1)
    with pytest.raises(ValueError, match=r"^Tube: radius must be"):
        Tube(src, -1.0)
    with pytest.raises(ValueError, match=r"^Tube: nodes must be"):
        Tube(src, 0.1, nodes="bad")
    np.testing.assert_array_equal(Tube(src, 0.1, nodes=[2, 3]).node_indices(10), [2, 3])
    # the node list is stored normalised (an integer array), like a Box's
    assert isinstance(Tube(src, 0.1, nodes=[2, 3]).nodes, np.ndarray)
    assert type(Tube(src, 0.1, nodes=[2, 3]).nodes) is type(Box([0, 0], [1, 1], nodes=[2, 3]).nodes)
    np.testing.assert_array_equal(Tube(src, 0.1).node_indices(4), [0, 1, 2, 3])
    with pytest.raises(ValueError, match=r"^Tube\(reference of 3 points, radius=0\.1, nodes=\[20\]\): node 20"):
        Tube(src, 0.1, nodes=[20]).node_indices(10)


def test_tube_centres_of_a_reference_that_starts_or_ends_still():
    """Kills xǁTubeǁcentres__mutmut_19/20 (the zero-length test ``s[-1] == 0`` on another entry) and
    _25/_28/_29 (the repeated point of a zero-length reference: axis, rows): a reference whose first
    segment has zero length still spreads the centres along it; an all-equal one gives (N, d) copies."""
    tube = Tube([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], 0.1)
    c = tube.centres(5)
    assert c.shape == (5, 2)
    np.testing.assert_allclose(c[[0, -1]], [[0.0, 0.0], [1.0, 0.0]])
    assert np.all(np.diff(c[:, 0]) > 0)
    still = Tube([[0.5, 2.0], [0.5, 2.0]], 0.1).centres(4)
    np.testing.assert_array_equal(still, np.tile([0.5, 2.0], (4, 1)))


def test_halfspace_rows_of_no_half_space_are_empty_integer_indices():
    """Kills xǁConstraintSetǁhalfspace_rows__mutmut_3/5 (float node indices) and _8/_10 (a row too many)."""
    nodes, normals, offsets = compile_constraints([], 10, 3).halfspace_rows()
    assert nodes.dtype.kind == "i" and nodes.shape == (0,)
    assert normals.shape == (0, 3) and offsets.shape == (0,)


def test_box_messages_name_the_bound():
    """Kills xǁBoxǁ__post_init____mutmut_8/9 and _14 (the names "Box: lower" and "Box: upper" in the
    messages of bad bounds)."""
    with pytest.raises(ValueError, match=r"^Box: lower\b"):
        Box(["a", 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"^Box: upper\b"):
        Box([0.0, 0.0], [1.0, "x"])
