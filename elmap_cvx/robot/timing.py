"""Time parameterisation of a joint path with TOPP-RA (``toppra``), sampled for the robot at 500 Hz.

Path: a cubic spline q(s) (``toppra.SplineInterpolator``, not-a-knot) through the joint waypoints
q_0..q_{N-1}, with knots s_{i+1} - s_i = ||q_{i+1} - q_i||^alpha: alpha = 1/2 ("centripetal", the
default), 1 ("chord") or 0 ("uniform"). Centripetal knots keep the spline close to the waypoint
polyline and tame waypoints that jitter in place (a demonstration that dwells: sub-milliradian steps
in changing directions), which chord-length knots turn into curvature ~ 1 / step. Uniform knots suit
evenly spaced nodes (an elastic map's) but make q'(s) ~ 0 where waypoints bunch up, and TOPP-RA then
fails numerically on the huge path speeds. Consecutive waypoints closer than 1e-12 rad are merged.

Constraints at every grid point s_k (``toppra.constraint``, interpolation discretisation for the
accelerations):

    |q'(s) sd| <= v_max * velocity_scale                        [rad/s]
    |q'(s) sdd + q''(s) sd^2| <= a_max * acceleration_scale      [rad/s^2]

TOPP-RA (``toppra.algorithm.TOPPRA``) gives the fastest path velocity sd(s_k) on the grid; the
constant-acceleration parametrizer (``"ParametrizeConstAccel"``: sdd constant on each grid interval,
t_{k+1} = t_k + 2 ds_k / (sd_k + sd_{k+1})) turns it into q(t). (The default spline parametrizer
overshoots the acceleration limit by about 10 %.) The samples are evaluated here with the same
formulas, vectorised.

Grid: every waypoint s_i is a grid point (so ``JointTrajectory.waypoint_times`` holds the exact time
the arm passes each waypoint) and each waypoint interval is cut into pieces no longer than
s_end / ``grid_points``. Between grid points the limits are not enforced by TOPP-RA, and qdd can bulge
past them (by 30 % and more at the stops and where waypoint spacing changes fast). So after each solve
the largest velocity and acceleration ratio inside every grid interval is computed (exactly, for the
acceleration: it is a quadratic in s there), intervals above 1 + ``refine_tol`` are split and TOPP-RA
is run again (typically 2-4 solves). If ``max_refinements`` is reached first, the whole profile is
slowed uniformly (sd / r) so that every ratio ends at or below 1. toppra's stage-wise LPs occasionally
fail numerically on a badly conditioned grid (``compute_trajectory`` returns None); such a solve is
retried on a grid twice as fine, twice, before the failure is reported with toppra's return code.

Samples: t_k = k / sample_rate, k = 0..K, K = ceil(T sample_rate); the state at t_k is that of the
parameterisation at min(t_k, T), so the last sample is the end state (T = ``duration``).
"""

from __future__ import annotations

import math
from typing import NoReturn, Sequence

import numpy as np

from .model import JointLimits, RobotModel
from .trajectory import JointTrajectory

# JointTrajectory is importable from here too (it lived here) but is documented in robot.trajectory
__all__ = [
    "TimeParameterizationError",
    "time_parameterize",
    "SAMPLE_RATE",
    "MAX_SAMPLES",
    "MAX_GRIDPOINTS",
    "check_scale",
    "duration_lower_bound",
]

#: The UR controller's rate [Hz].
SAMPLE_RATE = 500.0
_MERGE_TOL = 1e-12
_END_MARGIN = 1e-3  # not-at-rest ends: this fraction below the fastest path speed, against round-off
#: Cap on the samples of one trajectory (30 min at 500 Hz; ~43 MB per (K, 6) array): a request needing
#: more is refused with an error before anything that large is allocated.
MAX_SAMPLES = 900_000
#: Cap on TOPP-RA's grid while refining (each solve is linear in it).
MAX_GRIDPOINTS = 200_000
_RETRIES = 2  # a failed TOPP-RA solve is retried this often, each time on a grid twice as fine
#: Spline knot spacing s_{i+1} - s_i = ||q_{i+1} - q_i||^alpha for each rule.
KNOT_RULES = {"uniform": 0.0, "centripetal": 0.5, "chord": 1.0}


class TimeParameterizationError(ValueError):
    """TOPP-RA found no parameterisation, or the request cannot have one."""


def _limits_of(limits: RobotModel | JointLimits) -> tuple[JointLimits, tuple]:
    if isinstance(limits, RobotModel):
        return limits.limits, limits.joint_names
    if isinstance(limits, JointLimits):
        return limits, ()
    raise TypeError(f"limits must be a RobotModel or JointLimits, got {type(limits).__name__}")


def _grid(ss: np.ndarray, grid_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid points containing every waypoint parameter ss, each interval split into pieces <= grid_step;
    and the grid index of each waypoint."""
    pieces = np.maximum(1, np.ceil(np.diff(ss) / grid_step).astype(np.int64))
    starts = np.concatenate([[0], np.cumsum(pieces)])
    grid = np.empty(starts[-1] + 1)
    for k in range(len(pieces)):
        grid[starts[k] : starts[k + 1]] = ss[k] + (ss[k + 1] - ss[k]) * np.arange(pieces[k]) / pieces[k]
    grid[-1] = ss[-1]
    return grid, starts


def _fail(message: str) -> NoReturn:
    raise TimeParameterizationError(message)


def check_scale(name: str, value) -> float:
    """The one rule for every limit scale (API, CLI, task files): a number with 0 < scale <= 1.

    Parameters
    ----------
    name : str
        The scale's name, for the message.
    value : float
        The scale.

    Returns
    -------
    float

    Raises
    ------
    TimeParameterizationError
        Not a number in (0, 1].
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating, np.integer))
        or not math.isfinite(value)
        or not 0.0 < value <= 1.0
    ):
        raise TimeParameterizationError(
            f"{name} must be a number with 0 < {name} <= 1 (a fraction of the robot's limits), got {value!r}"
        )
    return float(value)


def duration_lower_bound(Q: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> float:
    """A lower bound on the duration of any rest-to-rest motion through the waypoints Q:
    joint j travels at least its total variation L_j, so T >= L_j / v_j and T >= 2 sqrt(L_j / a_j)
    (from rest to rest |qd_j(t)| <= a_j min(t, T - t), which integrates to a_j T^2 / 4).

    Parameters
    ----------
    Q : (N, n) ndarray
        Waypoints [rad].
    velocity : (n,) ndarray
        Velocity limits v_j [rad/s].
    acceleration : (n,) ndarray
        Acceleration limits a_j [rad/s^2].

    Returns
    -------
    float
        The bound [s].
    """
    L = np.abs(np.diff(Q, axis=0)).sum(axis=0)
    return float(max((L / velocity).max(), (2.0 * np.sqrt(L / acceleration)).max()))


def check_samples(duration: float, sample_rate: float, max_samples: int, what: str = "the trajectory") -> int:
    """K + 1 samples for a duration at ``sample_rate``; more than ``max_samples`` is an error.

    Parameters
    ----------
    duration : float
        [s].
    sample_rate : float
        [Hz].
    max_samples : int
        The cap on K + 1.
    what : str
        What is sampled, for the message.

    Returns
    -------
    int
        K = ceil(duration * sample_rate).

    Raises
    ------
    TimeParameterizationError
        More than ``max_samples`` samples (or an infinite duration).
    """
    finite = math.isfinite(duration) and duration < 1e15
    K = int(math.ceil(duration / (1.0 / sample_rate) - 1e-9)) if finite else max_samples + 1
    if K + 1 > max_samples:
        _fail(
            f"{what} would last {duration:.6g} s, {K + 1} samples at {sample_rate:g} Hz, more than "
            f"max_samples = {max_samples}: raise the velocity/acceleration scales or max_samples"
        )
    return K


def _speed_capped_velocity(constraint, vel: np.ndarray, path_speed_limit):
    """toppra's varying joint-velocity constraint with the limits of all grid points computed at once:
    |q'_j(s) sd| <= v_j, and for the joint with the largest |q'_j(s)| also <= |q'_j(s)| cap(s), i.e.
    sd <= cap(s). (toppra's own class calls a Python function per grid point.)"""
    from toppra._CythonUtils import _create_velocity_constraint_varying

    class SpeedCapped(constraint.JointVelocityConstraintVarying):
        def compute_constraint_params(self, path, gridpoints):
            g = np.asarray(gridpoints, dtype=float)
            qs = path(g, 1)
            cap = np.asarray(path_speed_limit(g), dtype=float).reshape(-1)
            d = np.abs(qs)
            j = np.argmax(d, axis=1)
            rows = np.arange(g.size)
            lim = np.repeat(vel[None, :], g.size, axis=0)
            lim[rows, j] = np.minimum(lim[rows, j], np.maximum(d[rows, j] * cap, 1e-9))
            _, _, xb = _create_velocity_constraint_varying(qs, np.stack([-lim, lim], axis=2))
            xbound = np.array(xb)
            xbound[:, 0] = xb[:, 1]
            xbound[:, 1] = -xb[:, 0]
            return None, None, None, None, None, None, xbound

    return SpeedCapped(lambda s: np.column_stack([-vel, vel]))


def joint_spline(Q: np.ndarray, knots: str):
    """The cubic path q(s) through the waypoints (repeats within 1e-12 rad merged).

    Parameters
    ----------
    Q : (N, n) ndarray
        Waypoints [rad].
    knots : str
        A rule of :data:`KNOT_RULES` ("uniform", "centripetal", "chord"): knot spacing ||q_{i+1} - q_i||^alpha.

    Returns
    -------
    spline : toppra.SplineInterpolator
        q(s).
    ss : ndarray
        Knot parameters of the kept waypoints.
    keep : (N,) ndarray of bool
        Which waypoints were kept.

    Raises
    ------
    TimeParameterizationError
        All waypoints are the same configuration.
    """
    import toppra as ta

    step = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    keep = np.concatenate([[True], step > _MERGE_TOL])
    Qk = Q[keep]
    if Qk.shape[0] < 2:
        _fail(f"all {Q.shape[0]} waypoints are the same configuration: the path has no length")
    chord = np.linalg.norm(np.diff(Qk, axis=0), axis=1)
    ss = np.concatenate([[0.0], np.cumsum(chord ** KNOT_RULES[knots])])
    return ta.SplineInterpolator(ss, Qk), ss, keep


def _solve(
    algo, constraints, path, grid, wp_grid, kept_index, scaled: JointLimits, start_at_rest: bool, end_at_rest: bool
):
    """One TOPP-RA solve on ``grid``: (gridpoints, sd (G,), sd_start, sd_end, duration of toppra's own
    constant-acceleration trajectory [s]); errors say why it failed."""
    instance = algo.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")

    def near_waypoint(grid_index: int) -> int:
        return int(kept_index.searchsorted(np.searchsorted(wp_grid, grid_index)))

    sd_end = 0.0
    if not end_at_rest:
        # the fastest end speed reachable from the start (at rest, or anywhere it is feasible)
        X = instance.compute_feasible_sets()
        if np.isnan(X).any():
            bad = int(np.flatnonzero(np.isnan(X).any(axis=1))[0])
            _fail(f"no feasible path velocity at grid point {bad} (near waypoint {near_waypoint(bad)})")
        start_max = 0.0 if start_at_rest else math.sqrt(max(X[0, 1], 0.0))
        L = instance.compute_reachable_sets(0.0, start_max)
        if np.isnan(L).any():
            bad = int(np.flatnonzero(np.isnan(L).any(axis=1))[0])
            _fail(
                f"the path end cannot be reached: no reachable path velocity at grid point {bad} "
                f"(near waypoint {near_waypoint(bad)})"
            )
        sd_end = math.sqrt(max(L[-1, 1], 0.0)) * (1.0 - _END_MARGIN)
    sd_start = 0.0
    if not start_at_rest:
        K = instance.compute_controllable_sets(sd_end, sd_end)
        if np.isnan(K).any():
            bad = int(np.flatnonzero(np.isnan(K).any(axis=1)).max())
            _fail(
                f"the path is not controllable: no path velocity at grid point {bad} "
                f"(near waypoint {near_waypoint(bad)}) reaches the requested end"
            )
        sd_start = math.sqrt(max(K[0, 1], 0.0)) * (1.0 - _END_MARGIN)
    out = instance.compute_trajectory(sd_start, sd_end)
    if out is None:
        data = instance.problem_data
        K = data.K
        where = ""
        if K is not None and np.isnan(K).any():
            bad = int(np.flatnonzero(np.isnan(K).any(axis=1)).max())
            where = f"; the controllable set is empty at grid point {bad} (near waypoint {near_waypoint(bad)})"
        _fail(
            f"TOPP-RA found no time parameterisation ({data.return_code.value}){where}: the path cannot be "
            f"followed within velocity limits {np.round(scaled.velocity, 4).tolist()} rad/s and "
            f"acceleration limits {np.round(scaled.acceleration, 4).tolist()} rad/s^2 "
            f"(start at rest: {start_at_rest}, end at rest: {end_at_rest})"
        )
    sd = np.asarray(instance.problem_data.sd_vec, dtype=float)
    gs = np.asarray(instance.problem_data.gridpoints, dtype=float)
    if not np.isfinite(sd).all() or np.any(sd < 0):
        _fail("TOPP-RA returned invalid path velocities (NaN or negative)")
    v_sum = sd[:-1] + sd[1:]
    if np.any(v_sum <= 0):
        k = int(np.flatnonzero(v_sum <= 0)[0])
        _fail(
            f"TOPP-RA stops on the path at grid point {k} (near waypoint {near_waypoint(k)}): "
            f"the limits admit no motion there"
        )
    return gs, sd, sd_start, sd_end, float(out.duration)


def _const_accel_times(gs: np.ndarray, sd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grid times t_k [s] and path accelerations u_k on each interval for constant path acceleration:
    t_{k+1} = t_k + 2 ds_k / (sd_k + sd_{k+1}), u_k = (sd_{k+1}^2 - sd_k^2) / (2 ds_k)."""
    ds = np.diff(gs)
    ts = np.concatenate([[0.0], np.cumsum(2.0 * ds / (sd[:-1] + sd[1:]))])
    us = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    return ts, us


_SIGMA = np.linspace(0.0, 1.0, 9)
_MAX_PIECES = 16
_AIM = 0.5  # split until the bulge of a quadratic would be this fraction of refine_tol


def _refinement(
    path, gs: np.ndarray, sd: np.ndarray, us: np.ndarray, lim: JointLimits, tol: float
) -> tuple[np.ndarray, float]:
    """How many pieces to split each grid interval into (G-1,) (1: keep), and the largest ratio
    r = max(|qd| / v_max, |qdd| / a_max) inside any interval.

    TOPP-RA enforces the limits at the grid points only. On a grid interval x = sd^2 is linear in s
    (constant path acceleration u) and the spline is one cubic, so qdd(s) = q''(s) x(s) + q'(s) u is a
    quadratic in s, whose largest |value| on the interval is found exactly from three points (ends and
    middle: the vertex); it can lie past the limit where both ends are within it. |qd| = |q'| sqrt(x) is
    checked at 9 points. An interval with r > 1 + tol is split into m = ceil(sqrt((r - 1) / (tol / 2)))
    pieces (the bulge of a quadratic shrinks as 1 / m^2).
    """
    ds = np.diff(gs)
    s = gs[:-1, None] + ds[:, None] * _SIGMA[None, :]  # (G-1, 9)
    x = np.maximum(sd[:-1, None] ** 2 + 2.0 * us[:, None] * (s - gs[:-1, None]), 0.0)
    d1 = path(s.reshape(-1), 1).reshape(s.shape + (-1,))
    qd = (np.abs(d1) * np.sqrt(x)[..., None] / lim.velocity).max(axis=(1, 2))
    ends = (0, len(_SIGMA) // 2, len(_SIGMA) - 1)  # sigma = 0, 1/2, 1
    d2 = path(s[:, ends].reshape(-1), 2).reshape((s.shape[0], 3, -1))
    f = (d2 * x[:, ends, None] + d1[:, ends] * us[:, None, None]) / lim.acceleration  # (G-1, 3, n)
    f0, fm, f1 = f[:, 0], f[:, 1], f[:, 2]
    A = 2.0 * (f0 + f1 - 2.0 * fm)
    B = f1 - f0 - A
    with np.errstate(divide="ignore", invalid="ignore"):
        sig_v = np.where(A != 0, -B / (2.0 * A), -1.0)
        f_v = np.where((sig_v > 0) & (sig_v < 1), f0 + B * sig_v + A * sig_v**2, 0.0)
    qdd = np.maximum(np.maximum(np.abs(f0), np.abs(f1)), np.abs(f_v)).max(axis=1)
    worst = np.maximum(qd, qdd)
    m = np.ceil(np.sqrt(np.maximum(worst - 1.0, 0.0) / (_AIM * tol)))
    pieces = np.where(worst > 1.0 + tol, np.clip(m, 2, _MAX_PIECES), 1).astype(np.int64)
    return pieces, float(worst.max())


def _split(grid: np.ndarray, wp_grid: np.ndarray, pieces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split grid interval k into pieces[k] equal parts; waypoint grid indices move accordingly."""
    a, b = grid[:-1], grid[1:]
    extra = [a[k] + (b[k] - a[k]) * np.arange(1, pieces[k]) / pieces[k] for k in np.flatnonzero(pieces > 1)]
    new = np.sort(np.concatenate([grid] + extra))
    return new, np.searchsorted(new, grid[wp_grid])


def time_parameterize(
    q_waypoints: np.ndarray,
    limits: RobotModel | JointLimits,
    *,
    knots: str = "centripetal",
    knots_fallback: bool = True,
    **options,
) -> JointTrajectory:
    """Fastest trajectory through joint waypoints (N, n) [rad] within the joint limits (TOPP-RA).

    Parameters
    ----------
    q_waypoints : (N, n) array_like
        Joint waypoints [rad], e.g. the IK of a map's nodes.
    limits : RobotModel or JointLimits
        Joint position, velocity [rad/s] and acceleration [rad/s^2] limits.
    knots : {'centripetal', 'chord', 'uniform'}
        Spline knots of the joint path (module docstring).
    knots_fallback : bool
        Retry on chord knots (``info["knots"]`` says which) when TOPP-RA fails on centripetal ones,
        which turn bunched-up nodes (steps ~1e-6 rad) into path speeds ~1e-3 that its LPs fail on.
    **options
        velocity_scale, acceleration_scale (0 < s <= 1), sample_rate [Hz], ... (``_time_parameterize``).

    Returns
    -------
    JointTrajectory
        t [s], q [rad], qd [rad/s], qdd [rad/s^2] sampled at ``sample_rate`` (default 500 Hz).
    """
    try:
        return _time_parameterize(q_waypoints, limits, knots=knots, **options)
    except TimeParameterizationError as first:
        if (
            knots != "centripetal"
            or not knots_fallback
            or "outside its position limits" in str(first)
            or "max_samples" in str(first)
            or "no length" in str(first)
        ):
            raise
        try:
            traj = _time_parameterize(q_waypoints, limits, knots="chord", **options)
        except TimeParameterizationError:
            raise first from None
        traj.info["knots_fallback"] = f"centripetal knots failed ({first}); chord knots used"
        return traj


def _time_parameterize(
    q_waypoints: np.ndarray,
    limits: RobotModel | JointLimits,
    *,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    start_at_rest: bool = True,
    end_at_rest: bool = True,
    sample_rate: float = SAMPLE_RATE,
    knots: str = "centripetal",
    grid_points: int = 100,
    refine_tol: float = 0.005,
    max_refinements: int = 8,
    joint_names: Sequence[str] | None = None,
    max_samples: int = MAX_SAMPLES,
    max_gridpoints: int = MAX_GRIDPOINTS,
    path_speed_limit=None,
) -> JointTrajectory:
    """Fastest trajectory through joint waypoints (N, n) [rad] within the joint limits (TOPP-RA).

    limits: a :class:`RobotModel` (its limits and joint names) or :class:`JointLimits`.
    velocity_scale, acceleration_scale: factors 0 < scale <= 1 on the velocity [rad/s] and acceleration
    [rad/s^2] limits (:func:`check_scale`). max_samples: cap on the samples; a path whose duration lower
    bound (:func:`duration_lower_bound`) or TOPP-RA duration needs more is refused before sampling.
    max_gridpoints: cap on the refined TOPP-RA grid (refinement stops there and the profile is slowed
    uniformly instead). path_speed_limit: optional function of the path parameter s (array) giving an upper
    bound on the path speed ds/dt there (used by :func:`~elmap_cvx.robot.jerk.jerk_limited` to slow down
    where the spline's third derivative is large); enforced at the grid points through the joint with
    the largest |q'(s)|. start_at_rest / end_at_rest: zero velocity at the ends; otherwise the path ends
    at the fastest path speed reachable from the start, and starts at the fastest speed from which that
    end can still be met (both 0.1 % below, against round-off). sample_rate [Hz]. knots: spline
    knot rule ("centripetal", "chord", "uniform"). grid_points: initial TOPP-RA grid resolution;
    refine_tol: allowed ratio above the limits between grid points before refining. See the module
    docstring. Raises :class:`TimeParameterizationError` (a ValueError) saying why when there is no
    parameterisation (infeasible scale, waypoint outside the position limits, TOPP-RA failure).
    """
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    lim, names = _limits_of(limits)
    if joint_names is not None:
        names = tuple(joint_names)
    Q = np.array(q_waypoints, dtype=float, copy=True)
    n = lim.n_joints
    if Q.ndim != 2 or Q.shape[1] != n:
        raise ValueError(f"q_waypoints must have shape (N, {n}), got {Q.shape}")
    if Q.shape[0] < 2:
        raise ValueError(f"q_waypoints: need at least 2 waypoints, got {Q.shape[0]}")
    if not np.isfinite(Q).all():
        i = int(np.argwhere(~np.isfinite(Q))[0, 0])
        raise ValueError(f"q_waypoints contain NaN or inf (first at waypoint {i})")
    if knots not in KNOT_RULES:
        raise ValueError(f"unknown knots rule {knots!r}; expected one of {', '.join(KNOT_RULES)}")
    for name, v in (("sample_rate", sample_rate), ("grid_points", grid_points), ("refine_tol", refine_tol)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be positive, got {v!r}")
    if isinstance(max_samples, bool) or not isinstance(max_samples, (int, np.integer)) or max_samples < 2:
        raise ValueError(f"max_samples must be an integer >= 2, got {max_samples!r}")
    scaled = lim.scaled(
        check_scale("velocity_scale", velocity_scale), check_scale("acceleration_scale", acceleration_scale)
    )
    outside = lim.violation(Q)
    if np.any(outside > 1e-9):
        i, j = (int(v) for v in np.unravel_index(np.argmax(outside), outside.shape))
        jn = names[j] if names else f"joint {j}"
        _fail(
            f"waypoint {i}: {jn} = {Q[i, j]:.6g} rad lies outside its position limits "
            f"[{lim.lower[j]:.6g}, {lim.upper[j]:.6g}] ({int((outside > 1e-9).any(axis=1).sum())} "
            f"waypoint(s) outside)"
        )

    # merge repeated waypoints; kept_index maps every input waypoint to the kept one it merged into
    path, ss, keep = joint_spline(Q, knots)
    kept_index = np.cumsum(keep) - 1
    if start_at_rest and end_at_rest:
        check_samples(
            duration_lower_bound(Q, scaled.velocity, scaled.acceleration),
            sample_rate,
            max_samples,
            "at these limits, the trajectory",
        )
    grid, wp_grid = _grid(ss, ss[-1] / grid_points)
    pc_vel = constraint.JointVelocityConstraint(scaled.velocity)
    if path_speed_limit is not None:
        pc_vel = _speed_capped_velocity(constraint, scaled.velocity, path_speed_limit)
    pc_acc = constraint.JointAccelerationConstraint(
        scaled.acceleration, discretization_scheme=constraint.DiscretizationType.Interpolation
    )

    refinements = retries = 0
    while True:
        try:
            gs, sd, sd_start, sd_end, toppra_duration = _solve(
                algo, [pc_vel, pc_acc], path, grid, wp_grid, kept_index, scaled, start_at_rest, end_at_rest
            )
        except TimeParameterizationError:
            # toppra's stage-wise LPs occasionally fail on a badly conditioned grid; a finer one helps
            if retries >= _RETRIES:
                raise
            retries += 1
            grid, wp_grid = _split(grid, wp_grid, np.full(grid.size - 1, 2))
            continue
        ts, us = _const_accel_times(gs, sd)
        pieces, worst = _refinement(path, gs, sd, us, scaled, refine_tol)
        too_many = gs.size + int((pieces - 1).sum()) > max_gridpoints
        if not (pieces > 1).any() or refinements >= max_refinements or too_many:
            break
        grid, wp_grid = _split(gs, wp_grid, pieces)
        refinements += 1
    slowed = worst > 1.0 + refine_tol
    if slowed:
        # sd -> sd / r scales qd by 1 / r and qdd by 1 / r^2: every ratio ends <= 1
        sd = sd / worst
        sd_start, sd_end = sd_start / worst, sd_end / worst
        ts, us = _const_accel_times(gs, sd)
    T = float(ts[-1])

    dt = 1.0 / float(sample_rate)
    K = check_samples(T, float(sample_rate), max_samples)
    t_samples = np.arange(K + 1) * dt
    te = np.minimum(t_samples, T)
    idx = np.clip(np.searchsorted(ts, te, side="right") - 1, 0, len(us) - 1)
    tau = te - ts[idx]
    u = us[idx]
    s = np.clip(gs[idx] + sd[idx] * tau + 0.5 * u * tau**2, gs[0], gs[-1])
    s_dot = np.maximum(sd[idx] + u * tau, 0.0)
    dq = path(s, 1)
    q = path(s)
    qd = dq * s_dot[:, None]
    qdd = path(s, 2) * (s_dot**2)[:, None] + dq * u[:, None]
    if end_at_rest:
        qd[-1] = 0.0
        qdd[-1] = 0.0  # held at rest: the deceleration ended at T
    waypoint_times = ts[wp_grid][kept_index]
    info = {
        "gridpoints": int(gs.size),
        "refinements": refinements,
        "retries": retries,
        "max_interior_ratio": worst,
        "slowed_uniformly": bool(slowed),
        "toppra_duration": toppra_duration,
        "sd_start": sd_start,
        "sd_end": sd_end,
        "merged_waypoints": int((~keep).sum()),
        "knots": knots,
        "grid": gs,
        "path_velocity": sd,
    }
    return JointTrajectory(t_samples, q, qd, qdd, T, names, waypoint_times, scaled.velocity, scaled.acceleration, info)
