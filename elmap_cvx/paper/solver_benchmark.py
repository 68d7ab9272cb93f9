"""Every M-step backend on the same fixed QP instances (issue 11), reported the way qpbenchmark does.

For each instance (:mod:`.qp_instances`), backend and accuracy setting, the backend is built on the
instance's unit-free M-step and solves it once, cold (set-up included in the time, as qpbenchmark
times ``solve_problem``), starting from the instance's previous nodes. Its raw answer (no polish) is
then measured against the instance:

* primal residual: largest constraint violation; dual residual: the stationarity residual
  |grad f + J^T lambda|_inf; duality gap: f minus the Lagrangian dual bound. The multipliers are
  recovered from the primal answer (:mod:`elmap_cvx.solvers.certificate`), since not every backend
  returns duals, so the three measure the answer itself;
* success at a setting: the backend returned an answer and all three are below that setting's
  absolute tolerance (qpbenchmark's rule; tolerances: default 1, low accuracy 1e-3, high accuracy
  1e-9), and "certified": the answer passes the package's relative certificate as it is;
* error: the largest node difference to the instance's reference solution (unit frame: half extents).

Summaries per setting: success rate, shifted geometric mean of the runtime (shift 10 s as in
qpbenchmark, failures charged the time limit; divided by the best backend's), median runtime, and the
worst residuals. Accuracy settings per solver follow qpbenchmark's table: absolute tolerance = eps,
relative = 0 (osqp eps_abs/eps_rel; clarabel tol_feas/tol_gap_abs/tol_gap_rel; piqp and proxqp
eps_abs/eps_duality_gap_abs; scs eps_abs/eps_rel; highs primal/dual feasibility; daqp primal_tol/dual_tol);
"default" is the package's own defaults. Exact solvers (active-set, quadprog) ignore the setting.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import solvers
from ..constraints import InfeasibleConstraints
from ..solvers.base import MStepProblem, SolverError, UnsupportedConstraint
from ..solvers.certificate import certify

__all__ = ["SETTINGS", "TOLERANCES", "Result", "run_instance", "summarise", "shifted_geometric_mean"]

TOLERANCES = {"default": 1.0, "low_accuracy": 1e-3, "high_accuracy": 1e-9}
SETTINGS = tuple(TOLERANCES)
TIME_LIMIT = 10.0  # [s], charged to failures (qpbenchmark's default)
SHIFT = 10.0  # [s], qpbenchmark's shift


def _eps_settings(backend: str, eps: float) -> dict:
    """solver_options for ``backend`` at absolute tolerance eps, relative 0 (qpbenchmark's mapping)."""
    base = backend.split(":", 1)[-1].lower()
    table = {
        "osqp": {"eps_abs": eps, "eps_rel": 0.0},
        "clarabel": {"tol_feas": eps, "tol_gap_abs": eps, "tol_gap_rel": 0.0},
        "piqp": {"eps_abs": eps, "eps_rel": 0.0, "eps_duality_gap_abs": eps, "eps_duality_gap_rel": 0.0},
        "proxqp": {"eps_abs": eps, "eps_rel": 0.0, "eps_duality_gap_abs": eps, "eps_duality_gap_rel": 0.0},
        "scs": {"eps_abs": eps, "eps_rel": 0.0},
        "highs": {"primal_feasibility_tolerance": eps, "dual_feasibility_tolerance": eps},
        "daqp": {"primal_tol": eps, "dual_tol": eps},
    }
    if base not in table:
        return {}
    return {"settings": table[base]}


def options_for(backend: str, setting: str) -> dict:
    """The solver options of ``backend`` at tolerance ``setting`` ({} for the exact backends and 'default').

    Parameters
    ----------
    backend : str
        An M-step backend name.
    setting : str
        A key of :data:`TOLERANCES`.

    Returns
    -------
    dict
        Its absolute tolerances = eps, relative = 0 (qpbenchmark's table, module docstring).
    """
    if setting == "default" or backend in ("active-set", "kkt", "closed-form"):
        return {}
    return _eps_settings(backend, TOLERANCES[setting])


@dataclass(frozen=True)
class Result:
    """One backend on one instance at one setting (module docstring).

    Attributes
    ----------
    instance, backend, setting : str
        The instance's name, the M-step backend and the accuracy setting (a key of :data:`TOLERANCES`).
    found : bool
        The backend returned a finite answer of the right shape.
    seconds : float
        Wall time of set-up and solve [s].
    primal, dual, gap : float
        Primal residual, dual (stationarity) residual and duality gap of the raw answer (inf if none).
    error : float
        Largest node difference to the instance's reference solution (unit frame: half extents).
    certified : bool
        The answer passes the package's relative certificate as it is.
    note : str
        The error or the solver's status.
    """

    instance: str
    backend: str
    setting: str
    found: bool
    seconds: float
    primal: float
    dual: float
    gap: float
    error: float
    certified: bool
    note: str = ""

    @property
    def success(self) -> bool:
        """The solver found a solution with primal, dual residual and gap below the setting's tolerance."""
        tol = TOLERANCES[self.setting]
        return self.found and self.primal < tol and self.dual < tol and abs(self.gap) < tol


def supports(backend: str, inst) -> bool:
    """Whether ``backend`` can enforce every constraint kind of instance ``inst``.

    Parameters
    ----------
    backend : str
        An M-step backend name.
    inst : Instance
        A QP instance (:mod:`elmap_cvx.paper.qp_instances`).
    """
    cls = solvers.get(backend)
    kinds = inst.constraints.kinds()
    if not kinds <= set(cls.supports):
        return False
    if backend == "active-set" and any(np.count_nonzero(n) != 1 for _, n, _ in inst.constraints.halfspaces):
        return False
    return True


def run_instance(inst, backend: str, setting: str) -> Result:
    """Build ``backend`` on the instance's M-step and solve it once, cold (module docstring).

    Parameters
    ----------
    inst : Instance
        A QP instance (:mod:`elmap_cvx.paper.qp_instances`).
    backend : str
        An M-step backend name.
    setting : str
        A key of :data:`TOLERANCES`.

    Returns
    -------
    Result
        The measured answer; a solver error is a Result with ``found=False`` and the error in ``note``.
    """
    problem = MStepProblem(inst.band, inst.dim, inst.constraints, options_for(backend, setting))
    t0 = time.perf_counter()
    try:
        b = solvers.get(backend)(problem)
        b.accept_inexact = True
        Z = np.asarray(b.solve(inst.v, inst.c, inst.start), dtype=float)
        seconds = time.perf_counter() - t0
    except (SolverError, InfeasibleConstraints, UnsupportedConstraint, ValueError) as exc:
        return Result(
            inst.name,
            backend,
            setting,
            False,
            time.perf_counter() - t0,
            np.inf,
            np.inf,
            np.inf,
            np.inf,
            False,
            f"{type(exc).__name__}: {str(exc)[:120]}",
        )
    if Z.shape != inst.c.shape or not np.isfinite(Z).all():
        return Result(
            inst.name, backend, setting, False, seconds, np.inf, np.inf, np.inf, np.inf, False, "non-finite answer"
        )
    cert = certify(inst.constraints, inst.band, inst.v, inst.c, Z)
    status = (getattr(b, "last_info", None) or {}).get("status")
    return Result(
        inst.name,
        backend,
        setting,
        True,
        seconds,
        cert.primal,
        cert.stationarity,
        cert.gap,
        float(np.abs(Z - inst.reference).max()),
        cert.ok,
        f"status {status}" if status else "",
    )


def shifted_geometric_mean(values, shift: float = SHIFT) -> float:
    """exp(mean(log(v + shift))) - shift (qpbenchmark's shm).

    Parameters
    ----------
    values : array_like
        Runtimes v [s].
    shift : float
        The shift [s].
    """
    v = np.asarray(values, dtype=float)
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def summarise(results: list[Result], setting: str) -> dict:
    """Per backend at ``setting``: success %, certified %, shm runtime (relative to the best), median
    ms, worst residuals and error, over the instances it supports.

    Parameters
    ----------
    results : list of Result
        The runs (of all settings).
    setting : str
        The setting summarised.

    Returns
    -------
    dict
        Backend -> {n, success, certified, shm, shm_ratio, median_ms, primal, dual, gap, error}.
    """
    rows: dict[str, dict[str, Any]] = {}
    for backend in sorted({r.backend for r in results}):
        rs = [r for r in results if r.backend == backend and r.setting == setting]
        if not rs:
            continue
        times = [r.seconds if r.success else TIME_LIMIT for r in rs]
        found = [r for r in rs if r.found]
        rows[backend] = dict(
            n=len(rs),
            success=100.0 * np.mean([r.success for r in rs]),
            certified=100.0 * np.mean([r.certified for r in rs]),
            shm=shifted_geometric_mean(times),
            median_ms=1e3 * statistics.median(r.seconds for r in rs),
            primal=max((r.primal for r in found), default=np.inf),
            dual=max((r.dual for r in found), default=np.inf),
            gap=max((abs(r.gap) for r in found), default=np.inf),
            error=max((r.error for r in found), default=np.inf),
        )
    best = min((float(row["shm"]) for row in rows.values()), default=1.0) or 1.0
    for row in rows.values():
        row["shm_ratio"] = row["shm"] / best
    return rows
