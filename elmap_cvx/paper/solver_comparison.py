"""The constrained LASA workload shared by the solver comparison and the constrained benchmark.

For a LASA shape (first demonstration, M = 1000, mm): hard via-points at the start (node 0), the middle
(phase 0.5, the demonstration's middle sample) and the end (node N-1), and a workspace box around the
demonstration (10 % margin) with one side pushed 15 % of the extent into it, on the side where the
via-points allow the deepest cut, so that the box is active and all constraints are feasible.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core import compiled
from .. import datasets
from ..constraints import Box, ViaPoint, compile_constraints
from ..core.em import Reproduction, fit

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
CUT = 0.15


@dataclass
class Task:
    """One LASA shape with its hard via-points and box for the solver comparison.

    Attributes
    ----------
    shape : str
        The LASA shape.
    demo : (T, 2) ndarray
        Its demonstration [mm].
    via_points : list of ViaPoint
        The hard via-points.
    box : Box
        The box.
    """

    shape: str
    demo: np.ndarray
    via_points: list
    box: Box

    @property
    def hard(self) -> list:
        """The hard constraints: the via-points, then the box."""
        return [*self.via_points, self.box]

    def soft(self) -> list:
        """The paper's way: the same via-points as heavy data points; the box cannot be expressed."""
        return [ViaPoint(v.position, node=v.node, phase=v.phase, soft=True) for v in self.via_points]


def lasa_task(shape: str) -> Task:
    """The constrained task for one LASA shape (see the module docstring).

    Parameters
    ----------
    shape : str
        The LASA shape.
    """
    X = datasets.lasa(shape)[0].positions
    vias = [ViaPoint(X[0], node=0), ViaPoint(X[len(X) // 2], phase=0.5), ViaPoint(X[-1], node=-1)]
    lo, hi = X.min(axis=0), X.max(axis=0)
    extent = hi - lo
    lower, upper = lo - 0.1 * extent, hi + 0.1 * extent
    pts = np.array([v.position for v in vias])
    best = None  # (cut depth, coordinate, side)
    for k in range(X.shape[1]):
        upper_cut = max(hi[k] - CUT * extent[k], pts[:, k].max())  # new upper bound
        lower_cut = min(lo[k] + CUT * extent[k], pts[:, k].min())  # new lower bound
        for depth, side, bound in ((hi[k] - upper_cut, "upper", upper_cut), (lower_cut - lo[k], "lower", lower_cut)):
            if best is None or depth > best[0]:
                best = (depth, k, side, bound)
    if best is None:
        raise ValueError("the demonstration has no coordinate to cut a box into")
    _, k, side, bound = best
    (upper if side == "upper" else lower)[k] = bound
    return Task(shape, X, vias, Box(lower, upper))


@dataclass
class Run:
    """One fit of one task with one backend.

    Attributes
    ----------
    solver, shape : str
        The backend and the LASA shape.
    rep : Reproduction
        The fit.
    seconds : float
        Its wall time [s].
    violation : float
        Its largest violation of the task's hard constraints.
    """

    solver: str
    shape: str
    rep: Reproduction
    seconds: float
    violation: float

    @property
    def ms_per_m_step(self) -> float:
        """Mean M-step time of the fit [ms]."""
        return 1e3 * self.rep.timings["m_step"] / max(self.rep.iterations, 1)


def run(task: Task, solver: str, constrained: bool = True, soft: bool = False, **options) -> Run:
    """Fit ``task`` with ``solver`` (hard constraints, soft via-points or none) and measure it.

    Parameters
    ----------
    task : Task
        The shape and its constraints.
    solver : str
        The M-step solver.
    constrained : bool
        Fit with the constraints (else none).
    soft : bool
        Soft via-points instead of the hard constraints.
    **options
        :func:`elmap_cvx.fit` settings over :data:`SETTINGS`.

    Returns
    -------
    Run
        The fit, its time [s] and its largest violation of the hard constraints.
    """
    cons = task.soft() if soft else (task.hard if constrained else [])
    compiled.warm_up()  # no timed fit loads the compiled kernels
    t0 = time.perf_counter()
    rep = fit(task.demo, constraints=cons, solver=solver, **{**SETTINGS, **options})
    seconds = time.perf_counter() - t0
    hard = compile_constraints(task.hard, rep.n_nodes, task.demo.shape[1])
    return Run(solver, task.shape, rep, seconds, hard.violation(rep.nodes))
