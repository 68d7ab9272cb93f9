"""The M-step written as a standard quadratic program, shared by the general-QP backends.

With x = Y.reshape(-1) (node-major: x[i d + k] = Y[i, k]) the M-step

    min_Y  tr(Y^T (diag(v) + K) Y) - 2 tr(c^T Y),   K = E + S,

is, up to a constant and a positive factor s (which does not change the minimiser),

    min_x  1/2 x^T P x + q^T x   s.t.  G x <= h,  A x = b,  lb <= x <= ub,
    P = 2 s (diag(v) + K) kron I_d,   q = -2 s c.reshape(-1).

Pins become A x = b, half-spaces G x <= h and boxes lb <= x <= ub; balls, tubes and custom
constraints are not linear and have no QP form. :class:`QPForm` builds the fixed structure once per
fit; each EM iteration only changes the diagonal of P and the vector q, so :meth:`QPForm.cost`
copies a template and adds to the diagonal entries of its data array (no new sparsity pattern).
This module registers no solver.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..constraints import ConstraintSet
from .base import MStepProblem

#: Constraint kinds a QP can express exactly.
QP_KINDS = frozenset({"pins", "bounds", "halfspaces"})

#: (G, h, A, b, lb, ub) of G x <= h, A x = b, lb <= x <= ub, each None when absent (G, A sparse or dense)
QPConstraints = tuple[
    "sp.spmatrix | np.ndarray | None",
    "np.ndarray | None",
    "sp.spmatrix | np.ndarray | None",
    "np.ndarray | None",
    "np.ndarray | None",
    "np.ndarray | None",
]


def _stiffness_csc(band: np.ndarray, dim: int, factor: float, upper_only: bool) -> tuple[sp.csc_matrix, np.ndarray]:
    """factor (K kron I_d) as CSC with the full pentadiagonal pattern (explicit zeros kept), or
    only its upper triangle; also the positions of the diagonal entries in the data array, in x order."""
    n_nodes = band.shape[1]
    offsets = np.arange(-2, 1) if upper_only else np.arange(-2, 3)  # row node = column node + offset
    col_node = np.arange(n_nodes)[:, None]
    row_node = col_node + offsets[None, :]
    valid = (row_node >= 0) & (row_node < n_nodes)
    # A[i, j] = band[2 - |i - j|, max(i, j)] for the upper banded storage of the symmetric K
    vals = band[np.clip(2 - np.abs(offsets), 0, 2)[None, :], np.maximum(row_node, col_node).clip(0, n_nodes - 1)]
    n = n_nodes * dim
    # column (j, k) holds rows (i d + k) for the valid row nodes i of node j, in increasing order;
    # C order over (j, k, offset) is exactly CSC order
    mask = np.broadcast_to(valid[:, None, :], (n_nodes, dim, offsets.size))
    indices = (row_node[:, None, :] * dim + np.arange(dim)[None, :, None])[mask]
    data = factor * np.broadcast_to(vals[:, None, :], mask.shape)[mask]
    indptr = np.concatenate([[0], np.cumsum(mask.sum(axis=2).reshape(-1))])
    n_below = (valid & (offsets[None, :] < 0)).sum(axis=1)  # entries above the diagonal, per column
    diag_pos = indptr[:-1] + np.repeat(n_below, dim)
    P = sp.csc_matrix((data, indices.astype(np.int64), indptr.astype(np.int64)), shape=(n, n))
    return P, diag_pos


class QPForm:
    """The QP data of one fit: fixed constraint matrices and a P template; (P, q) per iteration.

    Attributes (None when the constraint kind is absent): ``A`` (sparse, pins), ``b``; ``G``
    (sparse, half-spaces), ``h``; ``lb``, ``ub`` (N d,) with +-inf where free. ``scale`` is s."""

    def __init__(self, problem: MStepProblem, scale: float = 1.0) -> None:
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"objective scale must be a positive finite number, got {scale!r}")
        cs = problem.constraints
        unsupported = cs.kinds() - QP_KINDS
        if unsupported:
            raise ValueError(f"constraint kinds {sorted(unsupported)} have no QP form")
        self.n_nodes = problem.n_nodes
        self.dim = problem.dim
        self.n = self.n_nodes * self.dim
        self.scale = float(scale)
        band = np.asarray(problem.stiffness_band, dtype=float)
        self._P_full, self._diag_full = _stiffness_csc(band, self.dim, 2.0 * self.scale, upper_only=False)
        self._P_upper, self._diag_upper = _stiffness_csc(band, self.dim, 2.0 * self.scale, upper_only=True)
        self._P_dense: np.ndarray | None = None
        self.A, self.b = self._pin_rows(cs)
        self.G, self.h = self._halfspace_rows(cs)
        self.lb: np.ndarray | None
        self.ub: np.ndarray | None
        if cs.has_bounds:
            self.lb = np.asarray(cs.lower, dtype=float).reshape(-1).copy()
            self.ub = np.asarray(cs.upper, dtype=float).reshape(-1).copy()
        else:
            self.lb = self.ub = None

    def _pin_rows(self, cs: ConstraintSet) -> tuple[sp.csc_matrix | None, np.ndarray | None]:
        """A x = b with one row per pinned coordinate: x[k d + j] = p_j."""
        if not cs.pins:
            return None, None
        nodes = cs.pinned_nodes
        cols = (nodes[:, None] * self.dim + np.arange(self.dim)[None, :]).reshape(-1)
        m = cols.size
        A = sp.csc_matrix((np.ones(m), (np.arange(m), cols)), shape=(m, self.n))
        return A, cs.pinned_positions().reshape(-1).copy()

    def _halfspace_rows(self, cs: ConstraintSet) -> tuple[sp.csc_matrix | None, np.ndarray | None]:
        """G x <= h with one row per (node, half-space): normal . y_i <= offset."""
        nodes, normals, offsets = cs.halfspace_rows()
        if nodes.size == 0:
            return None, None
        r = nodes.size
        rows = np.repeat(np.arange(r), self.dim)
        cols = (nodes[:, None] * self.dim + np.arange(self.dim)[None, :]).reshape(-1)
        G = sp.csc_matrix((normals.reshape(-1), (rows, cols)), shape=(r, self.n))
        return G, np.asarray(offsets, dtype=float).copy()

    @property
    def has_constraints(self) -> bool:
        """True when the QP has equality, inequality or bound rows."""
        return self.A is not None or self.G is not None or self.lb is not None

    def diagonal(self, v: np.ndarray) -> np.ndarray:
        """The data-dependent diagonal 2 s (v kron 1_d) added to the stiffness part of P."""
        return np.repeat(2.0 * self.scale * np.asarray(v, dtype=float), self.dim)

    def q(self, c: np.ndarray) -> np.ndarray:
        """q = -2 s c.reshape(-1) (a new array)."""
        return -2.0 * self.scale * np.asarray(c, dtype=float).reshape(-1)

    def cost(self, v: np.ndarray, c: np.ndarray, upper: bool = False) -> tuple[sp.csc_matrix, np.ndarray]:
        """(P, q) as sparse CSC; ``upper=True`` gives only the upper triangle of P (OSQP, PIQP)."""
        template, pos = (self._P_upper, self._diag_upper) if upper else (self._P_full, self._diag_full)
        P = template.copy()
        P.data[pos] += self.diagonal(v)
        return P, self.q(c)

    def P_values(self, v: np.ndarray, upper: bool = True) -> np.ndarray:
        """Just the data array of P in the template's pattern (for solvers updated in place)."""
        template, pos = (self._P_upper, self._diag_upper) if upper else (self._P_full, self._diag_full)
        data = template.data.copy()
        data[pos] += self.diagonal(v)
        return data

    def diag_positions(self, upper: bool = False) -> np.ndarray:
        """Indices of the diagonal entries in the data array of P's pattern, in x order."""
        return (self._diag_upper if upper else self._diag_full).copy()

    def P_template(self, upper: bool = False) -> sp.csc_matrix:
        """A copy of the fixed part 2 s (K kron I_d) of P, in the pattern every (P, q) shares."""
        return (self._P_upper if upper else self._P_full).copy()

    def cost_dense(self, v: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P, q) with P a dense (N d, N d) array, for dense-only solvers."""
        if self._P_dense is None:
            self._P_dense = self._P_full.toarray()
        P = self._P_dense.copy()
        P.flat[:: self.n + 1] += self.diagonal(v)
        return P, self.q(c)

    def dense_constraints(self) -> QPConstraints:
        """(G, h, A, b, lb, ub) with dense matrices."""
        return (
            None if self.G is None else self.G.toarray(),
            self.h,
            None if self.A is None else self.A.toarray(),
            self.b,
            self.lb,
            self.ub,
        )

    def shifted(
        self, P: sp.spmatrix | np.ndarray, q: np.ndarray, x0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """The same QP in dx = x - x0: q + P x0, h - G x0, b - A x0, lb - x0, ub - x0 (P, G, A unchanged).

        Near the solution its optimal value is small instead of ~ -s |Y|^2, which is what limits the
        attainable accuracy of interior-point solvers (their gap tolerances are relative to it)."""
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        return (
            q + P @ x0,
            None if self.G is None else self.h - self.G @ x0,
            None if self.A is None else self.b - self.A @ x0,
            None if self.lb is None else self.lb - x0,
            None if self.ub is None else self.ub - x0,
        )

    def is_feasible(self) -> bool | None:
        """Whether some x satisfies G x <= h, A x = b, lb <= x <= ub (an LP with zero cost, HiGHS);
        None when the LP solver gives no verdict."""
        from scipy.optimize import linprog

        lb = np.full(self.n, -np.inf) if self.lb is None else self.lb
        ub = np.full(self.n, np.inf) if self.ub is None else self.ub
        res = linprog(
            np.zeros(self.n),
            A_ub=self.G,
            b_ub=self.h,
            A_eq=self.A,
            b_eq=self.b,
            bounds=np.column_stack([lb, ub]),
            method="highs",
        )
        if res.status == 0:
            return True
        if res.status == 2:
            return False
        return None

    def objective(self, x: np.ndarray, v: np.ndarray, c: np.ndarray) -> float:
        """1/2 x^T P x + q^T x = s [tr(Y^T (diag(v) + K) Y) - 2 tr(c^T Y)] for x = Y.reshape(-1)."""
        P, q = self.cost(v, c)
        x = np.asarray(x, dtype=float).reshape(-1)
        return float(0.5 * x @ (P @ x) + q @ x)
