"""Figs. 10-11 of the paper: DMP spring/damping tunings against elastic-map lambda/mu tunings on the
square-like ``box`` drawing, with a number for "keeping the corners" (the distance of each corner of
the drawing to the reproduction). Metrics and normalisation as in :mod:`~elmap_cvx.paper.comparisons`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from .. import datasets, metrics
from .comparisons import DMP_METHODS, _markdown_table, baseline_curve, make_dmp, make_map, map_curve


#: DMP tunings of the box grid (Fig. 11): (K, D); D None means K / 4
BOX_DMP_TUNINGS = (
    (25.0, None),
    (50.0, None),
    (100.0, None),
    (500.0, None),
    (1000.0, None),
    (5000.0, None),
    (50.0, 2 * np.sqrt(50.0)),
    (50.0, 25.0),
    (400.0, 40.0),
    (400.0, 10.0),
    (1600.0, 80.0),
)
#: elastic-map tunings of the box grid: (lambda, mu)
BOX_ELMAP_TUNINGS = (
    (1e-4, 1e-5),
    (1e-3, 1e-4),
    (1e-2, 1e-3),
    (1e-1, 1e-2),
    (1.0, 1e-1),
    (1e-3, 1e-2),
    (1e-2, 1e-1),
    (1e-2, 1.0),
    (1e-1, 1e-3),
    (1.0, 1e-3),
)


# --------------------------------------------------------------------------------------------------
# Figs. 10-11: tunings on the box drawing and how close they come to its corners
# --------------------------------------------------------------------------------------------------


def find_corners(
    X: np.ndarray,
    n_corners: int = 3,
    window: float = 0.02,
    separation: float = 0.1,
    margin: float = 0.05,
    samples: int = 500,
) -> np.ndarray:
    """Sample indices of the ``n_corners`` sharpest corners of a drawing X (T, d), in drawing order.

    The drawing is resampled to ``samples`` points uniformly in arc length; the turning angle at each
    point is the angle between the chords to the points ``window`` (fraction of the length) before and
    after it. Corners are picked greedily by largest turning angle, at least ``separation`` apart and not
    within ``margin`` of either end (the box is drawn from one corner back to it: that corner is the
    start and the end, which every method meets by construction). Returned as the nearest samples of X.

    Parameters
    ----------
    X : (T, d) ndarray
        The drawing [data units].
    n_corners : int
        Number of corners.
    window : float
        Chord length before and after, as a fraction of the drawing's length.
    separation : float
        Least distance between corners, as a fraction of the length.
    margin : float
        Least distance from either end, as a fraction of the length.
    samples : int
        Number of arc-length samples.

    Returns
    -------
    (K,) ndarray of int
        Sample indices into X, in drawing order (K <= n_corners: fewer if no point is left to pick).
    """
    X = np.asarray(X, dtype=float)
    R = metrics.resample_arclength(X, samples)
    w = max(1, int(round(window * (samples - 1))))
    a, b = R[w:-w] - R[: -2 * w], R[2 * w :] - R[w:-w]
    cos = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
    turn = np.zeros(samples)
    turn[w:-w] = np.arccos(np.clip(cos, -1.0, 1.0))
    m = int(np.ceil(margin * (samples - 1)))
    turn[:m] = turn[samples - m :] = -1.0
    sep = int(round(separation * (samples - 1)))
    picked = []
    for _ in range(n_corners):
        i = int(np.argmax(turn))
        if turn[i] < 0:
            break
        picked.append(i)
        turn[max(0, i - sep) : i + sep + 1] = -1.0
    return np.array(sorted(int(np.argmin(np.linalg.norm(X - R[i], axis=1))) for i in picked), dtype=int)


def distance_to_polyline(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Euclidean distance of each point to the polyline ``curve`` [data units].

    Parameters
    ----------
    points : (K, d) ndarray
        The points [data units].
    curve : (n, d) ndarray
        The polyline [data units].

    Returns
    -------
    (K,) ndarray
        The distances [data units].
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    A, B = curve[:-1], curve[1:]
    AB = B - A
    t = np.einsum("kjd,jd->kj", P[:, None, :] - A[None], AB) / np.maximum(np.einsum("jd,jd->j", AB, AB), 1e-300)
    Q = A[None] + np.clip(t, 0.0, 1.0)[..., None] * AB[None]
    return np.linalg.norm(P[:, None, :] - Q, axis=2).min(axis=1)


@dataclass
class Tuning:
    """One panel of the box grid.

    Attributes
    ----------
    method : str
        ``"pastor-dmp"``, ``"dmp"`` or ``"elastic map"``.
    params : dict
        Its parameters ((K, D) or (lambda, mu)).
    curve : (n, d) ndarray
        The reproduction of the first demo [data units].
    frechet : (m,) ndarray
        Per demo the Fréchet distance [data units].
    corner_distances : list of (K,) ndarray
        Per demo the distances of its K interior corners to the reproduction [data units].
    """

    method: str
    params: dict
    curve: np.ndarray
    frechet: np.ndarray
    corner_distances: list

    @property
    def label(self) -> str:
        """A short label: DMP gains K, D or the map's lambda, mu."""
        if self.method in DMP_METHODS:
            K, D = self.params["K"], self.params["D"]
            short = "DMP paper" if self.method == "pastor-dmp" else "DMP mp"
            return f"{short} K={K:g}, D={D:.3g}" + (" (K/4)" if np.isclose(D, K / 4) else "")
        return f"EM lambda={self.params['lam']:g}, mu={self.params['mu']:g}"

    @property
    def mean_corner(self) -> float:
        """Mean corner distance on the first demonstration."""
        return float(np.mean(self.corner_distances[0]))

    @property
    def max_corner(self) -> float:
        """The largest corner distance on demonstration 0 [data units]."""
        return float(np.max(self.corner_distances[0]))

    @property
    def mean_corner_all(self) -> float:
        """Mean corner distance over all corners of all demonstrations."""
        return float(np.mean(np.concatenate(self.corner_distances)))


@dataclass
class BoxGrid:
    """Fig. 11 data, the result of :func:`box_grid`.

    Attributes
    ----------
    demos : list of Demonstration
        The box demonstrations.
    corners : list of ndarray
        Their interior corners (sample indices per demo).
    tunings : list of Tuning
        One per method and tuning.
    settings : dict
        The settings used (path, N, basis functions, corners, ...).
    """

    demos: list
    corners: list
    tunings: list
    settings: dict

    def by_method(self, method: str) -> list:
        """The tunings of one method, in grid order.

        Parameters
        ----------
        method : str
            ``"pastor-dmp"``, ``"dmp"`` or ``"elastic map"``.
        """
        return [t for t in self.tunings if t.method == method]

    def find(self, method: str, **params) -> Tuning:
        """The tuning of ``method`` whose parameters match ``params``.

        Parameters
        ----------
        method : str
            ``"pastor-dmp"``, ``"dmp"`` or ``"elastic map"``.
        **params
            ``K``, ``D`` or ``lam``, ``mu``.

        Raises
        ------
        KeyError
            If there is no such tuning.
        """
        for t in self.tunings:
            if t.method == method and all(np.isclose(t.params[k], v) for k, v in params.items()):
                return t
        raise KeyError(f"no {method} tuning with {params}")

    def markdown(self) -> str:
        """One Markdown row per tuning: Fréchet and corner distances [data units]."""
        m = len(self.demos)
        header = [
            "tuning",
            "Fréchet (demo 0)",
            "corner distance mean (demo 0)",
            "corner distance max (demo 0)",
            f"corner distance mean ({m} demos)",
            f"Fréchet mean ({m} demos)",
        ]
        rows = [
            [
                t.label,
                f"{t.frechet[0]:.4f}",
                f"{t.mean_corner:.4f}",
                f"{t.max_corner:.4f}",
                f"{t.mean_corner_all:.4f}",
                f"{np.mean(t.frechet):.4f}",
            ]
            for t in self.tunings
        ]
        return _markdown_table(header, rows)


def box_grid(
    path: str | Path,
    demo_indices: Sequence[int] | None = None,
    n_nodes: int = 100,
    dmp_tunings: Sequence[tuple] = BOX_DMP_TUNINGS,
    elmap_tunings: Sequence[tuple] = BOX_ELMAP_TUNINGS,
    n_basis: int = 20,
    n_corners: int = 3,
    init: str = "distance",
    weights: str = "curvature",
    sampling: str = "native",
    kind: str = "normalized",
    dmp_methods: Sequence[str] = DMP_METHODS,
    progress: bool = False,
) -> BoxGrid:
    """Reproduce the box drawing(s) with every DMP (K, D) and elastic-map (lambda, mu) tuning.

    For each tuning and demonstration: the Fréchet distance to the demonstration and the distance of each
    of its ``n_corners`` interior corners (:func:`find_corners`) to the reproduction polyline. DMPs have
    ``n_basis`` basis functions, one set of tunings per formulation in ``dmp_methods``, and are taken as
    ``sampling`` says (default: their native rollout at the demonstration's samples); maps have ``n_nodes`` nodes.

    Parameters
    ----------
    path : str or Path
        The writing file holding the box drawing (:func:`elmap_cvx.datasets.writing`).
    demo_indices : sequence of int, optional
        Which demonstrations (None: every one in the file; the figure shows the first).
    n_nodes : int
        Number of nodes N of the maps.
    dmp_tunings : sequence of tuple
        DMP (K, D) tunings.
    elmap_tunings : sequence of tuple
        Elastic-map (lambda, mu) tunings.
    n_basis : int
        Number of basis functions of the DMPs.
    n_corners : int
        Number of interior corners per demonstration.
    init : str
        Initialisation of the maps.
    weights : str
        Data weights of the maps.
    sampling : str
        How the DMPs are taken, as :func:`~elmap_cvx.paper.comparisons.baseline_curve`.
    kind : str
        Which coordinates of the file (as :func:`elmap_cvx.datasets.writing`).
    dmp_methods : sequence of str
        DMP formulations (:data:`~elmap_cvx.paper.comparisons.DMP_METHODS`).
    progress : bool
        Show a progress bar.
    """
    demos = datasets.writing(path, kind=kind)
    if demo_indices is not None:
        demos = [datasets.writing(path, kind=kind, demo=int(k))[0] for k in demo_indices]
    corners = [find_corners(d.positions, n_corners) for d in demos]
    jobs = [
        (name, dict(K=float(K), D=float(K) / 4.0 if D is None else float(D)))
        for name in dmp_methods
        for K, D in dmp_tunings
    ]
    jobs += [("elastic map", dict(lam=float(lam), mu=float(mu))) for lam, mu in elmap_tunings]
    tunings = []
    for method, p in tqdm(jobs, desc="box tunings", unit="tuning", disable=not progress):
        curves = []
        for d in demos:
            if method in DMP_METHODS:
                model = make_dmp(method, n_basis, **p).fit(d)
                curves.append(baseline_curve(model, n_nodes, sampling))
            else:
                curves.append(map_curve(make_map(n_nodes=n_nodes, init=init, weights=weights, **p).fit(d)))
        fr = np.array([metrics.frechet(d.positions, c) for d, c in zip(demos, curves)])
        cd = [distance_to_polyline(d.positions[j], c) for d, j, c in zip(demos, corners, curves)]
        tunings.append(Tuning(method, p, curves[0], fr, cd))
    settings = dict(
        path=str(path),
        n_nodes=n_nodes,
        n_basis=n_basis,
        n_corners=n_corners,
        init=init,
        weights=weights,
        sampling=sampling,
        demos=[d.name for d in demos],
        dmp_methods=tuple(dmp_methods),
    )
    return BoxGrid(demos, corners, tunings, settings)
