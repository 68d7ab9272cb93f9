"""Safeguarded acceleration of the EM iteration (``fit(..., accelerate=True)``): adaptive over-relaxation,
Anderson acceleration or SQUAREM, energy-checked, projected onto the hard constraints, ending on the
published rule.

Why this method
---------------
EM for an elastic map is a fixed-point iteration Y <- F(Y) = M-step(E-step(Y)) on the node positions,
exactly like Lloyd's algorithm for k-means (which it becomes at lam = mu = 0). Where it crawls (many
points per node, heavy constraints, nodes sliding along a curve: the slow mode of principal-curve EM)
F is close to linear with a contraction factor near 1, which is the case the literature accelerates:

* **Anderson acceleration (AA)** of a fixed-point map (Anderson 1965; Walker & Ni 2011) mixes the last
  m iterates so that the linearised residual F(Y) - Y is minimised. Zhang, Yao, Peng, Yu & Deng, *Fast
  K-Means Clustering with Anderson Acceleration* (arXiv:1805.10638, 2018), apply it to Lloyd's
  algorithm with an energy check (fall back to the Lloyd step when the accelerated iterate has higher
  energy) and report 2-10x fewer iterations; Henderson & Varadhan, *Damped Anderson Acceleration with
  Restarts and Monotonicity Control for Accelerating EM-like Algorithms* (JCGS 2019) do the same for EM.
* **SQUAREM** (Varadhan & Roland, Scand. J. Stat. 2008) extrapolates from two successive F steps with
  the step length alpha = -|r| / |v| (their scheme S3; r and v the first and second differences):
  two M-steps per cycle, and here two E-steps (the first plain step's, which the second M-step needs,
  and the candidate's), because the second plain step is bounded in O(N d) without one (below).
* **Over-relaxation** (Salakhutdinov & Roweis, ICML 2003) is the one-dimensional special case of AA
  and needs a step length schedule.

AA and adaptive over-relaxation cost one M-step and one E-step per accepted iterate (the same
as plain EM; a rejected candidate costs one more E-step), use every M-step answer (each one certified
by :mod:`elmap_cvx.solvers.certified`), and share the same cheap safeguard; SQUAREM (:func:`squarem_em`)
uses the same safeguard with the bound of its second plain step. All three are implemented
(``acceleration_options={"method": "squarem" | "overrelax" | "anderson"}``). The default is **SQUAREM**
because it loses the least time, and on 7 demonstrations none (benchmarks/bench_acceleration.py and
bench_acceleration_alternatives.py, medians over the 26 LASA shapes of per-shape ratios plain /
accelerated, machine load 4-9): 7 demonstrations 1.51x fewer iterations at 0.94-1.18x the speed over
five runs, where adaptive over-relaxation (eta = 2, doubled after every accepted step up to 16, back to
2 after a rejected one) removes more iterations (1.90x) but takes more time (0.63-0.76x); hard
constraints 1.34x at 0.89-0.93x (over-relaxation 1.47x at 0.74x); single demonstrations 1.13x at
0.64-0.85x (1.24x at 0.49-0.53x); AA (window 5) removed fewer iterations than either (1.16x on 7
demonstrations). On 100,000 noisy points along a helix from ``init="cloud"`` (seeds 0-4, medians of
per-seed ratios; results_acceleration_cloud*.md) SQUAREM takes 1.74x fewer M-steps and 1.15x less time
at N = 100, 1.42x and 0.99x at N = 1000; over-relaxation 2.14x / 0.90x and 2.55x / 0.53x.

Why over-relaxation loses time (measured on the 7-demonstration fits, medians over the 26 shapes, from
``Reproduction.timings`` and ``Reproduction.acceleration``): it runs 1.48 E-steps per M-step (eta
alternates 2 accepted, 4 rejected, and a rejected candidate costs a second E-step, of the plain
step), and each E-step costs 2.4x a plain EM one, because the Hamerly bounds of
:mod:`elmap_cvx.core.estep` shrink by the largest node movement since the object's last call, and
both the extrapolated candidates and the plain steps seen only after a rejection move far: 3.6x the
E-step cost per M-step against 1.9x fewer M-steps. SQUAREM runs 1.04 E-steps per M-step at 1.34x
the plain cost each (its candidates are accepted ~90 % of the time: alpha is about -1.5 there).

What it does not do (measured, see benchmarks/results_acceleration*.md and results_scaling.md): it
saves little *time* (SQUAREM; over-relaxation and AA save none on LASA). EM's iterations end when the
discrete assignment stops changing, and the map F(Y) = M-step(E-step(Y)) is piecewise constant in Y,
so extrapolation removes at most ~2x of the iterations (on the 7-demonstration fits the last ~40
iterations move a few points per iteration, all to the next node in one direction: a slow discrete
drift, not a linear mode); and the E-step (:mod:`elmap_cvx.core.estep`) is cheap because its Hamerly
bounds skip points whose nodes moved little since its last call, which an extrapolated step (larger
moves, and rejected candidates) defeats. That is why
``accelerate=False`` stays the default of :func:`elmap_cvx.core.em.fit`.

Also measured, and not adopted (benchmarks/bench_acceleration_alternatives.py, 7-demonstration LASA fits,
medians over the 26 shapes of plain / method): L-BFGS on the true energy with the M-step matrix as the
initial inverse Hessian (its first step is the EM step; quasi-Newton EM as in Jamshidian & Jennrich
1997) 1.00-1.12x fewer iterations; coarse-to-fine in the data (every 16th, 4th, then every sample) 1.21x;
coarse-to-fine in the nodes (N/8 to N, prolonged) 0.43x; the mean demonstration first 1.39x (1.5-1.7x
time, energy +3.6e-3); SQUAREM with separate step lengths along the map's tangents and across them
1.53x (the tangential sliding is not a mode it can jump); Hartigan-style exact point-by-point
reassignment (a point moves to a neighbouring node only when the re-optimised energy drops, by
Sherman-Morrison-Woodbury on the M-step) 1.45x sweeps, 0.42x time, energy +5 % at worst. On these fits
EM's iterations are the map moving between the demonstrations (hundreds of points change node per
iteration until the last few), not a slow linear mode that extrapolation or a coarse level could skip.
Where EM *does* crawl for want of a start, an unordered cloud walked in its random row order by the
"distance" initialisation, the cure is the start:
``init="cloud"`` (:mod:`elmap_cvx.core.cloud_init`): on 100,000 noisy points along a helix the plain fit
from "distance" has not converged after 1,000 iterations; from "cloud" it reaches the published fixed
point in a median of 148 (N = 100) and 206 (N = 1000) iterations over five seeds, and with
over-relaxation in 91 and 87 (SQUAREM: 87 and 130), at 31 % and 18 % lower energy
(benchmarks/results_acceleration.md, workload C; results_acceleration_cloud*.md).
On the 7-demonstration fits the crawl is not the hard assignment itself: from the optimum of a
deterministic annealing of the data term (Gaussian soft assignments, sigma lowered to 0.25 node spacings)
the published rule ends in a median of 4-5 iterations, at 1.7 % lower energy. But reaching that optimum
costs more passes over the data than plain EM, even by damped Newton on the smoothed energy
(benchmarks/bench_hard_tail.py, results_hard_tail.md).

The start, with hard via-points
-------------------------------
Where a fit with hard via-points crawls, the cause is the start, not a slow mode: the published distance
start puts node k where no pin holds it, and EM slides the nodes along the curve towards the pins a few
data points per iteration (LASA "Line": 203 iterations). So ``accelerate=True`` starts with the nodes
spread between the pins (:mod:`elmap_cvx.core.pinned_start`, ``start="pins"``, the default; ``"init"``
keeps the given start): on the 26 hard-constrained LASA tasks (3 via-points and a box) a median of 7.5
iterations instead of 32, lower final energy on every task (benchmarks/results_pinned_start.md).

The iteration (one M-step per step)
-----------------------------------
With the accepted iterate Y_k and its nearest-node assignment a_k:

1. plain step: Y_p = M-step(a_k) (certified, feasible). Its energy *for the assignment a_k*,
   E(Y_p | a_k), is an upper bound on its energy after the next E-step; it costs O(N d) from the
   cluster sums (:func:`assigned_energy`), no pass over the data.
2. candidate: Y_c = Y_k + eta (Y_p - Y_k) (over-relaxation) or the AA mix of the stored pairs
   (Y_i, F(Y_i)), moved into the hard constraints'
   feasible set (pins copied in, boxes clipped, half-spaces/balls/tubes projected:
   ``ConstraintSet.make_feasible``). If it cannot be made feasible (custom CVXPY constraints) or is not
   finite, there is no candidate.
3. accept Y_c when its energy E(Y_c) (after its own E-step) is no higher than both E(Y_p | a_k) and
   E(Y_k); otherwise accept Y_p (one more E-step). So the energy of accepted iterates never increases,
   and never falls by less than one plain M-step guarantees.
4. The end is always the published rule on a plain step: when the candidate's assignment equals a_k, or
   the plain step is accepted, the E-step of Y_p is compared with a_k; equal means Y_p is a fixed point
   of Algorithm 1 (one more E-step and M-step return it unchanged), and Y_p is returned.

``stop="energy"`` (also without acceleration) ends when the energy fell by no more than ``energy_tol``
(relative) over the last ``energy_window`` accepted iterates; the result is then not necessarily a
fixed point and ``stop_reason`` says "energy".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

__all__ = [
    "AndersonMixer",
    "AccelerationStats",
    "accelerated_em",
    "assigned_energy",
    "energy_stalled",
    "later_stop",
    "squarem_em",
    "squarem_step",
    "DEFAULTS",
    "options",
]

#: Options of ``fit(accelerate=True, acceleration_options=...)``.
#: ``start``: "pins" (with hard via-points and the default ``init="distance"``, the nodes start spread
#: between the pins, :mod:`elmap_cvx.core.pinned_start`) or "init" (the start ``fit`` was given).
DEFAULTS: dict[str, Any] = dict(
    method="squarem",
    growth=2.0,
    max_step=16.0,
    window=5,
    regularisation=1e-10,
    restart_on_reject=False,
    start="pins",
)
METHODS = ("overrelax", "anderson", "squarem")
STARTS = ("pins", "init")


def options(given: dict[str, Any] | None) -> dict[str, Any]:
    """DEFAULTS updated with ``given``; unknown keys are errors."""
    opts = dict(DEFAULTS)
    if not given:  # the defaults (checked once, at import, below)
        return opts
    for key, value in (given or {}).items():
        if key not in DEFAULTS:
            raise ValueError(f"acceleration_options: unknown key {key!r} (known: {sorted(DEFAULTS)})")
        opts[key] = value
    if opts["start"] not in STARTS:
        raise ValueError(f"acceleration_options['start'] must be one of {STARTS}, got {opts['start']!r}")
    if opts["method"] not in METHODS:
        raise ValueError(f"acceleration_options['method'] must be one of {METHODS}, got {opts['method']!r}")
    if not (np.isfinite(opts["growth"]) and opts["growth"] > 1.0):
        raise ValueError(f"acceleration_options['growth'] must be a number > 1, got {opts['growth']!r}")
    if not (np.isfinite(opts["max_step"]) and opts["max_step"] >= opts["growth"]):
        raise ValueError("acceleration_options['max_step'] must be a number >= growth")
    if isinstance(opts["window"], bool) or not isinstance(opts["window"], (int, np.integer)) or opts["window"] < 1:
        raise ValueError(f"acceleration_options['window'] must be an integer >= 1, got {opts['window']!r}")
    if not np.isfinite(opts["regularisation"]) or opts["regularisation"] < 0:
        raise ValueError("acceleration_options['regularisation'] must be a non-negative number")
    return opts


options(dict(DEFAULTS))  # the defaults pass the checks that options(None) skips


@dataclass
class AccelerationStats:
    """Counts of one accelerated fit: candidates proposed, accepted, rejected (energy), infeasible
    (could not be projected), and E-steps run."""

    proposed: int = 0
    accepted: int = 0
    rejected: int = 0
    infeasible: int = 0
    e_steps: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counts as a plain dict (for Reproduction.acceleration)."""
        return dict(
            proposed=self.proposed,
            accepted=self.accepted,
            rejected=self.rejected,
            infeasible=self.infeasible,
            e_steps=self.e_steps,
        )


@dataclass
class OverRelaxation:
    """Adaptive over-relaxation (Salakhutdinov & Roweis 2003): x_k + eta (F(x_k) - x_k); eta grows by
    ``growth`` after an accepted step and returns to 1 (the plain step) after a rejected one."""

    growth: float = 2.0
    max_step: float = 16.0
    eta: float = 0.0
    x: np.ndarray | None = None
    f: np.ndarray | None = None

    def reset(self) -> None:
        """Back to the first extrapolation factor (eta = growth)."""
        self.eta = self.growth

    def push(self, x: np.ndarray, fx: np.ndarray) -> None:
        """Store the accepted iterate x (N, d) and its plain EM step F(x) (N, d), flattened."""
        self.x, self.f = np.asarray(x, dtype=float).ravel(), np.asarray(fx, dtype=float).ravel()

    def accepted(self, ok: bool) -> None:
        """Grow eta by ``growth`` (up to ``max_step``) after an accepted candidate, back to ``growth`` after a
        rejected one."""
        self.eta = min(self.eta * self.growth, self.max_step) if ok else self.growth

    def propose(self) -> np.ndarray:
        """x + eta (F(x) - x) of the last :meth:`push`."""
        if self.x is None or self.f is None:
            raise RuntimeError("OverRelaxation.propose before push")
        if self.eta <= 0.0:
            self.eta = self.growth
        return self.x + self.eta * (self.f - self.x)


@dataclass
class AndersonMixer:
    """Type-II Anderson mixing (Walker & Ni 2011) of a fixed-point map on flattened node positions.

    :meth:`push` stores one pair (x, F(x)); :meth:`propose` returns the mix
    F(x_k) - dF gamma, gamma = argmin ||g_k - dG gamma||^2 + reg ||gamma||^2 (g = F(x) - x, dG, dF the
    differences of consecutive g and F over the last ``window`` pairs), or None with fewer than 2 pairs."""

    window: int = 5
    regularisation: float = 1e-10
    xs: list[np.ndarray] = field(default_factory=list)
    fs: list[np.ndarray] = field(default_factory=list)

    def reset(self) -> None:
        """Forget the stored pairs (a restart)."""
        self.xs.clear()
        self.fs.clear()

    def push(self, x: np.ndarray, fx: np.ndarray) -> None:
        """Store one pair (x, F(x)) of flattened node positions; the oldest beyond ``window`` + 1 pairs is dropped."""
        self.xs.append(np.array(x, dtype=float).ravel())
        self.fs.append(np.array(fx, dtype=float).ravel())
        if len(self.xs) > self.window + 1:
            del self.xs[0], self.fs[0]

    def propose(self) -> np.ndarray | None:
        """The Anderson mix of the stored pairs (flattened nodes), or None with fewer than two pairs or a singular
        least-squares problem."""
        if len(self.xs) < 2:
            return None
        F = np.array(self.fs)
        Gr = F - np.array(self.xs)
        dG = np.diff(Gr, axis=0).T  # (n, m)
        dF = np.diff(F, axis=0).T
        g = Gr[-1]
        scale = np.sqrt(np.sum(dG * dG, axis=0))
        keep = scale > 0
        if not keep.any():
            return None
        dG, dF, scale = dG[:, keep], dF[:, keep], scale[keep]
        A = dG / scale
        H = A.T @ A
        H[np.diag_indices_from(H)] += self.regularisation
        try:
            gamma = np.linalg.solve(H, A.T @ g) / scale
        except np.linalg.LinAlgError:
            return None
        out = F[-1] - dF @ gamma
        return out if np.isfinite(out).all() else None


def assigned_energy(
    Y: np.ndarray,
    V: np.ndarray,
    C: np.ndarray,
    const: float,
    origin: np.ndarray,
    b: float,
    internal: Callable[[np.ndarray], float],
) -> float:
    """Total energy of nodes Y (N, d) for a fixed assignment with cluster sums V (N,), C (N, d):
    U_Y = (sum_j w_j |g_j - o|^2 - 2 sum_i <C_i - V_i o, y_i - o> + sum_i V_i |y_i - o|^2) / b plus the
    internal energy; ``const`` = sum_j w_j |g_j - o|^2 about the weighted mean ``origin`` o (which keeps
    the cancellation small). O(N d): no pass over the data."""
    Z = Y - origin
    Cc = C - V[:, None] * origin
    u = const - 2.0 * float(np.sum(Cc * Z)) + float(np.dot(V, np.einsum("ij,ij->i", Z, Z)))
    return max(u, 0.0) / b + internal(Y)


def energy_stalled(energies: list[float], tol: float, window: int) -> bool:
    """``stop="energy"``: the energy fell by no more than ``tol`` (relative to the last one) over the
    last ``window`` iterates (False while fewer than window + 1 are known or an energy is NaN)."""
    if len(energies) <= window:
        return False
    old, new = energies[-1 - window], energies[-1]
    return bool(old - new <= tol * max(abs(new), np.finfo(float).tiny))


def later_stop(
    stop: str,
    moved: float | None,
    tol: float,
    energies: list[float],
    energy_tol: float,
    energy_window: int,
    new_assignment: np.ndarray,
    seen: set[bytes],
    key: bytes | None = None,
) -> str | None:
    """The stopping rules checked after the published one (an unchanged assignment), shared by the
    plain and the accelerated loop: "movement" (no node moved more than ``tol``), "energy"
    (:func:`energy_stalled`), "cycle" (an assignment seen before, which ``seen`` records), or None.
    ``moved`` may be None unless ``stop="movement"``; ``key``: ``new_assignment.tobytes()`` when the
    caller has it already."""
    if stop == "movement":
        if moved is None:
            raise ValueError("later_stop: stop='movement' needs the largest node movement, got None")
        if moved <= tol:
            return "movement"
    if stop == "energy" and energy_stalled(energies, energy_tol, energy_window):
        return "energy"
    if key is None:
        key = new_assignment.tobytes()
    if key in seen:
        return "cycle"
    seen.add(key)
    return None


def accelerated_em(
    Y: np.ndarray,
    assignment: np.ndarray,
    dist: np.ndarray,
    energy0: float,
    *,
    m_step: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    e_step: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    e_step_plain: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    total_energy: Callable[[np.ndarray, np.ndarray], float],
    bound: Callable[[np.ndarray, np.ndarray, np.ndarray], float],
    project: Callable[[np.ndarray], tuple[np.ndarray, bool]],
    stop: str,
    tol: float,
    energy_tol: float,
    energy_window: int,
    max_iter: int,
    opts: dict[str, Any],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[float], int, str, AccelerationStats]:
    """The safeguarded AA loop of the module docstring.

    m_step(assignment, Y_prev) -> (Y_p, V, C) (certified, counted as an iteration); e_step(Y) ->
    (assignment, dist) for candidates, e_step_plain the same for plain steps (two E-step objects: each
    keeps its bounds for maps that move little between its calls); total_energy(Y, dist);
    bound(Y_p, V, C) = E(Y_p | assignment);
    project(Y) -> (Z, feasible). Returns (Y, assignment, dist, energies, iterations, stop_reason, stats)
    with energies[t] the energy of the accepted iterate after t M-steps."""
    if opts["method"] == "squarem":
        return squarem_em(
            Y,
            assignment,
            dist,
            energy0,
            m_step=m_step,
            e_step=e_step,
            total_energy=total_energy,
            bound=bound,
            project=project,
            stop=stop,
            tol=tol,
            energy_tol=energy_tol,
            energy_window=energy_window,
            max_iter=max_iter,
            max_step=float(opts["max_step"]),
        )
    stats = AccelerationStats()
    mixer: AndersonMixer | OverRelaxation
    if opts["method"] == "anderson":
        mixer = AndersonMixer(int(opts["window"]), float(opts["regularisation"]))
    else:
        mixer = OverRelaxation(float(opts["growth"]), float(opts["max_step"]))
    shape = Y.shape
    energies = [energy0]
    E = energy0
    seen = {assignment.tobytes()}
    stop_reason, iterations = "max_iter", 0
    while iterations < max_iter:
        Y_p, V, C = m_step(assignment, Y)
        iterations += 1
        upper = bound(Y_p, V, C)
        mixer.push(Y, Y_p)
        cand = mixer.propose()
        new: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None  # (Y, assignment, dist, energy) accepted
        check_plain = True
        if cand is not None:
            stats.proposed += 1
            Z, feasible = project(cand.reshape(shape))
            if not feasible or not np.isfinite(Z).all():
                stats.infeasible += 1
            else:
                a_c, d_c = e_step(Z)
                stats.e_steps += 1
                E_c = total_energy(Z, d_c)
                limit = upper if not np.isfinite(E) else min(upper, E)
                if E_c <= limit and not np.array_equal(a_c, assignment):
                    new = (Z, a_c, d_c, E_c)
                    check_plain = False
                    stats.accepted += 1
                else:
                    stats.rejected += 1
                if hasattr(mixer, "accepted"):
                    mixer.accepted(new is not None)
        if check_plain:
            # the plain step, and the published rule on it
            a_p, d_p = e_step_plain(Y_p)
            stats.e_steps += 1
            E_p = total_energy(Y_p, d_p)
            if np.array_equal(a_p, assignment):
                Y, dist = Y_p, d_p
                energies.append(E_p)
                stop_reason = "assignment"
                break
            new = (Y_p, a_p, d_p, E_p)
            if cand is not None and opts["restart_on_reject"]:
                mixer.reset()
        assert new is not None, "a candidate was accepted, or the plain step taken"
        Z, a_new, d_new, E_new = new
        moved = float(np.sqrt(np.max(np.sum((Z - Y) ** 2, axis=1))))
        Y, dist, E = Z, d_new, E_new
        energies.append(E)
        assignment = a_new
        reason = later_stop(stop, moved, tol, energies, energy_tol, energy_window, a_new, seen)
        if reason is not None:
            stop_reason = reason
            break
    return Y, assignment, dist, energies, iterations, stop_reason, stats


def squarem_step(Y0: np.ndarray, Y1: np.ndarray, Y2: np.ndarray, max_step: float) -> tuple[np.ndarray, float]:
    """The SQUAREM extrapolation (Varadhan & Roland 2008, scheme S3) from three successive iterates
    Y0, Y1 = F(Y0), Y2 = F(Y1) (N, d): r = Y1 - Y0, v = Y2 - 2 Y1 + Y0, alpha = -|r| / |v| clipped to
    [-max_step, -1], and Y0 - 2 alpha r + alpha^2 v (alpha = -1 gives Y2). Returns (candidate, alpha)."""
    r = Y1 - Y0
    v = (Y2 - Y1) - r
    nr, nv = float(np.linalg.norm(r)), float(np.linalg.norm(v))
    alpha = -nr / nv if nv > 0.0 else -max_step
    alpha = min(max(alpha, -max_step), -1.0)
    return Y0 - 2.0 * alpha * r + (alpha * alpha) * v, alpha


def squarem_em(
    Y: np.ndarray,
    assignment: np.ndarray,
    dist: np.ndarray,
    energy0: float,
    *,
    m_step: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    e_step: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    total_energy: Callable[[np.ndarray, np.ndarray], float],
    bound: Callable[[np.ndarray, np.ndarray, np.ndarray], float],
    project: Callable[[np.ndarray], tuple[np.ndarray, bool]],
    stop: str,
    tol: float,
    energy_tol: float,
    energy_window: int,
    max_iter: int,
    max_step: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[float], int, str, AccelerationStats]:
    """Safeguarded SQUAREM (``acceleration_options={"method": "squarem"}``), one cycle per two M-steps:

    1. Y1 = M-step(a), its E-step a1; a1 = a ends the fit on the published rule (Y1 is a fixed point);
    2. Y2 = M-step(a1) and its bound E(Y2 | a1) (no E-step);
    3. the candidate :func:`squarem_step` (Y, Y1, Y2), moved into the hard constraints, with its E-step:
       accepted when its energy is at most E(Y2 | a1) (<= E(Y1) <= E(Y)) and its assignment is not a1;
       otherwise Y2 with its own E-step, where a2 = a1 ends the fit on the published rule.

    The later rules (:func:`later_stop`) are checked on Y1 and on the accepted iterate of step 3, as on
    every iterate of plain EM.

    So the energies of accepted iterates never rise, every accepted iterate is feasible, and the fit ends
    on a fixed point of Algorithm 1 (or by the later rules, :func:`later_stop`). One E-step object serves
    all calls (they come one after another, each near the last). Same returns as :func:`accelerated_em`."""
    stats = AccelerationStats()
    energies = [energy0]
    seen = {assignment.tobytes()}
    key = assignment.tobytes()
    stop_reason, iterations = "max_iter", 0
    while iterations < max_iter:
        Y1, _, _ = m_step(assignment, Y)
        iterations += 1
        a1, d1 = e_step(Y1)
        stats.e_steps += 1
        E1 = total_energy(Y1, d1)
        energies.append(E1)
        key1 = a1.tobytes()
        if key1 == key:  # the published rule: the next M-step would return Y1 again
            Y, assignment, dist, stop_reason = Y1, a1, d1, "assignment"
            break
        # Y1 is an accepted iterate too: the later rules are checked on it as on every plain EM iterate
        moved = float(np.sqrt(np.max(np.sum((Y1 - Y) ** 2, axis=1))))
        reason = later_stop(stop, moved, tol, energies, energy_tol, energy_window, a1, seen, key1)
        if reason is not None or iterations >= max_iter:
            Y, assignment, dist, key = Y1, a1, d1, key1
            stop_reason = reason or stop_reason
            break
        Y2, V2, C2 = m_step(a1, Y1)
        iterations += 1
        upper = bound(Y2, V2, C2)
        cand, alpha = squarem_step(Y, Y1, Y2, max_step)
        new: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None
        if alpha < -1.0:
            stats.proposed += 1
            Z, feasible = project(cand)
            if not feasible or not np.isfinite(Z).all():
                stats.infeasible += 1
            else:
                a_c, d_c = e_step(Z)
                stats.e_steps += 1
                E_c = total_energy(Z, d_c)
                # (a candidate with Y1's assignment would lead back to Y2: the plain step is taken)
                if E_c <= min(upper, E1) and a_c.tobytes() != key1:
                    new = (Z, a_c, d_c, E_c)
                    stats.accepted += 1
                else:
                    stats.rejected += 1
        if new is None:
            a2, d2 = e_step(Y2)
            stats.e_steps += 1
            E2 = total_energy(Y2, d2)
            if a2.tobytes() == key1:  # the published rule on the plain step
                Y, assignment, dist, stop_reason = Y2, a2, d2, "assignment"
                energies.append(E2)
                break
            new = (Y2, a2, d2, E2)
        Z, a_new, d_new, E_new = new
        moved = float(np.sqrt(np.max(np.sum((Z - Y1) ** 2, axis=1))))
        Y, assignment, dist = Z, a_new, d_new
        key = a_new.tobytes()
        energies.append(E_new)
        reason = later_stop(stop, moved, tol, energies, energy_tol, energy_window, a_new, seen, key)
        if reason is not None:
            stop_reason = reason
            break
    return Y, assignment, dist, energies, iterations, stop_reason, stats
