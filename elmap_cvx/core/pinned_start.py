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
the nodes are the interpolated distance rule on that piece: y_{k_a} = g_{j_a}, y_{k_b} = g_{j_b} and,
for k_a < k < k_b, y_k is the point of the polyline G at arc length t_k = s_{j_a} + (k - k_a) Delta,
Delta = (s_{j_b} - s_{j_a}) / (k_b - k_a): y_k = g_j + (t_k - s_j) / (s_{j+1} - s_j) (g_{j+1} - g_j)
with s_j <= t_k < s_{j+1}. Without pins this is ``init="distance-interpolated"``. (Interpolated rather
than the published rows of ``"distance"``: on the 26 LASA tasks the accelerated fits then end lower than
the plain ones on every shape, 7.5 iterations median; from rows, 8 iterations and one shape +9e-5
higher.) The pinned nodes are then moved onto their pins by ``ConstraintSet.make_feasible``, as every
start is.

When the rows j_k do not increase with k (the via-points are not in the order the data visits them,
e.g. a loop), there is no such start and :func:`pinned_start` returns None: the caller keeps its own.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..numerics.geometry import row_norms

__all__ = ["pinned_start"]


def _knots(G: np.ndarray, n_nodes: int, pins: Mapping[int, np.ndarray]) -> tuple[list[int], list[int]] | None:
    """The knots (nodes, rows) of the rule, or None when the rows do not increase with the nodes."""
    M, N = G.shape[0], n_nodes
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
    return nodes, rows


def pinned_start(G: np.ndarray, n_nodes: int, pins: Mapping[int, np.ndarray]) -> np.ndarray | None:
    """Initial nodes (N, d): the interpolated distance rule piece by piece between the pinned nodes
    (module docstring), or None when there is no such start.

    Parameters
    ----------
    G : (M, d) ndarray
        Stacked data [data units], finite, M >= 2.
    n_nodes : int
        N >= 2.
    pins : mapping node -> (d,) position
        Pinned nodes (``ConstraintSet.pins``: node indices 0..N-1) [data units].

    Returns
    -------
    (N, d) ndarray (a new array) [data units], or None.
    """
    G = np.asarray(G, dtype=float)
    if G.ndim != 2 or G.shape[0] < 2:
        raise ValueError(f"G: expected an (M, d) array with M >= 2, got shape {G.shape}")
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, (int, np.integer)) or n_nodes < 2:
        raise ValueError(f"n_nodes: expected an integer >= 2, got {n_nodes!r}")
    N = int(n_nodes)
    knots = _knots(G, N, pins)
    if knots is None:
        return None
    nodes, rows = knots
    seg = row_norms(G[1:] - G[:-1])
    s = np.zeros(G.shape[0])  # arc length, as the distance initialisations measure it
    np.cumsum(seg, out=s[1:])
    Y = np.empty((N, G.shape[1]))
    for (ka, ja), (kb, jb) in zip(zip(nodes, rows), zip(nodes[1:], rows[1:])):
        Y[ka], Y[kb] = G[ja], G[jb]
        if kb - ka < 2:
            continue
        if not s[jb] > s[ja]:  # a piece of zero length: its nodes at its row
            Y[ka + 1 : kb] = G[ja]
            continue
        t = s[ja] + np.arange(1, kb - ka) * ((s[jb] - s[ja]) / (kb - ka))
        # the segment j with s_j <= t < s_{j+1} (never one of zero length), within the piece
        j = np.clip(np.searchsorted(s, t, side="right") - 1, ja, jb - 1)
        frac = np.where(seg[j] > 0, (t - s[j]) / np.where(seg[j] > 0, seg[j], 1.0), 0.0)
        Y[ka + 1 : kb] = G[j] + frac[:, None] * (G[j + 1] - G[j])
    return Y
