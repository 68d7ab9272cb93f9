"""Jerk-limited time parameterisation: TOPP-RA's profile, smoothed in time by a moving average, then
time-scaled so that velocity, acceleration and jerk are all within their limits.

Why not a library: ruckig's community version plans state-to-state motions only (intermediate
waypoints are a Ruckig Pro feature) and would leave the geometric path between them; toppra has no
jerk constraints; jerk is not convex in TOPP's variables. So the path q(s) (the same cubic spline
TOPP-RA uses, :func:`~elmap_cvx.robot.timing.joint_spline`) is kept exactly and only the timing s(t)
changes, in three steps (a moving-average "FIR" smoothing of the motion law, as in Biagiotti and
Melchiorri's FIR trajectory filters):

1. TOPP-RA with the acceleration limits times a factor k_a <= 1 gives s(t) on [0, T] with piecewise
   constant path acceleration u(t) (:func:`~elmap_cvx.robot.timing.time_parameterize`); s = 0 before
   and s = s_end after (at rest at both ends).
2. A moving average of width w: s_w(theta) = (1/w) int_{theta-w}^{theta} s(t) dt, theta in [0, T + w].
   Exactly, with S the antiderivative of s (piecewise quartic-free: cubic in t on each grid interval):
   s_w = (S(theta) - S(theta - w)) / w,  s_w' = (s(theta) - s(theta - w)) / w,
   s_w'' = (s'(theta) - s'(theta - w)) / w,  s_w''' = (u(theta) - u(theta - w)) / w.
   s_w stays in [0, s_end] and is non-decreasing (so the tool stays on the path, never goes back);
   its path acceleration s_w'' is continuous and its path jerk bounded, and s_w' = s_w'' = 0 at both ends.
   The joint derivatives follow by the chain rule:
   qd = q' s', qdd = q'' s'^2 + q' s'', qddd = q''' s'^3 + 3 q'' s' s'' + q' s'''.
3. A uniform time scale theta = t / c: velocity scales by 1/c, acceleration 1/c^2, jerk 1/c^3, so
   c = max(r_v, r_a^(1/2), r_j^(1/3)) / ``target`` with r the largest ratios to the limits (measured on a
   grid 4x finer than the samples) puts the binding one at ``target`` (0.995) of its limit.
   After sampling at 500 Hz the finite differences are measured; should any exceed its limit, c grows
   by that ratio and the samples are redone.

4. Local slow-downs (``local_iterations``, default 3): where the smoothed motion still exceeds the
   limits (per-sample ratio r > 0.995 in time-scale units, max(r_v, r_a^(1/2), r_j^(1/3))), the path
   speed is capped at 0.995 / r of its value there, the cap spread over +-w (a running minimum: the
   moving average reaches that far), and TOPP-RA is solved again; a result is kept only if shorter.
   On the four recordings (N = 100 maps) this gains 0-4 %.

The speed cap of step 1: the spline's third derivative d3 is constant on each piece, and even at
constant path speed the jerk is d3 s'^3, so the path speed on a piece is capped at
(``jerk_share`` j / |d3|)^(1/3); the default share 0.7 leaves 30 % of the jerk budget to the terms in
s'' and s''' (on the four recordings, N = 100 maps and 100 recorded samples: 0.7 gives 1.42-1.94x
TOPP-RA's duration, 0.5 gives 1.56-1.99x, 1.0 gives 1.46-1.95x).

Several (k_a, w) pairs are tried (k_a in ``acceleration_factors``, w in ``window_factors`` times
w_0 = max_j a_j / j_j, the time a joint needs to ramp to full acceleration) and the shortest result
is kept. ``info["toppra_duration"]`` holds the duration of the time-optimal TOPP-RA trajectory (no
jerk limit) at the same velocity and acceleration limits, ``info["duration_ratio"]`` the ratio.

Jerk limit: Universal Robots publish none. The default, :data:`DEFAULT_JERK_LIMIT` = 50 rad/s^3 on
every joint, is ten times the 5 rad/s^2 acceleration limit per second: full acceleration is reached in
0.1 s (50 controller cycles). Pass ``jerk_limit`` (scalar or per joint) to change it.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.ndimage import minimum_filter1d

from .model import JointLimits, RobotModel
from .timing import (
    MAX_SAMPLES,
    SAMPLE_RATE,
    JointTrajectory,
    TimeParameterizationError,
    check_samples,
    check_scale,
    joint_spline,
    time_parameterize,
)

__all__ = ["DEFAULT_JERK_LIMIT", "jerk_limited", "jerk_limit_vector"]

#: Default joint jerk limit [rad/s^3] (UR publishes none: 10 x the 5 rad/s^2 acceleration limit per second).
DEFAULT_JERK_LIMIT = 50.0
_TARGET = 0.995
_FINE = 4  # ratios are measured on a grid this many times finer than the samples
_RETRIES = 4


def jerk_limit_vector(jerk_limit: float | Sequence[float] | None, n: int, jerk_scale: float = 1.0) -> np.ndarray:
    """The jerk limit of every joint, times ``jerk_scale``.

    Parameters
    ----------
    jerk_limit : float, sequence of float or None
        [rad/s^3], a scalar or one per joint; None: :data:`DEFAULT_JERK_LIMIT`.
    n : int
        The number of joints.
    jerk_scale : float
        Factor, 0 < scale <= 1.

    Returns
    -------
    (n,) ndarray
        [rad/s^3].

    Raises
    ------
    ValueError
        Wrong length, or a limit that is not positive and finite.
    TimeParameterizationError
        ``jerk_scale`` outside (0, 1].
    """
    scale = check_scale("jerk_scale", jerk_scale)
    arr = np.array(DEFAULT_JERK_LIMIT if jerk_limit is None else jerk_limit, dtype=float, copy=True).reshape(-1)
    if arr.shape == (1,):
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise ValueError(f"jerk_limit must be a scalar or have one entry per joint ({n}), got shape {arr.shape}")
    if not np.isfinite(arr).all() or np.any(arr <= 0):
        raise ValueError(f"jerk_limit must be positive and finite [rad/s^3], got {arr.tolist()}")
    return arr * scale


class _Profile:
    """TOPP-RA's constant-acceleration s(t) on [0, T], extended at rest: s, s', u and the antiderivative S."""

    def __init__(self, gs: np.ndarray, sd: np.ndarray) -> None:
        ds = np.diff(gs)
        self.ts = np.concatenate([[0.0], np.cumsum(2.0 * ds / (sd[:-1] + sd[1:]))])
        self.u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        self.gs, self.sd = gs, sd
        h = np.diff(self.ts)
        self.Scum = np.concatenate([[0.0], np.cumsum(gs[:-1] * h + sd[:-1] * h**2 / 2 + self.u * h**3 / 6)])
        self.T = float(self.ts[-1])

    def __call__(self, t: np.ndarray):
        """s, s', s'' (= u) and S at times t (any shape; outside [0, T] the path is at rest)."""
        ts, gs, sd, u = self.ts, self.gs, self.sd, self.u
        k = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(u) - 1)
        tau = np.clip(t, 0.0, self.T) - ts[k]
        s = gs[k] + sd[k] * tau + 0.5 * u[k] * tau**2
        v = sd[k] + u[k] * tau
        a = u[k].copy()
        S = self.Scum[k] + gs[k] * tau + sd[k] * tau**2 / 2 + u[k] * tau**3 / 6
        before, after = t < 0.0, t > self.T
        s = np.where(before, gs[0], np.where(after, gs[-1], s))
        v = np.where(before | after, 0.0, v)
        a = np.where(before | after, 0.0, a)
        S = np.where(before, gs[0] * t, np.where(after, self.Scum[-1] + gs[-1] * (t - self.T), S))
        return s, v, a, S


def _smoothed(profile: _Profile, w: float, theta: np.ndarray):
    """Path parameter and its first three time derivatives of the moving average of width w at theta."""
    s1, v1, a1, S1 = profile(theta)
    s0, v0, a0, S0 = profile(theta - w)
    s = np.clip((S1 - S0) / w, profile.gs[0], profile.gs[-1])
    return s, np.maximum((s1 - s0) / w, 0.0), (v1 - v0) / w, (a1 - a0) / w


def _joint_derivatives(path, s, v, a, j) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d1, d2 = path(s, 1), path(s, 2)
    d3 = path.cspl(s, 3)
    qd = d1 * v[:, None]
    qdd = d2 * (v**2)[:, None] + d1 * a[:, None]
    qddd = d3 * (v**3)[:, None] + 3.0 * d2 * (v * a)[:, None] + d1 * j[:, None]
    return qd, qdd, qddd


def _ratios(qd, qdd, qddd, vmax, amax, jmax) -> tuple[float, float, float]:
    return (float((np.abs(qd) / vmax).max()), float((np.abs(qdd) / amax).max()), float((np.abs(qddd) / jmax).max()))


def _sample_ratios(qd, qdd, qddd, vmax, amax, jmax) -> np.ndarray:
    """Per sample, the largest ratio over the joints in time-scale units: max(v, sqrt(a), cbrt(j))."""
    return np.maximum.reduce(
        [
            (np.abs(qd) / vmax).max(axis=1),
            np.sqrt((np.abs(qdd) / amax).max(axis=1)),
            np.cbrt((np.abs(qddd) / jmax).max(axis=1)),
        ]
    )


def _scale_for(rv: float, ra: float, rj: float) -> float:
    return max(rv, math.sqrt(ra), rj ** (1.0 / 3.0))


def jerk_limited(
    q_waypoints: np.ndarray,
    limits: RobotModel | JointLimits,
    *,
    jerk_limit: float | Sequence[float] | None = None,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    jerk_scale: float = 1.0,
    sample_rate: float = SAMPLE_RATE,
    knots: str = "centripetal",
    acceleration_factors: Sequence[float] = (1.0, 0.7, 0.5),
    window_factors: Sequence[float] = (1.0, 1.5, 2.0, 3.0),
    max_samples: int = MAX_SAMPLES,
    joint_names: Sequence[str] | None = None,
    jerk_share: float = 0.7,
    local_iterations: int = 3,
    **toppra_options,
) -> JointTrajectory:
    """Rest-to-rest trajectory through joint waypoints within velocity, acceleration and jerk limits,
    with continuous acceleration (see the module docstring).

    Parameters
    ----------
    q_waypoints : (N, n) array_like
        Joint waypoints [rad].
    limits : RobotModel or JointLimits
        Velocity [rad/s] and acceleration [rad/s^2] limits.
    jerk_limit : float or sequence of float, optional
        [rad/s^3], scalar or per joint (default :data:`DEFAULT_JERK_LIMIT`).
    velocity_scale, acceleration_scale, jerk_scale : float
        Fractions 0 < scale <= 1 of the limits.
    sample_rate : float
        [Hz] (default 500).
    knots : str
        Spline knots of the joint path (:mod:`elmap_cvx.robot.timing`).
    acceleration_factors : sequence of float
        The k_a tried (step 1 of the module docstring); the shortest result is kept.
    window_factors : sequence of float
        The w / w_0 tried (step 2 of the module docstring); the shortest result is kept.
    max_samples : int
        Cap on the number of samples.
    joint_names : sequence of str, optional
        Names of the joints (default: the model's).
    jerk_share : float
        Share of the jerk budget for the constant-speed term (the speed cap of step 1).
    local_iterations : int
        Local slow-downs (step 4).
    **toppra_options
        Passed to :func:`~elmap_cvx.robot.timing.time_parameterize`.

    Returns
    -------
    JointTrajectory
        With ``qddd`` (analytic jerk) and ``jerk_limit``; ``info`` holds the TOPP-RA reference
        duration, the chosen window and scale.
    """
    for key in ("start_at_rest", "end_at_rest"):
        if toppra_options.pop(key, True) is not True:
            raise ValueError(f"jerk_limited plans rest-to-rest motions only ({key} must be True)")
    lim = limits.limits if isinstance(limits, RobotModel) else limits
    if not isinstance(lim, JointLimits):
        raise TypeError(f"limits must be a RobotModel or JointLimits, got {type(limits).__name__}")
    n = lim.n_joints
    jmax = jerk_limit_vector(jerk_limit, n, jerk_scale)
    vs = check_scale("velocity_scale", velocity_scale)
    acs = check_scale("acceleration_scale", acceleration_scale)
    factors = [float(f) for f in acceleration_factors]
    if not factors or any(not 0.0 < f <= 1.0 for f in factors):
        raise ValueError(f"acceleration_factors must be non-empty, each in (0, 1], got {acceleration_factors!r}")
    windows = [float(f) for f in window_factors]
    if not windows or any(not (math.isfinite(f) and f > 0) for f in windows):
        raise ValueError(f"window_factors must be non-empty and positive, got {window_factors!r}")
    scaled = lim.scaled(vs, acs)
    vmax, amax = scaled.velocity, scaled.acceleration
    w0 = float((amax / jmax).max())
    Q = np.array(q_waypoints, dtype=float, copy=True)

    best = None
    dt_fine = 1.0 / (_FINE * float(sample_rate))
    reference = time_parameterize(
        Q,
        limits,
        velocity_scale=vs,
        acceleration_scale=acs,
        sample_rate=sample_rate,
        knots=knots,
        max_samples=max_samples,
        joint_names=joint_names,
        **toppra_options,
    )
    knots = reference.info["knots"]  # chord when centripetal knots failed (time_parameterize's fallback)
    path = joint_spline(Q, knots)[0]
    # the third derivative is constant on each spline piece: |d3_j| sd^3 <= share j_j caps the path speed
    d3 = np.abs(6.0 * path.cspl.c[0])  # (pieces, n)
    with np.errstate(divide="ignore"):
        piece_cap = ((jerk_share * jmax) / d3).min(axis=1) ** (1.0 / 3.0)
    knots_s = np.asarray(path.ss_waypoints)

    def speed_cap(s: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(knots_s, s, side="right") - 1, 0, piece_cap.size - 1)
        k0 = np.clip(np.searchsorted(knots_s, s, side="left") - 1, 0, piece_cap.size - 1)
        return np.minimum(piece_cap[k], piece_cap[k0])

    for f in factors:
        topp = time_parameterize(
            Q,
            limits,
            velocity_scale=vs,
            acceleration_scale=acs * f,
            sample_rate=sample_rate,
            knots=knots,
            knots_fallback=False,
            max_samples=max_samples,
            joint_names=joint_names,
            path_speed_limit=speed_cap if jerk_share > 0 else None,
            **toppra_options,
        )
        profile = _Profile(topp.info["grid"], topp.info["path_velocity"])
        for wf in windows:
            w = wf * w0
            span = profile.T + w
            check_samples(span, _FINE * float(sample_rate), _FINE * max_samples, "the smoothed trajectory")
            theta = np.linspace(0.0, span, max(int(math.ceil(span / dt_fine)), 2) + 1)
            s, v, a, j = _smoothed(profile, w, theta)
            c = _scale_for(*_ratios(*_joint_derivatives(path, s, v, a, j), vmax, amax, jmax)) / _TARGET
            if best is None or c * span < best[0]:
                best = (c * span, c, w, f, path, profile, topp)
    assert best is not None and reference is not None
    _, c, w, f, path, profile, topp = best

    # local slow-downs: where the smoothed motion is over the limits (ratio r > target in time-scale
    # units), cap the path speed at target / r of what it was, spread over +-w (the moving average
    # reaches that far), and solve again; keep the shortest
    local_s: np.ndarray | None = None
    local_cap: np.ndarray | None = None
    for _ in range(int(local_iterations)):
        span = profile.T + w
        theta = np.linspace(0.0, span, max(int(math.ceil(span / dt_fine)), 2) + 1)
        s, v, a, j = _smoothed(profile, w, theta)
        r = _sample_ratios(*_joint_derivatives(path, s, v, a, j), vmax, amax, jmax)
        fac = np.minimum(1.0, _TARGET / np.maximum(r, 1e-300))
        if fac.min() >= 1.0:
            break
        fac = minimum_filter1d(fac, size=2 * int(math.ceil(w / (theta[1] - theta[0]))) + 1, mode="nearest")
        cap_here = np.where(fac < 1.0, v * fac, np.inf)
        cap_here = np.maximum(cap_here, 1e-6)
        if local_s is None or local_cap is None:
            local_s, local_cap = s, cap_here
        else:
            local_cap = np.minimum(np.interp(s, local_s, local_cap), cap_here)
            local_s = s
        ls, lc = local_s.copy(), local_cap.copy()

        def capped(x: np.ndarray, ls=ls, lc=lc) -> np.ndarray:
            return np.minimum(speed_cap(x), np.interp(x, ls, lc))

        try:
            t2 = time_parameterize(
                Q,
                limits,
                velocity_scale=vs,
                acceleration_scale=acs * f,
                sample_rate=sample_rate,
                knots=knots,
                knots_fallback=False,
                max_samples=max_samples,
                joint_names=joint_names,
                path_speed_limit=capped,
                **toppra_options,
            )
        except TimeParameterizationError:
            break
        p2 = _Profile(t2.info["grid"], t2.info["path_velocity"])
        span2 = p2.T + w
        theta2 = np.linspace(0.0, span2, max(int(math.ceil(span2 / dt_fine)), 2) + 1)
        c2 = _scale_for(*_ratios(*_joint_derivatives(path, *_smoothed(p2, w, theta2)), vmax, amax, jmax)) / _TARGET
        if c2 * span2 < c * span:
            c, profile, topp = c2, p2, t2
        else:
            break

    dt = 1.0 / float(sample_rate)
    for attempt in range(_RETRIES + 1):
        T = c * (profile.T + w)
        K = check_samples(T, float(sample_rate), max_samples)
        t = np.arange(K + 1) * dt
        theta = np.minimum(t, T) / c
        s, v, a, j = _smoothed(profile, w, theta)
        qd, qdd, qddd = _joint_derivatives(path, s, v, a, j)
        qd, qdd, qddd = qd / c, qdd / c**2, qddd / c**3
        q = path(s)
        qd[-1] = qdd[-1] = 0.0
        # finite differences of the samples against the limits (what check_trajectory measures)
        fd = (
            float((np.abs(np.diff(q, axis=0)) / (vmax * dt)).max()),
            float((np.abs(np.diff(qd, axis=0)) / (amax * dt)).max()),
            float((np.abs(np.diff(qdd, axis=0)) / (jmax * dt)).max()),
        )
        analytic = _ratios(qd, qdd, qddd, vmax, amax, jmax)
        worst = _scale_for(*(max(x, y) for x, y in zip(fd, analytic)))
        if worst <= 1.0:
            break
        if attempt == _RETRIES:
            raise TimeParameterizationError(
                f"jerk-limited timing: the samples stay {worst:.4f}x over the limits after {_RETRIES} rescalings"
            )
        c *= worst * 1.001

    # waypoint times: s_w(theta) = ss_i by bisection (s_w is non-decreasing)
    ss_wp = np.asarray(path.ss_waypoints)
    keep = joint_spline(Q, knots)[2]
    kept_index = np.cumsum(keep) - 1
    lo, hi = np.zeros(ss_wp.size), np.full(ss_wp.size, profile.T + w)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = _smoothed(profile, w, mid)[0] < ss_wp
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    waypoint_times = (c * hi)[kept_index]
    waypoint_times[0] = 0.0
    info = {
        "method": "TOPP-RA + moving average + time scale",
        "window": w,
        "time_scale": c,
        "toppra_acceleration_factor": f,
        "toppra_duration": reference.duration,
        "duration_ratio": T / reference.duration,
        "ratios": dict(zip(("velocity", "acceleration", "jerk"), analytic)),
        "grid": topp.info["grid"],
        "path_velocity": topp.info["path_velocity"],
        "knots": knots,
    }
    return JointTrajectory(t, q, qd, qdd, T, topp.joint_names, waypoint_times, vmax, amax, info, jmax, qddd)
