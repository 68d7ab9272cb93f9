"""``osqp`` and ``piqp`` through their own interfaces (no qpsolvers layer): set up once per fit, then
only the diagonal of P and the vector q are updated each EM iteration. The QP, its tolerances, the
change of variables and the status checks are those of :mod:`~elmap_cvx.solvers.qpsolvers_backend`.
"""

from __future__ import annotations


import numpy as np
import scipy.sparse as sp

from .base import MStepProblem, MStepSolver, SolverError
from .qpsolvers_backend import DEFAULT_SETTINGS, _QPBackend, _quiet_stdout, _refused, _user_settings

try:
    import osqp as _osqp
    from osqp import SolverStatus as _OSQPStatus  # osqp >= 1.0
except ImportError:
    _osqp = None

try:
    import piqp as _piqp

    if tuple(int(p) for p in _piqp.__version__.split(".")[:2]) < (0, 6):  # setup(..., h_l, h_u, ...) API
        _piqp = None
except (ImportError, AttributeError, ValueError):
    _piqp = None


class OSQPSolver(_QPBackend):
    """``osqp``: OSQP set up once per fit; each iteration updates diag(P) and q and warm-starts."""

    name = "osqp"

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        f = self.form
        self.solver_settings = {
            **DEFAULT_SETTINGS["osqp"],
            "verbose": self.verbose,
            "warm_starting": self.warm,
            **_user_settings(self.settings["settings"], self.name, "osqp"),
        }
        # l <= C x <= u: pins (l = u), half-spaces (l = -inf) and one identity row per bounded coordinate
        blocks: list[sp.csc_matrix] = []
        lower: list[np.ndarray] = []
        upper: list[np.ndarray] = []
        if f.A is not None and f.b is not None:  # (QPForm sets A and b together, G and h, lb and ub)
            blocks.append(f.A)
            lower.append(f.b)
            upper.append(f.b)
        if f.G is not None and f.h is not None:
            blocks.append(f.G)
            lower.append(np.full(f.h.shape, -np.inf))
            upper.append(f.h)
        if f.lb is not None and f.ub is not None:
            rows = np.flatnonzero(np.isfinite(f.lb) | np.isfinite(f.ub))
            blocks.append(sp.csc_matrix((np.ones(rows.size), (np.arange(rows.size), rows)), shape=(rows.size, f.n)))
            lower.append(f.lb[rows])
            upper.append(f.ub[rows])
        self._C: sp.csc_matrix | None
        self._l: np.ndarray | None
        self._u: np.ndarray | None
        if blocks:
            self._C = sp.vstack(blocks, format="csc")
            self._l, self._u = np.concatenate(lower), np.concatenate(upper)
        else:
            self._C = self._l = self._u = None
            # nothing to polish without constraints, and OSQP would say so on stdout at every solve
            self.solver_settings["polishing"] = False
        self._diag_idx = f.diag_positions(upper=True)
        self._diag_base = f.P_template(upper=True).data[self._diag_idx]
        self._solver: _osqp.OSQP | None = None

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d)."""
        q = self.form.q(c)
        l, u = self._l, self._u
        x0 = self._origin(y_prev)
        if x0 is not None:
            q = q + self.form.cost(v, c)[0] @ x0
            if self._C is not None and l is not None and u is not None:
                Cx0 = self._C @ x0
                l, u = l - Cx0, u - Cx0
        with _quiet_stdout(not self.verbose and bool(self.solver_settings.get("polishing"))):
            try:
                if self._solver is None:
                    P, _ = self.form.cost(v, c, upper=True)
                    self._solver = _osqp.OSQP()
                    self._solver.setup(P=P, q=q, A=self._C, l=l, u=u, **self.solver_settings)
                else:
                    extra = {"l": l, "u": u} if x0 is not None and self._C is not None else {}
                    self._solver.update(Px=self.form.diagonal(v) + self._diag_base, Px_idx=self._diag_idx, q=q, **extra)
                if self.warm:
                    start = (
                        np.zeros(self.form.n)
                        if x0 is not None
                        else np.array(y_prev, dtype=float, copy=True).reshape(-1)
                    )
                    self._solver.warm_start(x=start)
                res = self._solver.solve(raise_error=False)
            except Exception as exc:
                raise _refused(self.name, exc, self.settings["settings"]) from exc
        self.last_info = {"status": str(res.info.status), "iterations": int(res.info.iter)}
        if res.info.status_val != _OSQPStatus.OSQP_SOLVED:
            code = next((m.name for m in _OSQPStatus if m.value == res.info.status_val), res.info.status_val)
            status = f"{res.info.status!r} ({code})"
            x = self._inexact(res.x, f"{res.info.status} {code}")
            if x is None:
                self._fail(
                    f"{status} after {res.info.iter} iterations, primal residual "
                    f"{res.info.prim_res:.2e}, dual residual {res.info.dual_res:.2e}"
                )
            return self._output(x if x0 is None else x0 + x)
        return self._output(res.x if x0 is None else x0 + res.x)


class PIQPSolver(_QPBackend):
    """``piqp``: PIQP's sparse solver set up once per fit; each iteration updates P and c in place."""

    name = "piqp"

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        self.solver_settings = {
            **DEFAULT_SETTINGS["piqp"],
            "verbose": self.verbose,
            **_user_settings(self.settings["settings"], self.name, "piqp"),
        }
        unknown = [k for k in self.solver_settings if not hasattr(_piqp.SparseSolver().settings, k)]
        if unknown:
            raise ValueError(f"solver {self.name!r}: unknown PIQP settings {unknown}")
        self._solver: _piqp.SparseSolver | None = None
        self._P = self.form.P_template(upper=True)
        self._P_full = self.form.P_template(upper=False)

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d)."""
        f = self.form
        # P in the fixed upper-triangular pattern; PIQP reads only the upper triangle
        self._P.data[:] = f.P_values(v, upper=True)
        q, h, b, lb, ub = f.q(c), f.h, f.b, f.lb, f.ub
        x0 = self._origin(y_prev)
        if x0 is not None:
            self._P_full.data[:] = f.P_values(v, upper=False)
            q, h, b, lb, ub = f.shifted(self._P_full, q, x0)
        try:
            if self._solver is None:
                self._solver = _piqp.SparseSolver()
                for key, value in self.solver_settings.items():
                    setattr(self._solver.settings, key, value)
                self._solver.setup(self._P, q, A=f.A, b=b, G=f.G, h_u=h, x_l=lb, x_u=ub)
            elif x0 is None:
                self._solver.update(P=self._P, c=q)
            else:
                self._solver.update(P=self._P, c=q, b=b, h_u=h, x_l=lb, x_u=ub)
            status = self._solver.solve()
        except Exception as exc:
            raise SolverError(f"solver {self.name!r} raised {type(exc).__name__}: {exc}") from exc
        info = self._solver.result.info
        self.last_info = {"status": status.name, "iterations": int(info.iter)}
        if status != _piqp.PIQP_SOLVED:
            x = self._inexact(self._solver.result.x, status.name)
            if x is None:
                self._fail(
                    f"{status.name} after {info.iter} iterations, primal residual {info.primal_res:.2e}, "
                    f"dual residual {info.dual_res:.2e}"
                )
            return self._output(x if x0 is None else x0 + x)
        x = self._solver.result.x  # a view into PIQP's memory: _output copies it
        return self._output(x if x0 is None else x0 + x)


SOLVERS: dict[str, type[MStepSolver]] = {}
MISSING: dict[str, str] = {}

if _osqp is not None:
    SOLVERS["osqp"] = OSQPSolver
else:
    MISSING["osqp"] = "pip install 'osqp>=1'"
if _piqp is not None:
    SOLVERS["piqp"] = PIQPSolver
else:
    MISSING["piqp"] = "pip install 'piqp>=0.6'"
