"""``closed-form``: the unconstrained M-step of Algorithm 1 as one banded Cholesky solve.

Solves (diag(v) + E + S) Y = c with LAPACK's ``pbsv`` (``scipy.linalg.solveh_banded``) on the
pentadiagonal matrix: O(N d) work, no dense matrix, no inverse. Exact to rounding; nothing to warm-start.
When the matrix is singular (lambda = 0 and too few non-empty clusters to fix the map) the minimisers
form an affine set; the one nearest to the previous nodes is returned (minimum-norm least-squares
step, dense, only then), a true minimiser of the M-step.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError

from .banded import banded_solve, minimum_norm_step
from .base import MStepSolver


class ClosedForm(MStepSolver):
    """The unconstrained M-step: one banded Cholesky solve (module docstring)."""

    name = "closed-form"

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d)."""
        ab = self.problem.stiffness_band.copy()
        ab[2] += v
        try:
            return banded_solve(ab, c)
        except LinAlgError:
            return minimum_norm_step(ab, c, y_prev)


SOLVERS = {"closed-form": ClosedForm}
