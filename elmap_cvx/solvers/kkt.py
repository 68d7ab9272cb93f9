"""``kkt``: exact M-step with pinned nodes (equality constraints only), no QP solver.

Pinned nodes are eliminated: the free nodes F solve (diag(v) + E + S)_FF Y_F = c_F - (..)_FP Y_P, and
removing rows and columns keeps the matrix pentadiagonal, so this is one banded Cholesky solve
(about as fast as the closed form). Exact to rounding; pins are met exactly (they are copied in).
Supports: pins (hard ViaPoints with radius 0).
"""

from __future__ import annotations

import numpy as np

from .banded import solve_with_fixed
from .base import MStepProblem, MStepSolver


class KKT(MStepSolver):
    """Exact M-step with pinned nodes (via-points): the pinned rows eliminated, one banded solve."""

    name = "kkt"
    supports = frozenset({"pins"})

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        cs = problem.constraints
        self._fixed = np.zeros(problem.n_nodes, dtype=bool)
        self._values = np.zeros((problem.n_nodes, problem.dim))
        if cs.pins:
            self._fixed[cs.pinned_nodes] = True
            self._values[cs.pinned_nodes] = cs.pinned_positions()

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d)."""
        ab = self.problem.stiffness_band.copy()
        ab[2] += v
        return solve_with_fixed(ab, c, self._fixed, self._values, empty=v <= 0, previous=y_prev)


SOLVERS = {"kkt": KKT}
