"""``active-set``: exact M-step with pinned nodes and boxes, by a primal-dual active-set method on
banded systems.

With bounds only (boxes, pins as lower = upper, and half-spaces whose normal is a coordinate axis,
such as a table plane) the M-step QP

    min_Y tr(Y^T A Y) - 2 tr(c^T Y)  s.t.  lower <= Y <= upper,   A = diag(v) + E + S,

splits into d independent problems, one per coordinate column, all with the same pentadiagonal A. Each
is solved by the primal-dual active-set method (Hintermueller, Ito and Kunisch, SIAM J. Optim. 13, 2002):
guess the nodes at their lower and upper bounds, hold them there and solve for the others (a banded
Cholesky solve of A restricted to the free nodes, see :mod:`.banded`), compute the multipliers
lambda = c - A y on the held nodes, and update the guess from the signs of lambda + s (y - bound) until
it repeats. The last guess of one EM iteration starts the next, so late iterations take one or two solves.
The result is exact to rounding (bounds hold to 1e-12 relative, stationarity to rounding); the method is
finite for M-matrices and in practice here for A; if it has not settled after ``max_active_set_iter``
guesses the coordinate is solved by bounded-variable least squares on the Cholesky factor instead.

After each solve ``multipliers`` (N, d) holds lambda = c - A Y: 0 on free coordinates, >= 0 at upper,
<= 0 at lower bounds, any sign on pinned nodes (the KKT conditions of the M-step).

Where Numba is installed the whole active-set loop of every coordinate runs compiled
(:func:`_active_set_kernel`: the same guesses and the same update rule, the free block's banded
Cholesky factor written out for bandwidth 2); a coordinate it cannot finish (a singular free block, or
no settled guess) is handed to the NumPy method above, which is also the reference the tests compare it
with. The NumPy loop spends ~0.1 ms per coordinate in call overhead at N = 100, longer than the
E-step, which made a hard-constrained EM iteration 3-4x the cost of an unconstrained one.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cholesky_banded, solve_triangular
from scipy.optimize import lsq_linear

from ..constraints import InfeasibleConstraints
from ..numerics.bands import band_matvec
from ..numerics.residual import _band_row
from .banded import solve_with_fixed, submatrix_band
from .base import MStepProblem, MStepSolver, SolverError, UnsupportedConstraint, box_bounds

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is not installed
    numba = None  # type: ignore[assignment]

#: run the compiled loop where Numba is installed (tests switch it off to compare with the NumPy loop)
COMPILED = numba is not None


class ActiveSet(MStepSolver):
    """Exact M-step with pins, boxes and axis-aligned half-spaces: the primal-dual active-set method of the module
    docstring, per coordinate, warm-started across EM iterations."""

    name = "active-set"
    supports = frozenset({"pins", "bounds", "halfspaces"})
    options = {"max_active_set_iter": 50}

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        cs = problem.constraints
        lower, upper = (b.copy() for b in box_bounds(cs))
        for nodes, normal, offset in cs.halfspaces:
            axes = np.flatnonzero(normal)
            if axes.size != 1:
                raise UnsupportedConstraint(
                    f"solver 'active-set' handles only axis-aligned half-spaces (normal along one coordinate); "
                    f"got normal {normal.tolist()}: use a cvxpy:* or qpsolvers:* solver"
                )
            k = int(axes[0])
            bound = offset / normal[k]
            if normal[k] > 0:
                upper[nodes, k] = np.minimum(upper[nodes, k], bound)
            else:
                lower[nodes, k] = np.maximum(lower[nodes, k], bound)
        pinned = np.zeros(problem.n_nodes, dtype=bool)
        if cs.pins:
            nodes, pos = cs.pinned_nodes, cs.pinned_positions()
            outside = (pos < lower[nodes] - 1e-12) | (pos > upper[nodes] + 1e-12)
            if outside.any():
                k = int(nodes[np.argmax(outside.any(axis=1))])
                raise InfeasibleConstraints(
                    f"via-point on node {k} violates a bound or half-space: " + ", ".join(repr(o) for o in cs.objects)
                )
            lower[nodes], upper[nodes], pinned[nodes] = pos, pos, True
        if np.any(lower > upper):
            k = int(np.argwhere(lower > upper)[0, 0])
            raise InfeasibleConstraints(
                f"the bounds and half-spaces on node {k} do not intersect: " + ", ".join(repr(o) for o in cs.objects)
            )
        self.lower, self.upper = lower, upper
        # a coordinate with lower == upper is held like a pin
        self._held = pinned[:, None] | (lower == upper)
        self._at_lower = np.zeros_like(self._held)
        self._at_upper = np.zeros_like(self._held)
        self.multipliers = np.zeros((problem.n_nodes, problem.dim))
        self.guesses = 0  # active-set guesses over the fit (diagnostics)

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d). ``multipliers`` holds lambda = c - A Y
        afterwards."""
        ab = self.problem.stiffness_band.copy()
        ab[2] += v
        Y = np.empty_like(c, dtype=float)
        todo: list[int] = list(range(c.shape[1]))
        if COMPILED:
            f = np.ascontiguousarray(c, dtype=float)
            status = np.zeros(c.shape[1], dtype=np.int64)
            self.guesses += int(
                _active_set_kernel(
                    ab,
                    f,
                    self.lower,
                    self.upper,
                    self._held,
                    self._at_lower,
                    self._at_upper,
                    int(self.settings["max_active_set_iter"]),
                    Y,
                    status,
                )
            )
            todo = np.flatnonzero(status).tolist()  # singular or unsettled: the NumPy method below
        for k in todo:
            Y[:, k] = self._solve_coordinate(ab, c[:, k], k, v <= 0, y_prev[:, k])
        self.multipliers = c - band_matvec(ab, Y)
        free = ~(self._held | self._at_lower | self._at_upper)
        self.multipliers[free] = 0.0
        return Y

    def _solve_coordinate(
        self, ab: np.ndarray, f: np.ndarray, k: int, empty: np.ndarray, previous: np.ndarray
    ) -> np.ndarray:
        lo, hi, held = self.lower[:, k], self.upper[:, k], self._held[:, k]
        at_lo, at_hi = self._at_lower[:, k].copy(), self._at_upper[:, k].copy()
        scale = float(np.mean(ab[2]))  # s in the update rule, in the units of A
        for _ in range(self.settings["max_active_set_iter"]):
            self.guesses += 1
            fixed = held | at_lo | at_hi
            values = np.where(at_hi, hi, lo)
            y = solve_with_fixed(ab, f, fixed, values, empty=empty, previous=previous)
            lam = np.where(fixed & ~held, f - band_matvec(ab, y[:, None])[:, 0], 0.0)
            with np.errstate(invalid="ignore"):
                new_hi = ~held & (lam + scale * (y - hi) > 0)
                new_lo = ~held & (lam + scale * (y - lo) < 0)
            if np.array_equal(new_hi, at_hi) and np.array_equal(new_lo, at_lo):
                self._at_lower[:, k], self._at_upper[:, k] = at_lo, at_hi
                return y
            at_lo, at_hi = new_lo, new_hi
        y = self._bounded_least_squares(ab, f, lo, hi, held)
        tol = 1e-10 * (1.0 + np.abs(y))
        self._at_lower[:, k] = ~held & (y <= lo + tol)
        self._at_upper[:, k] = ~held & (y >= hi - tol)
        return y

    @staticmethod
    def _bounded_least_squares(
        ab: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray, held: np.ndarray
    ) -> np.ndarray:
        """Fallback: min ||R y - R^-T f||^2 over lo <= y <= hi with A = R^T R (dense BVLS)."""
        y = np.where(held, lo, 0.0)
        free = ~held
        rhs = (f - band_matvec(ab, y[:, None])[:, 0])[free]
        sub = submatrix_band(ab, free)
        try:
            rb = cholesky_banded(sub)  # upper factor R of A_FF = R^T R, banded
        except np.linalg.LinAlgError as exc:
            raise SolverError(f"solver 'active-set': singular M-step matrix ({exc})") from None
        n = rb.shape[1]
        R = np.diag(rb[2]) + np.diag(rb[1, 1:], 1) + (np.diag(rb[0, 2:], 2) if n > 2 else 0.0)
        target = solve_triangular(R, rhs, trans="T")
        res = lsq_linear(R, target, bounds=(lo[free], hi[free]), method="bvls", tol=1e-14)
        if not res.success:
            raise SolverError(f"solver 'active-set': bounded least squares failed ({res.message})")
        y[free] = res.x
        return y


def _active_set_kernel(
    ab: np.ndarray,
    f: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    held: np.ndarray,
    at_lower: np.ndarray,
    at_upper: np.ndarray,
    max_iter: int,
    Y: np.ndarray,
    status: np.ndarray,
) -> int:
    """Compiled :meth:`ActiveSet._solve_coordinate` for every column of f (N, d): Y (N, d) and the
    guesses at_lower / at_upper (the warm start, updated in place) for the settled columns; status[k] = 1
    where column k needs the NumPy method (free block not positive definite: the minimum-norm step; or
    no settled guess after max_iter: bounded least squares). Returns the number of guesses made."""
    N, d = f.shape
    idx = np.empty(N, dtype=np.int64)
    r = np.empty(N)
    u0 = np.empty(N)  # U[j-2, j] of the free block's upper Cholesky factor U (A_FF = U^T U)
    u1 = np.empty(N)  # U[j-1, j]
    u2 = np.empty(N)  # U[j, j]
    y = np.empty((N, 1))  # a column: (A y)_i by numerics.residual's _band_row
    at_lo = np.empty(N, dtype=np.bool_)
    at_hi = np.empty(N, dtype=np.bool_)
    scale = 0.0
    for i in range(N):
        scale += ab[2, i]
    scale /= N
    guesses = 0
    for k in range(d):
        for i in range(N):
            at_lo[i] = at_lower[i, k]
            at_hi[i] = at_upper[i, k]
        settled = False
        for _ in range(max_iter):
            guesses += 1
            n = 0
            for i in range(N):
                if held[i, k] or at_lo[i] or at_hi[i]:
                    y[i, 0] = upper[i, k] if at_hi[i] else lower[i, k]
                else:
                    y[i, 0] = 0.0
                    idx[n] = i
                    n += 1
            # reduced right-hand side r_F = f_F - A_F,fixed y_fixed (y is 0 on the free rows)
            for j in range(n):
                r[j] = f[idx[j], k] - _band_row(ab, y, idx[j], 0)
            ok = True
            for j in range(n):  # banded Cholesky of A_FF, bandwidth 2
                i = idx[j]
                a0 = 0.0
                a1 = 0.0
                if j >= 2 and i - idx[j - 2] <= 2:
                    a0 = ab[2 - (i - idx[j - 2]), i]
                if j >= 1 and i - idx[j - 1] <= 2:
                    a1 = ab[2 - (i - idx[j - 1]), i]
                t0 = a0 / u2[j - 2] if j >= 2 else 0.0
                t1 = (a1 - (u1[j - 1] * t0 if j >= 2 else 0.0)) / u2[j - 1] if j >= 1 else 0.0
                diag = ab[2, i] - t0 * t0 - t1 * t1
                if not diag > 0.0:
                    ok = False
                    break
                u0[j], u1[j], u2[j] = t0, t1, np.sqrt(diag)
            if not ok:
                break
            for j in range(n):  # U^T z = r
                z = r[j]
                if j >= 1:
                    z -= u1[j] * r[j - 1]
                if j >= 2:
                    z -= u0[j] * r[j - 2]
                r[j] = z / u2[j]
            for j in range(n - 1, -1, -1):  # U y_F = z
                z = r[j]
                if j + 1 < n:
                    z -= u1[j + 1] * r[j + 1]
                if j + 2 < n:
                    z -= u0[j + 2] * r[j + 2]
                r[j] = z / u2[j]
            for j in range(n):
                y[idx[j], 0] = r[j]
            same = True
            for i in range(N):
                new_hi = False
                new_lo = False
                if not held[i, k]:
                    lam = 0.0
                    if at_lo[i] or at_hi[i]:
                        lam = f[i, k] - _band_row(ab, y, i, 0)
                    new_hi = lam + scale * (y[i, 0] - upper[i, k]) > 0.0
                    new_lo = lam + scale * (y[i, 0] - lower[i, k]) < 0.0
                if new_hi != at_hi[i] or new_lo != at_lo[i]:
                    same = False
                at_hi[i] = new_hi
                at_lo[i] = new_lo
            if same:
                settled = True
                break
        if settled:
            for i in range(N):
                Y[i, k] = y[i, 0]
                at_lower[i, k] = at_lo[i]
                at_upper[i, k] = at_hi[i]
        else:
            status[k] = 1
    return guesses


if numba is not None:
    _active_set_kernel = numba.njit(cache=True)(_active_set_kernel)


SOLVERS = {"active-set": ActiveSet}
