"""Approach and retreat moves, and joining trajectories into one.

A real arm starts wherever it is, not at q(0) of the planned path (on the UR5e recordings the planned
start differs from the recorded first joints by 1.3-2.8 mrad, a jump for a servoj stream). The approach
is a straight joint-space move from the current joints q_from to the path's first configuration, at
rest at both ends, under the same limits and with the same timing law as the path (jerk-limited or
TOPP-RA); the retreat is the same move from the path's last configuration to q_to. They are joined
into one :class:`~elmap_cvx.robot.trajectory.JointTrajectory` by :func:`concatenate`: every part starts
and ends at rest, so the joint is continuous in q, qd and qdd.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .timing import JointTrajectory

__all__ = ["joint_move", "concatenate", "MIN_MOVE"]

#: A move shorter than this [rad] (largest joint change) is skipped.
MIN_MOVE = 1e-9


def joint_move(
    q_from: np.ndarray, q_to: np.ndarray, limits, *, timing: str = "jerk-limited", **options
) -> JointTrajectory | None:
    """Rest-to-rest straight joint-space move q_from -> q_to.

    Parameters
    ----------
    q_from, q_to : (n,) array_like
        Start and end configurations [rad].
    limits : RobotModel or JointLimits
        The joint limits.
    timing : {'jerk-limited', 'toppra'}
        :func:`~elmap_cvx.robot.jerk.jerk_limited` or :func:`~elmap_cvx.robot.timing.time_parameterize`.
    **options
        Passed to that function.

    Returns
    -------
    JointTrajectory or None
        The move; None when the configurations coincide (within :data:`MIN_MOVE`).
    """
    a = np.array(q_from, dtype=float, copy=True).reshape(-1)
    b = np.array(q_to, dtype=float, copy=True).reshape(-1)
    if a.shape != b.shape:
        raise ValueError(f"joint_move: q_from has {a.size} joints, q_to {b.size}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("joint_move: joints contain NaN or inf")
    if np.abs(b - a).max() <= MIN_MOVE:
        return None
    Q = np.vstack([a, b])
    if timing == "jerk-limited":
        from .jerk import jerk_limited

        return jerk_limited(Q, limits, **options)
    if timing == "toppra":
        from .timing import time_parameterize

        options.pop("jerk_limit", None)
        options.pop("jerk_scale", None)
        return time_parameterize(Q, limits, **options)
    raise ValueError(f"unknown timing {timing!r}; expected 'jerk-limited' or 'toppra'")


def concatenate(
    parts: Sequence[JointTrajectory | None], join_tol: float = 1e-9, main: int | None = None
) -> tuple[JointTrajectory, list]:
    """One trajectory from parts played one after the other (None parts skipped).

    Each part must end at rest where the next starts at rest (zero velocity; and zero acceleration for
    jerk-limited parts), in the same configuration (within
    ``join_tol`` [rad]), at the same sample rate. The first sample of each later part (equal to the last
    of the one before) is dropped. Waypoint times and info are those of part ``main`` (an index into
    ``parts``; default the longest), its waypoint times shifted; limits are the elementwise minimum over
    the parts.

    Parameters
    ----------
    parts : sequence of JointTrajectory or None
        The parts in playing order.
    join_tol : float
        Allowed configuration jump [rad] where two parts meet.
    main : int, optional
        Index of the part whose waypoint times and info are kept (default: the longest).

    Returns
    -------
    tuple
        The joined JointTrajectory and the start time [s] of every part in it (None for skipped parts).
    """
    kept = [p for p in parts if p is not None]
    if not kept:
        raise ValueError("concatenate: no trajectories")
    if len(kept) == 1:
        return kept[0], [0.0 if p is not None else None for p in parts]
    dt = kept[0].sample_period
    for k, (a, b) in enumerate(zip(kept[:-1], kept[1:])):
        if a.n_joints != b.n_joints:
            raise ValueError(f"concatenate: part {k} has {a.n_joints} joints, part {k + 1} {b.n_joints}")
        gap = float(np.abs(a.q[-1] - b.q[0]).max())
        if gap > join_tol:
            raise ValueError(f"concatenate: part {k} ends {gap:.3g} rad away from where part {k + 1} starts")
        for name, x in (("end of part", a), ("start of part", b)):
            i = -1 if name.startswith("end") else 0
            smooth = x.jerk_limit is not None  # TOPP-RA's acceleration jumps at the ends anyway
            if np.abs(x.qd[i]).max() > 1e-9 or (smooth and np.abs(x.qdd[i]).max() > 1e-9):
                raise ValueError(f"concatenate: the {name} {k if i == -1 else k + 1} is not at rest")
        if b.n_samples > 1 and abs(b.sample_period - dt) > 1e-12:
            raise ValueError(
                f"concatenate: parts sampled at different rates ({1 / dt:g} and {1 / b.sample_period:g} Hz)"
            )
    ts, qs, qds, qdds, jerks, starts = [], [], [], [], [], []
    offset = 0.0
    has_jerk = all(p.qddd is not None for p in kept)
    for k, p in enumerate(kept):
        sl = slice(0 if k == 0 else 1, None)
        ts.append(p.t[sl] - p.t[0] + offset)
        qs.append(p.q[sl])
        qds.append(p.qd[sl])
        qdds.append(p.qdd[sl])
        if has_jerk and p.qddd is not None:
            jerks.append(p.qddd[sl])
        starts.append(offset)
        offset += p.t[-1] - p.t[0]
    if main is None:
        main_k = int(np.argmax([p.duration for p in kept]))
    else:
        if not 0 <= main < len(parts) or parts[main] is None:
            raise ValueError(f"concatenate: main = {main} is not one of the given parts")
        main_k = sum(1 for p in parts[:main] if p is not None)
    main_part = kept[main_k]

    def lim(name):
        vals = [getattr(p, name) for p in kept]
        return None if any(v is None for v in vals) else np.minimum.reduce(vals)

    wt = None if main_part.waypoint_times is None else main_part.waypoint_times + starts[main_k]
    info = dict(main_part.info)
    info["part_start_times"] = starts
    it = iter(starts)
    out = JointTrajectory(
        np.concatenate(ts),
        np.vstack(qs),
        np.vstack(qds),
        np.vstack(qdds),
        starts[-1] + kept[-1].duration,
        main_part.joint_names,
        wt,
        lim("velocity_limit"),
        lim("acceleration_limit"),
        info,
        lim("jerk_limit"),
        np.vstack(jerks) if has_jerk else None,
    )
    return out, [next(it) if p is not None else None for p in parts]
