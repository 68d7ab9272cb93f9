"""Fitting an elastic map to demonstrations by expectation-maximisation (Algorithm 1 of the paper).

E-step: every data point g_j joins the cluster K_i of its nearest node y_i (exact Euclidean nearest
neighbour: a k-d tree over the nodes, with Hamerly's bounds to skip points whose nearest node cannot
have changed, see :mod:`elmap_cvx.core.estep`).
M-step: the nodes minimising the energy (1)-(3) for that assignment, by a pluggable solver from
:mod:`elmap_cvx.solvers` (``"closed-form"``: one banded Cholesky solve).

Stopping rules: ``stop="assignment"`` (the published rule) ends when the assignment of every data
point is unchanged from the previous iteration; ``stop="movement"`` also ends when no node moved more
than ``tol`` [data units] in the last M-step; ``stop="energy"`` also ends when the energy fell by no more
than ``energy_tol`` (relative) over the last ``energy_window`` iterations (for large noisy data, where
EM crawls). Either way ``max_iter`` M-steps at most; a return to an
assignment seen earlier (not the last one) is reported as ``"cycle"``. ``energies[t]`` is the total
energy of the nodes after t M-steps with their nearest-node assignment; EM never increases it.

``accelerate=True`` runs the safeguarded SQUAREM (or over-relaxation, or Anderson acceleration) of
:mod:`elmap_cvx.core.acceleration`: the energy of every accepted iterate is no higher than the last
one, every accepted iterate meets the hard constraints, and with ``stop="assignment"`` the result is a
fixed point of Algorithm 1 (possibly a different local optimum from the plain iteration's).
``accelerate=False`` (the default) is the published iteration, bit for bit.

With hard constraints the initial map is first moved into the feasible set (pins copied in, boxes
clipped, half-spaces, balls and tubes by cyclic projection, node by node); if that fails (custom CVXPY
constraints) ``energies[0]`` is NaN, as an infeasible map has no energy in the constrained problem.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Callable, Sequence, Union

import numpy as np

from .. import solvers as solver_registry
from ..solvers.certified import CertifiedMStep
from ..solvers.frame import frame_of
from ..numerics.validate import constraint_tuple
from ..constraints import ConstraintSet, ViaPoint, compile_constraints, insert_soft, via_point_residuals
from .estep import EStep, nearest_nodes
from .demonstration import DemoLike, as_demonstrations, common_length, interleave, rows_look_unordered
from .initialisation import _initial_nodes
from .keepout import KeepOutError, KeepOutMStep
from .model import ElasticMap, EnergyTerms, _compiled, cluster_sums
from .weights import data_weights
from . import acceleration as _acc

STOP_RULES = ("assignment", "movement", "energy")


@dataclass(repr=False)
class Reproduction:
    """The result of :func:`fit`.

    Attributes
    ----------
    nodes : (N, d) ndarray
        The fitted map [data units].
    assignment : (M',) ndarray of int
        Node index of each data row (the last E-step).
    iterations : int
        The number of M-steps.
    energies : (iterations + 1,) ndarray
        Total energy (1)-(3) after each M-step, index 0 the initial map [data units^2].
    converged : bool
        A stopping rule fired (not ``max_iter``).
    stop_reason : str
        "assignment", "movement", "energy", "cycle" or "max_iter".
    energy : EnergyTerms
        The final energy's three terms.
    data, weights : (M', d) and (M',) ndarray
        The stacked data G [data units] and its weights, soft-constraint points appended last.
    initial_nodes : (N, d) ndarray
        The initial map (after it was moved into the feasible set).
    elastic_map : ElasticMap
        The stiffness of the fit (lambda, mu, bending).
    solver : str
        The M-step backend that made the last step.
    constraints : tuple
        The constraint objects the fit was given.
    constraint_residuals : ndarray
        ||y_k - c|| per via-point [data units].
    hard_constraints : ConstraintSet or None
        The compiled hard constraints.
    timings : dict
        Seconds spent in "setup", "e_step", "m_step" and "total".
    multipliers : tuple
        Per constraint object, the final M-step's sensitivity of the energy to its data
        (:meth:`elmap_cvx.solvers.certified.CertifiedMStep.multipliers`).
    m_steps : list
        Per M-step diagnostics of the certified solve.
    solver_switches : list
        (EM iteration, from, to, why) for each fallback to another backend.
    acceleration : dict
        Counts of an accelerated fit (candidates proposed, accepted, rejected, infeasible; E-steps),
        empty without.
    keep_out : dict
        With KeepOut constraints, the least node and segment clearance [data units] and the SCP counts
        (M-steps, re-solves, segment planes; :mod:`elmap_cvx.core.keepout`), empty without.
    """

    nodes: np.ndarray
    assignment: np.ndarray
    iterations: int
    energies: np.ndarray
    converged: bool
    stop_reason: str
    energy: EnergyTerms
    data: np.ndarray
    weights: np.ndarray
    initial_nodes: np.ndarray
    elastic_map: ElasticMap
    solver: str
    constraints: tuple = ()
    constraint_residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hard_constraints: ConstraintSet | None = None
    timings: dict = field(default_factory=dict)
    multipliers: tuple = ()
    m_steps: list = field(default_factory=list)
    solver_switches: list = field(default_factory=list)
    acceleration: dict = field(default_factory=dict)
    keep_out: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        """N, the number of nodes of the map."""
        return self.nodes.shape[0]

    @property
    def max_constraint_error(self) -> float:
        """Largest via-point residual [data units], 0 without constraints."""
        return float(self.constraint_residuals.max()) if self.constraint_residuals.size else 0.0

    @property
    def max_constraint_violation(self) -> float:
        """Largest violation of any hard constraint (pins, balls, boxes, half-spaces, tubes) [data units]."""
        return self.hard_constraints.violation(self.nodes) if self.hard_constraints is not None else 0.0

    def __repr__(self) -> str:
        """One line: the map's size and how the fit ended (the arrays are attributes, not shown)."""
        energy = f"{self.energies[-1]:.6g}" if len(self.energies) else "nan"
        return (
            f"Reproduction(n_nodes={self.n_nodes}, dim={self.nodes.shape[1]}, data={self.data.shape[0]}, "
            f"iterations={self.iterations}, stop_reason={self.stop_reason!r}, energy={energy}, "
            f"solver={self.solver!r}, constraints={len(self.constraints)})"
        )


#: the initialisations that walk the rows of each demonstration in their (time) order
_TIME_ORDER_INITS = ("naive", "distance", "distance-interpolated", "douglas-peucker")


def _named(init: object) -> str | None:
    """A named initialisation method as its key ("Distance" and "distance" alike), None otherwise."""
    return init.strip().lower().replace("_", "-") if isinstance(init, str) else None


def _warn_if_unordered(positions: Sequence[np.ndarray]) -> None:
    """Warn when a demonstration's rows are not in time order (a point cloud,
    :func:`~elmap_cvx.core.demonstration.rows_look_unordered`): a time-order initialisation then starts EM
    from a tangle (use init="cloud")."""
    for k, X in enumerate(positions):
        if rows_look_unordered(X):
            warnings.warn(
                f"demonstration {k}: consecutive samples are far apart compared with the data's extent: "
                "the rows look unordered (a point cloud, not a time series); the initialisation walks "
                'them in row order, so EM starts from a tangle: use init="cloud"',
                UserWarning,
                stacklevel=3,
            )
            return


def _check_int(value: object, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value}")
    return int(value)


def fit(
    demos: Union[DemoLike, Sequence[DemoLike]],
    n_nodes: int | None = 100,
    lam: Union[float, np.ndarray] = 0.01,
    mu: Union[float, np.ndarray] = 0.001,
    init: Union[str, np.ndarray, Callable] = "distance",
    weights: Union[str, np.ndarray, Callable] = "curvature",
    constraints: Sequence[object] = (),
    solver: str = "auto",
    bending: str = "eq3",
    stop: str = "assignment",
    tol: float = 1e-9,
    max_iter: int = 1000,
    init_options: dict | None = None,
    solver_options: dict | None = None,
    callback: Callable | None = None,
    accelerate: bool = False,
    acceleration_options: dict | None = None,
    energy_tol: float = 1e-9,
    energy_window: int = 10,
    assignment: str = "nearest",
) -> Reproduction:
    """Fit an elastic map of ``n_nodes`` nodes to one or more demonstrations (Algorithm 1).

    EM on the energy U = U_approx + U_stretch + U_bend of eqs. (1)-(3): the E-step gives every data point
    to a node, the M-step moves the nodes to the minimiser of U for that assignment (subject to the hard
    ``constraints``); see the module docstring for the stopping rules.

    Parameters
    ----------
    demos : Demonstration, (T, d) array, or a sequence of them
        The demonstrations [data units]; different lengths are resampled to the longest
        (:mod:`elmap_cvx.core.demonstration`) and stacked into the data G (M = sum of T rows).
    n_nodes : int or None
        N, the number of nodes (2 <= N <= M); None with an (N, d) array ``init``, or with
        ``init="douglas-peucker"`` and ``init_options={"epsilon": tol}`` (the classic tolerance rule).
    lam : float or (N-1,) array
        Stretching stiffness lambda >= 0 of eq. (2), one value or one per edge.
    mu : float or (N-2,) array
        Bending stiffness mu >= 0 of eq. (3), one value or one per rib.
    init : str, (N, d) array or callable
        The initial map: "naive", "distance", "distance-interpolated", "douglas-peucker", "cloud" (for
        data without time order), an array, or a callable (G, N) -> (N, d); ``init_options`` for it.
    weights : str, (M,) array or callable
        The data weights w_j of eq. (1): "uniform", "curvature", "jerk", "jerk-published", an array over
        G or a callable applied per demonstration.
    constraints : sequence of constraint objects
        ViaPoint, Box, HalfSpace, Tube, KeepOut, CvxpyConstraint (:mod:`elmap_cvx.constraints`). Soft
        via-points are inserted as heavy data points; hard ones go to the M-step ``solver``; KeepOut
        regions by sequential convex programming (:mod:`elmap_cvx.core.keepout`).
    solver : str
        The M-step backend, a name from :func:`elmap_cvx.solvers.available`; "auto" takes the cheapest
        installed backend that enforces every hard constraint (:func:`elmap_cvx.solvers.choose`). Every
        answer is certified (:mod:`elmap_cvx.solvers.certified`).
    bending : {"eq3", "printed"}
        "eq3": S = mu D2^T D2 as eq. (3) is printed; "printed": the authors' code's mu / 4.
    stop : {"assignment", "movement", "energy"}
        The stopping rule ("assignment" is the published one; module docstring).
    tol : float
        The ``stop="movement"`` threshold on the largest node movement [data units].
    max_iter : int
        The most M-steps.
    init_options : dict, optional
        Keyword options of the initialisation (e.g. ``{"epsilon": tol}``, ``{"coarse": k, "seed": s}``).
    solver_options : dict, optional
        Keyword options of the M-step backend.
    callback : callable, optional
        Called after every M-step as ``callback(iteration, v, c, y_prev, nodes)``: cluster shares v (N,),
        weighted centres c (N, d) [data units], the nodes before and after (e.g. to record M-steps).
    accelerate : bool
        Safeguarded acceleration (:mod:`elmap_cvx.core.acceleration`); not with KeepOut constraints or an
        order-preserving ``assignment``. False (the default) is the published iteration bit for bit.
    acceleration_options : dict, optional
        ``method``: "squarem" (the default; ``max_step``, the largest |alpha|), "overrelax" (``growth``,
        ``max_step``) or "anderson" (``window``, ``regularisation``, ``restart_on_reject``). ``start``:
        "pins" (the default: with hard via-points and ``init="distance"`` the nodes start spread between
        the pinned nodes, :mod:`elmap_cvx.core.pinned_start`; a median of 32 -> 7.5 iterations on the
        hard-constrained LASA tasks) or "init" (the given start).
    energy_tol : float
        The ``stop="energy"`` rule's relative energy decrease.
    energy_window : int
        The ``stop="energy"`` rule's window [iterations].
    assignment : {"nearest", "monotone", "monotone-onto", "monotone-shared"}
        The E-step. "nearest": every point to its nearest node (the paper). The order-preserving kinds
        (:mod:`elmap_cvx.core.monotone`, exact by dynamic programming; keep several spread-out
        demonstrations from pulling on the nodes out of order): "monotone", each demonstration's points
        to non-decreasing node indices; "monotone-onto", also every node gets points of every
        demonstration; "monotone-shared", one non-decreasing assignment shared by all demonstrations
        (sample t of each to the same node).

    Returns
    -------
    Reproduction
        The fitted nodes (N, d) with the energies, assignment, stopping reason, constraint residuals,
        multipliers and timings.

    Raises
    ------
    ValueError
        A malformed argument (the message names it), or options that do not combine.
    InfeasibleConstraints
        Hard constraints that no map can meet (found before the first iteration).
    SolverNotFound, UnsupportedConstraint
        The named backend is not installed, or no installed backend enforces the constraints together.
    SolverError
        An M-step answer failed its certificate and could not be repaired.
    KeepOutError
        A keep-out region that cannot be avoided, or SCP that does not settle (with the closest iterate).

    Warns
    -----
    UserWarning
        The rows of a demonstration look unordered while a time-order ``init`` is used (try "cloud").
    """
    t_start = time.perf_counter()
    demo_list = common_length(as_demonstrations(demos))
    dim = demo_list[0].dim
    positions = [d.positions for d in demo_list]
    G = interleave(positions)
    M = G.shape[0]
    if stop not in STOP_RULES:
        raise ValueError(f"stop must be one of {STOP_RULES}, got {stop!r}")
    max_iter = _check_int(max_iter, "max_iter", 1)
    if isinstance(tol, (str, bytes)) or not np.isfinite(tol) or tol < 0:
        raise ValueError(f"tol must be a non-negative number, got {tol!r}")
    if isinstance(energy_tol, (str, bytes)) or not np.isfinite(energy_tol) or energy_tol < 0:
        raise ValueError(f"energy_tol must be a non-negative number, got {energy_tol!r}")
    energy_window = _check_int(energy_window, "energy_window", 1)
    if not isinstance(accelerate, (bool, np.bool_)):
        raise ValueError(f"accelerate must be True or False, got {accelerate!r}")
    acc_opts = _acc.options(acceleration_options)
    if acceleration_options and not accelerate:  # refused rather than ignored, as the CLI and task files do
        raise ValueError(
            f"acceleration_options: {dict(acceleration_options)!r} set up accelerate=True, which is off: pass "
            "accelerate=True, or leave acceleration_options out"
        )
    if n_nodes is not None:
        n_nodes = _check_int(n_nodes, "n_nodes", 2)
        if n_nodes > M:
            raise ValueError(f"n_nodes={n_nodes} exceeds the number of data points M={M}")
    try:
        w = data_weights(weights, demo_list)  # (Demonstrations: their positions are checked already)
    except ValueError as exc:  # name the argument of fit ("weights"), not of data_weights ("method")
        raise ValueError(f"weights: {str(exc).removeprefix('method: ').removeprefix('weights: ')}") from None
    if _named(init) in _TIME_ORDER_INITS:
        _warn_if_unordered(positions)
    try:
        # G is stacked from checked demonstrations: the initialisation need not check it again
        Y0 = np.asarray(_initial_nodes(init, G, n_nodes, dict(init_options or {})), dtype=float)
    except ValueError as exc:
        raise ValueError(f"init: {str(exc).removeprefix('method: ')}") from None
    n_nodes = Y0.shape[0]
    emap = ElasticMap.create(n_nodes, lam, mu, bending)

    constraints = constraint_tuple(constraints)
    hard_set = compile_constraints(constraints, n_nodes, dim)
    if accelerate and acc_opts["start"] == "pins" and hard_set.pins and _named(init) == "distance":
        from .pinned_start import pinned_start

        start = pinned_start(G, n_nodes, hard_set.pins)  # None: the pins are not in the data's order
        if start is not None:
            Y0 = start
    soft = [c for c in constraints if isinstance(c, ViaPoint) and c.soft]
    if soft:
        ins = insert_soft(soft, n_nodes, M, dim)
        Y0[ins.nodes] = ins.points
        G = np.vstack([G, ins.points])
        w = np.concatenate([w, ins.weights])
    # (no constraint objects: nothing to move the map into, and make_feasible would return a copy)
    Y0, initial_feasible = hard_set.make_feasible(Y0) if constraints else (Y0, True)
    b = float(np.sum(w))

    problem = solver_registry.MStepProblem(emap.stiffness_band(), dim, hard_set, dict(solver_options or {}))
    fallbacks: tuple = ()
    keep: KeepOutMStep | None = None
    m_solver: CertifiedMStep | KeepOutMStep
    if hard_set.keep_outs:  # keep-out regions: sequential convex programming (core/keepout.py)
        if accelerate:
            raise ValueError("KeepOut constraints do not combine with accelerate=True")
        m_solver = keep = KeepOutMStep(solver, problem, frame_of(G))
        Y0 = keep.initial_map(Y0)
    else:
        if solver == "auto":  # the cheapest backend that enforces the constraints; the others if it fails
            solver, *rest = solver_registry.candidates(problem)
            fallbacks = tuple(rest)
        m_solver = CertifiedMStep(
            solver, solver_registry.get(solver), problem, lambda: frame_of(G), fallbacks=fallbacks
        )
    if assignment != "nearest":
        from .monotone import KINDS, MonotoneAssignment

        if assignment not in KINDS:
            raise ValueError(f"assignment must be one of {('nearest',) + KINDS}, got {assignment!r}")
        if accelerate:
            raise ValueError(f"assignment={assignment!r} does not combine with accelerate=True")
        e_step: EStep = MonotoneAssignment(G, w, n_demos=len(demo_list), n_extra=len(soft), kind=assignment)
    else:
        e_step = nearest_nodes(G)
    timings = {
        "setup": time.perf_counter() - t_start,
        "solver_setup": m_solver.setup_seconds,
        "e_step": 0.0,
        "m_step": 0.0,
    }

    def timed_e_step(Y):
        t0 = time.perf_counter()
        out = e_step(Y)
        timings["e_step"] += time.perf_counter() - t0
        return out

    def approximation_energy(dist):
        """U_Y of eq. (1) from the E-step's exact nearest-node distances."""
        return float(np.dot(w, dist * dist) / b)

    def total_energy(Y, dist):
        return approximation_energy(dist) + emap.internal_energy(Y)

    wG = G * w[:, None] if _compiled() is None else None  # (only the NumPy cluster sums use it)
    Y = Y0.copy()
    labels, dist = timed_e_step(Y)  # the assignment: node index of every data row
    # an initial map that breaks the hard constraints has no energy in the constrained problem
    energies = [total_energy(Y, dist) if initial_feasible else np.nan]
    key = labels.tobytes()  # the E-step's assignments share one dtype and length: equal bytes = equal arrays
    seen = {key}
    stop_reason, iterations = "max_iter", 0
    acc_stats = {}
    if accelerate:
        origin = (w @ G) / b
        const = float(np.dot(w, np.sum((G - origin) ** 2, axis=1)))

        m_step_calls = [0]

        def m_step(a: np.ndarray, Y_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            t0 = time.perf_counter()
            V, C = cluster_sums(G, w, a, n_nodes, wG)
            Y_new = m_solver.solve(V / b, C / b, Y_prev)  # certified
            timings["m_step"] += time.perf_counter() - t0
            m_step_calls[0] += 1
            if callback is not None:
                callback(m_step_calls[0], V / b, C / b, Y_prev, Y_new)
            return Y_new, V, C

        e_step_plain: list[EStep] = []  # made on first use (SQUAREM never uses it)

        def timed_e_step_plain(Y):
            t0 = time.perf_counter()
            if not e_step_plain:
                e_step_plain.append(nearest_nodes(G))
            out = e_step_plain[0](Y)
            timings["e_step"] += time.perf_counter() - t0
            return out

        Y, labels, dist, energies, iterations, stop_reason, stats = _acc.accelerated_em(
            Y,
            labels,
            dist,
            energies[0],
            m_step=m_step,
            e_step=timed_e_step,
            e_step_plain=timed_e_step_plain,
            total_energy=total_energy,
            bound=lambda Yp, V, C: _acc.assigned_energy(Yp, V, C, const, origin, b, emap.internal_energy),
            project=hard_set.make_feasible,
            stop=stop,
            tol=tol,
            energy_tol=energy_tol,
            energy_window=energy_window,
            max_iter=max_iter,
            opts=acc_opts,
        )
        acc_stats = stats.as_dict()
    while not accelerate and iterations < max_iter:
        t0 = time.perf_counter()
        V, C = cluster_sums(G, w, labels, n_nodes, wG)
        Y_new = m_solver.solve(V / b, C / b, Y)  # certified: a wrong answer raises SolverError
        timings["m_step"] += time.perf_counter() - t0
        if callback is not None:
            callback(iterations + 1, V / b, C / b, Y, Y_new)
        iterations += 1
        moved = float(np.sqrt(np.max(np.sum((Y_new - Y) ** 2, axis=1)))) if stop == "movement" else None
        settled = keep.settled(Y, Y_new) if keep is not None else True
        Y = Y_new
        new_labels, dist = timed_e_step(Y)
        energies.append(total_energy(Y, dist))
        new_key = new_labels.tobytes()
        if settled and new_key == key:
            # a fixed point: the next M-step would return the same nodes, whatever the rule
            stop_reason = "assignment"
            break
        labels, key = new_labels, new_key
        # with keep-outs a repeated assignment is no cycle (the planes move): a fresh set skips that rule
        reason = _acc.later_stop(
            stop,
            moved,
            tol,
            energies,
            energy_tol,
            energy_window,
            new_labels,
            set() if keep is not None else seen,
            key=new_key,
        )
        if reason is not None:
            stop_reason = reason
            break
    if keep is not None and stop_reason == "max_iter":
        raise KeepOutError(
            f"keep-out: EM did not settle within max_iter={max_iter} M-steps (the map still "
            "slides along a region); .nodes holds the last feasible iterate",
            Y,
            iterations,
            energies[-1],
        )

    timings["total"] = time.perf_counter() - t_start
    return Reproduction(
        nodes=Y,
        assignment=labels,
        iterations=iterations,
        energies=np.array(energies),
        converged=stop_reason in STOP_RULES,
        stop_reason=stop_reason,
        # assignment is the nearest-node one of Y, so its distances are the last E-step's
        energy=EnergyTerms(approximation_energy(dist), emap.stretching_energy(Y), emap.bending_energy(Y)),
        data=G,
        weights=w,
        initial_nodes=Y0,
        elastic_map=emap,
        solver=m_solver.name,
        constraints=constraints,
        constraint_residuals=via_point_residuals(Y, constraints),
        hard_constraints=hard_set,
        timings=timings,
        multipliers=m_solver.multipliers(constraints),
        m_steps=m_solver.diagnostics,
        solver_switches=m_solver.switches,
        acceleration=acc_stats,
        keep_out=keep.report(Y) if keep is not None else {},
    )
