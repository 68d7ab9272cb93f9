"""elmap_cvx.robot.export: URScript and ROS 2 JointTrajectory YAML round-trip; NPZ keeps the limits."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from elmap_cvx import robot
from elmap_cvx.robot.approach import joint_move
from elmap_cvx.robot.export import read_joint_trajectory_yaml, read_urscript, save_trajectory, to_urscript


@pytest.fixture(scope="module")
def traj():
    arm = robot.UR5e()
    Q = np.array(
        [[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], [0.3, -1.4, 1.5, -1.7, -1.5, 0.2], [0.5, -1.2, 1.2, -1.5, -1.4, 0.5]]
    )
    return robot.jerk_limited(Q, arm)


def test_urscript_round_trip(traj, tmp_path):
    path = save_trajectory(traj, tmp_path / "t.script", tcp=[0, 0, 0.15, 0, 0, 0], payload=1.2)
    text = path.read_text()
    assert text.startswith("def elmap_trajectory():") and text.rstrip().endswith("elmap_trajectory()")
    assert "set_tcp(p[0.0000000000, 0.0000000000, 0.1500000000" in text and "set_payload(1.2000000000)" in text
    assert text.count("servoj(") == traj.n_samples - 1 and "lookahead_time" in text
    t, q = read_urscript(text)
    np.testing.assert_allclose(t, traj.t, atol=1e-9)
    np.testing.assert_allclose(q, traj.q, atol=1e-10)
    # the servoj lines hold t = 0.002, lookahead 0.1, gain 300
    line = next(ln for ln in text.splitlines() if "servoj(" in ln and not ln.strip().startswith("#"))
    assert line.strip().endswith(", 0, 0, 0.002, 0.1, 300)")


def test_urscript_movej_mode_and_bad_options(traj):
    text = to_urscript(traj, mode="movej", stride=100)
    assert "servoj(" not in text and text.count("movej(") >= traj.n_samples // 100
    for kw, msg in (
        (dict(gain=50), "gain must be in"),
        (dict(lookahead_time=1.0), "lookahead_time"),
        (dict(tcp=[0, 0, 0.1]), "tcp must be 6"),
        (dict(payload=9.0), "payload"),
        (dict(mode="movel"), "mode"),
    ):
        with pytest.raises(ValueError, match=msg):
            to_urscript(traj, **kw)


def test_joint_trajectory_yaml_round_trip(traj, tmp_path):
    path = save_trajectory(traj, tmp_path / "t.yaml")
    msg = yaml.safe_load(path.read_text())
    assert msg["joint_names"] == list(traj.joint_names) and len(msg["points"]) == traj.n_samples
    assert set(msg["points"][1]) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}
    assert msg["points"][1]["time_from_start"] == {"sec": 0, "nanosec": 2_000_000}
    back = read_joint_trajectory_yaml(path.read_text())
    np.testing.assert_allclose(back.t, traj.t, atol=1e-9)
    np.testing.assert_array_equal(back.q, traj.q)
    np.testing.assert_array_equal(back.qd, traj.qd)
    np.testing.assert_array_equal(back.qdd, traj.qdd)


def test_npz_keeps_the_limits(traj, tmp_path):
    back = robot.JointTrajectory.load(save_trajectory(traj, tmp_path / "t.npz"))
    np.testing.assert_array_equal(back.jerk_limit, traj.jerk_limit)
    np.testing.assert_array_equal(back.velocity_limit, traj.velocity_limit)
    np.testing.assert_array_equal(back.acceleration_limit, traj.acceleration_limit)
    np.testing.assert_array_equal(back.qddd, traj.qddd)


def test_unknown_extension(traj, tmp_path):
    with pytest.raises(ValueError, match=r"unknown extension '.txt'; use one of .csv, .npz, .script, .yaml, .mcap"):
        save_trajectory(traj, tmp_path / "t.txt")


def test_a_short_move_is_a_valid_stream(tmp_path):
    arm = robot.UR5e()
    m = joint_move(np.zeros(6), np.full(6, 0.01), arm)
    t, q = read_urscript(to_urscript(m))
    assert np.all(np.abs(np.diff(q, axis=0)) <= np.pi * 0.002 * 1.0001)


def test_mcap_round_trip(traj, tmp_path):
    from elmap_cvx.robot.export import read_mcap

    path = save_trajectory(traj, tmp_path / "t.mcap")
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n" and list(tmp_path.iterdir()) == [path]
    back = read_mcap(path)
    assert back.joint_names == traj.joint_names
    np.testing.assert_allclose(back.t, traj.t, atol=1e-9)
    np.testing.assert_array_equal(back.q, traj.q)
    np.testing.assert_array_equal(back.qd, traj.qd)
    np.testing.assert_array_equal(back.qdd, traj.qdd)
