"""Certified M-steps: every backend's answer checked (and repaired or refused) before EM uses it.

:class:`CertifiedMStep` wraps one registered backend for a whole fit:

1. The M-step is posed in the unit-free frame of :mod:`.frame` (data centred, unit half extent, unit
   normals, redundant rows removed) for every backend with tolerances. The exact banded backends
   (``closed-form``, ``kkt``, ``active-set``: no tolerances, nothing depends on units) solve in data
   units, so their answers stay bit for bit what they were; they are certified in the frame all the same.
2. Each answer gets a :class:`~.certificate.Certificate` (primal violation, stationarity with
   recovered multipliers, complementarity, duality gap). One that fails is polished on its active set
   and certified again; one that still fails raises :class:`~.base.SolverError` naming the backend,
   the EM iteration and the residuals. A wrong answer is never returned.
3. Backends may return inexact iterates (``optimal_inaccurate``, "almost solved", an iteration limit)
   with their status: the certificate, not the status, decides. Infeasible constraints still raise
   :class:`~elmap_cvx.constraints.InfeasibleConstraints`.
4. :meth:`CertifiedMStep.multipliers` turns the last certificate's multipliers into derivatives of the
   final energy with respect to each hard constraint's data, in data units (see
   :func:`elmap_cvx.core.em.fit`, ``Reproduction.multipliers``).

Per-M-step diagnostics (``diagnostics``): backend status and iterations where the backend reports them,
the certificate's residuals, whether it was polished, and solve / certificate / polish seconds;
``setup_seconds`` is the backend's construction.
"""

from __future__ import annotations

import time
from typing import Callable, NamedTuple, Sequence, Union

import numpy as np

from ..constraints import Box, ConstraintSet, HalfSpace, InfeasibleConstraints, Tube, ViaPoint
from ..numerics.residual import stationarity_terms
from .base import MStepProblem, MStepSolver, SolverError, box_bounds
from .certificate import DEFAULT_TOLERANCES, Certificate, Prepared, RowKey, Tolerances, certify, polish
from .frame import Frame, scaled_constraints

__all__ = ["CertifiedMStep", "MStepDiagnostics", "EXACT_BACKENDS"]

#: Backends without tolerances: they solve in data units (their answers do not depend on units).
EXACT_BACKENDS = frozenset({"closed-form", "kkt", "active-set"})


class MStepDiagnostics(NamedTuple):
    """One M-step: EM ``iteration``, the backend's ``status`` and ``iterations`` (None when it does
    not say), the certificate's residuals, ``polished``, and seconds spent solving, certifying, polishing."""

    iteration: int
    status: str | None
    iterations: int | None
    primal: float
    stationarity: float
    complementarity: float
    gap: float
    polished: bool
    solve_seconds: float
    certificate_seconds: float
    polish_seconds: float


class CertifiedMStep:
    """Backend ``name`` (a registered M-step solver class ``cls``) on the M-step ``problem`` (data
    units), posed in ``frame``; :meth:`solve` has the signature of :meth:`MStepSolver.solve`."""

    def __init__(
        self,
        name: str,
        cls: type[MStepSolver],
        problem: MStepProblem,
        frame: Union[Frame, Callable[[], Frame]],
        tolerances: Tolerances = DEFAULT_TOLERANCES,
        fallbacks: Sequence[str] = (),
    ) -> None:
        self.name = name
        #: registered backend names to switch to, in order, when this one raises SolverError
        #: (``solver="auto"``); each switch is recorded in ``switches`` as (EM iteration, from, to, why)
        self.fallbacks = list(fallbacks)
        self.switches: list[tuple[int, str, str, str]] = []
        self._frame = frame  # a Frame, or a function that makes it when first needed
        self.problem = problem
        self.tolerances = tolerances
        self._unit: tuple[ConstraintSet, Prepared] | None = None  # (constraints in the frame, their Prepared)
        t0 = time.perf_counter()
        self._build(name, cls)
        self.setup_seconds = time.perf_counter() - t0
        self.diagnostics: list[MStepDiagnostics] = []
        self.last_certificate: Certificate | None = None
        self._last_Z: np.ndarray | None = None
        self._band = np.asarray(problem.stiffness_band, dtype=float)
        # no hard constraints and an exact backend: the certificate is the stationarity residual alone
        self._unconstrained = self.in_data_units and not problem.constraints.kinds()

    def _build(self, name: str, cls: type[MStepSolver]) -> None:
        self.name = name
        self.in_data_units = name in EXACT_BACKENDS
        if self.in_data_units:
            self.backend = cls(self.problem)
        else:
            self.backend = cls(
                MStepProblem(
                    self.problem.stiffness_band, self.problem.dim, self.unit_constraints, dict(self.problem.options)
                )
            )
        self.backend.accept_inexact = True

    @property
    def frame(self) -> Frame:
        """The unit-free frame of the fit (made on first use when given as a function)."""
        if not isinstance(self._frame, Frame):
            self._frame = self._frame()
        return self._frame

    def _unit_pair(self) -> tuple[ConstraintSet, Prepared]:
        """(the hard constraints in the unit-free frame, their Prepared), built on first use."""
        if self._unit is None:
            cs = scaled_constraints(self.problem.constraints, self.frame)
            self._unit = (cs, Prepared(cs))
        return self._unit

    @property
    def unit_constraints(self) -> ConstraintSet:
        """The hard constraints in the unit-free frame (built on first use)."""
        return self._unit_pair()[0]

    @property
    def _prepared(self) -> Prepared:
        return self._unit_pair()[1]

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The M-step for cluster shares v (N,) and weighted centres c (N, d) [data units]; y_prev (N, d), the
        previous nodes, is the warm start. Returns the nodes (N, d). Certified; on a SolverError the next
        fallback backend is tried (recorded in ``switches``)."""
        while True:
            try:
                return self._solve_once(v, c, y_prev)
            except SolverError as exc:
                if not self.fallbacks:
                    raise
                from . import get

                old, new = self.name, self.fallbacks.pop(0)
                self.switches.append((len(self.diagnostics) + 1, old, new, str(exc)))
                self._build(new, get(new))
                self._unconstrained = self.in_data_units and not self.problem.constraints.kinds()

    def _solve_once(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        c = np.asarray(c, dtype=float)
        if self._unconstrained:
            return self._solve_unconstrained(v, c, y_prev)
        t0 = time.perf_counter()
        if self.in_data_units:
            Y, Z = np.asarray(self.backend.solve(v, c, y_prev), dtype=float), None
        else:
            f = self.frame
            Y, Z = None, np.asarray(self.backend.solve(v, f.centres(v, c), f.to_unit(y_prev)), dtype=float)
        return self._certified(v, c, Y, Z, t0, time.perf_counter())

    def _certified(
        self, v: np.ndarray, c: np.ndarray, Y: np.ndarray | None, Z: np.ndarray | None, t0: float, t1: float
    ) -> np.ndarray:
        """Certify a backend's answer (Y in data units, or Z in the frame), polish or refuse it, record
        the diagnostics; returns the nodes in data units."""
        f, cs = self.frame, self.unit_constraints
        answer = Y if Z is None else Z
        assert answer is not None, "the callers pass the answer in data units (Y) or in the frame (Z)"
        if answer.shape != c.shape or not np.isfinite(answer).all():
            raise SolverError(
                f"solver {self.name!r} returned "
                f"{'non-finite nodes' if answer.shape == c.shape else 'shape ' + str(answer.shape)}"
                f" at EM iteration {len(self.diagnostics) + 1}"
            )
        c_unit = f.centres(v, c)
        if Z is None:
            Z = f.to_unit(answer)
        cert = certify(cs, self._band, v, c_unit, Z, self.tolerances, self._prepared)
        t2 = time.perf_counter()
        polished = not cert.ok
        if polished:
            Z, cert = polish(cs, self._band, v, c_unit, Z, self.tolerances)
            if not cert.ok:
                self._refuse(cert)
        t3 = time.perf_counter()
        if Y is None or polished:
            Y = self._to_data_units(Z)
        info = getattr(self.backend, "last_info", None) or {}
        self.diagnostics.append(
            MStepDiagnostics(
                len(self.diagnostics) + 1,
                info.get("status"),
                info.get("iterations"),
                cert.primal,
                cert.stationarity,
                cert.complementarity,
                cert.gap,
                polished,
                t1 - t0,
                t2 - t1,
                t3 - t2,
            )
        )
        self.last_certificate, self._last_Z = cert, Z
        return Y

    def _solve_unconstrained(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """The certificate without constraints, in data units (it is unit-free: residual and gap are
        relative): s = 2 (A Y - c), gap = (1/4) s^T A^-1 s, bounded by |s|^2 / (4 min v) when every
        cluster has data; the general certificate (and polish) when that bound does not settle it."""
        t0 = time.perf_counter()
        Y = np.asarray(self.backend.solve(v, c, y_prev), dtype=float)
        t1 = time.perf_counter()
        if Y.shape != c.shape:
            raise SolverError(
                f"solver {self.name!r} returned shape {Y.shape} at EM iteration {len(self.diagnostics) + 1}"
            )
        # (non-finite nodes give a non-finite residual: the general path refuses them)
        stationarity, ssq, scale, energy_scale, vmin = stationarity_terms(self._band, v, c, Y)
        scale, energy_scale = scale or 1.0, energy_scale or 1.0
        gap = 0.25 * ssq / vmin if vmin > 0 else np.inf
        tol = self.tolerances
        if not (stationarity <= tol.dual * scale and gap <= 1e-3 * tol.gap * energy_scale):
            return self._certified(v, c, Y, None, t0, t1)  # empty clusters or a large residual
        self.diagnostics.append(
            MStepDiagnostics(
                len(self.diagnostics) + 1,
                None,
                None,
                0.0,
                stationarity,
                0.0,
                gap,
                False,
                t1 - t0,
                time.perf_counter() - t1,
                0.0,
            )
        )
        self.last_certificate, self._last_Z = None, None  # no constraints: no multipliers
        return Y

    def _to_data_units(self, Z: np.ndarray) -> np.ndarray:
        """Y = o + L Z, with pins copied in and boxes clipped in data units (rounding of the map back)."""
        cs = self.problem.constraints
        Y = np.clip(self.frame.from_unit(Z), cs.lower, cs.upper)
        for k, p in cs.pins.items():
            Y[k] = p
        return Y

    def _refuse(self, cert: Certificate) -> None:
        it = len(self.diagnostics) + 1
        status = (getattr(self.backend, "last_info", None) or {}).get("status")
        if cert.primal > self.tolerances.primal and self._infeasible():
            raise InfeasibleConstraints(
                f"solver {self.name!r}: the hard constraints cannot all hold (an LP feasibility check on "
                f"them finds no feasible point): " + ", ".join(repr(o) for o in self.problem.constraints.objects)
            )
        raise SolverError(
            f"solver {self.name!r}: the M-step answer at EM iteration {it} fails its "
            f"certificate even after polishing ({cert.describe()})" + (f"; backend status {status!r}" if status else "")
        )

    def _infeasible(self) -> bool:
        cs = self.unit_constraints
        if cs.kinds() - {"pins", "bounds", "halfspaces"}:
            return False
        from .qp_form import QPForm

        return QPForm(MStepProblem(self._band, cs.dim, cs)).is_feasible() is False

    # -- multipliers in data units -------------------------------------------------------------------

    def multipliers(self, constraints: Sequence[object]) -> tuple[np.ndarray | dict[str, np.ndarray] | None, ...]:
        """For each object of ``constraints`` (the fit's, soft via-points included), the derivative of
        the final M-step's optimal energy with respect to that constraint's data, in data units
        (energy per data unit; energy in data units^2), for the fixed final assignment:

        * hard ViaPoint (pin): dE*/dp, shape (d,) (the force the map pulls the point with);
          with a radius: dE*/dcentre (d,);
        * Box: ``{"lower": dE*/dlower (n, d) >= 0, "upper": dE*/dupper (n, d) <= 0}`` on its nodes
          (a bound shared by several boxes is credited to each box that has it);
        * HalfSpace: dE*/doffset (n,) <= 0 on its nodes; Tube: dE*/dradius (n,) <= 0;
        * soft via-points and CvxpyConstraint: None.
        """
        cert = self.last_certificate
        if cert is None or cert.multipliers is None:
            return tuple(None for _ in constraints)
        L = self.frame.length
        cs_data, cs_unit = self.problem.constraints, self.unit_constraints
        N = cs_data.n_nodes
        data_lower, data_upper = box_bounds(cs_data)
        m = cert.multipliers
        rows = m["rows"]
        half = {}  # (node, rounded unit normal) -> (scaled offset, lambda)
        for (kind, (a, b)), lam in rows.items():
            if kind == "halfspace":
                nodes, unit, h = cs_unit.halfspaces[a]
                half[(int(nodes[b]), tuple(np.round(unit, 12)))] = (h, lam)
        out = []
        for obj in constraints:
            if isinstance(obj, ViaPoint) and not obj.soft:
                k = obj.node_index(N)
                if obj.radius == 0:
                    out.append(-L * m["pins"][k])
                else:
                    out.append(self._ball_force(k, obj, rows))
            elif isinstance(obj, Box):
                idx = obj.node_indices(N)
                bm = m["bounds"][idx]
                lower_hit = obj.lower == data_lower[idx]
                upper_hit = obj.upper == data_upper[idx]
                out.append(
                    {
                        "lower": np.where(lower_hit, L * np.maximum(-bm, 0.0), 0.0),
                        "upper": np.where(upper_hit, -L * np.maximum(bm, 0.0), 0.0),
                    }
                )
            elif isinstance(obj, HalfSpace):
                idx = obj.node_indices(N)
                norm = float(np.linalg.norm(obj.normal))
                unit = tuple(np.round(obj.normal / norm, 12))
                h_unit = (obj.offset - float(obj.normal @ self.frame.origin)) / (norm * L)
                vals = []
                for i in idx:
                    h, lam = half.get((int(i), unit), (None, 0.0))
                    vals.append(
                        -L * lam / norm if h is not None and np.isclose(h, h_unit, rtol=1e-12, atol=1e-15) else 0.0
                    )
                out.append(np.array(vals))
            elif isinstance(obj, Tube):
                idx = obj.node_indices(N)
                tube_vals = np.zeros(idx.size)
                for (kind, (a, b)), lam in rows.items():
                    if kind == "tube" and cs_unit.tubes[a][2] * L == obj.radius:
                        node = int(cs_unit.tubes[a][0][b])
                        hit = np.flatnonzero(idx == node)
                        if hit.size:
                            tube_vals[hit[0]] = -L * lam
                out.append(tube_vals)
            else:
                out.append(None)
        return tuple(out)

    def _ball_force(self, k: int, obj: ViaPoint, rows: dict[RowKey, float]) -> np.ndarray:
        """dE*/dcentre = L lambda n^ for the ball on node k (n^ the outward unit normal at the node)."""
        L = self.frame.length
        centre = self.frame.to_unit(obj.position)
        for (kind, (a, _)), lam in rows.items():
            if kind != "ball":
                continue
            node, q, _r = self.unit_constraints.balls[a]
            if node == k and np.allclose(q, centre, rtol=0, atol=1e-15) and lam > 0:
                assert self._last_Z is not None, "the certificate with these multipliers came with its nodes"
                diff = self._last_Z[k] - q
                return L * lam * diff / np.linalg.norm(diff)
        return np.zeros(obj.dim)
