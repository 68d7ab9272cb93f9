"""Tables II and III of the paper and the data of its Figs. 10-12: elastic maps against other LfD methods.

Table II (Sec. V-E, Fig. 10): one 2-D writing demonstration reproduced by an elastic map and by a DMP
(Pastor et al. 2009, 20 basis functions), once unconstrained and once constrained. Table III (Fig. 12):
three pushing demonstrations on a UR5e reproduced by an elastic map (from all three), GMM/GMR, CorrDMP
and ProMP. Figs. 10-11 (the DMP and elastic-map tunings on the ``box`` drawing) are in
:mod:`~elmap_cvx.paper.box_tunings`.

Metrics (as for Table I, :mod:`elmap_cvx.metrics`): discrete Fréchet distance between the demonstration
and the reproduction, angular dissimilarity, and total jerk of the reproduction (the 2022 code's stencil,
about 8 x path length). Every method is a :func:`elmap_cvx.baselines.make` model, the elastic map included
(``make("elmap")``). Every reproduction is compared as ``n_nodes`` points. The map's are its N nodes
(:func:`map_curve`),
spread along the path (distance-based initialisation spaces them evenly by arc length). The baselines
are time-indexed, so ``sampling="time"`` (the default) takes them at N instants equally spaced in time --
their natural output, and what reproduces the published Table III pattern (see below).
``sampling="arclength"`` integrates/evaluates them at the demonstration's T time steps and resamples the
result to N points uniformly in arc length, as the map's nodes are spread. The discrete Fréchet distance
and the angular dissimilarity depend on this choice: time sampling puts many points where the motion is
slow (the UR5e demonstrations dwell for much of their duration, and the direction of the tiny segments
there is dominated by noise, which raises the angular dissimilarity) and few where it is fast (which
raises the discrete Fréchet distance to a dense demonstration by up to half the largest gap).

Normalisation (only the published numbers exist for Tables II and III, see paper_facts.md):

* Table II: every metric row is divided by its maximum over **all four** cells (both scenarios). Of the two
  obvious rules this is the one that matches the published pattern: each row holds exactly one 1.00, and no 1.00 in the
  unconstrained half (per-scenario maxima would give a 1.00 in every scenario). ``scope="scenario"``
  gives the per-scenario variant.
* Table III: each metric is computed for every (method, demonstration) pair, divided by its maximum over
  all 4 x 3 pairs and then averaged over the three demonstrations -- the Table I rule (divide by the global
  maximum, then average over the instances). It reproduces the published pattern: the jerk row (which
  does not depend on the demonstration) has a 1.00, the Fréchet and angular rows need not.
  ``normalisation="row-max"`` (average over the demonstrations first, then divide by the row maximum)
  forces a 1.00 into every row.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from tqdm import tqdm

from .. import baselines, datasets, metrics
from ..core import compiled
from ..constraints import ViaPoint
from ..core.demonstration import Demonstration
from ..core.em import Reproduction
from ..core.keypoints import via_points_at_positions

METRICS = ("frechet", "angular", "jerk")
METRIC_LABELS = {"frechet": "Fréchet", "angular": "Angular", "jerk": "Jerk"}

#: Table II columns: (scenario, method)
TABLE2_COLUMNS = (
    ("unconstrained", "elastic map"),
    ("unconstrained", "dmp"),
    ("constrained", "elastic map"),
    ("constrained", "dmp"),
)
#: Table II as printed (rows Fréchet / angular / jerk, columns as TABLE2_COLUMNS)
PUBLISHED_TABLE2 = np.array([[0.15, 0.46, 0.72, 1.00], [0.03, 0.20, 1.00, 0.56], [0.95, 0.97, 0.88, 1.00]])

#: Table III columns
TABLE3_METHODS = ("elastic map", "gmr", "corrdmp", "promp")
TABLE3_LABELS = {"elastic map": "Elastic Maps", "gmr": "GMM/GMR", "corrdmp": "CorrDMP", "promp": "ProMP"}
#: Table III as printed (rows Fréchet / angular / jerk, columns as TABLE3_METHODS)
PUBLISHED_TABLE3 = np.array([[0.85, 0.47, 0.47, 0.47], [0.60, 0.94, 0.86, 0.92], [1.00, 0.87, 0.85, 0.86]])

#: elastic-map settings of Table II (the paper does not state them): Table I's lambda, mu
TABLE2_ELMAP = dict(n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
#: the DMP of Table II: Pastor et al. 2009, 20 basis functions, the authors' usual K = 50, D = K / 4
TABLE2_DMP = dict(n_weights_per_dim=20, K=50.0, D=None)
#: the two DMP formulations: the paper's (our implementation of the authors' DMP) and movement_primitives'
DMP_METHODS = ("pastor-dmp", "dmp")
DMP_LABELS = {"pastor-dmp": "DMP (paper: Pastor 2009, LWR)", "dmp": "DMP (movement_primitives)"}
#: elastic-map settings of Table III: the paper's setting for pushing skills (RAIL, Sec. V-D)
TABLE3_ELMAP = dict(n_nodes=100, lam=0.01, mu=0.1, init="distance", weights="curvature")


# --------------------------------------------------------------------------------------------------
# metrics and normalisation
# --------------------------------------------------------------------------------------------------


def score(demo: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """(Fréchet, angular dissimilarity, total jerk) of ``curve`` against ``demo`` (raw, data units)."""
    return np.array(
        [
            metrics.frechet(demo, curve),
            metrics.angular_dissimilarity(demo, curve),
            metrics.total_jerk(curve, stencil="published"),
        ]
    )


SAMPLINGS = ("native", "time", "arclength")


def baseline_curve(model, n_points: int, sampling: str = "time", **conditions) -> np.ndarray:
    """A fitted baseline's reproduction (n, d) [data units] as ``n_points`` points (module docstring).

    Parameters
    ----------
    model : Baseline
        A fitted baseline.
    n_points : int
        Number of points N.
    sampling : str
        ``"time"`` (N instants equally spaced in time), ``"arclength"`` (T time steps resampled to N
        points uniformly in arc length) or ``"native"`` (the demonstration's T samples, ``n_points`` ignored).
    **conditions
        ``start``, ``goal``, ... passed to ``model.reproduce``.
    """
    if sampling == "native":
        return model.reproduce(**conditions)
    if sampling == "time":
        return model.reproduce(n_points, **conditions)
    if sampling != "arclength":
        raise ValueError(f"sampling must be one of {SAMPLINGS}, got {sampling!r}")
    dense = model.reproduce(max(model.n_samples_, n_points), **conditions)
    return metrics.resample_arclength(dense, n_points)


def make_map(**params: Any) -> baselines.ElasticMapModel:
    """``baselines.make("elmap", **params)``, typed as the elastic-map model it is."""
    model = baselines.make("elmap", **params)
    assert isinstance(model, baselines.ElasticMapModel), "the registry's elmap is ElasticMapModel"
    return model


def map_curve(model: baselines.ElasticMapModel, **conditions: Any) -> np.ndarray:
    """A fitted elastic-map model's curve as the comparisons score it: the map's N nodes
    (:meth:`~elmap_cvx.baselines.ElasticMapModel.reproduce_map`), spread along the path, not samples at phases."""
    return model.reproduce_map(**conditions).nodes


def make_dmp(method: str, n_basis: int = 20, K: float = 50.0, D: float | None = None):
    """An unfitted DMP of either formulation (:data:`DMP_METHODS`) with ``n_basis`` kernels, K and D."""
    if method == "pastor-dmp":
        return baselines.make(method, n_kernels=n_basis, K=K, D=D)
    if method == "dmp":
        return baselines.make(method, n_weights_per_dim=n_basis, K=K, D=D)
    raise ValueError(f"method must be one of {DMP_METHODS}, got {method!r}")


def normalise_rows(raw: np.ndarray, groups: Sequence[Sequence[int]] | None = None) -> np.ndarray:
    """Each row of ``raw`` (metrics x columns) divided by its maximum, over all columns or within each
    group of column indices."""
    raw = np.asarray(raw, dtype=float)
    out = np.empty_like(raw)
    for cols in groups or [range(raw.shape[1])]:
        cols = list(cols)
        out[:, cols] = raw[:, cols] / raw[:, cols].max(axis=1, keepdims=True)
    return out


def _markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# Table II: one writing demonstration, elastic map vs DMP
# --------------------------------------------------------------------------------------------------


def arc_length_point(X: np.ndarray, fraction: float) -> np.ndarray:
    """The sample of polyline X (T, d) at (or just past) the given fraction of its arc length."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    return np.array(X[min(int(np.searchsorted(s, fraction * s[-1])), len(X) - 1)], dtype=float)


@dataclass(frozen=True)
class ConstrainedScenario:
    """The constrained environment of Table II (Fig. 10 right).

    The DMP gets start and goal only: it has no mechanism for via-points.

    Attributes
    ----------
    start, goal : (d,) ndarray
        The new initial and final positions: the demonstration's, moved by ``start_offset`` /
        ``goal_offset`` times the diagonal of its bounding box [data units].
    via : (d,) ndarray or None
        The demonstration's sample at half its arc length, which the elastic map must still pass.
    constraints : tuple of ViaPoint
        The elastic map's hard via-points (start on node 0, via on the nearest free node of the initial
        map, goal on node N-1).
    """

    start: np.ndarray
    goal: np.ndarray
    via: np.ndarray | None
    constraints: tuple


def constrained_scenario(
    X: np.ndarray,
    n_nodes: int = 100,
    start_offset: Sequence[float] = (-0.1, 0.1),
    goal_offset: Sequence[float] = (0.1, -0.1),
    via: bool = True,
    init: str = "distance",
) -> ConstrainedScenario:
    """New start/goal and a via-point for a demonstration X (T, d), see :class:`ConstrainedScenario`.

    Parameters
    ----------
    X : (T, d) ndarray
        The demonstration [data units].
    n_nodes : int
        Number of nodes N of the map (the via-point's node is the nearest free node of its initial map).
    start_offset : sequence of float
        Start shift, in units of the bounding-box diagonal.
    goal_offset : sequence of float
        Goal shift, in units of the bounding-box diagonal.
    via : bool
        Whether the map must pass the mid-arc-length via-point.
    init : str
        Initialisation of the map (as :func:`elmap_cvx.fit`).
    """
    X = np.asarray(X, dtype=float)
    diag = float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))
    start = X[0] + diag * np.asarray(start_offset, dtype=float)
    goal = X[-1] + diag * np.asarray(goal_offset, dtype=float)
    cons = [ViaPoint(start, node=0)]
    mid = None
    if via:
        mid = arc_length_point(X, 0.5)
        # the nearest free node of the initial map (nodes 0 and N-1 are taken by start and goal)
        cons += via_points_at_positions(X, mid[None], n_nodes, init=init, with_ends=False)
        if cons[-1].node in (0, n_nodes - 1):  # pragma: no cover - only for tiny maps
            raise ValueError("constrained_scenario: the via-point falls on an end node; use more nodes")
    cons.append(ViaPoint(goal, node=n_nodes - 1))
    return ConstrainedScenario(start, goal, mid, tuple(cons))


@dataclass
class Table2:
    """Table II, the result of :func:`table2`.

    Attributes
    ----------
    cells, raw : (3, 4) ndarray
        Normalised and raw [data units] metrics, rows :data:`METRICS`, columns :data:`TABLE2_COLUMNS`.
    demo : Demonstration
        The demonstration.
    curves : dict
        The reproductions (N, d) by (scenario, method) [data units].
    scenario : ConstrainedScenario
        The constrained scenario.
    fits : dict
        ``"free"`` and ``"held"`` (the map's Reproductions), ``"dmp"`` (the fitted DMP).
    errors : dict
        Constraint errors of the map, start/goal errors of the DMP [data units].
    settings : dict
        The arguments of :func:`table2`.
    scope : str
        The normalisation scope; ``seconds`` the wall time [s].
    """

    cells: np.ndarray
    raw: np.ndarray
    demo: Demonstration
    curves: dict
    scenario: ConstrainedScenario
    fits: dict
    errors: dict
    settings: dict
    scope: str
    seconds: float = 0.0

    def difference(self) -> np.ndarray:
        """Ours minus published (3 x 4)."""
        return self.cells - PUBLISHED_TABLE2

    def markdown(self, with_published: bool = True, raw: bool = False) -> str:
        """Table II as Markdown: normalised cells (``raw=True``: unnormalised), the paper's beside them."""
        header = ["Metric"] + [
            f"{m.replace('elastic map', 'Elastic Maps').replace('dmp', 'DMPs')} ({s})" for s, m in TABLE2_COLUMNS
        ]
        rows = []
        for i, m in enumerate(METRICS):
            vals = self.raw[i] if raw else self.cells[i]
            cells = [f"{v:.4g}" if raw else f"{v:.2f}" for v in vals]
            if with_published and not raw:
                cells = [f"{c} ({p:.2f})" for c, p in zip(cells, PUBLISHED_TABLE2[i])]
            rows.append([METRIC_LABELS[m]] + cells)
        return _markdown_table(header, rows)


def _dmp_settled_error(dmp, start: np.ndarray, goal: np.ndarray, periods: float) -> float:
    """Distance from the goal of a fitted DMP integrated on to ``periods`` x its execution time (a diagnostic:
    the reproductions stop at t = tau)."""
    if hasattr(dmp, "rollout"):  # PastorDMP
        _, Y, _ = dmp.rollout(start, goal, periods=periods)
        return float(np.linalg.norm(Y[-1] - goal))
    lib = dmp.dmp_
    lib.configure(start_y=np.array(start, copy=True), goal_y=np.array(goal, copy=True))
    _, Y = lib.open_loop(run_t=periods * dmp.duration_, step_function=dmp.step_function)
    return float(np.linalg.norm(Y[-1] - goal))


def table2(
    demo_file: str | Path,
    demo_index: int = 0,
    n_nodes: int = 100,
    lam: float = 0.01,
    mu: float = 0.001,
    init: str = "distance",
    weights: str = "curvature",
    n_basis: int = 20,
    K: float = 50.0,
    D: float | None = None,
    start_offset: Sequence[float] = (-0.1, 0.1),
    goal_offset: Sequence[float] = (0.1, -0.1),
    via: bool = True,
    solver: str = "kkt",
    scope: str = "table",
    sampling: str = "native",
    kind: str = "normalized",
    dmp: str = "pastor-dmp",
) -> Table2:
    """Compute Table II on demonstration ``demo_index`` of a writing file (see the module docstring).

    Unconstrained: both methods reproduce the demonstration from its own start to its own goal.
    Constrained: :func:`constrained_scenario` (new start and goal; the elastic map also passes a hard
    via-point in the middle of the drawing, solved exactly by ``solver``; the DMP takes start and goal).

    Parameters
    ----------
    demo_file : str or Path
        A writing file (:func:`elmap_cvx.datasets.writing`), its coordinates ``kind``.
    demo_index : int
        Which demonstration of it.
    n_nodes : int
        Number of nodes N of the map; the DMP is scored as N points too.
    lam : float
        Stretching stiffness lambda of the map.
    mu : float
        Bending stiffness mu of the map.
    init : str
        Initialisation of the map.
    weights : str
        Data weights of the map.
    n_basis : int
        Number of basis functions of the DMP.
    K : float
        Spring constant of the DMP.
    D : float, optional
        Damping of the DMP (default K / 4).
    start_offset, goal_offset : sequence of float
        As :func:`constrained_scenario`; ``via`` too.
    via : bool
    solver : str
        M-step solver of the constrained map.
    scope : str
        ``"table"`` (row maximum over all four cells, the published pattern) or ``"scenario"``.
    sampling : str
        ``"native"`` (the DMP's rollout at the demonstration's T samples), ``"time"`` (N instants
        equally spaced in time) or ``"arclength"``.
    kind : str
    dmp : str
        ``"pastor-dmp"`` (the paper's formulation) or ``"dmp"`` (movement_primitives).

    Raises
    ------
    ValueError
        If ``scope`` is neither ``"table"`` nor ``"scenario"``.
    """
    if scope not in ("table", "scenario"):
        raise ValueError(f"scope must be 'table' or 'scenario', got {scope!r}")
    t0 = time.perf_counter()
    demo = datasets.writing(demo_file, kind=kind, demo=demo_index)[0]
    X = demo.positions
    em_opts: dict[str, Any] = dict(n_nodes=n_nodes, lam=lam, mu=mu, init=init, weights=weights)
    sc = constrained_scenario(X, n_nodes, start_offset, goal_offset, via, init)
    # the map is refitted from the initialisation under the constraints (warm_start=False), as the paper does
    elmap = make_map(solver=solver, warm_start=False, **em_opts).fit(demo)
    free = elmap.reproduce_map()
    held = elmap.reproduce_map(constraints=sc.constraints)
    dmp_name = dmp
    dmp_model = make_dmp(dmp_name, n_basis, K, D).fit(demo)
    curves = {
        ("unconstrained", "elastic map"): free.nodes,
        ("unconstrained", "dmp"): baseline_curve(dmp_model, n_nodes, sampling),
        ("constrained", "elastic map"): held.nodes,
        ("constrained", "dmp"): baseline_curve(dmp_model, n_nodes, sampling, start=sc.start, goal=sc.goal),
    }
    raw = np.column_stack([score(X, curves[c]) for c in TABLE2_COLUMNS])
    groups = [[0, 1], [2, 3]] if scope == "scenario" else None
    dmp_c = curves[("constrained", "dmp")]
    dmp_u = curves[("unconstrained", "dmp")]
    errors = {
        "elastic map via-points": held.max_constraint_error,
        "elastic map hard constraints": held.max_constraint_violation,
        "dmp start (constrained)": float(np.linalg.norm(dmp_c[0] - sc.start)),
        "dmp goal (constrained)": float(np.linalg.norm(dmp_c[-1] - sc.goal)),
        "dmp goal (unconstrained)": float(np.linalg.norm(dmp_u[-1] - X[-1])),
        "dmp goal at 3 tau (constrained)": _dmp_settled_error(dmp_model, sc.start, sc.goal, 3.0),
        "goal shift": float(np.linalg.norm(sc.goal - X[-1])),
        "start shift": float(np.linalg.norm(sc.start - X[0])),
    }
    settings = dict(
        demo_file=str(demo_file),
        demo_index=demo_index,
        kind=kind,
        **em_opts,
        solver=solver,
        n_basis=n_basis,
        K=float(K),
        D=float(dmp_model.D),
        start_offset=tuple(start_offset),
        goal_offset=tuple(goal_offset),
        via=via,
        sampling=sampling,
        dmp=dmp_name,
    )
    return Table2(
        normalise_rows(raw, groups),
        raw,
        demo,
        curves,
        sc,
        {"free": free, "held": held, "dmp": dmp_model},
        errors,
        settings,
        scope,
        time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------------------------------
# Table III: three pushing demonstrations, elastic map vs GMM/GMR, CorrDMP, ProMP
# --------------------------------------------------------------------------------------------------


@dataclass
class Table3:
    """Table III, the result of :func:`table3`.

    Attributes
    ----------
    cells : (3, 4) ndarray
        The normalised metrics, rows :data:`METRICS`, columns :data:`TABLE3_METHODS`.
    raw : (3, 4, m) ndarray
        Each metric of each method against each demonstration [data units].
    demos : list of Demonstration
        The resampled demonstrations.
    curves : dict
        Each method's reproduction (N, d) [data units].
    settings : dict
        The arguments of :func:`table3`.
    normalisation : str
        The normalisation rule (:func:`normalise_table3`).
    fit_seconds : dict
        Each method's fit and reproduction time [s].
    elastic_map : Reproduction or None
        The elastic map's Reproduction.
    """

    cells: np.ndarray
    raw: np.ndarray
    demos: list
    curves: dict
    settings: dict
    normalisation: str
    fit_seconds: dict = field(default_factory=dict)
    elastic_map: Reproduction | None = None

    def difference(self) -> np.ndarray:
        """Our cells minus the published Table III (3, 4)."""
        return self.cells - PUBLISHED_TABLE3

    def markdown(self, with_published: bool = True) -> str:
        """Table III as Markdown, the paper's value beside each cell when ``with_published``."""
        header = ["Metric"] + [TABLE3_LABELS[m] for m in TABLE3_METHODS]
        rows = []
        for i, m in enumerate(METRICS):
            cells = [f"{v:.2f}" for v in self.cells[i]]
            if with_published:
                cells = [f"{c} ({p:.2f})" for c, p in zip(cells, PUBLISHED_TABLE3[i])]
            rows.append([METRIC_LABELS[m]] + cells)
        return _markdown_table(header, rows)

    def raw_markdown(self) -> str:
        """The unnormalised metric of every demonstration and method, as Markdown."""
        m = len(self.demos)
        header = ["Metric", "demo"] + [TABLE3_LABELS[k] for k in TABLE3_METHODS]
        rows = []
        for i, name in enumerate(METRICS):
            for j in range(m):
                if name == "jerk" and j > 0:
                    continue  # the jerk of a reproduction does not depend on the demonstration
                rows.append(
                    [METRIC_LABELS[name], "-" if name == "jerk" else str(j + 1)]
                    + [f"{v:.4g}" for v in self.raw[i, :, j]]
                )
        return _markdown_table(header, rows)


def normalise_table3(raw: np.ndarray, normalisation: str = "per-demo") -> np.ndarray:
    """Table III cells from raw values (metrics x methods x demos), see the module docstring."""
    raw = np.asarray(raw, dtype=float)
    if normalisation == "per-demo":
        return (raw / raw.max(axis=(1, 2), keepdims=True)).mean(axis=2)
    if normalisation == "row-max":
        return normalise_rows(raw.mean(axis=2))
    raise ValueError(f"normalisation must be 'per-demo' or 'row-max', got {normalisation!r}")


def load_pushing(paths: Sequence[str | Path], n_samples: int | None = 1000) -> list[Demonstration]:
    """The first demonstration of each UR5e file, resampled in normalised time to ``n_samples``
    (None: the length of the longest)."""
    demos = [datasets.ur5e(p)[0] for p in paths]
    T = max(d.n_samples for d in demos) if n_samples is None else int(n_samples)
    return [d.resampled(T) for d in demos]


def table3(
    paths: Sequence[str | Path],
    n_samples: int | None = 1000,
    n_nodes: int = 100,
    lam: float = 0.01,
    mu: float = 0.1,
    init: str = "distance",
    weights: str = "curvature",
    baseline_params: dict | None = None,
    normalisation: str = "per-demo",
    sampling: str = "time",
    progress: bool = False,
) -> Table3:
    """Compute Table III on the demonstrations in ``paths`` (see the module docstring).

    All methods learn from all demonstrations.

    Parameters
    ----------
    paths : sequence of str or Path
        UR5e recordings (the first demonstration of each, :func:`load_pushing`).
    n_samples : int, optional
        Length each demonstration is resampled to (None: the longest's).
    n_nodes : int
        Number of nodes N of the map; the baselines are taken as N points (``sampling``).
    lam : float
        Stretching stiffness lambda of the map.
    mu : float
        Bending stiffness mu of the map.
    init : str
    weights : str
    baseline_params : dict, optional
        ``{"gmr": {...}, "corrdmp": {...}, "promp": {...}}`` constructor parameters (defaults otherwise).
    normalisation : str
        As :func:`normalise_table3`.
    sampling : str
        As :func:`baseline_curve`.
    progress : bool
        Show a progress bar.
    """
    demos = load_pushing(paths, n_samples)
    params = {"gmr": {}, "corrdmp": {}, "promp": {}, **(baseline_params or {})}
    curves, seconds = {}, {}
    rep = None
    compiled.warm_up()  # the timed elastic-map fit must not load the compiled kernels
    for method in tqdm(TABLE3_METHODS, desc="Table III", unit="method", disable=not progress):
        t0 = time.perf_counter()
        if method == "elastic map":
            elmap = make_map(n_nodes=n_nodes, lam=lam, mu=mu, init=init, weights=weights).fit(demos)
            rep = elmap.reproduce_map()
            curves[method] = rep.nodes
        else:
            model = baselines.make(method, **params[method]).fit(demos)
            curves[method] = baseline_curve(model, n_nodes, sampling)
        seconds[method] = time.perf_counter() - t0
    raw = np.stack(
        [np.column_stack([score(d.positions, curves[m]) for d in demos]) for m in TABLE3_METHODS], axis=1
    )  # (metrics, methods, demos)
    settings = dict(
        paths=[str(p) for p in paths],
        n_samples=demos[0].n_samples,
        n_nodes=n_nodes,
        lam=lam,
        mu=mu,
        init=init,
        weights=weights,
        baseline_params=params,
        sampling=sampling,
    )
    return Table3(normalise_table3(raw, normalisation), raw, demos, curves, settings, normalisation, seconds, rep)
