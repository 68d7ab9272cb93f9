"""Tests written for the mutants of elmap_cvx/robot/checks.py (issue 18, tests/MUTANTS.md): every
measured ratio and error of ``check_trajectory`` against its definition computed by hand on synthetic
trajectories of the UR5e, each check failing just past its tolerance and passing just inside it, with a
message that names the quantity, and ``polyline_distance`` against dense sampling of the segments."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from elmap_cvx.robot import JointTrajectory, UR5e, check_trajectory
from elmap_cvx.robot.checks import TrajectoryCheckError, polyline_distance, stream_acceleration_steps


@pytest.fixture(scope="module")
def arm():
    return UR5e()


def _sine(arm, amp=0.5, omega=2.0, rate=500.0, T=1.0, **kw):
    """q_j = q0_j + amp_j sin(omega t) with exact derivatives, sampled at ``rate`` for T seconds."""
    t = np.arange(int(round(T * rate)) + 1) / rate
    q0 = 0.5 * (arm.limits.lower + arm.limits.upper) + np.array([0.1, -0.2, 0.3, 0.0, 0.2, -0.1])
    a = np.broadcast_to(np.asarray(amp, dtype=float), (6,)) * np.linspace(1.0, 0.5, 6)
    s, co = np.sin(omega * t)[:, None], np.cos(omega * t)[:, None]
    return JointTrajectory(t, q0 + a * s, a * omega * co, -a * omega**2 * s, T, **kw)


def test_ratios_by_hand(arm):
    traj = _sine(arm)
    r = check_trajectory(traj, arm)
    vmax, amax = arm.limits.velocity, arm.limits.acceleration
    assert r.velocity_ratio == pytest.approx(np.max(np.abs(traj.qd) / vmax), rel=1e-12)
    assert r.acceleration_ratio == pytest.approx(np.max(np.abs(traj.qdd) / amax), rel=1e-12)
    steps = np.abs(np.diff(traj.q, axis=0)) / (vmax * np.diff(traj.t)[:, None])
    assert r.sample_step_ratio == pytest.approx(steps.max(), rel=1e-12)
    assert r.position_violation == 0.0 and r.ok and r.failures == ()
    assert r.nodes_at_waypoint_times is False
    assert r.node_position_error is None and r.path_deviation is None and r.fd_jerk_ratio is None
    # the limits the trajectory was planned with win over the model's
    scaled = _sine(arm, velocity_limit=0.5 * vmax, acceleration_limit=0.25 * amax)
    rs = check_trajectory(scaled, arm)
    assert rs.velocity_ratio == pytest.approx(2 * r.velocity_ratio, rel=1e-12)
    assert rs.acceleration_ratio == pytest.approx(4 * r.acceleration_ratio, rel=1e-12)
    assert rs.sample_step_ratio == pytest.approx(2 * r.sample_step_ratio, rel=1e-12)
    assert rs.tolerances == dict(
        ratio_tol=1.01, node_tolerance=1e-3, orientation_tolerance=1e-3, path_tolerance=None, fd_tol=1.02, step_tol=1.05
    )


def test_one_sample_has_no_step(arm):
    q = 0.5 * (arm.limits.lower + arm.limits.upper)[None]
    r = check_trajectory(JointTrajectory([0.0], q, 0 * q, 0 * q, 0.0), arm)
    assert r.sample_step_ratio == 0.0 and r.ok


@pytest.mark.parametrize("which, limit", [("velocity", "velocity_limit"), ("acceleration", "acceleration_limit")])
def test_velocity_and_acceleration_fail_just_past_the_tolerance(arm, which, limit):
    base = check_trajectory(_sine(arm), arm)
    ratio = base.velocity_ratio if which == "velocity" else base.acceleration_ratio
    model = arm.limits.velocity if which == "velocity" else arm.limits.acceleration
    for factor, ok in ((1.005, True), (1.015, False)):
        traj = _sine(arm, **{limit: model * ratio / factor})
        r = check_trajectory(traj, arm, ratio_tol=1.01)
        got = r.velocity_ratio if which == "velocity" else r.acceleration_ratio
        assert got == pytest.approx(factor, rel=1e-9)
        assert r.ok is ok
        if not ok:
            assert f"joint {which} reaches {factor:.4f}x its limit (allowed 1.01x)" in r.failures


def test_a_jump_between_samples_fails(arm):
    traj = _sine(arm)
    q = traj.q.copy()
    q[300:, 1] += 0.02  # 0.02 rad in 2 ms: 10 rad/s > pi
    r = check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0), arm)
    assert r.sample_step_ratio > 3.0
    assert any(
        f.startswith("a joint jumps ") and f.endswith("x the distance its velocity limit allows between two samples")
        for f in r.failures
    )
    with pytest.raises(TrajectoryCheckError, match="^trajectory check failed: a joint jumps"):
        r.raise_if_failed()
    with pytest.raises(TrajectoryCheckError):
        check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0), arm, raise_on_failure=True)
    assert check_trajectory(traj, arm, raise_on_failure=True).raise_if_failed().ok


def test_position_violation_is_the_distance_outside(arm):
    traj = _sine(arm)
    q = traj.q.copy()
    q[10, 2] = arm.limits.upper[2] + 0.25
    q[20, 0] = arm.limits.lower[0] - 0.125
    r = check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0), arm)
    assert r.position_violation == pytest.approx(0.25)
    assert "joint positions leave their limits by 0.25 rad" in r.failures


def _jerk_limited(arm, jerk_scale=1.0, rest=True):
    """A smooth rest-to-rest move q = q0 + A (1 - cos(pi t / T)) / 2 ... built from its samples so the
    finite differences are those of the samples; jerk_limit from the exact jerk times jerk_scale."""
    rate, T = 500.0, 1.0
    t = np.arange(int(rate * T) + 1) / rate
    q0 = 0.5 * (arm.limits.lower + arm.limits.upper)
    A = np.array([0.4, -0.3, 0.2, 0.1, -0.2, 0.3])
    w = np.pi / T
    s = 0.5 * (1 - np.cos(w * t))[:, None] if rest else np.sin(w * t)[:, None]
    # a quintic-like rest-to-rest profile: s(t) = 10 u^3 - 15 u^4 + 6 u^5 (zero velocity and acceleration at the ends)
    u = (t / T)[:, None]
    s = 10 * u**3 - 15 * u**4 + 6 * u**5 if rest else s
    sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / T if rest else w * np.cos(w * t)[:, None]
    sdd = (60 * u - 180 * u**2 + 120 * u**3) / T**2 if rest else -(w**2) * np.sin(w * t)[:, None]
    q, qd, qdd = q0 + A * s, A * sd, A * sdd
    jerk = np.abs(np.diff(qdd, axis=0)) / np.diff(t)[:, None]
    jmax = jerk.max(axis=0) / jerk_scale
    return JointTrajectory(t, q, qd, qdd, T, jerk_limit=jmax), jerk, jmax


def test_jerk_limited_finite_differences_by_hand(arm):
    traj, jerk, jmax = _jerk_limited(arm)
    r = check_trajectory(traj, arm)
    dt = np.diff(traj.t)[:, None]
    vmax, amax = arm.limits.velocity, arm.limits.acceleration
    assert r.fd_velocity_ratio == pytest.approx(np.max(np.abs(np.diff(traj.q, axis=0)) / (vmax * dt)), rel=1e-12)
    assert r.fd_acceleration_ratio == pytest.approx(np.max(np.abs(np.diff(traj.qd, axis=0)) / (amax * dt)), rel=1e-12)
    assert r.fd_jerk_ratio == pytest.approx(1.0, rel=1e-12)
    # the acceleration step of the positions alone: |diff(q, 3)| / (jerk_limit dt^3) at this fixed rate
    by_hand = np.abs(np.diff(traj.q, 3, axis=0)) / (jmax * 0.002**3)
    assert r.acceleration_step_ratio == pytest.approx(by_hand.max(), rel=1e-6)
    assert 0.98 < r.acceleration_step_ratio < 1.0  # the samples' third differences average the jerk
    assert r.end_speed == pytest.approx(max(np.abs(traj.qd[[0, -1]]).max(), np.abs(traj.qdd[[0, -1]]).max()), abs=1e-15)
    assert r.end_speed <= 1e-9 and r.ok
    assert "finite differences: velocity" in r.summary() and "jerk 1.0000x" in r.summary()


def test_jerk_limited_checks_fail_past_their_tolerances(arm):
    traj, _, _ = _jerk_limited(arm, jerk_scale=1.03)  # jerk 1.03x: past fd_tol 1.02, inside step_tol 1.05
    r = check_trajectory(traj, arm)
    assert r.fd_jerk_ratio == pytest.approx(1.03, rel=1e-9)
    assert "finite-difference joint jerk reaches 1.0300x its limit (allowed 1.02x)" in r.failures
    assert not any(f.startswith("the acceleration steps") for f in r.failures)
    traj, _, jmax = _jerk_limited(arm, jerk_scale=1.08)
    r = check_trajectory(traj, arm)
    steps = np.abs(np.diff(traj.q, 3, axis=0)) / (jmax * 0.002**3)
    assert r.acceleration_step_ratio == pytest.approx(steps.max(), rel=1e-6) and r.acceleration_step_ratio > 1.05
    k = int(np.argmax(steps.max(axis=1)))
    assert (
        f"the acceleration of the positions steps by {steps.max():.3f}x jerk_limit dt at t = {traj.t[k + 1]:.3f} s "
        "(allowed 1.05x)" in r.failures
    )
    traj, _, _ = _jerk_limited(arm, jerk_scale=1.015)
    assert check_trajectory(traj, arm).ok
    # velocity and acceleration by finite differences against scaled limits
    traj, _, jmax = _jerk_limited(arm)
    r0 = check_trajectory(traj, arm)
    slow = JointTrajectory(
        traj.t,
        traj.q,
        traj.qd,
        traj.qdd,
        1.0,
        jerk_limit=jmax,
        velocity_limit=arm.limits.velocity * r0.fd_velocity_ratio / 1.03,
        acceleration_limit=arm.limits.acceleration * r0.fd_acceleration_ratio / 1.04,
    )
    fails = check_trajectory(slow, arm).failures
    assert any(f.startswith("finite-difference joint velocity reaches 1.0300x") for f in fails)
    assert any(f.startswith("finite-difference joint acceleration reaches 1.0400x") for f in fails)


def test_a_jerk_limited_trajectory_must_start_and_end_at_rest(arm):
    traj, _, _ = _jerk_limited(arm, rest=False)
    r = check_trajectory(traj, arm)
    assert r.end_speed > 1e-3
    assert any(f.startswith("not at rest at the ends (|qd| or |qdd| = ") for f in r.failures)


def test_nodes_at_waypoint_times_and_their_orientations(arm):
    traj0 = _sine(arm)
    wt = np.array([0.0, 0.25, 0.5, 1.0])
    traj = JointTrajectory(traj0.t, traj0.q, traj0.qd, traj0.qdd, 1.0, waypoint_times=wt)
    qw, _, _ = traj.state_at(wt)
    R, P = arm.rotations_batch(qw)
    r = check_trajectory(traj, arm, P, R)
    assert r.nodes_at_waypoint_times and r.ok
    assert r.node_position_error < 1e-6 and r.node_orientation_error < 1e-6
    shifted = P.copy()
    shifted[2, 0] += 2e-3
    r = check_trajectory(traj, arm, shifted, R)
    assert r.node_position_error == pytest.approx(2e-3, rel=1e-3)
    assert "tool misses a node by 2.000 mm (allowed 1 mm)" in r.failures
    turned = Rotation.from_rotvec([0.0, 0.0, 0.01]).as_matrix() @ R
    r = check_trajectory(traj, arm, P, turned)
    assert r.node_orientation_error == pytest.approx(0.01, rel=1e-3)
    assert any(f.startswith("tool orientation misses a node by 0.01 rad (allowed 0.001 rad)") for f in r.failures)
    assert check_trajectory(traj, arm, shifted, R, node_tolerance=3e-3).ok
    assert check_trajectory(traj, arm, P, turned, orientation_tolerance=0.02).ok


def test_nodes_without_waypoint_times_use_the_nearest_sample(arm):
    traj = _sine(arm)
    _, P = arm.rotations_batch(traj.q)
    nodes = P[[0, 100, 400]] + np.array([0.0, 0.0, 5e-4])
    r = check_trajectory(traj, arm, nodes)
    assert not r.nodes_at_waypoint_times
    expected = max(np.linalg.norm(P - y, axis=1).min() for y in nodes)
    assert r.node_position_error == pytest.approx(expected, rel=1e-12)
    assert r.ok
    with pytest.raises(ValueError) as info:
        check_trajectory(traj, arm, nodes, np.eye(3))
    assert str(info.value) == (
        "orientations can only be checked with waypoint times matching the nodes "
        "(trajectory has None waypoint times, 3 nodes)"
    )


def test_path_deviation_and_its_window(arm):
    traj = _sine(arm)
    _, P = arm.rotations_batch(traj.q)
    nodes = P[[0, 250, 500]]
    r = check_trajectory(traj, arm, nodes)
    assert r.path_deviation == pytest.approx(polyline_distance(P, nodes).max(), rel=1e-12)
    assert r.ok  # reported, not a failure without path_tolerance
    tight = check_trajectory(traj, arm, nodes, path_tolerance=0.5 * r.path_deviation)
    assert any(f.startswith("tool leaves the node polyline by ") for f in tight.failures)
    assert check_trajectory(traj, arm, nodes, path_tolerance=2 * r.path_deviation).ok
    window = check_trajectory(traj, arm, nodes, path_window=(0.2, 0.3))
    inside = (traj.t >= 0.2 - 1e-12) & (traj.t <= 0.3 + 1e-12)
    assert window.path_deviation == pytest.approx(polyline_distance(P[inside], nodes).max(), rel=1e-12)
    assert check_trajectory(traj, arm, nodes, path_window=(5.0, 6.0)).path_deviation == 0.0


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda arm: check_trajectory("traj", arm), TypeError, "traj must be a JointTrajectory, got str"),
        (
            lambda arm: check_trajectory(
                JointTrajectory([0.0], np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)), 0.0), arm
            ),
            ValueError,
            "trajectory has 2 joints, the model 6",
        ),
        (
            lambda arm: check_trajectory(_sine(arm), arm, np.zeros((3, 2))),
            ValueError,
            "nodes must have shape (N, 3) [m], got (3, 2)",
        ),
        (
            lambda arm: check_trajectory(_sine(arm), arm, np.full((3, 3), np.nan)),
            ValueError,
            "nodes contain NaN or inf",
        ),
        (
            lambda arm: check_trajectory(_sine(arm), arm, None, np.eye(3)),
            ValueError,
            "orientations given without nodes",
        ),
    ],
)
def test_bad_arguments(arm, call, error, message):
    with pytest.raises(error) as info:
        call(arm)
    assert str(info.value).startswith(message), str(info.value)


def test_summary_lists_every_measured_quantity(arm):
    traj = _sine(arm)
    _, P = arm.rotations_batch(traj.q)
    r = check_trajectory(traj, arm, P[[0, 500]])
    s = r.summary()
    assert s.startswith("OK: velocity ") and "acceleration " in s and "position outside limits 0 rad" in s
    assert "sample step " in s and "node position error " in s and "path deviation " in s
    q = traj.q.copy()
    q[5, 2] = 10.0
    bad = check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0), arm)
    assert bad.summary().startswith("FAILED: ") and bad.summary().endswith(" -- " + "; ".join(bad.failures))


def _polyline_distance_by_sampling(P, V, samples=20001):
    if len(V) == 1:
        return np.linalg.norm(P - V[0], axis=1)
    pts = np.concatenate([a + np.linspace(0.0, 1.0, samples)[:, None] * (b - a) for a, b in zip(V[:-1], V[1:])])
    return np.array([np.linalg.norm(pts - p, axis=1).min() for p in P])


@pytest.mark.parametrize(
    "V",
    [
        np.array([[0.3, -0.2, 0.5]]),
        np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 1.0]]),  # with a zero-length segment
        np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.1]]),
    ],
)
def test_polyline_distance_by_dense_sampling(V):
    rng = np.random.default_rng(len(V))
    P = rng.uniform(-1.0, 2.0, (25, 3))
    got = polyline_distance(P, V, chunk=7)  # several chunks and a short last one
    np.testing.assert_allclose(got, _polyline_distance_by_sampling(P, V), atol=2e-4)
    assert np.all(got <= _polyline_distance_by_sampling(P, V) + 1e-12)
    np.testing.assert_array_equal(polyline_distance(P, V), got)


def test_summary_and_message_formats(arm):
    traj0 = _sine(arm)
    wt = np.array([0.0, 0.5, 1.0])
    traj = JointTrajectory(traj0.t, traj0.q, traj0.qd, traj0.qdd, 1.0, waypoint_times=wt)
    qw, _, _ = traj.state_at(wt)
    _, P = arm.rotations_batch(qw)
    shifted = P.copy()
    shifted[1, 2] += 2.5e-3
    r = check_trajectory(traj, arm, shifted, node_tolerance=5e-3)
    s = r.summary()
    assert s.startswith(f"OK: velocity {r.velocity_ratio:.4f}x, acceleration {r.acceleration_ratio:.4f}x, ")
    assert f"node position error {r.node_position_error * 1e3:.4f} mm" in s and "error 2.5000 mm" in s
    assert s.endswith(f", path deviation {r.path_deviation * 1e3:.2f} mm")
    assert r.path_deviation > 1e-3  # so the mm figure is not 0.00 whatever the scale
    q = traj.q.copy()
    q[300:, 1] += 0.02
    q[10, 2] = arm.limits.upper[2] + 0.25
    bad = check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0), arm)
    assert len(bad.failures) == 2
    with pytest.raises(TrajectoryCheckError) as info:
        bad.raise_if_failed()
    assert str(info.value) == "trajectory check failed: " + "; ".join(bad.failures)


def test_two_samples_and_one_sample_of_a_jerk_limited_trajectory(arm):
    q0 = 0.5 * (arm.limits.lower + arm.limits.upper)
    q = np.vstack([q0, q0 + 0.01])  # 0.01 rad in 2 ms: 5 rad/s > pi
    z = np.zeros_like(q)
    r = check_trajectory(JointTrajectory([0.0, 0.002], q, z, z, 0.002, jerk_limit=np.full(6, 100.0)), arm)
    assert r.sample_step_ratio == pytest.approx(0.01 / (np.pi * 0.002))
    assert r.fd_velocity_ratio == pytest.approx(0.01 / (np.pi * 0.002)) and r.fd_jerk_ratio == 0.0
    assert r.acceleration_step_ratio == 0.0  # two samples carry no acceleration step
    one = check_trajectory(JointTrajectory([0.0], q[:1], z[:1], z[:1], 0.0, jerk_limit=np.full(6, 100.0)), arm)
    assert one.ok and one.fd_jerk_ratio is None and one.end_speed is None


def test_a_small_end_speed_fails_the_rest_check(arm):
    traj, _, jmax = _jerk_limited(arm)
    qd = traj.qd.copy()
    qd[-1, 3] = 1e-3
    r = check_trajectory(JointTrajectory(traj.t, traj.q, qd, traj.qdd, 1.0, jerk_limit=jmax), arm)
    assert r.end_speed == pytest.approx(1e-3)
    assert "not at rest at the ends (|qd| or |qdd| = 0.001)" in r.failures


def test_the_acceleration_step_is_placed_at_its_sample(arm):
    traj, _, jmax = _jerk_limited(arm)
    q = traj.q.copy()
    q[300:, 2] += 0.01 * (traj.t[300:] - traj.t[300])  # a kink of 0.01 rad/s at sample 300, in q alone
    r = check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0, jerk_limit=jmax), arm)
    ratio = np.abs(np.diff(q, 3, axis=0)) / (jmax * 0.002**3)
    k = int(np.argmax(ratio.max(axis=1)))  # the step from a_k (at t_{k+1}) to a_{k+1}
    assert k in (298, 299) and ratio.max() > 50
    assert r.acceleration_step_ratio == pytest.approx(ratio.max(), rel=1e-6)
    assert (
        f"the acceleration of the positions steps by {ratio.max():.3f}x jerk_limit dt at t = {traj.t[k + 1]:.3f} s "
        "(allowed 1.05x)" in r.failures
    )


def test_positions_that_do_not_match_their_derivatives_fail_the_step_check(arm):
    """The sampled qd and qdd are those of the smooth move, q has a kink: only the positions show it, and a
    position-streaming controller sees only them. (Before 2026-12-23 the step ratio was computed from qdd,
    the same number as the finite-difference jerk, and this trajectory passed every check.)"""
    traj, _, jmax = _jerk_limited(arm)
    q = traj.q.copy()
    q[250:, 0] += 1e-3 * (traj.t[250:] - traj.t[250])  # 1 mrad/s: far inside every velocity check
    r = check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0, jerk_limit=jmax), arm)
    assert r.fd_jerk_ratio == pytest.approx(1.0, rel=1e-12) and r.fd_velocity_ratio < 0.5
    assert r.acceleration_step_ratio > 5.0
    assert len(r.failures) == 1 and r.failures[0].startswith("the acceleration of the positions steps by ")
    assert not check_trajectory(JointTrajectory(traj.t, q, traj.qd, traj.qdd, 1.0, jerk_limit=jmax), arm).ok


def test_stream_acceleration_steps_by_hand_on_uneven_samples():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.5e-3, 3e-3, 40))
    jmax = np.array([50.0, 80.0])
    # constant acceleration: a_k is exact on any grid, so no step at all
    quad = np.column_stack([3.0 * t**2, -1.5 * t**2 + t])
    ratios, times = stream_acceleration_steps(t, quad, jmax)
    assert ratios.shape == (37, 2) and times.shape == (37,)
    assert np.abs(ratios).max() < 1e-6
    # any positions: the definition, one sample at a time
    q = rng.normal(size=(40, 2))
    ratios, times = stream_acceleration_steps(t, q, jmax)
    for k in range(37):
        v = [(q[i + 1] - q[i]) / (t[i + 1] - t[i]) for i in range(k, k + 3)]
        m = [(t[i] + t[i + 1]) / 2 for i in range(k, k + 3)]
        a0, a1 = (v[1] - v[0]) / (m[1] - m[0]), (v[2] - v[1]) / (m[2] - m[1])
        c0, c1 = (m[0] + m[1]) / 2, (m[1] + m[2]) / 2
        np.testing.assert_allclose(ratios[k], np.abs(a1 - a0) / (jmax * (c1 - c0)), rtol=1e-12)
        assert times[k] == pytest.approx(c0, rel=1e-15)
    # at a fixed rate: |diff(q, 3)| / (jerk_limit dt^3), the step starting at t_{k+1}
    tu = np.arange(40) * 0.002
    ratios, times = stream_acceleration_steps(tu, q, jmax)
    np.testing.assert_allclose(ratios, np.abs(np.diff(q, 3, axis=0)) / (jmax * 0.002**3), rtol=1e-9)
    np.testing.assert_allclose(times, tu[1:-2], rtol=1e-12)
    # fewer than four samples: no step to measure
    for K in (1, 2, 3):
        ratios, times = stream_acceleration_steps(tu[:K], q[:K], jmax)
        assert ratios.shape == (0, 2) and times.shape == (0,)


def test_path_window_of_one_sample_and_the_path_message(arm):
    traj = _sine(arm)
    _, P = arm.rotations_batch(traj.q)
    nodes = P[[0, 500]]
    for t0 in (0.2, 0.5):
        k = int(round(t0 * 500))
        assert traj.t[k] == t0
        r = check_trajectory(traj, arm, nodes, path_window=(t0, t0))
        assert r.path_deviation == pytest.approx(float(polyline_distance(P[k : k + 1], nodes)[0]), rel=1e-12)
    full = check_trajectory(traj, arm, nodes)
    tol = 0.5 * full.path_deviation
    r = check_trajectory(traj, arm, nodes, path_tolerance=tol)
    assert r.tolerances["path_tolerance"] == tol
    assert (
        f"tool leaves the node polyline by {full.path_deviation * 1e3:.2f} mm (allowed {tol * 1e3:g} mm)" in r.failures
    )


def test_nearest_sample_of_many_nodes_takes_the_loop(arm):
    # 2001 samples x 2001 nodes > 4e6 distances: the nodes are matched one at a time
    t = np.arange(2001) / 500.0
    q0 = 0.5 * (arm.limits.lower + arm.limits.upper)
    q = q0 + 0.3 * np.sin(t)[:, None] * np.linspace(1.0, 0.5, 6)
    traj = JointTrajectory(
        t,
        q,
        0.3 * np.cos(t)[:, None] * np.linspace(1.0, 0.5, 6),
        -0.3 * np.sin(t)[:, None] * np.linspace(1.0, 0.5, 6),
        t[-1],
    )
    _, P = arm.rotations_batch(q)
    nodes = P + np.array([0.0, 3e-4, 4e-4])  # every node 0.5 mm from its sample, or nearer another
    r = check_trajectory(traj, arm, nodes)
    expected = max(np.linalg.norm(P - y, axis=1).min() for y in nodes)
    assert r.node_position_error == pytest.approx(expected, rel=1e-12)
    assert 0.0 < r.node_position_error <= 5e-4 + 1e-12


def test_orientations_need_one_waypoint_time_per_node(arm):
    traj0 = _sine(arm)
    traj = JointTrajectory(traj0.t, traj0.q, traj0.qd, traj0.qdd, 1.0, waypoint_times=np.array([0.0, 1.0]))
    _, P = arm.rotations_batch(traj.q)
    with pytest.raises(ValueError) as info:
        check_trajectory(traj, arm, P[[0, 100, 200, 500]], np.eye(3))
    assert str(info.value) == (
        "orientations can only be checked with waypoint times matching the nodes "
        "(trajectory has 2 waypoint times, 4 nodes)"
    )
