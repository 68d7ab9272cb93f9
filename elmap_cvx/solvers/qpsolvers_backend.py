"""``qpsolvers:<solver>`` (here) and ``osqp``, ``piqp`` (:mod:`~elmap_cvx.solvers.native_qp`): the M-step as a
quadratic program for general QP solvers.

The M-step with pins, boxes and half-spaces is the QP of :mod:`elmap_cvx.solvers.qp_form`

    min_x 1/2 x^T P x + q^T x  s.t.  G x <= h,  A x = b,  lb <= x <= ub,   x = Y.reshape(-1),

with P = 2 s (diag(v) + E + S) kron I_d and q = -2 s c. Balls, tubes and custom constraints are not
QP constraints, so these backends do not take them (use ``cvxpy:*`` for those).

``qpsolvers:<solver>`` (one per solver that `qpsolvers <https://qpsolvers.github.io/qpsolvers/>`_
reports available) hands the QP to ``qpsolvers.solve_problem`` every iteration, sparse CSC matrices
for solvers in ``qpsolvers.sparse_solvers`` and dense arrays otherwise. Good for comparing solvers
and for reaching one that has no direct backend; each call sets the solver up from scratch.
Warm start: the previous nodes are passed as ``initvals`` to the solvers that use them (osqp,
proxqp, scs, daqp); the others start cold.

``osqp`` (direct, no qpsolvers layer) sets ``osqp.OSQP`` up once per fit and then only updates the
diagonal of P and the vector q (the constraint matrix never changes), warm-started from the last
primal-dual pair: the fastest general-QP path. ``piqp`` does the same with PIQP's sparse
interior-point solver (updated in place, but interior-point methods do not warm start).

Tolerances (``DEFAULT_SETTINGS``, replaced key by key by ``solver_options={"settings": {...}}``),
tight enough for ~1e-9 in the nodes [data units] where the solver gets there:
osqp eps_abs = eps_rel = 1e-9 with polishing (polishing solves the KKT system of the active set it
detects, so the nodes are exact to rounding when it succeeds); clarabel tol_gap_abs = 1e-12,
tol_gap_rel = 1e-14, tol_feas = 1e-12, tol_ktratio = 1e-10; piqp eps_abs = 1e-10, eps_rel = 1e-11,
eps_duality_gap_abs = 1e-12, eps_duality_gap_rel = 1e-14; proxqp eps_abs = 1e-9, eps_rel = 0;
scs eps_abs = eps_rel = 1e-9; highs primal/dual feasibility 1e-9 and qp_regularization_value 1e-12
(its default 1e-7 regularisation moves the nodes by ~1e-5); daqp primal_tol = 1e-9; quadprog is an
exact dual active-set method without tolerances. Solvers not listed run with their own defaults.
Measured against quadprog on EM sequences (d = 2, 3 pins and a box): the active-set solvers and
polished OSQP agree to ~1e-11 or better; proxqp and scs to ~1e-9; the interior-point solvers (piqp,
clarabel) to ~1e-11 at N = 100 and ~5e-8 at N = 1000 (gap tolerances tighter than these made them
end at their iteration limit or "AlmostSolved").

Two changes of variables make those tolerances mean something. ``objective_scale`` ("auto", the
default, is N) multiplies the objective by s: the shares v sum to 1, so diag(v) ~ 1/N and s = N makes
the cost O(1) whatever N (the minimiser is unchanged). It matters most for the interior-point
solvers (piqp at N = 1000: 1.2e-6 with s = 1, 3.5e-8 with s = N) and for OSQP without polishing
(2.5e-7 and 1.4e-8 at N = 1000); with polishing OSQP is exact either way. ``recentre`` ("auto": on
for the interior-point and conic solvers in ``RECENTRED``) solves for dx = x - y_prev instead of x:
the optimal value is then small instead of ~ -s |Y|^2, so gap tolerances are relative to the step
(piqp: 3.7e-9 without, 3.7e-11 with at N = 100; 1.6e-6 and 3.5e-8 at N = 1000). The other options:
``warm_start`` (default True), ``verbose`` (default False; when False the C-level output OSQP and
HiGHS print regardless is silenced by redirecting stdout during their solves, process-wide).

Every solve checks the solver status. A solver that reports primal infeasibility raises
:class:`~elmap_cvx.constraints.InfeasibleConstraints`; any other failure is checked with an LP
feasibility problem on the constraints alone (once per fit), so infeasible constraints are
reported as such even by solvers that give no status, and everything else raises
:class:`~elmap_cvx.solvers.base.SolverError` with the solver's status.
"""

from __future__ import annotations

import contextlib
import ctypes
import difflib
import functools
import os
import sys
import warnings
from typing import Any, Iterator

import numpy as np

from ..constraints import InfeasibleConstraints, ViaPoint
from .base import MStepProblem, MStepSolver, SolverError
from .qp_form import QP_KINDS, QPConstraints, QPForm

try:
    import qpsolvers
except ImportError:  # the module must import without it: the solvers are then listed as missing
    qpsolvers = None  # type: ignore[assignment]

#: pip package of each qpsolvers solver, for install hints.
PIP_PACKAGES = {
    "clarabel": "clarabel",
    "cvxopt": "cvxopt",
    "daqp": "daqp",
    "ecos": "ecos",
    "gurobi": "gurobipy",
    "highs": "highspy",
    "kvxopt": "kvxopt",
    "mosek": "mosek",
    "osqp": "osqp",
    "piqp": "piqp",
    "proxqp": "proxsuite",
    "qpalm": "qpalm",
    "qpswift": "qpSWIFT",
    "quadprog": "quadprog",
    "scs": "scs",
}

#: Tolerances per qpsolvers solver name (see the module docstring); user settings override them.
DEFAULT_SETTINGS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 100_000},
    "clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-14, "tol_feas": 1e-12, "tol_ktratio": 1e-10},
    "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-11, "eps_duality_gap_abs": 1e-12, "eps_duality_gap_rel": 1e-14},
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 1_000_000},
    "highs": {
        "primal_feasibility_tolerance": 1e-9,
        "dual_feasibility_tolerance": 1e-9,
        "qp_regularization_value": 1e-12,
    },
    "daqp": {"primal_tol": 1e-9},
    "quadprog": {},
}

#: qpsolvers solvers whose wrapper uses ``initvals`` (the others ignore it or warn about it).
WARM_STARTED = frozenset({"osqp", "proxqp", "scs", "daqp"})

#: Solvers that qpsolvers replaces by SciPy's LSQR when the QP has no constraint at all (LSQR's
#: accuracy and an absolute 1e-8 residual check make that fail on our data); they get a vacuous box.
_LSQR_FALLBACK = frozenset({"clarabel", "scs", "mosek", "jaxopt_osqp", "qtqp"})

#: Solvers whose C code prints to stdout whatever their verbosity (OSQP's "Polishing not needed"
#: line on every solve without active constraints, the HiGHS banner on first use).
_CHATTY = frozenset({"osqp", "highs"})

#: Solvers that solve for the step dx = x - y_prev by default (``recentre="auto"``): interior-point
#: and other methods whose accuracy is limited by gap tolerances relative to the objective value.
RECENTRED = frozenset(
    {"clarabel", "piqp", "scs", "cvxopt", "kvxopt", "ecos", "mosek", "gurobi", "copt", "qpswift", "hpipm"}
)

COMMON_OPTIONS: dict[str, Any] = {
    "settings": {},
    "objective_scale": "auto",
    "warm_start": True,
    "recentre": "auto",
    "verbose": False,
}


def _flush_c_stdout() -> None:
    """fflush(NULL): C stdio buffers its output, which must reach the redirected descriptor in time."""
    if _LIBC is not None:
        _LIBC.fflush(None)


try:
    _LIBC = ctypes.CDLL(None) if os.name == "posix" else None
except OSError:
    _LIBC = None


@contextlib.contextmanager
def _quiet_stdout(enabled: bool) -> Iterator[None]:
    """Silence stdout for the block, both sys.stdout (OSQP's C prints go through PySys_WriteStdout)
    and file descriptor 1 (plain printf, e.g. the HiGHS banner); process-wide while it lasts."""
    if not enabled:
        yield
        return
    try:
        sys.stdout.flush()
        _flush_c_stdout()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):
        yield
        return
    try:
        with open(os.devnull, "w") as devnull, contextlib.redirect_stdout(devnull):
            os.dup2(devnull.fileno(), 1)
            try:
                yield
            finally:
                _flush_c_stdout()
                os.dup2(saved, 1)
    finally:
        os.close(saved)


def _objective_scale(value: Any, n_nodes: int) -> float:
    if isinstance(value, str):
        if value != "auto":
            raise ValueError(f"objective_scale must be 'auto' or a positive number, got {value!r}")
        return float(n_nodes)
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.number))
        or not np.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"objective_scale must be 'auto' or a positive number, got {value!r}")
    return float(value)


def _user_settings(value: Any, solver: str, package: str | None = None) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(
            f"solver {solver!r}: solver_options['settings'] must be a dict of solver settings, got {value!r}"
        )
    check_settings(value, solver, package)
    return dict(value)


class UnknownSetting(ValueError, TypeError):
    """A solver setting the solver package does not know (a ValueError like every bad input; also the
    TypeError an unexpected keyword argument is in Python, which is what the solvers raised before)."""


@functools.lru_cache(maxsize=None)
def known_settings(package: str) -> frozenset[str] | None:
    """The setting names a solver package takes, read from the package itself (osqp, clarabel, piqp);
    None when they cannot be listed (the solver then checks them itself)."""
    try:
        if package == "osqp":
            import osqp

            names = dir(osqp.OSQP().ext.OSQPSettings())
        elif package == "clarabel":
            import clarabel

            names = [k for k in dir(clarabel.DefaultSettings()) if k != "default"]
        elif package == "piqp":
            import piqp

            names = dir(piqp.SparseSolver().settings)
        else:
            return None
    except Exception:  # noqa: BLE001 - package missing or its API changed: no list, no check
        return None
    return frozenset(k for k in names if not k.startswith("_"))


def _is_tolerance(name: str) -> bool:
    n = name.lower()
    return n.startswith(("eps", "tol_", "reduced_tol")) or n.endswith(
        ("_tol", "tolerance", "abstol", "reltol", "feastol")
    )


def check_settings(settings: dict[str, Any], solver: str, package: str | None, extra: tuple[str, ...] = ()) -> None:
    """Refuse, before any solve, a setting the package does not know (with a did-you-mean) and a
    tolerance or iteration cap that is not a non-negative / positive number; the message names the
    option as ``solver_options['settings']['<name>']``."""
    known = known_settings(package) if package else None
    for name, value in settings.items():
        where = f"solver {solver!r}: solver_options['settings'][{name!r}]"
        if not isinstance(name, str):
            raise ValueError(f"{where}: setting names must be strings")
        if known is not None and name not in known and name not in extra:
            close = difflib.get_close_matches(name, sorted(known | set(extra)), n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"known: {', '.join(sorted(known))}"
            raise UnknownSetting(f"{where}: unrecognized {package} setting ({hint})")
        number = isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
        if _is_tolerance(name) and not (number and np.isfinite(value) and value >= 0):
            raise ValueError(f"{where}: a tolerance must be a non-negative number, got {value!r}")
        if name.lower() in ("max_iter", "max_iters", "maxiter") and not (
            number and float(value).is_integer() and value >= 1
        ):
            raise ValueError(f"{where}: an iteration cap must be a positive integer, got {value!r}")


def _refused(solver: str, exc: Exception, user: Any) -> SolverError:
    """A solver exception, with the user's settings named when there are any (they are the usual cause)."""
    text = f"solver {solver!r} raised {type(exc).__name__}: {exc}"
    if isinstance(user, dict) and user:
        text += (
            f"; check solver_options['settings'] ({', '.join(f'{k}={v!r}' for k, v in user.items())}): "
            f"the solver refused one of them"
        )
    return SolverError(text)


def _hard_objects(problem: MStepProblem) -> str:
    objs = [o for o in problem.constraints.objects if not (isinstance(o, ViaPoint) and o.soft)]
    return ", ".join(repr(o) for o in objs) or "(none)"


def _says_infeasible(status: str) -> bool | None:
    """True when the status reports primal infeasibility outright; None when it is inaccurate,
    about something else, or unknown (then an LP check decides)."""
    s = status.lower().replace("_", "").replace(" ", "")
    if "dualinfeasible" in s or "unbounded" in s or "infeasible" not in s:
        return None
    return None if "inaccurate" in s or "almost" in s else True


class _QPBackend(MStepSolver):
    """Shared parts: option handling, the QP form, status to error."""

    supports = QP_KINDS
    options = COMMON_OPTIONS

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        self.scale = _objective_scale(self.settings["objective_scale"], problem.n_nodes)
        self.form = QPForm(problem, self.scale)
        self.verbose = bool(self.settings["verbose"])
        self.warm = bool(self.settings["warm_start"])
        recentre = self.settings["recentre"]
        if recentre == "auto":
            recentre = self._base_solver() in RECENTRED
        if not isinstance(recentre, (bool, np.bool_)):
            raise ValueError(f"solver {self.name!r}: recentre must be 'auto', True or False, got {recentre!r}")
        self.recentre = bool(recentre)
        self._feasible: bool | None = None

    def _base_solver(self) -> str:
        return self.name

    def _origin(self, y_prev: np.ndarray) -> np.ndarray | None:
        """x0 = y_prev flattened (a copy) when solving for dx = x - x0, else None."""
        if not self.recentre:
            return None
        x0 = np.array(y_prev, dtype=float, copy=True).reshape(-1)
        return x0 if x0.shape == (self.form.n,) and np.isfinite(x0).all() else None

    def _output(self, x: Any) -> np.ndarray:
        # copy: several solvers return views into memory they reuse on the next solve
        x = np.array(x, dtype=float, copy=True).reshape(-1)
        if x.shape != (self.form.n,) or not np.isfinite(x).all():
            raise SolverError(
                f"solver {self.name!r} reported success but returned "
                f"{'non-finite values' if x.size == self.form.n else 'shape ' + str(x.shape)}"
            )
        return x.reshape(self.form.n_nodes, self.form.dim)

    def _inexact(self, x: Any, status: str) -> np.ndarray | None:
        """The solver's last iterate when it stopped short of its own tolerances (not infeasible) and
        the caller certifies answers itself (``accept_inexact``, set by CertifiedMStep), else None."""
        if not getattr(self, "accept_inexact", False) or x is None or _says_infeasible(status):
            return None
        x = np.asarray(x, dtype=float).reshape(-1)
        return x if x.shape == (self.form.n,) and np.isfinite(x).all() else None

    def _fail(self, status: str, detail: str = "") -> None:
        """Raise InfeasibleConstraints when the solver or an LP check proves infeasibility, else SolverError."""
        verdict = _says_infeasible(status)
        how = f"status {status}"
        if verdict is None:
            if self._feasible is None:
                self._feasible = self.form.is_feasible()
            if self._feasible is False:
                verdict = True
                how += "; an LP feasibility check on the constraints alone finds no feasible point"
        if verdict:
            raise InfeasibleConstraints(
                f"solver {self.name!r}: the hard constraints cannot all hold ({how}): {_hard_objects(self.problem)}"
            )
        raise SolverError(f"solver {self.name!r} failed: {how}{'; ' + detail if detail else ''}")


class QpsolversSolver(_QPBackend):
    """One qpsolvers solver (``qp_solver``) called through ``qpsolvers.solve_problem``."""

    qp_solver: str = ""
    sparse: bool = True

    def _base_solver(self) -> str:
        return self.qp_solver

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        s = self.qp_solver
        self.solver_settings = {
            **DEFAULT_SETTINGS.get(s, {}),
            **_user_settings(self.settings["settings"], self.name, s if s in ("osqp", "clarabel", "piqp") else None),
        }
        if s == "highs":
            # HiGHS's QP solver refuses problems with a null space larger than this (default 4000)
            self.solver_settings.setdefault("qp_nullspace_limit", max(4000, self.form.n + 1))
        f = self.form
        self._constraints: QPConstraints
        if self.sparse:
            self._constraints = (f.G, f.h, f.A, f.b, f.lb, f.ub)
        else:
            self._constraints = f.dense_constraints()
        if not f.has_constraints and s in _LSQR_FALLBACK:
            self._constraints = self._constraints[:4] + (np.full(f.n, -np.inf), np.full(f.n, np.inf))

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d)."""
        P, q = self.form.cost(v, c) if self.sparse else self.form.cost_dense(v, c)
        G, h, A, b, lb, ub = self._constraints
        x0 = self._origin(y_prev)
        if x0 is not None:
            q, h, b, lb, ub = self.form.shifted(P, q, x0)
            if lb is None and self._constraints[4] is not None:  # the vacuous box of _LSQR_FALLBACK
                lb, ub = self._constraints[4], self._constraints[5]
        qp = qpsolvers.Problem(P, q, G, h, A, b, lb, ub)
        initvals = None
        if self.warm and self.qp_solver in WARM_STARTED:
            initvals = np.zeros(self.form.n) if x0 is not None else np.array(y_prev, dtype=float, copy=True).reshape(-1)
        with (
            warnings.catch_warnings(record=True) as caught,
            _quiet_stdout(self.qp_solver in _CHATTY and not self.verbose),
        ):
            warnings.simplefilter("always")
            try:
                sol = qpsolvers.solve_problem(
                    qp, solver=self.qp_solver, initvals=initvals, verbose=self.verbose, **self.solver_settings
                )
            except Exception as exc:  # the solvers raise all sorts (ValueError, ProblemError, panics)
                raise _refused(self.name, exc, self.settings["settings"]) from exc
        status = _solution_status(sol)
        self.last_info = {"status": status, "iterations": _solution_iterations(sol)}
        if not sol.found or sol.x is None:
            x = self._inexact(sol.x, status)
            if x is None:
                notes = [
                    str(w.message)
                    for w in caught
                    if not issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning))
                ]
                self._fail(status, "; ".join(notes))
            return self._output(x if x0 is None else x0 + x)
        return self._output(sol.x if x0 is None else x0 + sol.x)


def _solution_status(sol: Any) -> str:
    """The solver's own status from a qpsolvers Solution, where its wrapper keeps one."""
    extras = sol.extras if isinstance(sol.extras, dict) else {}
    info = extras.get("info")
    for value in (extras.get("status"), getattr(info, "status", None), getattr(info, "status_val", None)):
        if value is not None:
            return str(value)
    return "unknown (the solver reports no status through qpsolvers)"


def _solution_iterations(sol: Any) -> int | None:
    """The solver's iteration count from a qpsolvers Solution, where its wrapper keeps one."""
    extras = sol.extras if isinstance(sol.extras, dict) else {}
    info = extras.get("info")
    for value in (
        extras.get("iter"),
        extras.get("iterations"),
        getattr(info, "iter", None),
        getattr(info, "iterations", None),
    ):
        if isinstance(value, (int, np.integer)):
            return int(value)
    return None


def _make_qpsolvers_class(solver: str) -> type[QpsolversSolver]:
    sparse = solver in qpsolvers.sparse_solvers
    doc = (
        f"``qpsolvers:{solver}``: the M-step QP solved by {solver} through qpsolvers "
        f"({'sparse' if sparse else 'dense'} matrices, "
        f"{'warm-started' if solver in WARM_STARTED else 'cold start'})."
    )
    return type(
        f"Qpsolvers_{solver}",
        (QpsolversSolver,),
        {"name": f"qpsolvers:{solver}", "qp_solver": solver, "sparse": sparse, "__doc__": doc},
    )


SOLVERS: dict[str, type[MStepSolver]] = {}
MISSING: dict[str, str] = {}

if qpsolvers is None:
    for _name, _pkg in PIP_PACKAGES.items():
        MISSING[f"qpsolvers:{_name}"] = f"pip install qpsolvers {_pkg}"
else:
    for _name in qpsolvers.available_solvers:
        SOLVERS[f"qpsolvers:{_name}"] = _make_qpsolvers_class(_name)
    for _name, _pkg in PIP_PACKAGES.items():
        if _name not in qpsolvers.available_solvers:
            MISSING[f"qpsolvers:{_name}"] = f"pip install {_pkg}"
