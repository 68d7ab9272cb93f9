"""examples/run_on_ur5e.py: dry run by default; with --host it streams every sample by servoJ (fake ur_rtde)."""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from elmap_cvx import robot

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "run_on_ur5e.py"


@pytest.fixture(scope="module")
def runner():
    spec = importlib.util.spec_from_file_location("run_on_ur5e", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def traj():
    Q = np.array([[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], [0.3, -1.4, 1.5, -1.7, -1.5, 0.2]])
    return robot.jerk_limited(Q, robot.UR5e())


def test_dry_run_sends_nothing(runner, traj, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rtde_control", None)  # importing it would fail
    path = traj.save(tmp_path / "t.npz")
    assert runner.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "dry run" in out and f"{traj.n_samples - 1} servoJ calls" in out


def test_toppra_output_is_not_streamable_under_a_jerk_limit(runner, traj, tmp_path, capsys):
    topp = robot.time_parameterize(traj.q[[0, -1]], robot.UR5e())
    bad = robot.JointTrajectory(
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
        np.full(6, 50.0),
    )
    assert runner.main([str(bad.save(tmp_path / "b.npz"))]) == 2
    assert "finite-difference jerk" in capsys.readouterr().err


def test_streaming_with_a_fake_ur_rtde(runner, traj, tmp_path, monkeypatch):
    sent = []

    class Control:
        def __init__(self, host):
            sent.append(("connect", host))

        def moveJ(self, q, v, a):
            sent.append(("moveJ", q))

        def initPeriod(self):
            return 0

        def servoJ(self, q, v, a, dt, lookahead, gain):
            sent.append(("servoJ", q, dt, lookahead, gain))

        def waitPeriod(self, t):
            pass

        def servoStop(self):
            sent.append(("servoStop",))

        def stopScript(self):
            sent.append(("stopScript",))

    class Receive:
        def __init__(self, host):
            pass

        def getActualQ(self):
            return list(traj.q[0] + 1e-4)

    monkeypatch.setitem(sys.modules, "rtde_control", types.SimpleNamespace(RTDEControlInterface=Control))
    monkeypatch.setitem(sys.modules, "rtde_receive", types.SimpleNamespace(RTDEReceiveInterface=Receive))
    path = traj.save(tmp_path / "t.npz")
    assert runner.main([str(path), "--host", "10.0.0.2"]) == 0
    servo = [s for s in sent if s[0] == "servoJ"]
    assert len(servo) == traj.n_samples - 1
    np.testing.assert_array_equal(np.array([s[1] for s in servo]), traj.q[1:])
    assert {(s[2], s[3], s[4]) for s in servo} == {(0.002, 0.1, 300)}
    assert sent[-2:] == [("servoStop",), ("stopScript",)]
    # an arm far from the first sample is refused before anything moves
    sent.clear()
    monkeypatch.setattr(Receive, "getActualQ", lambda self: list(traj.q[0] + 0.1))
    assert runner.main([str(path), "--host", "10.0.0.2"]) == 2
    assert not [s for s in sent if s[0] in ("moveJ", "servoJ")]
