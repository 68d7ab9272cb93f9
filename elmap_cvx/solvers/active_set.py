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
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cholesky_banded, solve_triangular
from scipy.optimize import lsq_linear

from ..constraints import InfeasibleConstraints
from ..numerics.bands import band_matvec
from .banded import solve_with_fixed, submatrix_band
from .base import MStepProblem, MStepSolver, SolverError, UnsupportedConstraint


class ActiveSet(MStepSolver):
    name = "active-set"
    supports = frozenset({"pins", "bounds", "halfspaces"})
    options = {"max_active_set_iter": 50}

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        cs = problem.constraints
        lower, upper = cs.lower.copy(), cs.upper.copy()
        for nodes, normal, offset in cs.halfspaces:
            axes = np.flatnonzero(normal)
            if axes.size != 1:
                raise UnsupportedConstraint(
                    f"solver 'active-set' handles only axis-aligned half-spaces (normal along one coordinate); "
                    f"got normal {normal.tolist()}: use a cvxpy:* or qpsolvers:* solver")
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
                raise InfeasibleConstraints(f"via-point on node {k} violates a bound or half-space: "
                                            + ", ".join(repr(o) for o in cs.objects))
            lower[nodes], upper[nodes], pinned[nodes] = pos, pos, True
        if np.any(lower > upper):
            k = int(np.argwhere(lower > upper)[0, 0])
            raise InfeasibleConstraints(f"the bounds and half-spaces on node {k} do not intersect: "
                                        + ", ".join(repr(o) for o in cs.objects))
        self.lower, self.upper = lower, upper
        # a coordinate with lower == upper is held like a pin
        self._held = pinned[:, None] | (lower == upper)
        self._at_lower = np.zeros_like(self._held)
        self._at_upper = np.zeros_like(self._held)
        self.multipliers = np.zeros((problem.n_nodes, problem.dim))
        self.guesses = 0  # active-set guesses over the fit (diagnostics)

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        ab = self.problem.stiffness_band.copy()
        ab[2] += v
        Y = np.empty_like(c, dtype=float)
        for k in range(c.shape[1]):
            Y[:, k] = self._solve_coordinate(ab, c[:, k], k, v <= 0, y_prev[:, k])
        self.multipliers = c - band_matvec(ab, Y)
        free = ~(self._held | self._at_lower | self._at_upper)
        self.multipliers[free] = 0.0
        return Y

    def _solve_coordinate(self, ab, f, k, empty, previous):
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
    def _bounded_least_squares(ab, f, lo, hi, held):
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


SOLVERS = {"active-set": ActiveSet}
