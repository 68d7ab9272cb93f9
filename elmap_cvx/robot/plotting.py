"""Figures of a planned robot motion: the 3-D path and q, qd, qdd (and the jerk of a jerk-limited
trajectory) against the joint limits, with the approach and retreat moves shaded."""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from .pipeline import Plan


def save_plan_figure(
    path: str | os.PathLike[str],
    plan: Plan,
    demo_positions: np.ndarray | None = None,
    via_points: Sequence = (),
    title: str = "",
) -> None:
    """Four panels: task-space path (demo grey, nodes red, tool path of the samples blue, via-points
    black), then joint positions, velocities and accelerations over time with their limits dashed (and
    jerks, for a jerk-limited plan).

    Parameters
    ----------
    path : str or os.PathLike
        The image file to write (the format from its extension).
    plan : Plan
        From :func:`~elmap_cvx.robot.pipeline.plan`.
    demo_positions : (T, 3) array_like, optional
        The demonstration's positions [m].
    via_points : sequence of ViaPoint
        Drawn as black points.
    title : str
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traj = plan.trajectory
    jerk = traj.qddd is not None
    rows, cols = (2, 3) if jerk else (2, 2)
    fig = plt.figure(figsize=(18 if jerk else 13, 8))
    ax = fig.add_subplot(rows, cols, 1, projection="3d")
    if demo_positions is not None:
        ax.plot(*np.asarray(demo_positions).T, color="0.6", lw=1, label="demonstration")
    ax.plot(*plan.nodes.T, color="tab:red", lw=1.5, label="elastic map")
    if via_points:
        pts = np.array([v.position for v in via_points])
        ax.scatter(*pts.T, color="black", s=18, label="via-points")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    names = traj.joint_names or tuple(f"q{j}" for j in range(traj.n_joints))
    panels: list[tuple[np.ndarray | None, np.ndarray | None, str]] = [
        (traj.q, None, "q [rad]"),
        (traj.qd, traj.velocity_limit, "qd [rad/s]"),
        (traj.qdd, traj.acceleration_limit, "qdd [rad/s^2]"),
    ]
    if jerk:
        panels.append((traj.qddd, traj.jerk_limit, "jerk [rad/s^3]"))
    path_end = plan.path_end if plan.path_end is not None else traj.duration
    for k, (data, limit, label) in enumerate(panels, start=2):
        if data is None:  # no jerk samples
            continue
        a = fig.add_subplot(rows, cols, k)
        if plan.path_start > 0:
            a.axvspan(0.0, plan.path_start, color="0.9", lw=0, label="approach" if k == 2 else None)
        if path_end < traj.t[-1] - 1e-9:
            a.axvspan(path_end, traj.t[-1], color="0.9", lw=0)
        for j in range(data.shape[1]):
            (line,) = a.plot(traj.t, data[:, j], lw=1, label=names[j])
            if limit is not None:
                a.axhline(limit[j], color=line.get_color(), ls="--", lw=0.6)
                a.axhline(-limit[j], color=line.get_color(), ls="--", lw=0.6)
        a.set_xlabel("t [s]")
        a.set_ylabel(label)
        if k == 2:
            a.legend(fontsize=6, ncol=2)
    fig.suptitle(title or f"duration {traj.duration:.2f} s", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
