"""A start for fits with hard via-points: the distance initialisation, piece by piece between the pins.

Why
---
The published start (:func:`elmap_cvx.core.initialisation.distance`) spreads the N nodes at equal arc
length along the data. A hard via-point then holds node k at a point p_k (``ConstraintSet.pins``), and
when p_k is not where the k-th of those equally spaced nodes lies (a via-point at phase 0.5 is the
middle *sample*, which lies at 70 % of the arc length of the LASA "Line" demonstration: LASA motions slow
down towards their end), EM must move every node between two pins along the curve. It does that a few
data points per iteration: the hard-constrained LASA tasks of :mod:`elmap_cvx.paper.solver_comparison`
take a median of 32 EM iterations (203 on "Line") against 9.5 without constraints. Starting from nodes
that are already spread between the pins removes that slide: a median of 10 iterations
(benchmarks/bench_pinned_start.py).

The rule
--------
With s_j the arc length along the data G (M, d) up to row j and, for every pinned node k, j_k the row
nearest to p_k, the knots (node, row) are (0, 0), (k, j_k) for the pins in node order, and (N-1, M-1)
(a pin at node 0 or N-1 replaces that end's row). Between consecutive knots (k_a, j_a) and (k_b, j_b)
the nodes are the distance rule on that piece: y_{k_a} = g_{j_a}, y_{k_b} = g_{j_b} and, for
k_a < k < k_b, y_k = g_j with j the first row with s_j >= s_{j_a} + (k - k_a) Delta,
Delta = (s_{j_b} - s_{j_a}) / (k_b - k_a). Without pins this is the published distance
initialisation, row for row.

When the rows j_k do not increase with k (the via-points are not in the order the data visits them,
e.g. a loop), there is no such start and :func:`pinned_start` returns None: the caller keeps its own.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..numerics.geometry import row_norms

__all__ = ["pinned_start", "pinned_start_indices"]


def pinned_start_indices(G: np.ndarray, n_nodes: int, pins: Mapping[int, np.ndarray]) -> np.ndarray | None:
    """Rows of G (N,) chosen by the rule of the module docstring, or None when the pins' nearest rows
    do not increase with their node index.

    Parameters
    ----------
    G : (M, d) ndarray
        Stacked data [data units], finite, M >= 2.
    n_nodes : int
        N, 2 <= N.
    pins : mapping node -> (d,) position
        Pinned nodes (``ConstraintSet.pins``: non-negative node indices) [data units].

    Returns
    -------
    (N,) ndarray of int, non-decreasing, or None.
    """
    G = np.asarray(G, dtype=float)
    if G.ndim != 2 or G.shape[0] < 2:
        raise ValueError(f"G: expected an (M, d) array with M >= 2, got shape {G.shape}")
    M, N = G.shape[0], int(n_nodes)
    if N < 2:
        raise ValueError(f"n_nodes: expected an integer >= 2, got {n_nodes!r}")
    s = np.zeros(M)  # arc length, as the distance initialisation measures it
    np.cumsum(row_norms(G[1:] - G[:-1]), out=s[1:])
    knots = {0: 0, N - 1: M - 1}
    for node in sorted(pins):
        if not 0 <= node < N:
            raise ValueError(f"pins: node {node} outside 0..{N - 1}")
        diff = G - np.asarray(pins[node], dtype=float)
        knots[int(node)] = int(np.argmin(np.einsum("ij,ij->i", diff, diff)))
    nodes = sorted(knots)
    rows = [knots[k] for k in nodes]
    if any(b < a for a, b in zip(rows, rows[1:])):
        return None
    idx = np.empty(N, dtype=np.intp)
    for (ka, ja), (kb, jb) in zip(zip(nodes, rows), zip(nodes[1:], rows[1:])):
        idx[ka], idx[kb] = ja, jb
        if kb - ka < 2:
            continue
        step = (s[jb] - s[ja]) / (kb - ka)
        targets = s[ja] + np.arange(1, kb - ka) * step
        # first row with s_j >= target, within the piece (round-off could put the last one past j_b)
        idx[ka + 1 : kb] = np.clip(np.searchsorted(s, targets, side="left"), ja, jb)
    return idx


def pinned_start(G: np.ndarray, n_nodes: int, pins: Mapping[int, np.ndarray]) -> np.ndarray | None:
    """Initial nodes (N, d): the distance initialisation piece by piece between the pinned nodes
    (module docstring), or None when there is no such start.

    Parameters
    ----------
    G : (M, d) ndarray
        Stacked data [data units].
    n_nodes : int
        N.
    pins : mapping node -> (d,) position
        Pinned nodes [data units].

    Returns
    -------
    (N, d) ndarray (rows of G, a new array) [data units], or None.
    """
    idx = pinned_start_indices(G, n_nodes, pins)
    return None if idx is None else np.array(np.asarray(G, dtype=float)[idx], dtype=float)
