"""Key points of a demonstration that tasks turn into via-points.

:func:`press_points` finds button presses as the local minima of one coordinate (z by default) that
stand out by at least ``prominence`` [data units] (``scipy.signal.find_peaks`` on -z).
:func:`via_points_at_samples` pins, for each chosen sample, the node of the initial map nearest to it
(nodes are placed by arc length, so the node at the sample's time phase can be far from it when the
demonstrator dwells, as at a press).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from scipy.signal import find_peaks

from ..constraints import ViaPoint
from .demonstration import Demonstration
from .initialisation import initial_nodes


def press_points(demo: Demonstration | np.ndarray, prominence: float = 0.02, axis: int = 2) -> np.ndarray:
    """Sample indices of the presses: local minima of coordinate ``axis`` with the given prominence.

    Parameters
    ----------
    demo : Demonstration or (T, d) array_like
        The demonstration.
    prominence : float
        How far a minimum must stand out, > 0 [data units] (``scipy.signal.find_peaks`` on -x_axis).
    axis : int
        The coordinate (2: z).

    Returns
    -------
    (K,) ndarray of int
        The sample indices, ascending.

    Raises
    ------
    ValueError
        Positions not (T, d) with d > axis, or a prominence <= 0.
    """
    X = np.asarray(getattr(demo, "positions", demo), dtype=float)
    if X.ndim != 2 or not 0 <= axis < X.shape[1]:
        raise ValueError(f"press_points: need (T, d) positions with d > axis={axis}, got shape {X.shape}")
    if not prominence > 0:
        raise ValueError(f"press_points: prominence must be positive, got {prominence!r}")
    peaks, _ = find_peaks(-X[:, axis], prominence=prominence)
    return peaks


def via_points_at_positions(
    demo: Demonstration | np.ndarray,
    positions: np.ndarray,
    n_nodes: int,
    init: str = "distance",
    with_ends: bool = True,
    radius: float = 0.0,
) -> list[ViaPoint]:
    """Hard via-points through ``positions``, each on the nearest free node of the initial map of the
    demonstration.

    Parameters
    ----------
    demo : Demonstration or (T, d) array_like
        The demonstration.
    positions : (K, d) array_like
        The points [data units].
    n_nodes : int
        N, the map's number of nodes.
    init : str
        The initialisation whose nodes are searched (:func:`~elmap_cvx.core.initialisation.initial_nodes`).
    with_ends : bool
        Add the demonstration's first and last samples on nodes 0 and N-1.
    radius : float
        Radius of every via-point [data units] (0: exact).

    Returns
    -------
    list of ViaPoint
        In the order start, ``positions``, end.

    Raises
    ------
    ValueError
        More via-points than nodes.
    """
    X = np.asarray(getattr(demo, "positions", demo), dtype=float)
    P = np.asarray(positions, dtype=float).reshape(-1, X.shape[1])
    Y0 = initial_nodes(init, X, n_nodes)
    vias = [ViaPoint(X[0], node=0, radius=radius)] if with_ends else []
    used = {0, n_nodes - 1} if with_ends else set()
    for p in P:
        order = np.argsort(np.linalg.norm(Y0 - p, axis=1))
        k = next((int(i) for i in order if int(i) not in used), None)
        if k is None:
            raise ValueError(f"via-points: more via-points than the {n_nodes} nodes of the map")
        used.add(k)
        vias.append(ViaPoint(p, node=k, radius=radius))
    if with_ends:
        vias.append(ViaPoint(X[-1], node=n_nodes - 1, radius=radius))
    return vias


def via_points_at_samples(
    demo: Demonstration | np.ndarray, samples: Sequence[int], n_nodes: int, **options: Any
) -> list[ViaPoint]:
    """:func:`via_points_at_positions` through the demonstration's samples ``samples``.

    Parameters
    ----------
    demo : Demonstration or (T, d) array_like
        The demonstration.
    samples : sequence of int
        Sample indices in 0..T-1 (e.g. from :func:`press_points`).
    n_nodes : int
        N.
    **options
        ``init``, ``with_ends``, ``radius`` of :func:`via_points_at_positions`.

    Returns
    -------
    list of ViaPoint

    Raises
    ------
    ValueError
        A sample out of range; the errors of :func:`via_points_at_positions`.
    """
    X = np.asarray(getattr(demo, "positions", demo), dtype=float)
    bad = [int(j) for j in samples if not 0 <= int(j) < len(X)]
    if bad:
        raise ValueError(f"via-points: sample {bad[0]} out of range 0..{len(X) - 1}")
    return via_points_at_positions(X, X[np.asarray(samples, dtype=int)], n_nodes, **options)
