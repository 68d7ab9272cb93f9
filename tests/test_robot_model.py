"""elmap_cvx.robot.model: the UR5e against the real recordings, user URDFs, limits and bad input."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from elmap_cvx import datasets
from elmap_cvx.robot import JointLimits, RobotModel, UR5e, ur5e_urdf
from elmap_cvx.robot.model import UR5E_JOINT_NAMES

RECORDINGS = ("pressing", "pushing_1", "pushing_2", "pushing_3")
PROJECT_ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def arm() -> UR5e:
    return UR5e()


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@pytest.mark.parametrize("name", RECORDINGS)
def test_fk_reproduces_every_recorded_tool_pose(shared_data, arm, name):
    """Nominal kinematics vs a calibrated robot: a few mm, a fraction of a degree (all samples)."""
    demo = datasets.ur5e(shared_data / "ur5e" / f"{name}.h5")[0]
    P, quats = arm.fk_batch(demo.extras["joint_positions"])
    pos_err = np.linalg.norm(P - demo.positions, axis=1)
    ang_err = (Rotation.from_quat(quats).inv() * Rotation.from_quat(demo.extras["quaternion_xyzw"])).magnitude()
    print(
        f"{name}: {demo.n_samples} samples, FK position error max {pos_err.max() * 1e3:.3f} mm "
        f"(mean {pos_err.mean() * 1e3:.3f}), orientation error max {np.degrees(ang_err.max()):.4f} deg"
    )
    assert pos_err.max() < 3e-3
    assert np.degrees(ang_err.max()) < 0.5


def _dh_fk(q: np.ndarray) -> np.ndarray:
    """Tool pose (4, 4) from the published standard DH table of the UR5e (independent of the URDF)."""
    a = [0, -0.425, -0.3922, 0, 0, 0]
    d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]
    alpha = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]
    T = np.eye(4)
    for th, ai, di, al in zip(q, a, d, alpha):
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array(
            [[ct, -st * ca, st * sa, ai * ct], [st, ct * ca, -ct * sa, ai * st], [0, sa, ca, di], [0, 0, 0, 1]]
        )
    return T


def test_fk_equals_the_dh_table(arm):
    """base and tool0 are the DH base and flange frames: FK equals the DH product exactly."""
    rng = np.random.default_rng(0)
    for q in np.vstack([np.zeros(6), rng.uniform(-math.pi, math.pi, (25, 6))]):
        R, p = arm.pose(q)
        T = _dh_fk(q)
        np.testing.assert_allclose(p, T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-12)


def test_fk_single_and_batch_agree_and_do_not_touch_input(arm):
    rng = np.random.default_rng(1)
    Q = _readonly(rng.uniform(-3, 3, (20, 6)))
    P, quats = arm.fk_batch(Q)
    for k in range(0, 20, 7):
        p, qt = arm.fk(Q[k])
        np.testing.assert_allclose(p, P[k], atol=1e-15)
        assert abs(abs(float(qt @ quats[k])) - 1) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)


def test_jacobian_matches_finite_differences(arm):
    rng = np.random.default_rng(2)
    q = rng.uniform(-2, 2, 6)
    J = arm.jacobian(q)
    R0, p0 = arm.pose(q)
    h = 1e-7
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        R1, p1 = arm.pose(q + dq)
        np.testing.assert_allclose((p1 - p0) / h, J[:3, j], atol=1e-6)
        omega = Rotation.from_matrix(R1 @ R0.T).as_rotvec() / h  # R1 = exp(omega h) R0, base axes
        np.testing.assert_allclose(omega, J[3:, j], atol=1e-6)


def test_ur5e_limits_and_names(arm):
    lim = arm.limits
    assert arm.joint_names == UR5E_JOINT_NAMES
    np.testing.assert_allclose(lim.upper, [2 * math.pi] * 2 + [math.pi] + [2 * math.pi] * 3)
    np.testing.assert_allclose(lim.lower, -lim.upper)
    np.testing.assert_allclose(lim.velocity, math.pi)
    np.testing.assert_allclose(lim.acceleration, 5.0)
    assert arm.model.nq == arm.model.nv == 6  # revolute, not continuous
    assert arm.model.existFrame("base") and arm.model.existFrame("tool0")
    np.testing.assert_allclose(UR5e(acceleration_limit=2.5).limits.acceleration, 2.5)
    np.testing.assert_allclose(UR5e(acceleration_limit=[1, 2, 3, 4, 5, 6]).limits.acceleration, [1, 2, 3, 4, 5, 6])
    with pytest.raises(ValueError, match="acceleration_limits"):
        UR5e(acceleration_limit=0.0)
    with pytest.raises(ValueError, match="acceleration_limits"):
        UR5e(acceleration_limit=[1, 2])


def test_user_urdf_path_gives_the_same_model(tmp_path, arm):
    path = tmp_path / "ur5e.urdf"
    path.write_text(ur5e_urdf())
    user = RobotModel.from_urdf(path, acceleration_limits=3.0)
    np.testing.assert_allclose(user.limits.velocity, arm.limits.velocity)
    np.testing.assert_allclose(user.limits.upper, arm.limits.upper)
    np.testing.assert_allclose(user.limits.acceleration, 3.0)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-3, 3, (10, 6)):
        p1, q1 = arm.fk(q)
        p2, q2 = user.fk(q)
        np.testing.assert_allclose(p1, p2, atol=1e-14)
        assert abs(abs(float(q1 @ q2)) - 1) < 1e-12


def test_user_urdf_limits_are_read_from_the_file(tmp_path):
    text = ur5e_urdf().replace('velocity="3.141592653589793"', 'velocity="1.5"', 1)
    path = tmp_path / "slow.urdf"
    path.write_text(text)
    model = RobotModel.from_urdf(path)
    assert model.limits.velocity[0] == 1.5 and model.limits.velocity[1] == pytest.approx(math.pi)


def test_urdf_without_the_named_frame_is_a_clear_error(tmp_path):
    path = tmp_path / "no_tool.urdf"
    path.write_text(ur5e_urdf().replace("tool0", "tool_flange"))
    with pytest.raises(ValueError, match=r"tool_frame 'tool0' is not a frame"):
        RobotModel.from_urdf(path)
    with pytest.raises(ValueError, match=r"base_frame 'world' is not a frame"):
        RobotModel.from_urdf(tmp_path / "no_tool.urdf", base_frame="world", tool_frame="tool_flange")
    # the renamed frame works when named
    assert RobotModel.from_urdf(path, tool_frame="tool_flange").n_joints == 6


def test_bad_urdfs(tmp_path):
    with pytest.raises(FileNotFoundError):
        RobotModel.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(ValueError, match="not a valid URDF|URDF"):
        RobotModel("<robot name='x'><link", source="broken")
    cont = ur5e_urdf().replace('name="wrist_3_joint" type="revolute"', 'name="wrist_3_joint" type="continuous"')
    with pytest.raises(ValueError, match="wrist_3_joint.*continuous|continuous.*revolute"):
        RobotModel(cont)
    with pytest.raises(ValueError, match="base frame 'wrist_1_link' moves"):
        RobotModel(ur5e_urdf(), base_frame="wrist_1_link")


def test_bad_configurations(arm):
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        arm.fk(np.zeros(5))
    with pytest.raises(ValueError, match="NaN"):
        arm.fk([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="fk_batch"):
        arm.pose(np.zeros((2, 6)))


def test_joint_limits_validation():
    with pytest.raises(ValueError, match="upper position limit"):
        JointLimits([0, 1], [0, 2], [1, 1], [1, 1])
    with pytest.raises(ValueError, match="velocity limit of joint 1"):
        JointLimits([0, 0], [1, 1], [1, 0], [1, 1])
    lim = JointLimits([0, 0], [1, 1], [1, 2], [3, 4])
    np.testing.assert_allclose(lim.scaled(0.5, 0.25).velocity, [0.5, 1])
    np.testing.assert_allclose(lim.scaled(0.5, 0.25).acceleration, [0.75, 1])
    with pytest.raises(ValueError, match="velocity_scale"):
        lim.scaled(0.0)
    with pytest.raises(ValueError, match="acceleration_scale"):
        lim.scaled(1.0, float("nan"))


def test_core_package_does_not_import_pinocchio():
    code = "import sys, elmap_cvx; print('pinocchio' in sys.modules, 'toppra' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PROJECT_ROOT, check=True)
    assert out.stdout.split() == ["False", "False"]
    code = "import elmap_cvx.robot as r; print(type(r.UR5e()).__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PROJECT_ROOT, check=True)
    assert out.stdout.strip() == "UR5e"
