"""elmap_cvx.robot.ik: round trips, position-only mode, continuity along a recorded path, and failures."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from elmap_cvx import datasets
from elmap_cvx.robot import IKError, UnreachablePoseError, UR5e, orientations_from_demonstration, solve_path


@pytest.fixture(scope="module")
def arm() -> UR5e:
    return UR5e()


def _random_configurations(arm: UR5e, n: int, seed: int) -> np.ndarray:
    """Random q within the limits, away from the wrist singularity (|sin q5| > 0.1) where a
    6-D pose pins the joints down well."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = rng.uniform(arm.limits.lower, arm.limits.upper)
        if abs(np.sin(q[4])) > 0.1:
            out.append(q)
    return np.array(out)


def _pose_errors(arm: UR5e, q: np.ndarray, p: np.ndarray, R: np.ndarray | None) -> tuple[float, float]:
    R_q, p_q = arm.pose(q)
    ang = 0.0 if R is None else float(Rotation.from_matrix(R @ R_q.T).magnitude())
    return float(np.linalg.norm(p_q - p)), ang


@pytest.mark.parametrize("seed_noise", [0.05, 0.3])
def test_round_trip_full_pose(arm, seed_noise):
    rng = np.random.default_rng(10)
    worst_p = worst_o = 0.0
    for q in _random_configurations(arm, 40, seed=int(seed_noise * 100)):
        R, p = arm.pose(q)
        seed = np.clip(q + rng.normal(0, seed_noise, 6), arm.limits.lower, arm.limits.upper)
        res = arm.ik(p, R, seed)
        ep, eo = _pose_errors(arm, res.q[0], p, R)  # measured by FK, not by the solver's own report
        worst_p, worst_o = max(worst_p, ep), max(worst_o, eo)
        assert res.position_error[0] == pytest.approx(ep, abs=1e-12)
    print(
        f"IK round trip (seed noise {seed_noise} rad): max position error {worst_p:.2e} m, "
        f"max orientation error {worst_o:.2e} rad"
    )
    assert worst_p <= 1e-6 and worst_o <= 1e-5


def test_round_trip_quaternion_input_and_tighter_tolerance(arm):
    q = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p, quat = arm.fk(q)
    res = arm.ik(p, quat, q + 0.1, tol_position=1e-9, tol_orientation=1e-9)
    ep, eo = _pose_errors(arm, res.q[0], p, Rotation.from_quat(quat).as_matrix())
    assert ep <= 1e-9 and eo <= 1e-9
    np.testing.assert_allclose(res.q[0], q, atol=1e-6)  # same branch: the seed was near q


def test_round_trip_position_only(arm):
    rng = np.random.default_rng(11)
    for q in _random_configurations(arm, 30, seed=5):
        p, _ = arm.fk(q)
        seed = np.clip(q + rng.normal(0, 0.2, 6), arm.limits.lower, arm.limits.upper)
        res = arm.ik(p, None, seed)
        assert res.position_only and np.isnan(res.orientation_error).all()
        ep, _ = _pose_errors(arm, res.q[0], p, None)
        assert ep <= 1e-6


def test_position_only_moves_less_than_full_pose(arm):
    """Position-only IK keeps the redundant orientation near the seed (minimum-norm steps)."""
    q0 = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p0, quat0 = arm.fk(q0)
    target = p0 + [0.05, -0.03, 0.02]
    pos_only = arm.ik(target, None, q0)
    full = arm.ik(target, quat0, q0)
    assert np.linalg.norm(pos_only.q[0] - q0) < np.linalg.norm(full.q[0] - q0)


def test_path_along_pressing_recording_is_continuous(shared_data, arm):
    demo = datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    idx = np.linspace(0, demo.n_samples - 1, 100).round().astype(int)
    nodes = demo.positions[idx]
    ori = orientations_from_demonstration(nodes, demo)
    recorded = demo.extras["joint_positions"][idx]
    res = arm.ik(nodes, ori, demo.extras["joint_positions"][0])
    recorded_step = np.abs(np.diff(recorded, axis=0)).max()
    print(f"pressing, 100 nodes: {res.summary()}; recorded joints' largest step {recorded_step:.4f} rad")
    assert res.max_position_error <= 1e-6 and res.max_orientation_error <= 1e-5
    # same branch as the robot used all along (nominal vs calibrated kinematics: ~0.01 rad)
    assert np.abs(res.q - recorded).max() < 0.05
    assert res.max_joint_step < 0.3
    assert res.max_joint_step <= recorded_step + 0.05
    # warm starts: a few Gauss-Newton iterations per node
    assert res.iterations[1:].max() <= 5 and res.iterations[1:].mean() <= 3


@pytest.mark.parametrize("position_only", [False, True])
def test_pushing_path_position_only_and_full(shared_data, arm, position_only):
    demo = datasets.ur5e(shared_data / "ur5e" / "pushing_1.h5")[0]
    idx = np.linspace(0, demo.n_samples - 1, 100).round().astype(int)
    nodes = demo.positions[idx]
    ori = None if position_only else orientations_from_demonstration(nodes, demo)
    res = solve_path(arm, nodes, ori, demo.extras["joint_positions"][0])
    P, _ = arm.fk_batch(res.q)
    assert np.linalg.norm(P - nodes, axis=1).max() <= 1e-6
    assert res.max_joint_step < 0.3


def test_unreachable_pose_names_the_node(arm):
    q0 = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p0, quat = arm.fk(q0)
    path = np.array([p0, p0 + [0.01, 0, 0], p0 + [0.02, 0, 0], [2.0, 0.5, 0.3], p0])
    with pytest.raises(UnreachablePoseError, match=r"node 3:.*beyond the arm's reach") as info:
        arm.ik(path, quat, q0)
    assert info.value.node == 3
    with pytest.raises(UnreachablePoseError, match="node 3"):
        arm.ik(path, None, q0)


def test_pose_inside_the_reach_sphere_but_not_reachable_names_the_node(arm):
    """1.0 m from the shoulder: inside the crude reach bound, outside the real workspace."""
    q0 = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p0, quat = arm.fk(q0)
    centre = arm.first_joint_position()
    direction = (p0 - centre) / np.linalg.norm(p0 - centre)
    far = centre + 1.0 * direction
    assert np.linalg.norm(far - centre) < arm.reach
    path = np.array([p0, p0 + 0.3 * (far - p0), far])
    with pytest.raises(IKError, match=r"node 2: IK did not reach the tolerance") as info:
        arm.ik(path, quat, q0)
    assert info.value.node == 2


def test_joint_limits_are_respected(arm):
    """A target reachable only with the elbow beyond +-pi: the solver stops at the limit and says so."""
    q_far = np.array([0.0, -1.0, 3.4, -1.0, 1.0, 0.0])  # elbow 3.4 rad > pi
    R, p = arm.pose(q_far)
    seed = np.array([0.0, -1.0, 3.0, -1.0, 1.0, 0.0])
    try:
        res = arm.ik(p, R, seed)
    except IKError as exc:
        assert "node 0" in str(exc)
    else:  # another solution within the limits exists: fine, as long as it is within them
        assert np.all(res.q[0] <= arm.limits.upper) and np.all(res.q[0] >= arm.limits.lower)


def test_max_node_step_flags_a_branch_change(arm):
    q0 = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p0, quat = arm.fk(q0)
    path = np.array([p0, p0 + [0.0, 0.0, 0.1]])
    res = arm.ik(path, quat, q0)
    with pytest.raises(IKError, match=r"node 1: joint .* more than max_node_step"):
        arm.ik(path, quat, q0, max_node_step=0.1 * res.max_joint_step)


def test_bad_input(arm):
    q0 = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p0, quat = arm.fk(q0)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        arm.ik(np.zeros((4, 2)), None, q0)
    with pytest.raises(ValueError, match="node 1"):
        arm.ik([p0, [np.nan, 0, 0]], None, q0)
    with pytest.raises(ValueError, match="q_seed"):
        arm.ik(p0, quat, q0[:5])
    with pytest.raises(ValueError, match="q_seed joint 2 .* outside"):
        arm.ik(p0, quat, [0, 0, 4.0, 0, 0, 0])
    with pytest.raises(ValueError, match="2 orientations given for 1 nodes"):
        arm.ik(p0, [quat, quat], q0)


def test_inputs_are_not_modified(arm):
    q0 = np.array([0.3, -1.2, 1.4, -1.5, -1.2, 0.4])
    p0, quat = arm.fk(q0)
    path = np.array([p0, p0 + [0.01, 0, 0]])
    for a in (q0, path, quat):
        a.setflags(write=False)
    res = arm.ik(path, quat, q0)
    assert res.q.shape == (2, 6)
