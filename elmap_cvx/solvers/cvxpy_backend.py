"""``cvxpy:<SOLVER>``: the constrained M-step as a CVXPY problem, one backend per installed solver.

What it is. The M-step ``min tr(Y^T (diag(v) + K) Y) - 2 tr(c^T Y)`` subject to the hard constraints
is written once per fit as a DPP-compliant CVXPY problem with Parameters for v and c, so later EM
iterations only update parameter values and re-solve without re-canonicalising. K = E + S enters as
``quad_form`` of the sparse pentadiagonal K (kron I_d) for solvers that take a quadratic objective
(every QP solver, Clarabel, SCS): the solver then sees P = 2 s (diag(v) + K) kron I_d and no extra
variable. Solvers that need a cone form instead get ``sum_squares`` of the first and second
differences scaled by sqrt(lambda_i) and sqrt(mu_i), recovered exactly from the band. Neither forms
a dense N x N matrix. (Measured at N = 100 with pins and a box: the quad_form is 1.4-1.9x faster than
the difference form, and OSQP's polish succeeds on it where it sometimes failed on the other.)

What it is good at. Every constraint kind: second-order cones (via-point balls, tubes) on the conic
solvers, and the user hook :class:`~elmap_cvx.constraints.CvxpyConstraint`, whose ``function(Y)``
receives the (N, d) node positions as an affine CVXPY expression of the internal Variable (it
behaves like a Variable in expressions). It is the reference for what the QP backends cannot
express; it is not fast (milliseconds per M-step at N = 100, against microseconds for closed-form).

Unit-free problem. Data come in mm, metres or pixels; absolute solver tolerances and the solvers'
regularisation do not. The Variable is z = vec(Z) with Y = o + L Z, o the centre and L (a power of
two) the half extent of the first call's y_prev, cluster centres and pins, and the objective is
multiplied by ``scale`` / L^2 (option ``scale``, default N, which makes N v_i, the cluster shares
relative to a uniform share, O(1); against scale 1 it took the worst error of SCS from 3e-6 to
1e-7, of HiGHS from 2e-6 to 1e-8 and of unpolished OSQP from 2e-6 to 2e-7, and left the
interior-point solvers unchanged). The built-in constraints are written on Z with unit-free data.
Measured on pins + box problems (N = 30-300, lambda = 1e-4..1, data in 1e-3, 1, 1e3 units):
without the frame Clarabel returned ``optimal_inaccurate`` or failed on 1e3-unit data and lost
1-2 digits on 1e-3-unit data; with it all 135 solves succeed. HiGHS fails on shifted problems, so
it gets Y = L Z (option ``frame``: "centred", "scaled" or "data"). The problem is therefore built
at the first :meth:`solve`, once per fit. ``objective_scale`` (= scale / L^2) is the factor between
the CVXPY objective and the energy in data units: divide dual values by it for multipliers.

Warm start. ``warm_start=True`` (default) is passed to every solve: OSQP and SCS restart from the
previous primal-dual pair, PROXQP and HiGHS from the previous solution; Clarabel and PIQP only
reuse their solver object (interior-point iterates are not warm-started); DAQP starts cold.
``rebuild=True`` builds and compiles a new problem at every solve instead (for benchmarks).

Tolerances (defaults, overridden key by key by ``solver_options={"settings": {...}}``):

- CLARABEL: tol_gap_abs = tol_gap_rel = tol_feas = 1e-12, tol_ktratio = 1e-10, max_iter 200.
- PIQP: eps_abs = eps_rel = eps_duality_gap_abs = eps_duality_gap_rel = 1e-12, max_iter 250.
- ECOS: abstol = reltol = feastol = 1e-10.
  Interior-point methods reach 1e-10 or better where every active constraint has a positive
  multiplier, but only about sqrt(tolerance), 1e-7..1e-5 of the data scale, at a node that touches
  a bound with zero multiplier (common at the ends of an active stretch, and at empty clusters);
  tighter gaps end in ``optimal_inaccurate``.
- OSQP: eps_abs = eps_rel = 1e-9, polishing with 10 refinement steps, max_iter 100000; a
  successful polish solves the active-set KKT system: exact to rounding.
- SCS: eps_abs = eps_rel = 1e-9, max_iters 100000: 1e-9..1e-7 relative (first order).
- PROXQP: eps_abs = 1e-10, eps_rel = 0, max_iter 100000: ~1e-10.
- DAQP: primal_tol = 1e-10: a dual active-set method on dense matrices, exact to rounding, O(n^3).
- HIGHS: primal and dual feasibility tolerances 1e-10, qp_regularization_value 1e-10 (its default
  1e-7 perturbs the answer by ~1e-5): ~1e-8.
- QPALM: eps_abs = eps_rel = 1e-10. Commercial solvers: their own defaults.

Status, checked at every solve. ``optimal`` returns the nodes; ``optimal_inaccurate`` only with
``accept_inaccurate=True``; ``infeasible`` (and ``infeasible_inaccurate``, and
``infeasible_or_unbounded``, since the objective is bounded below for valid v, c) raises
:class:`InfeasibleConstraints` listing the hard constraints; any other status, a missing value or a
solver exception raises :class:`SolverError`.

Registration does not import CVXPY (about 1 s): a solver of :data:`KNOWN_SOLVERS` is listed when
CVXPY and the solver's package are importable; CVXPY is imported when a backend is built.
"""

from __future__ import annotations

import importlib.util
import numbers
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from ..constraints import CvxpyConstraint, InfeasibleConstraints, ViaPoint
from ..numerics.bands import band_matvec
from .base import MStepProblem, MStepSolver, SolverError, SolverNotFound, UnsupportedConstraint, box_bounds
from .qpsolvers_backend import _quiet_stdout, _refused, check_settings

if TYPE_CHECKING:  # CVXPY is imported when a backend is built (module docstring)
    import cvxpy
    from cvxpy.constraints.constraint import Constraint

#: CVXPY solver name -> (Python module, pip package, "conic" if it takes second-order cones
#: together with a quadratic objective, "qp" if only linear constraints). LP-only solvers (SCIPY,
#: GLPK, ...) cannot solve the M-step and are not listed.
KNOWN_SOLVERS: dict[str, tuple[str, str, str]] = {
    "CLARABEL": ("clarabel", "clarabel", "conic"),
    "SCS": ("scs", "scs", "conic"),
    "ECOS": ("ecos", "ecos", "conic"),
    "QOCO": ("qoco", "qoco", "conic"),
    "CVXOPT": ("cvxopt", "cvxopt", "conic"),
    "MOSEK": ("mosek", "mosek", "conic"),
    "GUROBI": ("gurobipy", "gurobipy", "conic"),
    "CPLEX": ("cplex", "cplex", "conic"),
    "COPT": ("coptpy", "coptpy", "conic"),
    "XPRESS": ("xpress", "xpress", "conic"),
    "OSQP": ("osqp", "osqp", "qp"),
    "PIQP": ("piqp", "piqp", "qp"),
    "PROXQP": ("proxsuite", "proxsuite", "qp"),
    "DAQP": ("daqp", "daqp", "qp"),
    "HIGHS": ("highspy", "highspy", "qp"),
    "QPALM": ("qpalm", "qpalm", "qp"),
}

#: Packages that ``pip install cvxpy`` brings along.
CVXPY_DEPENDENCIES = frozenset({"clarabel", "osqp", "scs", "highspy"})

QP_KINDS = frozenset({"pins", "bounds", "halfspaces", "custom"})
CONIC_KINDS = QP_KINDS | {"balls", "tubes"}

DEFAULT_SETTINGS: dict[str, dict[str, Any]] = {
    "CLARABEL": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-10, "max_iter": 200},
    "SCS": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 100_000},
    "ECOS": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
    "OSQP": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "polish_refine_iter": 10, "max_iter": 100_000},
    "PIQP": {
        "eps_abs": 1e-12,
        "eps_rel": 1e-12,
        "eps_duality_gap_abs": 1e-12,
        "eps_duality_gap_rel": 1e-12,
        "max_iter": 250,
    },
    "PROXQP": {"eps_abs": 1e-10, "eps_rel": 0.0, "max_iter": 100_000},
    "DAQP": {"primal_tol": 1e-10},
    "HIGHS": {
        "primal_feasibility_tolerance": 1e-10,
        "dual_feasibility_tolerance": 1e-10,
        "qp_regularization_value": 1e-10,
    },
    "QPALM": {"eps_abs": 1e-10, "eps_rel": 1e-10},
}

# HiGHS 1.16's QP solver stops with "Solve error" (optimality claimed with primal infeasibilities
# ~1e-4) on most shifted M-steps; scaled but unshifted it solved all 135 benchmark problems.
DEFAULT_FRAME = {"HIGHS": "scaled"}
FRAMES = ("centred", "scaled", "data")
# SCS 3 refuses a problem without constraint rows ("m must be a positive integer").
NEEDS_ROWS = frozenset({"SCS"})
STIFFNESS_FORMS = ("quad_form", "differences")

_OPTIONS: dict[str, Any] = {
    "settings": {},  # passed to the solver, over DEFAULT_SETTINGS[solver]
    "warm_start": True,
    "rebuild": False,  # build and compile a new CVXPY problem at every solve
    "scale": None,  # objective factor in unit-free coordinates; None: N
    "frame": None,  # "centred" Y = o + L Z, "scaled" Y = L Z, "data" Y = Z; None: per solver
    "stiffness": None,  # "quad_form" or "differences"; None: what the solver takes best
    "accept_inaccurate": False,
    "verbose": False,
}


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def difference_weights(band: np.ndarray, rtol: float = 1e-12) -> tuple[np.ndarray, np.ndarray] | None:
    """Per-edge lambda (N-1,) and per-rib mu (N-2,) >= 0 with band = D1^T diag(lambda) D1 +
    D2^T diag(mu) D2 (upper banded storage), or None when the band is not of that form."""
    n = band.shape[1]
    mu = band[0, 2:].copy()  # K[i, i+2] = mu_i
    mu_prev = np.concatenate([[0.0], mu])[: n - 1]  # mu_{i-1} for edge i
    mu_next = np.concatenate([mu, [0.0]])[: n - 1]  # mu_i for edge i
    lam = -(band[1, 1:] + 2.0 * mu_prev + 2.0 * mu_next)  # K[i, i+1] = -lam_i - 2 mu_{i-1} - 2 mu_i
    tol = rtol * max(float(np.abs(band).max()), np.finfo(float).tiny)
    if (lam < -tol).any() or (mu < -tol).any():
        return None
    lam, mu = np.clip(lam, 0.0, None), np.clip(mu, 0.0, None)
    rebuilt = np.zeros_like(band)
    for coeff, stencil in ((lam, (-1.0, 1.0)), (mu, (1.0, -2.0, 1.0))):
        rows = n - len(stencil) + 1
        for p in range(len(stencil)):
            for q in range(p, len(stencil)):
                if rows > 0:
                    rebuilt[2 - (q - p), q : q + rows] += coeff * stencil[p] * stencil[q]
    if np.abs(rebuilt - band).max() > 8 * tol:
        return None
    return lam, mu


def _difference_operator(n: int, stencil: tuple[float, ...], weights: np.ndarray) -> sp.csr_matrix | None:
    """The difference operator with rows scaled by sqrt(weights), zero rows dropped (None if none left)."""
    keep = np.flatnonzero(weights > 0)
    if keep.size == 0:
        return None
    rows = np.repeat(np.arange(keep.size), len(stencil))
    cols = (keep[:, None] + np.arange(len(stencil))[None, :]).ravel()
    vals = (np.sqrt(weights[keep])[:, None] * np.asarray(stencil)[None, :]).ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(keep.size, n))


def _band_to_sparse(band: np.ndarray) -> sp.csc_matrix:
    n = band.shape[1]
    return sp.diags(
        [band[2], band[1, 1:], band[1, 1:], band[0, 2:], band[0, 2:]], [0, 1, -1, 2, -2], shape=(n, n), format="csc"
    )


class CvxpyMStep(MStepSolver):
    """M-step by CVXPY with the solver ``cvxpy_solver`` (set by each registered subclass)."""

    cvxpy_solver: str = ""
    options = _OPTIONS

    def __init__(self, problem: MStepProblem) -> None:
        super().__init__(problem)
        try:
            import cvxpy as cp
        except ImportError:
            raise SolverNotFound(f"solver {self.name!r} needs CVXPY: pip install cvxpy") from None
        if self.cvxpy_solver not in cp.installed_solvers():
            raise SolverNotFound(
                f"solver {self.name!r}: CVXPY does not find {self.cvxpy_solver} "
                f"(it finds: {', '.join(cp.installed_solvers())})"
            )
        self._cp = cp
        opts = self.settings
        if not isinstance(opts["settings"], dict):
            raise ValueError(f"solver_options['settings'] must be a dict, got {opts['settings']!r}")
        package = {"CLARABEL": "clarabel", "OSQP": "osqp", "PIQP": "piqp"}.get(self.cvxpy_solver)
        # keys CVXPY itself takes from solver_opts before the rest reach the solver
        check_settings(
            opts["settings"], self.name, package, extra=("use_quad_obj", "accept_unknown", "backend", "polish")
        )
        self.solver_settings = {**DEFAULT_SETTINGS.get(self.cvxpy_solver, {}), **opts["settings"]}
        n = problem.n_nodes
        scale = float(n) if opts["scale"] is None else opts["scale"]
        if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not 0 < float(scale) < np.inf:
            raise ValueError(f"solver_options['scale'] must be a positive number, got {opts['scale']!r}")
        self.scale = float(scale)
        self.frame = opts["frame"] or DEFAULT_FRAME.get(self.cvxpy_solver, "centred")
        if self.frame not in FRAMES:
            raise ValueError(f"solver_options['frame'] must be one of {FRAMES}, got {self.frame!r}")
        band = np.array(problem.stiffness_band, dtype=float)
        if band.shape != (3, n) or not np.isfinite(band).all():
            raise ValueError(f"stiffness_band must be a finite (3, N) array, got shape {band.shape}")
        self._band = band
        self._weights = difference_weights(band)
        if self._weights is None:
            self._check_psd(band)
        custom_is_qp = self._check_custom()
        self.stiffness = opts["stiffness"] or self._default_stiffness(custom_is_qp)
        if self.stiffness not in STIFFNESS_FORMS:
            raise ValueError(f"solver_options['stiffness'] must be one of {STIFFNESS_FORMS}, got {self.stiffness!r}")
        if self.stiffness == "differences" and self._weights is None:
            raise ValueError(
                "solver_options['stiffness']='differences' needs a band of the form "
                "D1^T diag(lambda) D1 + D2^T diag(mu) D2 with lambda, mu >= 0"
            )
        self.hard_objects = tuple(c for c in problem.constraints.objects if not (isinstance(c, ViaPoint) and c.soft))
        self.origin: np.ndarray | None = None  # o (d,) of Y = o + L Z, fixed at the first solve
        self.length: float | None = None  # L
        self.objective_scale: float | None = None
        self.cvx_problem: cvxpy.Problem | None = None
        self.node_expression: cvxpy.Expression | None = None  # Y as a CVXPY expression of the Variable
        self.last_status: str | None = None
        self.n_builds = 0

    # -- checks made once ----------------------------------------------------------------------------

    @staticmethod
    def _check_psd(band: np.ndarray) -> None:
        from scipy.linalg import eigvals_banded

        lowest = float(eigvals_banded(band, lower=False, select="i", select_range=(0, 0))[0])
        if lowest < -1e-10 * max(float(np.abs(band).max()), 1.0):
            raise ValueError(f"stiffness_band is not positive semi-definite (eigenvalue {lowest:g})")

    def _check_custom(self) -> bool:
        """Call each CvxpyConstraint on a probe Variable: its constraints must be DCP and DPP, and
        linear for a QP-only solver. True when all of them are linear (or there are none)."""
        cp = self._cp
        linear = True
        probe = cp.Variable((self.problem.n_nodes, self.problem.dim))
        for c in self.problem.constraints.custom:
            prob = cp.Problem(cp.Minimize(0), self._call_custom(c, probe))
            if not prob.is_dcp():
                raise ValueError(f"{c!r}: its constraints are not convex (DCP) in the node positions")
            if not prob.is_dcp(dpp=True):
                raise ValueError(f"{c!r}: its constraints use Parameters in a way that is not DPP")
            if not prob.is_qp():
                linear = False
                if "balls" not in self.supports:
                    raise UnsupportedConstraint(
                        f"solver {self.name!r} cannot enforce {c!r}: it is not linear and this solver "
                        "takes linear constraints only; use a conic solver such as 'cvxpy:CLARABEL'"
                    )
        return linear

    @staticmethod
    def _call_custom(c: CvxpyConstraint, Y: cvxpy.Expression) -> list[Constraint]:
        from cvxpy.constraints.constraint import Constraint

        out = c.function(Y)
        cons = list(out) if isinstance(out, (list, tuple)) else [out]
        bad = [x for x in cons if not isinstance(x, Constraint)]
        if bad:
            raise ValueError(f"{c!r}: function(Y) must return a list of CVXPY constraints, got {bad[0]!r}")
        return cons

    def _default_stiffness(self, custom_is_qp: bool) -> str:
        """quad_form when the solver will see a quadratic objective; differences when CVXPY would
        have to factorise P densely to make cones of it."""
        from cvxpy.reductions.solvers import defines

        if self._weights is None:
            return "quad_form"
        conic = defines.SOLVER_MAP_CONIC.get(self.cvxpy_solver)
        cones = bool(self.problem.constraints.kinds() & {"balls", "tubes"}) or not custom_is_qp
        via_qp = self.cvxpy_solver in defines.SOLVER_MAP_QP and not cones
        return "quad_form" if via_qp or (conic is not None and conic.supports_quad_obj()) else "differences"

    # -- building ------------------------------------------------------------------------------------

    def _set_frame(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> None:
        """o and L of Y = o + L Z from the first call's nodes, cluster centres and pins."""
        cs = self.problem.constraints
        parts = [y_prev]
        has = v > 0
        if has.any():
            parts.append(c[has] / v[has, None])
        if cs.pins:
            parts.append(cs.pinned_positions())
        pts = np.vstack(parts)
        pts = pts[np.isfinite(pts).all(axis=1)]
        origin = np.zeros(cs.dim)
        half = 1.0
        if pts.size and self.frame == "centred":
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            origin = 0.5 * (lo + hi)
            half = 0.5 * float(np.max(hi - lo))
        elif pts.size and self.frame == "scaled":
            half = float(np.abs(pts).max())
        if not half > 0:
            half = max(float(np.abs(origin).max()), 1.0)
        # a power of two, so that scaling by L or 1/L adds no rounding of its own
        self.length = 1.0 if self.frame == "data" else float(2.0 ** np.round(np.log2(half)))
        self.origin = origin
        self.objective_scale = self.scale / self.length**2

    def _build(self) -> None:
        cp = self._cp
        cs = self.problem.constraints
        n, d = self.problem.n_nodes, self.problem.dim
        o, L = self.origin, self.length
        assert o is not None and L is not None, "_set_frame runs before the first build"
        # z = vec(Z) column by column: z[k n + i] = Z[i, k]
        z = cp.Variable(n * d, name="z")
        vd = cp.Parameter(n * d, nonneg=True, name="v")
        g = cp.Parameter(n * d, name="g")
        Z = cp.reshape(z, (n, d), order="F")
        eye = sp.identity(d, format="csc")
        if self.stiffness == "quad_form":
            # K is PSD: checked in __init__ (recovered lambda, mu >= 0, or its lowest eigenvalue)
            stiff = cp.quad_form(z, cp.psd_wrap(sp.kron(eye, _band_to_sparse(self._band), format="csc")))
        else:
            assert self._weights is not None, "__init__ allows 'differences' only with lambda, mu recovered"
            lam, mu = self._weights
            ops = [
                op
                for op in (_difference_operator(n, (-1.0, 1.0), lam), _difference_operator(n, (1.0, -2.0, 1.0), mu))
                if op is not None
            ]
            stiff = sum((cp.sum_squares(sp.kron(eye, op, format="csr") @ z) for op in ops), cp.Constant(0.0))
        # tr(Z^T (diag v + K) Z) + 2 tr(G^T Z), G = (A o - c) / L, is the energy in Z up to a constant
        objective = self.scale * (stiff + vd @ cp.square(z) + 2.0 * (g @ z))

        def flat(nodes: np.ndarray, k: int | np.ndarray) -> np.ndarray:
            return np.asarray(k) * n + np.asarray(nodes)

        cons = []
        if cs.pins:
            nodes = cs.pinned_nodes
            idx = flat(nodes[None, :], np.arange(d)[:, None]).ravel()
            cons.append(z[idx] == ((cs.pinned_positions() - o) / L).T.ravel())
        for bound, is_lower in zip(box_bounds(cs), (True, False)):
            finite = np.isfinite(bound.T.ravel())
            if finite.any():
                idx = np.flatnonzero(finite)
                z_bound = ((bound - o) / L).T.ravel()[idx]
                cons.append(z[idx] >= z_bound if is_lower else z[idx] <= z_bound)
        for nodes, normal, offset in cs.halfspaces:
            unit = normal / np.linalg.norm(normal)
            rows = np.repeat(np.arange(nodes.size), d)
            cols = flat(np.repeat(nodes, d), np.tile(np.arange(d), nodes.size))
            H = sp.csr_matrix((np.tile(unit, nodes.size), (rows, cols)), shape=(nodes.size, n * d))
            cons.append(H @ z <= (offset - normal @ o) / (np.linalg.norm(normal) * L))
        for node, centre, radius in cs.balls:
            cons.append(cp.norm(z[flat(node, np.arange(d))] - (centre - o) / L, 2) <= radius / L)
        for nodes, centres, radius in cs.tubes:
            cons.append(cp.norm(Z[nodes] - (centres - o) / L, 2, axis=1) <= radius / L)
        Y = Z * L + o[None, :] if self.frame == "centred" else Z * L
        for c in cs.custom:
            cons.extend(self._call_custom(c, Y))
        if not cons and self.cvxpy_solver in NEEDS_ROWS:
            cons.append(0 * z[0] <= 1)  # a zero row, always true
        prob = cp.Problem(cp.Minimize(objective), cons)
        if not prob.is_dcp(dpp=True):
            raise ValueError(f"solver {self.name!r}: the M-step problem is not DPP (a custom constraint?)")
        self.cvx_problem, self.node_expression = prob, Y
        self._z, self._vd, self._g = z, vd, g
        self.n_builds += 1

    # -- solving -------------------------------------------------------------------------------------

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d)."""
        n, d = self.problem.n_nodes, self.problem.dim
        v = np.asarray(v, dtype=float).reshape(-1)
        c = np.asarray(c, dtype=float)
        y_prev = np.asarray(y_prev, dtype=float)
        if v.shape != (n,) or c.shape != (n, d) or y_prev.shape != (n, d):
            raise ValueError(
                f"solver {self.name!r}: expected v ({n},), c and y_prev ({n}, {d}); got "
                f"{v.shape}, {c.shape}, {y_prev.shape}"
            )
        if not (np.isfinite(v).all() and np.isfinite(c).all()) or (v < 0).any():
            raise ValueError(f"solver {self.name!r}: v must be finite and >= 0, c finite")
        if self.origin is None:
            self._set_frame(v, c, y_prev)
        if self.cvx_problem is None or self.settings["rebuild"]:
            self._build()
        o, L = self.origin, self.length
        prob, Y = self.cvx_problem, self.node_expression
        assert o is not None and L is not None and prob is not None and Y is not None, "set by _set_frame, _build"
        G = v[:, None] * o[None, :] - c
        if self._weights is None and o.any():  # difference operators annihilate constants: K o = 0
            G = G + band_matvec(self._band, np.repeat(o[None, :], n, axis=0))
        self._vd.value = np.tile(v, d)
        self._g.value = (G / L).T.ravel()
        if np.isfinite(y_prev).all():
            self._z.value = ((y_prev - o) / L).T.ravel()  # for solvers that start from variable values
        cp = self._cp
        verbose = bool(self.settings["verbose"])
        try:
            # HiGHS prints its banner and OSQP "Polishing not needed" from C whatever their verbosity
            with _quiet_stdout(not verbose):
                prob.solve(
                    solver=self.cvxpy_solver,
                    warm_start=bool(self.settings["warm_start"]),
                    verbose=verbose,
                    **dict(self.solver_settings),
                )
        except cp.error.SolverError as exc:
            self.last_status = "solver_error"
            raise SolverError(f"solver {self.name!r} failed: {exc}") from exc
        except (TypeError, ValueError, AttributeError) as exc:  # a setting the solver refused
            self.last_status = "solver_error"
            raise _refused(self.name, exc, self.settings["settings"]) from exc
        status = self.last_status = prob.status
        stats = prob.solver_stats
        self.last_info = {"status": status, "iterations": getattr(stats, "num_iters", None)}
        inexact_ok = self.settings["accept_inaccurate"] or getattr(self, "accept_inexact", False)
        if status == cp.OPTIMAL or (status == cp.OPTIMAL_INACCURATE and inexact_ok):
            value = Y.value
            if value is None or not np.isfinite(value).all():
                raise SolverError(f"solver {self.name!r} reported status {status!r} but returned no finite nodes")
            return np.array(value, dtype=float).reshape(n, d)
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.settings.INFEASIBLE_OR_UNBOUNDED):
            listed = "; ".join(repr(x) for x in self.hard_objects) or "none"
            raise InfeasibleConstraints(
                f"solver {self.name!r} reports status {status!r}: the hard constraints cannot all hold: {listed}"
            )
        hint = " (allow it with solver_options={'accept_inaccurate': True})" if status == cp.OPTIMAL_INACCURATE else ""
        raise SolverError(f"solver {self.name!r} returned status {status!r}{hint}")


def _registry() -> tuple[dict[str, type[MStepSolver]], dict[str, str]]:
    solvers: dict[str, type[MStepSolver]] = {}
    missing: dict[str, str] = {}
    have_cvxpy = _installed("cvxpy")
    for solver, (module, package, kind) in KNOWN_SOLVERS.items():
        name = f"cvxpy:{solver}"
        if not have_cvxpy:
            missing[name] = "pip install cvxpy" + ("" if package in CVXPY_DEPENDENCIES else f" {package}")
        elif not _installed(module):
            missing[name] = f"pip install {package}"
        else:
            solvers[name] = type(
                f"Cvxpy{solver.title()}",
                (CvxpyMStep,),
                {
                    "name": name,
                    "cvxpy_solver": solver,
                    "supports": CONIC_KINDS if kind == "conic" else QP_KINDS,
                    "__doc__": f"M-step by CVXPY with {solver} "
                    f"({'cones too' if kind == 'conic' else 'linear constraints only'}).",
                },
            )
    return solvers, missing


SOLVERS, MISSING = _registry()
