"""An independent reference for the M-step and the fit: dense linear algebra only, written for the tests.

:func:`solve_qp` is the textbook primal active-set method (Nocedal and Wright, Numerical
Optimization, Algorithm 16.3) on dense matrices, started from a feasible point that an LP finds;
:func:`reference_fit` is Algorithm 1 with a brute-force E-step and this QP as the M-step, in data
units. Neither uses the package's frame, certificate, banded solvers or QP backends.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

#: pins [(node, position (d,))], (lower (N, d), upper (N, d)), half-spaces [(node, normal (d,), offset)]
ConstraintData = tuple[list[tuple[int, np.ndarray]], tuple[np.ndarray, np.ndarray], list[tuple[int, np.ndarray, float]]]


def solve_qp(
    H: np.ndarray,
    g: np.ndarray,
    A: ArrayLike | None = None,
    b: ArrayLike | None = None,
    C: ArrayLike | None = None,
    d: ArrayLike | None = None,
    x0: ArrayLike | None = None,
    tol: float = 1e-13,
    max_iter: int = 20_000,
) -> np.ndarray:
    """min 1/2 x^T H x + g^T x  s.t.  A x = b,  C x <= d  (H symmetric PSD, definite on the feasible
    directions), from the feasible start x0 (checked here) or one an LP finds. Returns x; raises
    RuntimeError when infeasible or not converged."""
    n = H.shape[0]
    A = np.zeros((0, n)) if A is None else np.atleast_2d(np.asarray(A, dtype=float))
    b = np.zeros(0) if b is None else np.asarray(b, dtype=float)
    C = np.zeros((0, n)) if C is None else np.atleast_2d(np.asarray(C, dtype=float))
    d = np.zeros(0) if d is None else np.asarray(d, dtype=float)
    x: np.ndarray
    if x0 is not None:
        x = np.asarray(x0, dtype=float).reshape(-1)
        scale_x = 1.0 + np.abs(x).max()
        if (A.shape[0] and np.abs(A @ x - b).max() > 1e-12 * scale_x) or (
            C.shape[0] and (C @ x - d).max() > 1e-12 * scale_x
        ):
            raise RuntimeError("reference QP: the given start is not feasible")
    elif C.shape[0] or A.shape[0]:
        lp = linprog(
            np.zeros(n),
            A_ub=C if C.shape[0] else None,
            b_ub=d if C.shape[0] else None,
            A_eq=A if A.shape[0] else None,
            b_eq=b if A.shape[0] else None,
            bounds=[(None, None)] * n,
            method="highs",
        )
        if lp.status != 0:
            raise RuntimeError(f"reference QP: no feasible start ({lp.message})")
        x = lp.x
        # start strictly from the LP point, snapped onto the equalities
        if A.shape[0]:
            x = x - np.linalg.lstsq(A, A @ x - b, rcond=None)[0]
    else:
        x = np.zeros(n)
    work = [i for i in range(C.shape[0]) if C[i] @ x >= d[i] - 1e-12 * (1 + abs(d[i]))]
    scale = max(1.0, float(np.abs(H).max()), float(np.abs(g).max()))
    for _ in range(max_iter):
        W = C[work] if work else np.zeros((0, n))
        E = np.vstack([A, W])
        m = E.shape[0]
        K = np.block([[H, E.T], [E, np.zeros((m, m))]])
        rhs = np.concatenate([-(H @ x + g), np.zeros(m)])
        try:
            sol = np.linalg.solve(K, rhs)
            if not np.isfinite(sol).all() or np.abs(K @ sol - rhs).max() > 1e-9 * (1 + np.abs(rhs).max()):
                raise np.linalg.LinAlgError("inaccurate")
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
        p, mult = sol[:n], sol[n:]
        if np.abs(p).max() <= tol * (1.0 + np.abs(x).max()):
            lam = mult[A.shape[0] :]  # K's multiplier rows give E^T mult = -(H x + g): lam >= 0 at optimum
            if lam.size == 0 or lam.min() >= -tol * scale * 1e3:
                # one Newton step on the final working set removes the start's rounding
                return x + p
            work.pop(int(np.argmin(lam)))
            continue
        alpha = 1.0
        block: int | None = None
        for i in range(C.shape[0]):
            if i in work:
                continue
            cp = C[i] @ p
            if cp > 1e-300:
                step = (d[i] - C[i] @ x) / cp
                if step < alpha:
                    alpha, block = max(step, 0.0), i
        x = x + alpha * p
        if block is not None:
            work.append(block)
    raise RuntimeError("reference QP: no convergence")


def mstep_matrices(
    v: np.ndarray, c: np.ndarray, lam: float, mu: float, constraints_data: ConstraintData
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """Dense (H, g, A, b, C, d) of the M-step min tr(Y^T (diag v + E + S) Y) - 2 tr(c^T Y), node-major
    x[i d + k] = Y[i, k], with pins [(node, p)], bounds (lower (N, d), upper (N, d)) and half-spaces
    [(node, normal, offset)] given in data units."""
    N, dim = c.shape
    D1 = np.diff(np.eye(N), axis=0)
    D2 = np.diff(np.eye(N), 2, axis=0)
    Kn = lam * D1.T @ D1 + mu * D2.T @ D2
    Hn = 2.0 * (np.diag(v) + Kn)
    H = np.kron(Hn, np.eye(dim))
    g = -2.0 * c.reshape(-1)
    pins, (lower, upper), halfspaces = constraints_data
    A_rows: list[np.ndarray] = []
    b_rows: list[float] = []
    for k, p in pins:
        for j in range(dim):
            row = np.zeros(N * dim)
            row[k * dim + j] = 1.0
            A_rows.append(row)
            b_rows.append(p[j])
    C_rows: list[np.ndarray] = []
    d_rows: list[float] = []
    for i in range(N):
        if i in {k for k, _ in pins}:
            continue
        for j in range(dim):
            if np.isfinite(upper[i, j]):
                row = np.zeros(N * dim)
                row[i * dim + j] = 1.0
                C_rows.append(row)
                d_rows.append(upper[i, j])
            if np.isfinite(lower[i, j]):
                row = np.zeros(N * dim)
                row[i * dim + j] = -1.0
                C_rows.append(row)
                d_rows.append(-lower[i, j])
    for i, normal, offset in halfspaces:
        if i in {k for k, _ in pins}:
            continue
        row = np.zeros(N * dim)
        row[i * dim : (i + 1) * dim] = normal
        C_rows.append(row)
        d_rows.append(offset)
    return H, g, _as_array(A_rows), _as_array(b_rows), _as_array(C_rows), _as_array(d_rows)


def _as_array(rows: list[np.ndarray] | list[float]) -> np.ndarray | None:
    """The stacked rows, or None for no rows."""
    return np.array(rows) if rows else None


def constraint_data(constraints: Sequence[object], N: int, dim: int) -> ConstraintData:
    """pins, (lower, upper), half-spaces in data units from ViaPoint / Box / HalfSpace objects."""
    from elmap_cvx import Box, HalfSpace, ViaPoint

    pins: list[tuple[int, np.ndarray]] = []
    hs: list[tuple[int, np.ndarray, float]] = []
    lower, upper = np.full((N, dim), -np.inf), np.full((N, dim), np.inf)
    for c in constraints:
        if isinstance(c, ViaPoint):
            pins.append((c.node_index(N), np.asarray(c.position, dtype=float)))
        elif isinstance(c, Box):
            idx = c.node_indices(N)
            lower[idx] = np.maximum(lower[idx], c.lower)
            upper[idx] = np.minimum(upper[idx], c.upper)
        elif isinstance(c, HalfSpace):
            for i in c.node_indices(N):
                hs.append((int(i), np.asarray(c.normal, dtype=float), float(c.offset)))
    return pins, (lower, upper), hs


def reference_mstep(
    v: np.ndarray,
    c: np.ndarray,
    lam: float,
    mu: float,
    constraints: Sequence[object],
    dim: int,
    start: ArrayLike | None = None,
) -> np.ndarray:
    """The M-step solved by :func:`solve_qp`, from the feasible nodes ``start`` (N, d) if given."""
    N = c.shape[0]
    H, g, A, b, C, d = mstep_matrices(v, c, lam, mu, constraint_data(constraints, N, dim))
    x0 = None if start is None else np.asarray(start, dtype=float).reshape(-1)
    return solve_qp(H, g, A, b, C, d, x0=x0).reshape(N, dim)


def reference_fit(
    G: np.ndarray,
    w: np.ndarray,
    Y0: ArrayLike,
    lam: float,
    mu: float,
    constraints: Sequence[object],
    max_iter: int = 500,
) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 1 in data units: brute-force nearest nodes, dense reference QP M-steps, stop when the
    assignment repeats. Y0 must already be feasible."""
    Y = np.array(Y0, dtype=float)
    N, dim = Y.shape
    b = w.sum()
    prev = None
    for _ in range(max_iter):
        a = np.argmin(((G[:, None, :] - Y[None]) ** 2).sum(-1), axis=1)
        if prev is not None and np.array_equal(a, prev):
            return Y, a
        V = np.bincount(a, weights=w, minlength=N)
        Cs = np.stack([np.bincount(a, weights=w * G[:, k], minlength=N) for k in range(dim)], axis=1)
        Y = reference_mstep(V / b, Cs / b, lam, mu, constraints, dim, start=Y)
        prev = a
    raise RuntimeError("reference fit did not converge")
