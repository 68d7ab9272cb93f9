"""Stream a planned joint trajectory to a UR5e with ur_rtde's servoJ, dry-run by default.

    elmap-cvx execute ../shared/data/ur5e/pressing.h5 --presses --from-joints Q1,...,Q6 --out pressing.npz
    python examples/run_on_ur5e.py pressing.npz                   # dry run: checks, prints what it would send
    python examples/run_on_ur5e.py pressing.npz --host 192.168.1.10   # connects and moves the arm

The trajectory file is a ``.npz`` (or ``.csv``) written by ``elmap-cvx execute`` or
``JointTrajectory.save``; it should start with the approach move from where the arm is (``--from-joints``
of ``execute``: the arm's actual joints). Before anything is sent the script checks, on the samples
themselves, that it is streamable: a constant 2 ms period, finite-difference speeds, accelerations and
(when the file has a jerk limit) jerks within 1.02x of the limits it was planned under, and rest at
both ends. With ``--host`` it also reads the arm's actual joints (``rtde_receive``) and refuses to start
when they differ from the first sample by more than ``--start-tolerance`` (default 0.01 rad): plan again
from the actual joints instead of letting servoJ jump.

Streaming (``rtde_control``): ``moveJ`` to the first sample at 0.25 rad/s (a no-op when already there),
then one ``servoJ(q, 0, 0, dt, lookahead_time, gain)`` per sample, each 2 ms cycle timed by
``initPeriod`` / ``waitPeriod``; ``servoStop`` and ``stopScript`` at the end or on Ctrl-C. Keep a hand
on the emergency stop.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from elmap_cvx.robot import JointTrajectory


def streamable(traj: JointTrajectory, tol: float = 1.02) -> list[str]:
    """Reasons the samples cannot be streamed as they are (empty: fine)."""
    problems = []
    if traj.n_joints != 6:
        problems.append(f"{traj.n_joints} joints, a UR5e has 6")
    dt = np.diff(traj.t)
    if dt.size == 0 or np.abs(dt - dt[0]).max() > 1e-9:
        problems.append("the samples are not evenly spaced")
        return problems
    h = float(dt[0])
    if abs(h - 0.002) > 1e-9:
        problems.append(f"sample period {h * 1e3:.3f} ms, the controller runs at 2 ms")
    vmax = traj.velocity_limit if traj.velocity_limit is not None else np.full(traj.n_joints, np.pi)
    checks = [("speed", np.abs(np.diff(traj.q, axis=0)) / h / vmax)]
    if traj.acceleration_limit is not None:
        checks.append(("acceleration", np.abs(np.diff(traj.q, 2, axis=0)) / h ** 2 / traj.acceleration_limit))
    if traj.jerk_limit is not None:
        checks.append(("jerk", np.abs(np.diff(traj.qdd, axis=0)) / h / traj.jerk_limit))
    for name, r in checks:
        if r.size and r.max() > tol:
            k, j = np.unravel_index(np.argmax(r), r.shape)
            problems.append(f"finite-difference {name} {r.max():.3f}x its limit at t = {traj.t[k]:.3f} s, "
                            f"{traj.joint_names[j]}")
    if np.abs(traj.qd[[0, -1]]).max() > 1e-6:
        problems.append("not at rest at both ends")
    return problems


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("trajectory", help="a .npz or .csv joint trajectory (elmap-cvx execute --out)")
    p.add_argument("--host", default=None, help="the robot's IP address; without it: dry run")
    p.add_argument("--lookahead-time", type=float, default=0.1, help="servoJ lookahead [s], 0.03-0.2 (default 0.1)")
    p.add_argument("--gain", type=float, default=300, help="servoJ gain, 100-2000 (default 300)")
    p.add_argument("--start-tolerance", type=float, default=0.01,
                   help="largest joint difference [rad] between the arm and the first sample (default 0.01)")
    p.add_argument("--show", type=int, default=3, help="dry run: how many servoJ calls to print (default 3)")
    args = p.parse_args(argv)

    try:
        traj = JointTrajectory.load(Path(args.trajectory))
    except (OSError, ValueError) as exc:  # missing, empty, not a joint trajectory: one line, no traceback
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not 0.03 <= args.lookahead_time <= 0.2 or not 100 <= args.gain <= 2000:
        print("error: lookahead_time must be in [0.03, 0.2] s and gain in [100, 2000]", file=sys.stderr)
        return 2
    problems = streamable(traj)
    if problems:
        print("error: not streamable: " + "; ".join(problems), file=sys.stderr)
        return 2
    dt = float(traj.t[1] - traj.t[0])
    print(f"{traj.n_samples} samples, {traj.duration:.3f} s at {1 / dt:.0f} Hz; joints {', '.join(traj.joint_names)}")
    calls = [f"servoJ({np.round(q, 6).tolist()}, 0, 0, {dt:g}, {args.lookahead_time:g}, {args.gain:g})"
             for q in traj.q[1:1 + args.show]]
    if args.host is None:
        print("dry run (no --host): would send")
        print(f"  moveJ({np.round(traj.q[0], 6).tolist()}, 0.25, 0.5)")
        for c in calls:
            print("  " + c)
        print(f"  ... {traj.n_samples - 1} servoJ calls in all, then servoStop(), stopScript()")
        return 0

    try:
        import rtde_control
        import rtde_receive
    except ImportError:
        print("error: --host needs the ur_rtde package (pip install ur_rtde), which elmap_cvx does not install",
              file=sys.stderr)
        return 2

    receive = rtde_receive.RTDEReceiveInterface(args.host)
    actual = np.array(receive.getActualQ())
    gap = float(np.abs(actual - traj.q[0]).max())
    if gap > args.start_tolerance:
        print(f"error: the arm is {gap:.4f} rad from the trajectory's first sample (allowed "
              f"{args.start_tolerance} rad); plan again with elmap-cvx execute --from-joints "
              f"{','.join(f'{v:.6f}' for v in actual)}", file=sys.stderr)
        return 2
    control = rtde_control.RTDEControlInterface(args.host)
    try:
        control.moveJ(traj.q[0].tolist(), 0.25, 0.5)
        for q in traj.q[1:]:
            t_start = control.initPeriod()
            control.servoJ(q.tolist(), 0.0, 0.0, dt, args.lookahead_time, args.gain)
            control.waitPeriod(t_start)
    except KeyboardInterrupt:
        print("interrupted: stopping", file=sys.stderr)
    finally:
        control.servoStop()
        control.stopScript()
    print("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
