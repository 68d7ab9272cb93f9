"""Elastic maps behind the baselines' interface: ``baselines.make("elmap").fit(demos).reproduce(goal=g)``.

:class:`ElasticMapModel` learns a map with :func:`elmap_cvx.fit` (Algorithm 1) and reproduces it under
new conditions by fitting again, with the conditions as **hard** constraints solved by the certified
M-step: ``start`` on node 0, ``goal`` on node N-1, each via-point ``(s, p)`` on the node at phase s,
plus any ``constraints`` given to the model or to :meth:`~ElasticMapModel.reproduce` (boxes,
half-spaces, tubes, ...). The start and goal are met exactly (they are copied into the pinned nodes).

Re-planning (``warm_start="retarget"``, the default; ``True`` means the same). EM starts from the
learned map moved onto the new end points by :func:`retarget_map`, not from the learned map with only
its end nodes moved: at the fixed point of a re-plan the nodes near a moved end run on a straight line
to it, about one map edge apart, and the rest of the map slides back along the data; EM from the
learned map builds that line one node per iteration or so (a median of 20 EM iterations over the 26
LASA shapes for a goal moved by 10 % of the shape's extent, up to 49), from the retargeted map in a
median of 4, to a lower energy on all 26 (``benchmarks/results_replanning.md``). Both are fixed points
of EM, possibly different local optima: on the three UR5e pushing demonstrations (lambda 0.01, mu 0.1)
with the start moved by 10 % the retargeted re-plan ends 8-9 % higher in energy (36 iterations against
158); ``warm_start="learned"`` is the previous re-plan, EM from the learned nodes. The data weights of
the learned fit are reused. With ``warm_start=False`` every reproduction is a fit from the
initialisation ``init``, as the paper fits a constrained map (slower, independent of the learned map).

:meth:`~ElasticMapModel.reproduce_map` returns the map itself (a :class:`~elmap_cvx.core.em.Reproduction`:
N nodes, energies, constraint residuals); :meth:`~ElasticMapModel.reproduce` samples it like the other
baselines.

Time. A map has nodes, not times. Each node gets the phase of the demonstration samples it fitted:
the mean normalised time s = t / (T - 1) of the data points assigned to it (its cluster K_i), made
non-decreasing along the map, with the end nodes at s = 0 and 1 and nodes of empty clusters
interpolated; where the map goes back in time (a run of equal phases, e.g. a map of several
demonstrations hopping between them) the run's nodes are spread by arc length up to the next phase,
so the phase-to-position curve passes every node of the map (before, the samples cut across such
runs at any number of samples: on the 26 LASA shapes with 7 demonstrations, nodes up to 12.9 % of the
shape's extent off them; now 3.5 % at 1000 samples, a run crossed in little time being undersampled,
and 0.4 % at 20000). Reproductions are sampled at ``n`` phases s = linspace(0, 1, n), as for the other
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
from ..core.em import Reproduction, fit
from .base import Baseline, ViaPointLike, check_float, check_int, single_threaded_blas

__all__ = ["ElasticMapModel", "RETARGET_SPACING", "node_phases", "retarget_map", "sample_at_phases"]

#: spacing of the nodes :func:`retarget_map` puts on the segment to a moved end, in mean edge lengths of
#: the learned map
RETARGET_SPACING = 1.25


def node_phases(
    assignment: np.ndarray, n_nodes: int, n_demos: int, n_samples: int, nodes: np.ndarray | None = None
) -> np.ndarray:
    """Phase s_i in [0, 1] of each node: the mean normalised time of the demonstration samples assigned
    to it (rows r < n_demos * n_samples of the interleaved G have time index r // n_demos), made
    non-decreasing, the ends at 0 and 1, empty clusters interpolated over the node index. With ``nodes``,
    every run of equal phases (where the map goes back in time, e.g. hopping between demonstrations) is
    spread by arc length up to the next phase (:func:`_spread_flat_runs`), so the phases strictly increase
    and sampling over them passes every node; interpolating over a flat run jumped from its first node
    to the one after it.

    Parameters
    ----------
    assignment : (M',) ndarray of int
        The node index of each row of G (soft via-points' rows after the M data rows are ignored).
    n_nodes : int
        Number of nodes N.
    n_demos : int
        Number of demonstrations m.
    n_samples : int
        Samples per demonstration T.
    nodes : (N, d) ndarray, optional
        The map [data units], for spreading the flat runs by arc length.

    Returns
    -------
    (N,) ndarray
        The phases s_i.
    """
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
    return phase if nodes is None else _spread_flat_runs(phase, np.asarray(nodes, dtype=float))


def _spread_flat_runs(phase: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Each run i..j of equal phases, with the node after it (the node before it for a run that ends the
    map), on phases linear in arc length from the run's phase to that node's. Coincident nodes keep one
    phase (skipping them moves nothing)."""
    phase = phase.copy()
    seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    N, i = phase.size, 0
    while i < N - 1:
        j = i
        while j + 1 < N and phase[j + 1] == phase[i]:
            j += 1
        if j > i:
            a, b = (i, j + 1) if j < N - 1 else (i - 1, j)
            arc = np.concatenate([[0.0], np.cumsum(seg[a:b])])
            if arc[-1] > 0.0:
                phase[a : b + 1] = phase[a] + (phase[b] - phase[a]) * arc / arc[-1]
        i = j + 1
    return phase


def sample_at_phases(nodes: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    """Positions (n, d) at s = linspace(0, 1, n) by linear interpolation of the nodes over their phases;
    the first and last samples are the end nodes exactly (a pinned start or goal stays exact).

    Parameters
    ----------
    nodes : (N, d) ndarray
        The map [data units].
    phases : (N,) ndarray
        The nodes' phases, non-decreasing from 0 to 1 (:func:`node_phases`).
    n : int
        Number of samples.
    """
    s = np.linspace(0.0, 1.0, n)
    out = np.column_stack([np.interp(s, phases, nodes[:, k]) for k in range(nodes.shape[1])])
    out[0], out[-1] = nodes[0], nodes[-1]
    return out


def _segment_nodes(n_moved: int, distance: float, edge: float, limit: int) -> int:
    """How many nodes go on the segment to a moved end: round(distance / (RETARGET_SPACING edge)), at most
    ``limit``."""
    if distance <= 0.0 or edge <= 0.0:
        return 0
    return min(int(round(distance / (RETARGET_SPACING * edge))), limit, n_moved)


def retarget_map(nodes: np.ndarray, start: np.ndarray | None = None, goal: np.ndarray | None = None) -> np.ndarray:
    """The learned map moved onto a new start and/or goal: the initial map of a re-plan.

    With N nodes y_0..y_{N-1} and mean edge length h, a moved goal g gets k_g = round(|g - y_{N-1}| /
    (1.25 h)) nodes equally spaced on the segment from y_{N-1} to g (the last one at g), a moved start
    likewise k_s nodes on the segment from the start to y_0 (the first one at the start), each at most
    N // 4; the learned map, resampled at equal steps of the node index (so its spacing along the curve is
    kept), fills the N - k_s - k_g nodes in between. Without a start or goal the map is returned as a copy.

    The spacing 1.25 h: moving k nodes off the data onto a segment of length L costs
    lambda L^2 / k in stretching (eq. 2) and frees them from the data; with equal edges everywhere (the
    stretching energy alone) k = L / h, and the approximation term (eq. 1) favours fewer nodes off the
    data. Over the 26 LASA shapes with the goal moved by 2-30 % of the extent in three directions (390
    cases), the k whose initial map has the least energy (k = 0..40) was within one of this rule in 368,
    at most three off; the rule's initial map had at most 2.9 % more energy than that k's (median 0).

    Parameters
    ----------
    nodes : (N, d) ndarray
        The learned map [data units].
    start, goal : (d,) ndarray, optional
        The new end points [data units].

    Returns
    -------
    (N, d) ndarray
        A new map with node 0 at ``start`` and node N-1 at ``goal`` where given.
    """
    Y = np.array(nodes, dtype=float, copy=True)
    N = Y.shape[0]
    if N < 2 or (start is None and goal is None):
        return Y
    edge = float(np.mean(np.linalg.norm(np.diff(Y, axis=0), axis=1)))
    limit = N // 4
    k_s = 0 if start is None else _segment_nodes(N, float(np.linalg.norm(Y[0] - start)), edge, limit)
    k_g = 0 if goal is None else _segment_nodes(N, float(np.linalg.norm(goal - Y[-1])), edge, limit)
    u = np.linspace(0.0, N - 1.0, N - k_s - k_g)  # the learned map at equal steps of the node index
    i = np.minimum(u.astype(int), N - 2)
    f = (u - i)[:, None]
    parts = [(1.0 - f) * Y[i] + f * Y[i + 1]]
    if k_s:
        parts.insert(0, start + (np.arange(k_s) / k_s)[:, None] * (Y[0] - start))
    if k_g:
        parts.append(Y[-1] + (np.arange(1, k_g + 1) / k_g)[:, None] * (goal - Y[-1]))
    out = np.vstack(parts)
    if start is not None:
        out[0] = start
    if goal is not None:
        out[-1] = goal
    return out


class ElasticMapModel(Baseline):
    """An elastic map (Hertel et al., IROS 2022) as a learning-from-demonstration model.

    Parameters
    ----------
    n_nodes : int
        Number of nodes N (at most the number of demonstrated samples; fewer are used if there are fewer).
    lam : float
        Stretching stiffness lambda >= 0 (eq. 2).
    mu : float
        Bending stiffness mu >= 0 (eq. 3).
    init : str
        Initial map, as :func:`elmap_cvx.fit`.
    weights : str
        Data weights, as :func:`elmap_cvx.fit`.
    solver : str
        M-step backend ("auto" picks an installed one that enforces the constraints).
    constraints : sequence of constraint objects
        Hard constraints kept in every reproduction (:mod:`elmap_cvx.constraints`).
    warm_start : bool or str
        Re-plan from the retargeted learned map (``"retarget"`` or True, the default, see
        :func:`retarget_map`), from the learned nodes (``"learned"``), or fit every reproduction from
        ``init`` (False); see the module docstring.

    Raises
    ------
    ValueError
        If ``n_nodes`` is not an integer >= 2, ``lam`` or ``mu`` is negative or not finite, or
        ``warm_start`` is none of the above.

    Attributes
    ----------
    reproduction_ : Reproduction
        The :class:`~elmap_cvx.core.em.Reproduction` of the learned map (after :meth:`fit`).
    nodes_ : (N, d) ndarray
        The learned nodes [data units].
    phases_ : (N,) ndarray
        The nodes' phases s in [0, 1].
    last_reproduction_ : Reproduction
        The re-planned map of the last conditioned reproduction.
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
        warm_start: bool | str = "retarget",
    ) -> None:
        self.n_nodes = check_int(n_nodes, "n_nodes", 2)
        self.lam = check_float(lam, "lam", nonnegative=True)
        self.mu = check_float(mu, "mu", nonnegative=True)
        if isinstance(warm_start, (bool, np.bool_)):
            warm_start = "retarget" if warm_start else False
        elif not isinstance(warm_start, str) or warm_start not in ("retarget", "learned"):
            raise ValueError(f"warm_start must be 'retarget' (or True), 'learned' or False, got {warm_start!r}")
        self.init, self.weights, self.solver = init, weights, solver
        self.constraints = tuple(constraints)
        self.warm_start: str | bool = warm_start
        self._params = dict(
            n_nodes=self.n_nodes,
            lam=self.lam,
            mu=self.mu,
            init=init,
            weights=weights,
            solver=solver,
            constraints=self.constraints,
            warm_start=self.warm_start,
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
        # the data weights as computed (soft via-points' rows come after the M data rows): a re-plan reuses them
        self._data_weights = self.reproduction_.weights[: len(demos) * demos[0].n_samples].copy()

    def _phases(self, rep: Reproduction) -> np.ndarray:
        return node_phases(rep.assignment, rep.n_nodes, len(self.demos_), self.demos_[0].n_samples, rep.nodes)

    def reproduce(
        self,
        n_samples: int | None = None,
        start: object = None,
        goal: object = None,
        via_points: Sequence[ViaPointLike] = (),
        constraints: Sequence[object] = (),
    ) -> np.ndarray:
        """The map under new conditions (module docstring), sampled at ``n_samples`` phases.

        Parameters
        ----------
        n_samples : int, optional
            Number of positions n (default T, the demonstrations' length).
        start, goal : (d,) array_like, optional
            New first and last positions [data units], hard constraints on nodes 0 and N-1.
        via_points : sequence of (float, (d,) array_like)
            (phase s in [0, 1], position) pairs, hard constraints on the node at phase s.
        constraints : sequence of constraint objects
            Extra hard constraints for this reproduction only (:mod:`elmap_cvx.constraints`).

        Returns
        -------
        (n, d) ndarray
            The reproduction at phases s = linspace(0, 1, n) [data units].
        """
        self._extra = tuple(constraints)
        try:
            return super().reproduce(n_samples, start, goal, via_points)
        finally:
            self._extra = ()

    def reproduce_map(
        self,
        start: object = None,
        goal: object = None,
        via_points: Sequence[ViaPointLike] = (),
        constraints: Sequence[object] = (),
    ) -> Reproduction:
        """The map itself under new conditions (those of :meth:`reproduce`): its N nodes, not samples.

        Parameters
        ----------
        start, goal : (d,) array_like, optional
            New first and last positions [data units], hard constraints on nodes 0 and N-1.
        via_points : sequence of (float, (d,) array_like)
            (phase s in [0, 1], position) pairs, hard constraints on the node at phase s.
        constraints : sequence of constraint objects
            Extra hard constraints for this re-plan only (:mod:`elmap_cvx.constraints`).

        Returns
        -------
        Reproduction
            The learned map's (``reproduction_``) without conditions, else the re-planned map's
            (also kept as ``last_reproduction_``): ``.nodes`` (N, d) [data units], energies, residuals.
        """
        _, start_v, goal_v, vias = self._check_conditions(None, start, goal, via_points)
        with single_threaded_blas():
            return self._map(start_v, goal_v, vias, tuple(constraints))

    def _map(
        self,
        start: np.ndarray | None,
        goal: np.ndarray | None,
        via_points: list[tuple[float, np.ndarray]],
        extra: tuple,
    ) -> Reproduction:
        conditions = list(extra)
        if start is not None:
            conditions.append(ViaPoint(start, node=0))
        if goal is not None:
            conditions.append(ViaPoint(goal, node=-1))
        conditions += [ViaPoint(p, phase=float(s)) for s, p in via_points]
        if not conditions:
            return self.reproduction_
        init: str | np.ndarray = self.init
        n_nodes: int | None = self.reproduction_.n_nodes
        weights: str | np.ndarray = self.weights
        if self.warm_start == "retarget":
            init, n_nodes, weights = retarget_map(self.nodes_, start, goal), None, self._data_weights
        elif self.warm_start == "learned":
            init, n_nodes, weights = self.nodes_, None, self._data_weights
        rep = fit(
            self.demos_,
            n_nodes=n_nodes,
            lam=self.lam,
            mu=self.mu,
            init=init,
            weights=weights,
            constraints=list(self.constraints) + conditions,
            solver=self.solver,
        )
        self.last_reproduction_ = rep
        return rep

    def _reproduce(
        self,
        n_samples: int,
        start: np.ndarray | None,
        goal: np.ndarray | None,
        via_points: list[tuple[float, np.ndarray]],
    ) -> np.ndarray:
        rep = self._map(start, goal, via_points, getattr(self, "_extra", ()))
        if rep is self.reproduction_:
            return sample_at_phases(self.nodes_, self.phases_, n_samples)
        return sample_at_phases(rep.nodes, self._phases(rep), n_samples)
