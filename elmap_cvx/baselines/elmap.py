"""Elastic maps behind the baselines' interface: ``baselines.make("elmap").fit(demos).reproduce(goal=g)``.

:class:`ElasticMapModel` learns a map with :func:`elmap_cvx.fit` (Algorithm 1) and reproduces it under
new conditions by fitting again from the learned map (warm start: the learned nodes are the initial
map), with the conditions as **hard** constraints solved by the certified M-step: ``start`` on node 0,
``goal`` on node N-1, each via-point ``(s, p)`` on the node at phase s, plus any ``constraints`` given
to the model or to :meth:`reproduce` (boxes, half-spaces, tubes, ...). The start and goal are met
exactly (to rounding).

Time. A map has nodes, not times. Each node gets the phase of the demonstration samples it fitted:
the mean normalised time s = t / (T - 1) of the data points assigned to it (its cluster K_i), made
non-decreasing along the map, with the end nodes at s = 0 and 1 and nodes of empty clusters
interpolated. Reproductions are sampled at ``n`` phases s = linspace(0, 1, n), as for the other
baselines, by linear interpolation of the nodes over their phases (so a demonstration that slows
down or rests is reproduced with the same timing), and
:meth:`~elmap_cvx.baselines.base.Baseline.reproduction_times` spreads the demonstrations' mean
duration over s. ``n_samples=None`` gives the demonstrations' common length T.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..constraints import ViaPoint
from ..core.demonstration import Demonstration
from ..core.em import fit
from .base import Baseline, ViaPointLike, check_float, check_int

__all__ = ["ElasticMapModel", "node_phases", "sample_at_phases"]


def node_phases(assignment: np.ndarray, n_nodes: int, n_demos: int, n_samples: int) -> np.ndarray:
    """Phase s_i in [0, 1] of each node: the mean normalised time of the demonstration samples assigned
    to it (rows r < n_demos * n_samples of the interleaved G have time index r // n_demos), made
    non-decreasing, the ends at 0 and 1, empty clusters interpolated over the node index."""
    rows = np.arange(n_demos * n_samples)
    s = (rows // n_demos) / max(n_samples - 1, 1)
    a = np.asarray(assignment)[rows]
    count = np.bincount(a, minlength=n_nodes)
    total = np.bincount(a, weights=s, minlength=n_nodes)
    have = count > 0
    idx = np.arange(n_nodes)
    phase = np.interp(idx, idx[have], total[have] / count[have]) if have.any() else idx / max(n_nodes - 1, 1)
    phase = np.maximum.accumulate(np.clip(phase, 0.0, 1.0))
    phase[0], phase[-1] = 0.0, 1.0
    return phase


def sample_at_phases(nodes: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    """Positions (n, d) at s = linspace(0, 1, n) by linear interpolation of the nodes over their phases;
    the first and last samples are the end nodes exactly (a pinned start or goal stays exact)."""
    s = np.linspace(0.0, 1.0, n)
    out = np.column_stack([np.interp(s, phases, nodes[:, k]) for k in range(nodes.shape[1])])
    out[0], out[-1] = nodes[0], nodes[-1]
    return out


class ElasticMapModel(Baseline):
    """An elastic map (Hertel et al., IROS 2022) as a learning-from-demonstration model.

    Parameters: ``n_nodes`` N, ``lam`` and ``mu`` (stretching and bending stiffness), ``init`` and
    ``weights`` (as :func:`elmap_cvx.fit`), ``solver`` (M-step backend, "auto" by default) and
    ``constraints``: hard constraints kept in every reproduction. After :meth:`fit`:
    ``reproduction_`` (the :class:`~elmap_cvx.core.em.Reproduction` of the learned map), ``nodes_``
    (N, d) and ``phases_`` (N,).
    """

    name = "elmap"
    supports_start = True
    supports_goal = True
    supports_via_points = True

    def __init__(
        self,
        n_nodes: int = 100,
        lam: float = 0.01,
        mu: float = 0.001,
        init: str = "distance",
        weights: str = "curvature",
        solver: str = "auto",
        constraints: Sequence[object] = (),
    ) -> None:
        self.n_nodes = check_int(n_nodes, "n_nodes", 2)
        self.lam = check_float(lam, "lam", nonnegative=True)
        self.mu = check_float(mu, "mu", nonnegative=True)
        self.init, self.weights, self.solver = init, weights, solver
        self.constraints = tuple(constraints)
        self._params = dict(
            n_nodes=self.n_nodes,
            lam=self.lam,
            mu=self.mu,
            init=init,
            weights=weights,
            solver=solver,
            constraints=self.constraints,
        )

    def _fit(self, demos: list[Demonstration]) -> None:
        n_nodes = min(self.n_nodes, len(demos) * demos[0].n_samples)
        self.reproduction_ = fit(
            demos,
            n_nodes=n_nodes,
            lam=self.lam,
            mu=self.mu,
            init=self.init,
            weights=self.weights,
            constraints=list(self.constraints),
            solver=self.solver,
        )
        self.nodes_ = self.reproduction_.nodes.copy()
        self.phases_ = self._phases(self.reproduction_)

    def _phases(self, rep) -> np.ndarray:
        return node_phases(rep.assignment, rep.n_nodes, len(self.demos_), self.demos_[0].n_samples)

    def reproduce(
        self,
        n_samples: int | None = None,
        start: object = None,
        goal: object = None,
        via_points: Sequence[ViaPointLike] = (),
        constraints: Sequence[object] = (),
    ) -> np.ndarray:
        """The map under new conditions (module docstring), sampled at ``n_samples`` phases (n, d)
        [data units]; ``constraints``: extra hard constraints for this reproduction only."""
        self._extra = tuple(constraints)
        try:
            return super().reproduce(n_samples, start, goal, via_points)
        finally:
            self._extra = ()

    def _reproduce(
        self,
        n_samples: int,
        start: np.ndarray | None,
        goal: np.ndarray | None,
        via_points: list[tuple[float, np.ndarray]],
    ) -> np.ndarray:
        conditions = list(getattr(self, "_extra", ()))
        if start is not None:
            conditions.append(ViaPoint(start, node=0))
        if goal is not None:
            conditions.append(ViaPoint(goal, node=-1))
        conditions += [ViaPoint(p, phase=float(s)) for s, p in via_points]
        if not conditions:
            return sample_at_phases(self.nodes_, self.phases_, n_samples)
        rep = fit(
            self.demos_,
            n_nodes=None,
            lam=self.lam,
            mu=self.mu,
            init=self.nodes_,
            weights=self.weights,
            constraints=list(self.constraints) + conditions,
            solver=self.solver,
        )
        self.last_reproduction_ = rep
        return sample_at_phases(rep.nodes, self._phases(rep), n_samples)
