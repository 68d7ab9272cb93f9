"""Keep-out regions by sequential convex programming inside EM.

A :class:`~elmap_cvx.constraints.KeepOut` ``(region, margin)`` asks every node y_i and every segment
[y_i, y_{i+1}] of the map to stay at least ``margin`` outside a convex region K (a
:class:`~elmap_cvx.constraints.Sphere`, :class:`~elmap_cvx.constraints.Capsule` or bounded
:class:`~elmap_cvx.constraints.Box`). The free space {y : dist(y, K) >= margin} is not convex, so
before every M-step each region is replaced by half-spaces built at the current map Y_t:

* **node planes**: for node i, p_i the nearest point of K to y_i^t and n_i the outward unit normal there,

      n_i . (y_i - p_i) >= m_i,   m_i = clip(n_i . (y_i^t - p_i), margin, margin + delta);

* **segment planes**: for the previous (clean) segment [y_i^t, y_{i+1}^t], q its point nearest to K,
  p the nearest point of K to q and n = (q - p) / |q - p|, both nodes i and i+1 get  n . (y - p) >= m
  (m as above), so the whole new segment stays on the plane's side.

Planes are imposed on the nodes and segments whose previous clearance is below the region's bounding
radius (the others are far, :attr:`KeepOutMStep.near`); where the M-step's answer still has a node or
segment inside (a far node that jumped, a segment between two nodes with different node planes), that
node's or segment's plane is added and the M-step solved again (at most once per node, segment and
region, so the repair ends).

Each plane supports K at p (n . (k - p) <= 0 for every k in K), so any y on its side has
dist(y, K) >= n . (y - p) >= m >= margin: the half-spaces are an **inner approximation** of the free
space, and the M-step, the exact energy (1)-(3) of the fixed assignment over a convex polyhedron, is
a convex QP for any backend that takes general half-spaces (``solver="auto"``: :data:`PREFERRED`
first, then :func:`elmap_cvx.solvers.candidates`; active-set takes axis-aligned planes only).
The previous map Y_t satisfies every plane: node planes pass at its own clearance (clipped above), and
a segment plane separates the whole previous segment from K (q minimises the convex distance along the
segment, so n . (x - q) >= 0 for every x of it; the offset is also capped by both end nodes' values).
Hence Y_t is feasible for the QP, the QP's answer has assigned energy no higher than Y_t's, and the
E-step lowers it further.

**Guarantee**: every accepted iterate (the initial map included) has all nodes and all segments at
distance >= margin from every region (checked after every M-step; up to 1e-9 of the data's half
extent L for rounding, and anything worse raises :class:`KeepOutError`), the hard convex constraints
hold as for any certified M-step, and the energy never increases between accepted iterates (up to the
certified M-step's primal tolerance). No trust region is needed for either property: only the
constraints are linearised, conservatively, never the energy. delta = 1e-6 L keeps the planes a hair
beyond the margin so rounding never lands a node inside, and margins below delta L are linearised as
delta L: a segment that touched a region (margin 0) would leave the separating plane's normal undefined
(at a box corner the face normal does not separate it, and the energy rose by 5e-3 relative in a test
before this rule).

The initial map is first routed around each region (:func:`route_around`); a hard via-point inside a
region (by more than its radius) is refused up front with
:class:`~elmap_cvx.constraints.InfeasibleConstraints` by :func:`~elmap_cvx.constraints.compile_constraints`.
EM stops when the assignment is unchanged *and* no node moved more than ``SETTLE`` L = 10 delta in the
last M-step (the planes re-linearised at an unchanged map give the same map; below 10 delta the planes'
own clipping moves nodes); the other stopping rules apply as usual, except "cycle" (a repeated
assignment is not a fixed point when the planes moved). Maps pressed against a region slide along it
slowly when the data pull straight into it (the tangential pull is small): hundreds of M-steps with the
energy flat to 1e-6 after a few dozen; ``stop="energy"`` ends such fits earlier. A fit whose map returns
to the one of two M-steps before (to 1e-3 of the step) while moving more than SETTLE L in between (an
oscillation; the energy, never rising, is then constant) or that does not settle within ``max_iter``
raises :class:`KeepOutError` carrying the last feasible iterate (the lowest energy seen).

The regions' geometry (:func:`support`, :func:`segment_nearest`, :func:`clearances`) is in
:mod:`elmap_cvx.core.keepout_geometry`, the initial map (:func:`route_around`) and :class:`KeepOutError` in
:mod:`elmap_cvx.core.keepout_route`; this module imports them, and they keep its name as their module.
"""

from __future__ import annotations

import time

import numpy as np

from .. import solvers as solver_registry
from ..constraints import Box, Capsule, ConstraintSet, KeepOut, Sphere  # noqa: F401 (Box: as before)
from ..solvers.certified import CertifiedMStep
from ..solvers.frame import Frame
from .keepout_geometry import _bounding_ball, clearances, segment_nearest, support
from .keepout_route import DELTA, KeepOutError, route_around

__all__ = [
    "KeepOut",
    "Sphere",
    "Capsule",
    "KeepOutError",
    "KeepOutMStep",
    "clearances",
    "route_around",
    "linearised_solvers",
    "SETTLE",
    "DELTA",
]

#: relative movement below which an unchanged assignment ends EM (10 DELTA)
SETTLE = 1e-5
#: relative rounding accepted in the clearance checks
CHECK = 1e-9
#: the backend ``solver="auto"`` tries first on the linearised M-steps (the fastest on them: 1.4 x
#: faster than osqp and 1.8 x than qpsolvers:daqp per LASA fit, benchmarks/results_keepout.md), then
#: the order of solvers.candidates
PREFERRED = ("piqp",)

# The names that moved to keepout_geometry and keepout_route keep this module as theirs, so pickles,
# tracebacks and reprs name them as before (elmap_cvx.core.keepout.KeepOutError).
for _moved in (KeepOutError, support, segment_nearest, clearances, route_around):
    _moved.__module__ = __name__
del _moved


# ------------------------------------------------------------------------------------------------
# the M-step


def linearised_solvers(problem: solver_registry.MStepProblem) -> list[str]:
    """The installed backends that take the linearised M-steps of ``problem`` (its hard constraints plus
    oblique half-spaces), :data:`PREFERRED` first: what ``solver="auto"`` tries, in order."""
    b = problem.constraints
    probe = ConstraintSet(
        b.n_nodes,
        b.dim,
        pins=b.pins,
        balls=b.balls,
        lower=b.lower,
        upper=b.upper,
        halfspaces=list(b.halfspaces) + [(np.array([0]), np.ones(b.dim), np.inf)],
        tubes=b.tubes,
        custom=b.custom,
        objects=b.objects,
    )
    found = solver_registry.candidates(solver_registry.MStepProblem(problem.stiffness_band, b.dim, probe))
    return sorted(found, key=lambda n: PREFERRED.index(n) if n in PREFERRED else len(PREFERRED))


class KeepOutMStep:
    """The M-step of a fit with keep-out regions (module docstring): linearise at the current map, solve
    the convex QP by a certified backend (``solver``, or for ``"auto"`` the first of
    :func:`linearised_solvers`, the others as fallbacks), repair what landed inside, check, return. Has the
    interface of :class:`~elmap_cvx.solvers.certified.CertifiedMStep` that :func:`~elmap_cvx.core.em.fit` uses.

    ``near``: planes go up front on the nodes and segments whose clearance is below ``near`` times the
    region's bounding radius; any other that lands inside is repaired (tests set it to 0)."""

    near: float = 1.0

    def __init__(self, solver: str, problem: solver_registry.MStepProblem, frame: Frame) -> None:
        t0 = time.perf_counter()
        self.base, self.frame, self.requested = problem.constraints, frame, solver
        self.problem = problem
        self.length = frame.length
        self.user_keep_outs = list(problem.constraints.keep_outs)
        #: the regions as linearised: margins of at least delta L, so that a previous segment never
        #: touches a region and every plane's normal is well defined (a user's margin 0 included)
        self.keep_outs = [KeepOut(k.region, max(k.margin, DELTA * frame.length)) for k in self.user_keep_outs]
        self.name = solver
        self.diagnostics: list = []
        self.switches: list = []
        self.stats = {"m_steps": 0, "re_solves": 0, "segment_planes": 0}
        able = linearised_solvers(problem)
        if solver != "auto" and solver not in able:
            solver_registry.get(solver)  # an unknown name: SolverNotFound
            raise solver_registry.UnsupportedConstraint(
                f"solver {solver!r} cannot enforce the tangent half-spaces of KeepOut constraints (oblique "
                f"normals); installed solvers that can: {', '.join(able)}"
            )
        self._last: CertifiedMStep | None = None
        self._before: np.ndarray | None = None  # the map before the last M-step's start (oscillation test)
        self.setup_seconds = time.perf_counter() - t0

    def initial_map(self, Y0: np.ndarray) -> np.ndarray:
        """Y0 routed around the regions (:func:`route_around`)."""
        return route_around(Y0, self.user_keep_outs, list(self.base.pins), self.length)

    def _planes(self, keep: KeepOut, P: np.ndarray, n: np.ndarray, current: np.ndarray) -> np.ndarray:
        """Offsets m = clip(current clearance, margin, margin + delta) of planes n . (y - p) >= m."""
        return np.clip(current, keep.margin, keep.margin + DELTA * self.length)

    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """Planes at y_prev for the nodes and segments near a region (previous clearance below the
        region's bounding radius; the planes of the others would not bind), solve, and where a node
        or segment of the answer lies inside, add its plane from y_prev and solve again.

        Parameters
        ----------
        v : (N,) ndarray, cluster shares V_ii / b
        c : (N, d) ndarray, weighted cluster centres C_i / b [data units]
        y_prev : (N, d) ndarray, the previous (feasible) map [data units]

        Returns
        -------
        (N, d) ndarray, the new nodes, checked against every region

        Raises
        ------
        KeepOutError
            A node or segment stays inside although its plane was imposed (a wrong M-step answer).
        """
        Yt = np.asarray(y_prev, dtype=float)
        rows: list = []  # (node, normal n, offset m, point p):  n . (y - p) >= m
        done: set = set()
        for r, keep in enumerate(self.keep_outs):
            near = self.near * _bounding_ball(keep.region)[1]
            node, seg = clearances(Yt, [keep])
            idx, sdx = np.flatnonzero(node < near), np.flatnonzero(seg < near)
            rows += self._node_planes(r, Yt, idx) + self._segment_planes(r, Yt, sdx)
            done |= {(r, "node", int(i)) for i in idx} | {(r, "segment", int(i)) for i in sdx}
        self.stats["m_steps"] += 1
        for _ in range(len(self.keep_outs) * (2 * Yt.shape[0] - 1) + 1):
            Y = self._solve_with(rows, v, c, Yt)
            bad = self._inside(Y)
            if not bad:
                return self._checked(Y)
            self.stats["re_solves"] += 1
            for r, kind, i in bad:
                if (r, kind, i) in done:
                    raise KeepOutError(
                        f"keep-out: {kind} {i} is inside {self.user_keep_outs[r]!r} although its "
                        "plane was imposed (a wrong M-step answer)",
                        Yt,
                    )
                done.add((r, kind, i))
                pick = np.array([i])
                rows += self._node_planes(r, Yt, pick) if kind == "node" else self._segment_planes(r, Yt, pick)
        raise KeepOutError("keep-out: the plane repair did not end", Yt)

    def _node_planes(self, r: int, Yt: np.ndarray, idx: np.ndarray) -> list:
        """The tangent planes of region r at the previous nodes idx."""
        if idx.size == 0:
            return []
        keep = self.keep_outs[r]
        P, n = support(keep.region, Yt[idx])
        m = self._planes(keep, P, n, np.einsum("ij,ij->i", n, Yt[idx] - P))
        return [(int(i), n[k], m[k], P[k]) for k, i in enumerate(idx)]

    def _segment_planes(self, r: int, Yt: np.ndarray, sdx: np.ndarray) -> list:
        """The planes separating the previous segments [y_s, y_s+1] (s in sdx) from region r, each on
        both nodes of its segment."""
        if sdx.size == 0:
            return []
        keep = self.keep_outs[r]
        A, B = Yt[sdx], Yt[sdx + 1]
        t, _ = segment_nearest(keep, A, B)
        q = A + t[:, None] * (B - A)
        P, n = support(keep.region, q)
        at = np.minimum(
            np.minimum(np.einsum("ij,ij->i", n, A - P), np.einsum("ij,ij->i", n, B - P)),
            np.einsum("ij,ij->i", n, q - P),
        )
        m = self._planes(keep, P, n, at)
        self.stats["segment_planes"] += int(sdx.size)
        out = []
        for k, s in enumerate(sdx):
            out += [(int(s), n[k], m[k], P[k]), (int(s) + 1, n[k], m[k], P[k])]
        return out

    def _solve_with(self, rows: list, v: np.ndarray, c: np.ndarray, Yt: np.ndarray) -> np.ndarray:
        b = self.base
        cs = ConstraintSet(
            b.n_nodes,
            b.dim,
            pins=b.pins,
            balls=b.balls,
            lower=b.lower,
            upper=b.upper,
            halfspaces=list(b.halfspaces),
            tubes=b.tubes,
            custom=b.custom,
            objects=b.objects,
        )
        # n . (y - p) >= m  <=>  (-n) . y <= -(n . p + m)
        cs.halfspaces += [(np.array([i]), -n, -float(n @ p + m)) for i, n, m, p in rows]
        problem = solver_registry.MStepProblem(self.problem.stiffness_band, b.dim, cs, self.problem.options)
        if self.requested == "auto":
            name, *fallbacks = linearised_solvers(problem)
        else:
            name, fallbacks = self.requested, []
        step = CertifiedMStep(name, solver_registry.get(name), problem, self.frame, fallbacks=tuple(fallbacks))
        Y = step.solve(v, c, Yt)
        self.name, self._last = step.name, step
        self.diagnostics += step.diagnostics
        self.switches += step.switches
        return Y

    def _inside(self, Y: np.ndarray) -> list[tuple[int, str, int]]:
        """(region, "node" | "segment", index) of every node and segment of Y inside a region's margin."""
        out = []
        for r, keep in enumerate(self.keep_outs):
            node, seg = clearances(Y, [keep])
            out += [(r, "node", int(i)) for i in np.flatnonzero(node < -CHECK * self.length)]
            out += [(r, "segment", int(s)) for s in np.flatnonzero(seg < -CHECK * self.length)]
        return out

    def _checked(self, Y: np.ndarray) -> np.ndarray:
        node, seg = clearances(Y, self.user_keep_outs)
        worst = min(float(node.min()), float(seg.min(initial=np.inf)))
        if worst < -CHECK * self.length:
            raise KeepOutError(
                f"keep-out: the M-step answer lies {-worst:.3g} inside a region's margin (a wrong M-step answer)", Y
            )
        return Y

    def settled(self, Y_prev: np.ndarray, Y: np.ndarray) -> bool:
        """No node moved more than SETTLE L in the last M-step (Y_prev -> Y).

        Parameters
        ----------
        Y_prev, Y : (N, d) ndarray, the maps before and after the M-step [data units]

        Returns
        -------
        bool

        Raises
        ------
        KeepOutError
            Y moved more than that yet is back within 1e-3 of that step of the map before Y_prev (an
            oscillation, not a damped one).
        """

        def moved(A: np.ndarray, B: np.ndarray) -> float:
            return float(np.sqrt(np.max(np.sum((A - B) ** 2, axis=1))))

        tol = SETTLE * self.length
        step = moved(Y, Y_prev)
        before, self._before = self._before, np.array(Y_prev, dtype=float)
        if step > tol and before is not None and moved(Y, before) <= 1e-3 * step:
            raise KeepOutError(
                f"keep-out: the map oscillates between two maps {step:.3g} apart (every node "
                f"back within {moved(Y, before):.3g} of where it was two M-steps before); "
                ".nodes holds the last one",
                Y,
                self.stats["m_steps"],
            )
        return step <= tol

    def multipliers(self, constraints: tuple) -> tuple:
        """The last M-step's multipliers of the user's constraints (None for keep-outs)."""
        if self._last is None:
            return tuple(None for _ in constraints)
        return self._last.multipliers(constraints)

    def report(self, Y: np.ndarray) -> dict:
        """Least node and segment clearance [data units] and the SCP counts, for Reproduction.keep_out."""
        node, seg = clearances(Y, self.user_keep_outs)
        return {"node_clearance": float(node.min()), "segment_clearance": float(seg.min(initial=np.inf)), **self.stats}
