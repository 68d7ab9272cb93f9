"""Jerk-limited timing (elmap_cvx.robot.jerk), the approach/retreat move and the guards, on the four real
UR5e recordings. The reference is independent of the planner: finite differences of the 500 Hz samples."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import datasets, robot
from elmap_cvx.core.keypoints import press_points, via_points_at_positions
from elmap_cvx.robot.approach import concatenate, joint_move
from elmap_cvx.robot.guards import SingularityWarning
from elmap_cvx.robot.jerk import DEFAULT_JERK_LIMIT, jerk_limited

DT = 0.002


@pytest.fixture(scope="module")
def arm():
    return robot.UR5e()


def _fitted(shared_data, name, presses):
    demo = datasets.ur5e(shared_data / "ur5e" / f"{name}.h5")[0]
    pts = demo.positions[press_points(demo)] if presses else np.zeros((0, 3))
    vias = via_points_at_positions(demo, pts, 100, with_ends=True)
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01, constraints=vias, solver="kkt")
    return demo, rep, vias


def _fd_ratios(tr):
    v = np.abs(np.diff(tr.q, axis=0)) / DT / tr.velocity_limit
    a = np.abs(np.diff(tr.qd, axis=0)) / DT / tr.acceleration_limit
    a2 = np.abs(np.diff(tr.q, 2, axis=0)) / DT**2 / tr.acceleration_limit  # from positions alone
    j = np.abs(np.diff(tr.qdd, axis=0)) / DT / tr.jerk_limit
    j3 = np.abs(np.diff(tr.q, 3, axis=0)) / DT**3 / tr.jerk_limit
    return v.max(), max(a.max(), a2.max()), max(j.max(), j3.max()), j.max()


CASES = [
    ("pressing", True),
    ("pressing", False),
    ("pushing_1", False),
    ("pushing_2", False),
    ("pushing_3", False),
    ("pushing_1", True),
]


@pytest.mark.parametrize("name,presses", CASES)
def test_jerk_limited_plan_on_the_recordings(shared_data, arm, name, presses):
    demo, rep, vias = _fitted(shared_data, name, presses)
    p = robot.plan_demonstration(rep, demo, arm, timing="jerk-limited", via_points=vias)
    tr = p.trajectory
    print(f"{name} presses={presses}: {p.summary()}")
    np.testing.assert_allclose(np.diff(tr.t), DT, atol=1e-12)
    rv, ra, rj, step = _fd_ratios(tr)
    assert rv <= 1.02 and ra <= 1.02 and rj <= 1.02
    assert step <= 1.05  # acceleration continuous: no step above jerk_limit dt
    assert np.abs(tr.qd[[0, -1]]).max() <= 1e-9 and np.abs(tr.qdd[[0, -1]]).max() <= 1e-9
    np.testing.assert_allclose(tr.jerk_limit, DEFAULT_JERK_LIMIT)
    # the approach move from the recording's first joints is part of the trajectory
    q_rec = demo.extras["joint_positions"][0]
    np.testing.assert_allclose(tr.q[0], q_rec, atol=1e-12)
    assert p.approach_duration > 0 and p.path_start == pytest.approx(tr.t[np.searchsorted(tr.t, p.path_start)])
    np.testing.assert_allclose(tr.state_at([p.path_start])[0][0], p.ik.q[0], atol=1e-9)
    # duration against the time-optimal TOPP-RA reference
    assert p.toppra_duration < p.path_duration <= 3.0 * p.toppra_duration
    assert p.report.ok and p.report.fd_jerk_ratio <= 1.02
    # the analytic jerk agrees with finite differences of the analytic acceleration
    fd_j = np.diff(tr.qdd, axis=0) / DT
    mid = 0.5 * (tr.qddd[1:] + tr.qddd[:-1])
    assert np.median(np.abs(fd_j - mid)) < 0.02 * DEFAULT_JERK_LIMIT


def test_check_trajectory_catches_an_acceleration_step(shared_data, arm):
    demo, rep, vias = _fitted(shared_data, "pushing_2", False)
    p = robot.plan_demonstration(rep, demo, arm, timing="jerk-limited")
    tr = p.trajectory
    qdd = tr.qdd.copy()
    k = tr.n_samples // 2
    qdd[k:] += 0.5 * DEFAULT_JERK_LIMIT * DT * 3  # one step of 1.5 x jerk_limit dt
    bad = robot.JointTrajectory(
        tr.t,
        tr.q,
        tr.qd,
        qdd,
        tr.duration,
        tr.joint_names,
        tr.waypoint_times,
        tr.velocity_limit,
        tr.acceleration_limit,
        {},
        tr.jerk_limit,
    )
    rep_ = robot.check_trajectory(bad, arm)
    assert not rep_.ok and any(f.startswith("finite-difference joint jerk reaches") for f in rep_.failures)
    # the same kind of step in the positions alone (all a servoj stream carries): the step check
    q = tr.q.copy()
    q[k:] += 0.5 * (6.0 * DEFAULT_JERK_LIMIT * DT) * (tr.t[k:, None] - tr.t[k]) ** 2  # a_k jumps 6 jerk dt
    bad_q = robot.JointTrajectory(
        tr.t,
        q,
        tr.qd,
        tr.qdd,
        tr.duration,
        tr.joint_names,
        tr.waypoint_times,
        tr.velocity_limit,
        tr.acceleration_limit,
        {},
        tr.jerk_limit,
    )
    failures = robot.check_trajectory(bad_q, arm).failures
    assert any(f.startswith("the acceleration of the positions steps by") for f in failures)
    # and TOPP-RA's own output would fail the jerk check (its acceleration jumps)
    topp = robot.time_parameterize(p.ik.q, arm)
    as_jerk = robot.JointTrajectory(
        topp.t,
        topp.q,
        topp.qd,
        topp.qdd,
        topp.duration,
        topp.joint_names,
        None,
        topp.velocity_limit,
        topp.acceleration_limit,
        {},
        np.full(6, DEFAULT_JERK_LIMIT),
    )
    assert any("jerk" in f for f in robot.check_trajectory(as_jerk, arm).failures)


def test_jerk_limit_is_a_parameter_and_scales_stay_in_0_1(arm):
    Q = np.linspace([0, -1.5, 1.2, -1.2, -1.5, 0], [0.6, -1.2, 0.9, -1.0, -1.3, 0.4], 5)
    a = jerk_limited(Q, arm)
    b = jerk_limited(Q, arm, jerk_limit=20.0)
    assert b.duration > a.duration
    assert _fd_ratios(b)[2] <= 1.02
    for kw in (dict(jerk_scale=1.5), dict(velocity_scale=2.0), dict(jerk_scale=0.0)):
        with pytest.raises(robot.TimeParameterizationError, match="0 < .* <= 1"):
            jerk_limited(Q, arm, **kw)
    with pytest.raises(ValueError, match="jerk_limit must be positive"):
        jerk_limited(Q, arm, jerk_limit=-1.0)


def test_approach_and_retreat_from_given_joints(shared_data, arm):
    demo, rep, _ = _fitted(shared_data, "pushing_1", False)
    home = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    p = robot.plan_demonstration(rep, demo, arm, timing="jerk-limited", q_start=home, retreat=True)
    tr = p.trajectory
    np.testing.assert_allclose(tr.q[0], home, atol=1e-12)
    np.testing.assert_allclose(tr.q[-1], home, atol=1e-12)
    assert p.approach_duration > 0.5 and p.retreat_duration > 0.5
    assert _fd_ratios(tr)[2] <= 1.02 and p.report.ok
    # the node check still holds: waypoint times were shifted by the approach
    assert p.report.nodes_at_waypoint_times and p.report.node_position_error <= 1e-3
    with pytest.raises(ValueError, match=r"q_start: joint 2 \(elbow_joint\) = 4 rad lies outside"):
        robot.plan_demonstration(rep, demo, arm, q_start=[0, 0, 4.0, 0, 0, 0])


def test_concatenate_refuses_a_gap(arm):
    a = joint_move(np.zeros(6), np.full(6, 0.1), arm)
    b = joint_move(np.full(6, 0.2), np.zeros(6), arm)
    with pytest.raises(ValueError, match="ends 0.1 rad away"):
        concatenate([a, b])
    assert joint_move(np.zeros(6), np.zeros(6), arm) is None


def test_branch_flip_between_nodes_is_caught_by_default(arm):
    """plan() passes max_node_step = 0.5 rad to IK: a flip between nodes is an error naming the node."""
    q0 = np.array([0.3, -1.4, 1.5, -1.7, -1.5, 0.2])
    p0, quat = arm.fk(q0)
    # a path whose orientation turns by pi about the tool axis between two nodes: wrist_3 must jump pi
    from scipy.spatial.transform import Rotation

    R0 = Rotation.from_quat(quat)
    turned = (R0 * Rotation.from_euler("z", np.pi - 1e-3)).as_quat()
    nodes = np.vstack([p0, p0 + [0.001, 0, 0]])
    with pytest.raises(robot.IKError, match=r"node 1: joint wrist_3_joint moves 3.14\d rad .*max_node_step = 0.5"):
        robot.plan(nodes, np.vstack([quat, turned]), q0, arm)
    # switched off, it passes IK
    p = robot.plan(nodes, np.vstack([quat, turned]), q0, arm, max_node_step=None)
    assert p.max_joint_step > 3.0


def test_singularity_warning_names_the_node(arm):
    q0 = np.array([0.3, -1.4, 1.5, -1.7, 1e-3, 0.2])  # wrist_2 near 0: wrist singularity
    p0, quat = arm.fk(q0)
    with pytest.warns(SingularityWarning, match=r"node 0: the tool Jacobian's smallest singular value"):
        robot.plan(np.vstack([p0, p0 + [0.0, 0.0, 0.002]]), None, q0, arm)


def test_unreachable_via_point_is_named(shared_data, arm):
    demo, _, _ = _fitted(shared_data, "pushing_1", False)
    far = np.array([0.0, -1.2, 0.3])
    vias = via_points_at_positions(demo, far[None], 100, with_ends=True)
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.01, constraints=vias, solver="kkt")
    idx = next(i for i, v in enumerate(vias) if np.allclose(v.position, far))
    with pytest.raises(robot.UnreachablePoseError, match=rf"via-point {idx} at \[0.0, -1.2, 0.3\] m \(node \d+\)"):
        robot.plan_demonstration(rep, demo, arm, via_points=vias)


def test_inputs_are_not_modified(arm):
    Q = np.linspace([0, -1.5, 1.2, -1.2, -1.5, 0], [0.6, -1.2, 0.9, -1.0, -1.3, 0.4], 5)
    Q0 = Q.copy()
    jerk_limited(Q, arm)
    np.testing.assert_array_equal(Q, Q0)


def test_sample_cap_counts_approach_path_and_retreat(arm):
    q0 = np.array([0.3, -1.4, 1.5, -1.7, -1.5, 0.2])
    p0, quat = arm.fk(q0)
    nodes = np.vstack([p0, p0 + [0.05, 0.0, 0.0], p0 + [0.1, 0.0, 0.0]])
    home = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    one = robot.plan(nodes, quat, q0, arm, timing="jerk-limited", q_start=home, retreat=True)
    n = one.trajectory.n_samples
    with pytest.raises(robot.TimeParameterizationError, match=r"approach, path and retreat need \d+ samples"):
        robot.plan(nodes, quat, q0, arm, timing="jerk-limited", q_start=home, retreat=True, max_samples=n - 10)


@pytest.mark.parametrize("seed", range(6))
def test_jerk_limited_on_random_joint_paths(arm, seed):
    """Random smooth-ish joint paths (5-40 waypoints, random scales and jerk limits): the finite differences
    stay within 1.02x of every limit, the acceleration is continuous and both ends are at rest."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 40))
    steps = rng.normal(0, rng.uniform(0.01, 0.2), (n - 1, 6))
    Q = np.clip(
        np.array([0.0, -1.5, 1.4, -1.4, -1.5, 0.0]) + np.vstack([np.zeros(6), np.cumsum(steps, axis=0)]), -3.0, 3.0
    )
    kw = dict(
        velocity_scale=float(rng.uniform(0.2, 1.0)),
        acceleration_scale=float(rng.uniform(0.2, 1.0)),
        jerk_limit=float(rng.uniform(10, 200)),
    )
    tr = jerk_limited(Q, arm, **kw)
    rv, ra, rj, step = _fd_ratios(tr)
    assert max(rv, ra, rj) <= 1.02 and step <= 1.05, (rv, ra, rj, step)
    assert np.abs(tr.qd[[0, -1]]).max() <= 1e-9 and np.abs(tr.qdd[[0, -1]]).max() <= 1e-9
    np.testing.assert_allclose(tr.q[[0, -1]], Q[[0, -1]], atol=1e-12)
    # passes every waypoint at its waypoint time (second-order state at that time)
    qw = tr.state_at(tr.waypoint_times)[0]
    assert np.abs(qw - Q).max() < 1e-6
