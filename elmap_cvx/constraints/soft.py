"""Soft constraints as the paper does them (Sec. IV-B and its published code): each soft via-point is inserted
into the data with a heavy weight, by default the published rule ``w_c = (M + n) d`` (M demonstration points,
n the number of constraint points inserted so far, this one included, d the dimension)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .via_point import ViaPoint


def published_soft_weight(n_data: int, n_inserted: int, dim: int) -> float:
    """Weight of the n-th inserted constraint point in the published code: (M + n) d."""
    return float((n_data + n_inserted) * dim)


@dataclass(frozen=True)
class SoftInsertion:
    """Soft via-points turned into data: node indices, points (n, d) and their weights (n,)."""

    nodes: np.ndarray
    points: np.ndarray
    weights: np.ndarray


def insert_soft(constraints: Sequence[ViaPoint], n_nodes: int, n_data: int, dim: int) -> SoftInsertion:
    """Resolve soft via-points into heavy-weight data points (see module docstring)."""
    nodes, points, weights = [], [], []
    for n, c in enumerate(constraints, start=1):
        nodes.append(c.node_index(n_nodes))
        points.append(c.position)
        weights.append(c.weight if c.weight is not None else published_soft_weight(n_data, n, dim))
    return SoftInsertion(
        np.array(nodes, dtype=int), np.array(points, dtype=float).reshape(-1, dim), np.array(weights, dtype=float)
    )


def via_point_residuals(nodes: np.ndarray, constraints: Sequence[object]) -> np.ndarray:
    """||y_k - c|| for each via-point (soft or hard) among ``constraints`` [data units]."""
    n = nodes.shape[0]
    return np.array(
        [float(np.linalg.norm(nodes[c.node_index(n)] - c.position)) for c in constraints if isinstance(c, ViaPoint)]
    )
