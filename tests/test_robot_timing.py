"""elmap_cvx.robot.timing and .checks: TOPP-RA on the recorded paths, infeasible requests, files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import toppra as ta

from elmap_cvx import datasets
from elmap_cvx.robot import (
    IKError,
    JointLimits,
    JointTrajectory,
    TimeParameterizationError,
    UR5e,
    check_trajectory,
    orientations_from_demonstration,
    plan_demonstration,
    time_parameterize,
)
from elmap_cvx.robot.timing import KNOT_RULES


@pytest.fixture(scope="module")
def arm() -> UR5e:
    return UR5e()


def _recorded_path(shared_data, name: str, n: int = 100):
    """n nodes subsampled (uniformly in time) from a recording, with Slerp orientations."""
    demo = datasets.ur5e(shared_data / "ur5e" / f"{name}.h5")[0]
    idx = np.linspace(0, demo.n_samples - 1, n).round().astype(int)
    nodes = demo.positions[idx]
    return demo, nodes, orientations_from_demonstration(nodes, demo)


@pytest.fixture(scope="module")
def pressing(shared_data, arm):
    demo, nodes, ori = _recorded_path(shared_data, "pressing")
    ik = arm.ik(nodes, ori, demo.extras["joint_positions"][0])
    return nodes, ori, ik, time_parameterize(ik.q, arm)


@pytest.mark.parametrize("name", ["pressing", "pushing_1", "pushing_2", "pushing_3"])
def test_recorded_paths_pass_every_check(shared_data, arm, name):
    demo, nodes, ori = _recorded_path(shared_data, name)
    result = plan_demonstration(nodes, demo, arm)  # raises if a check fails
    rep = result.report
    print(f"{name}: {result.summary()}")
    assert rep.ok and rep.nodes_at_waypoint_times
    assert rep.velocity_ratio <= 1.01 and rep.acceleration_ratio <= 1.01
    assert rep.sample_step_ratio <= 1.01 and rep.position_violation == 0.0
    assert rep.node_position_error <= 1e-3 and rep.node_orientation_error <= 1e-3
    traj = result.trajectory
    np.testing.assert_allclose(np.diff(traj.t), 0.002, atol=1e-12)
    assert traj.t[-1] >= traj.duration > traj.t[-1] - 0.002
    np.testing.assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-9)  # rest to rest
    # time optimal: some joint is at a limit somewhere
    assert max(rep.velocity_ratio, rep.acceleration_ratio) > 0.99


def test_samples_agree_with_toppras_own_const_accel_output(pressing, arm):
    """The vectorised sampling equals toppra's ParametrizeConstAccel on the same grid and sd."""
    _, _, ik, traj = pressing
    Q = ik.q
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1) ** KNOT_RULES["centripetal"])])
    ref = ta.ParametrizeConstAccel(ta.SplineInterpolator(ss, Q), traj.info["grid"], traj.info["path_velocity"])
    assert ref.duration == pytest.approx(traj.duration, rel=1e-12)
    assert traj.info["toppra_duration"] == pytest.approx(traj.duration, rel=1e-12)
    k = np.arange(0, traj.n_samples - 1, 37)
    np.testing.assert_allclose(traj.q[k], ref(traj.t[k], 0), atol=1e-10)
    np.testing.assert_allclose(traj.qd[k], ref(traj.t[k], 1), atol=1e-8)
    np.testing.assert_allclose(traj.qdd[k], ref(traj.t[k], 2), atol=1e-6)


def test_samples_are_self_consistent(pressing):
    """Finite differences of the samples match qd and qdd (piecewise-constant path acceleration)."""
    _, _, _, traj = pressing
    dt = 0.002
    qd_fd = (traj.q[2:] - traj.q[:-2]) / (2 * dt)
    assert np.abs(qd_fd - traj.qd[1:-1]).max() < 5e-3 * math.pi
    v_fd = (traj.qd[1:] - traj.qd[:-1]) / dt
    mean_a = 0.5 * (traj.qdd[1:] + traj.qdd[:-1])
    assert np.median(np.abs(v_fd - mean_a)) < 1e-2


def test_waypoint_times_pass_through_the_ik_solutions(pressing, arm):
    nodes, _, ik, traj = pressing
    assert traj.waypoint_times.shape == (100,) and np.all(np.diff(traj.waypoint_times) > 0)
    assert traj.waypoint_times[0] == 0.0 and traj.waypoint_times[-1] == pytest.approx(traj.duration)
    q_at, _, _ = traj.state_at(traj.waypoint_times)
    assert np.abs(q_at - ik.q).max() < 1e-5
    P, _ = arm.fk_batch(q_at)
    assert np.linalg.norm(P - nodes, axis=1).max() < 1e-4


def test_scaled_limits_slow_the_trajectory_down(pressing, arm):
    _, _, ik, fast = pressing
    slow = time_parameterize(ik.q, arm, velocity_scale=0.5, acceleration_scale=0.25)
    np.testing.assert_allclose(slow.velocity_limit, 0.5 * math.pi)
    np.testing.assert_allclose(slow.acceleration_limit, 1.25)
    assert slow.duration > 1.5 * fast.duration
    rep = check_trajectory(slow, arm)
    assert rep.ok and rep.acceleration_ratio <= 1.01
    assert np.abs(slow.qdd).max() <= 1.01 * 1.25


def test_not_at_rest_ends(pressing, arm):
    _, _, ik, _ = pressing
    traj = time_parameterize(ik.q, arm, start_at_rest=False, end_at_rest=False)
    assert np.abs(traj.qd[0]).max() > 0.01 and np.abs(traj.qd[-1]).max() > 0.01
    assert check_trajectory(traj, arm).ok


def test_uniform_slowdown_fallback_keeps_the_limits(pressing, arm):
    _, _, ik, traj = pressing
    rough = time_parameterize(ik.q, arm, max_refinements=0, grid_points=30)
    assert rough.info["slowed_uniformly"]
    assert check_trajectory(rough, arm).ok
    assert rough.duration > traj.duration


def test_jittering_waypoints_stay_within_limits(arm):
    """A dwell recorded with sensor noise: 40 waypoints within 1e-4 rad of each other mid-path."""
    rng = np.random.default_rng(0)
    a = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    b = a + [0.5, 0.3, -0.4, 0.2, 0.1, -0.3]
    line = np.linspace(a, b, 30)
    dwell = b + rng.normal(0, 5e-5, (40, 6))
    back = np.linspace(b, a, 30)
    traj = time_parameterize(np.vstack([line, dwell, back]), arm)
    rep = check_trajectory(traj, arm)
    assert rep.ok, rep.summary()


@pytest.mark.parametrize(
    "kw",
    [
        dict(velocity_scale=0.0),
        dict(acceleration_scale=-1.0),
        dict(velocity_scale=1.5),
        dict(acceleration_scale=3.0),
        dict(velocity_scale=float("nan")),
        dict(velocity_scale=True),
    ],
)
def test_scales_outside_0_1_are_refused(pressing, arm, kw):
    _, _, ik, _ = pressing
    name = next(iter(kw))
    with pytest.raises(TimeParameterizationError, match=rf"{name} must be a number with 0 < {name} <= 1"):
        time_parameterize(ik.q, arm, **kw)


@pytest.mark.parametrize("kw", [dict(velocity_scale=1e-6), dict(acceleration_scale=1e-9)])
def test_tiny_scales_hit_the_sample_cap_before_any_large_allocation(pressing, arm, kw):
    """Issue 13: acceleration_scale=1e-9 used to run 116 s and ask for 2.7 TiB; now it is refused at once."""
    import tracemalloc

    _, _, ik, _ = pressing
    tracemalloc.start()
    with pytest.raises(TimeParameterizationError, match=r"samples at 500 Hz, more than max_samples = 900000"):
        time_parameterize(ik.q, arm, **kw)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6


def test_waypoint_outside_the_limits_is_named(arm):
    Q = np.zeros((5, 6))
    Q[3, 2] = 3.5  # elbow beyond pi
    with pytest.raises(TimeParameterizationError, match=r"waypoint 3: elbow_joint = 3.5 rad lies outside"):
        time_parameterize(Q, arm)


def test_unreachable_waypoint_in_a_plan_is_named(shared_data, arm):
    demo, nodes, _ = _recorded_path(shared_data, "pushing_1", 20)
    nodes = nodes.copy()
    nodes[7] = [2.0, 0.0, 0.5]
    with pytest.raises(IKError, match="node 7"):
        plan_demonstration(nodes, demo, arm)


def test_toppra_failure_is_explained(monkeypatch, arm):
    """toppra returns None when it fails: that becomes an error with toppra's return code."""
    import toppra.algorithm as algo

    monkeypatch.setattr(algo.TOPPRA, "compute_trajectory", lambda self, *a, **k: None)
    Q = np.linspace(np.zeros(6), np.full(6, 0.5), 10)
    with pytest.raises(TimeParameterizationError, match="TOPP-RA found no time parameterisation"):
        time_parameterize(Q, arm)


def test_bad_waypoints(arm):
    with pytest.raises(ValueError, match=r"shape \(N, 6\)"):
        time_parameterize(np.zeros((5, 5)), arm)
    with pytest.raises(ValueError, match="at least 2"):
        time_parameterize(np.zeros((1, 6)), arm)
    Q = np.zeros((4, 6))
    Q[2, 1] = np.nan
    with pytest.raises(ValueError, match="waypoint 2"):
        time_parameterize(Q, arm)
    with pytest.raises(TimeParameterizationError, match="no length"):
        time_parameterize(np.zeros((4, 6)), arm)
    with pytest.raises(ValueError, match="knots"):
        time_parameterize(np.linspace(np.zeros(6), np.ones(6), 4), arm, knots="bezier")


def test_repeated_waypoints_are_merged(arm):
    Q = np.linspace(np.zeros(6), np.full(6, 0.4), 6)
    Q = np.insert(Q, 3, Q[3], axis=0)
    traj = time_parameterize(Q, arm)
    assert traj.info["merged_waypoints"] == 1
    assert traj.waypoint_times.shape == (7,) and traj.waypoint_times[3] == traj.waypoint_times[4]


def test_joint_limits_object_works_without_a_model():
    lim = JointLimits(-np.ones(2), np.ones(2), [1.0, 2.0], [1.0, 1.0])
    traj = time_parameterize(np.linspace([-0.5, -0.5], [0.5, 0.8], 5), lim, sample_rate=100.0)
    np.testing.assert_allclose(np.diff(traj.t), 0.01)
    assert traj.joint_names == ("joint_1", "joint_2")
    assert np.abs(traj.qd).max(axis=0)[0] <= 1.01 and np.abs(traj.qdd).max() <= 1.01


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_file_round_trip(pressing, tmp_path, suffix):
    _, _, _, traj = pressing
    path = traj.save(tmp_path / f"traj{suffix}")
    back = JointTrajectory.load(path)
    for name in ("t", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.joint_names == traj.joint_names
    if suffix == ".npz":
        assert back.duration == traj.duration
        np.testing.assert_array_equal(back.waypoint_times, traj.waypoint_times)
        np.testing.assert_array_equal(back.velocity_limit, traj.velocity_limit)
    else:
        assert back.waypoint_times is None
        assert path.read_text().splitlines()[0].startswith("t,q_shoulder_pan_joint,")


def test_file_errors(tmp_path, pressing):
    _, _, _, traj = pressing
    with pytest.raises(ValueError, match="unknown extension"):
        traj.save(tmp_path / "traj.txt")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a joint trajectory CSV"):
        JointTrajectory.load(bad)
    with pytest.raises(FileNotFoundError):
        JointTrajectory.load(tmp_path / "missing.npz")


def test_trajectory_arrays_are_read_only_copies(pressing):
    _, _, _, traj = pressing
    with pytest.raises(ValueError):
        traj.q[0, 0] = 1.0
    q = np.zeros((3, 2))
    t = JointTrajectory([0, 1, 2], q, q, q, 2.0)
    q[0, 0] = 5.0
    assert t.q[0, 0] == 0.0


def test_checks_catch_violations(pressing, arm):
    nodes, ori, _, traj = pressing
    assert check_trajectory(traj, arm, nodes, ori).ok
    fast = JointTrajectory(
        traj.t,
        traj.q,
        2.0 * traj.qd,
        traj.qdd,
        traj.duration,
        traj.joint_names,
        traj.waypoint_times,
        traj.velocity_limit,
        traj.acceleration_limit,
    )
    rep = check_trajectory(fast, arm)
    assert not rep.ok and "velocity" in rep.failures[0]
    jerky = JointTrajectory(traj.t, traj.q, traj.qd, 1.5 * traj.qdd, traj.duration, traj.joint_names)
    assert any("acceleration" in f for f in check_trajectory(jerky, arm).failures)
    q = traj.q.copy()
    q[100:, 0] += 0.05  # a 0.05 rad jump in one 2 ms step: 8x what pi rad/s allows
    jump = JointTrajectory(traj.t, q, traj.qd, traj.qdd, traj.duration, traj.joint_names, traj.waypoint_times)
    rep = check_trajectory(jump, arm)
    assert any("jumps" in f for f in rep.failures) and rep.sample_step_ratio > 7
    moved = nodes + [0.0, 0.0, 0.002]
    rep = check_trajectory(traj, arm, moved, ori)
    assert any("misses a node by 2.0" in f for f in rep.failures)
    from elmap_cvx.robot import TrajectoryCheckError

    with pytest.raises(TrajectoryCheckError, match="misses a node"):
        rep.raise_if_failed()
    q = traj.q.copy()
    q[5, 2] = 3.3
    out = JointTrajectory(traj.t, q, traj.qd, traj.qdd, traj.duration, traj.joint_names)
    assert any("leave their limits" in f for f in check_trajectory(out, arm).failures)


def test_bunched_nodes_fall_back_to_chord_knots(shared_data, arm):
    """A map whose last nodes bunch up (steps ~1e-6 rad, no end constraint): TOPP-RA fails on centripetal
    knots (path speeds q'(s) ~ 1e-3); the fallback to chord knots plans it, and the checks pass."""
    import elmap_cvx as em
    from elmap_cvx.robot.jerk import jerk_limited

    demo = datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    X = demo.positions
    vias = [em.ViaPoint(X[s] - [0, 0, 0.005], node=k, soft=True) for s, k in ((1580, 33), (3060, 66))]
    rep = em.fit(demo, n_nodes=100, constraints=vias, lam=0.01, mu=0.01)
    ik = arm.ik(rep.nodes, orientations_from_demonstration(rep.nodes, demo), demo.extras["joint_positions"][0])
    assert np.sort(np.abs(np.diff(ik.q, axis=0)).max(axis=1))[5] < 1e-5  # the bunched tail
    with pytest.raises(TimeParameterizationError, match="not controllable"):
        time_parameterize(ik.q, arm, knots_fallback=False)
    traj = time_parameterize(ik.q, arm)
    assert traj.info["knots"] == "chord" and "centripetal knots failed" in traj.info["knots_fallback"]
    assert check_trajectory(traj, arm, rep.nodes).ok
    smooth = jerk_limited(ik.q, arm)
    assert smooth.info["knots"] == "chord" and check_trajectory(smooth, arm, rep.nodes).ok


def test_refinement_stops_at_the_grid_cap(pressing, arm):
    """max_gridpoints bounds TOPP-RA's refined grid; the profile is then slowed uniformly and still passes."""
    _, _, ik, free = pressing
    capped = time_parameterize(ik.q, arm, grid_points=50, max_gridpoints=140)  # the first grid: 129 points
    assert capped.info["gridpoints"] <= 140 < free.info["gridpoints"]
    assert check_trajectory(capped, arm).ok
    assert capped.duration >= free.duration * 0.999
