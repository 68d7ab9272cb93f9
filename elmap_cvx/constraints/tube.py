"""Tube constraints: each selected node within a radius of its point on a reference polyline (a cone per node)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numerics.validate import NodeSelection, check_node_selection, checked_number, nodes_repr, select_nodes
from ._value import value_semantics


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
class Tube:
    """||y_i - p_i|| <= radius, p_i the reference polyline resampled to N points uniformly in arc length.

    Parameters
    ----------
    reference : (R, d) array_like or Demonstration, R >= 2 [data units]
    radius : float > 0 [data units]; a convex, node-wise tube (the distance to a whole polyline is not convex)
    nodes : None (all), slice or sequence of int (negative from the end)
    """

    reference: np.ndarray
    radius: float
    nodes: NodeSelection = None

    def __post_init__(self) -> None:
        ref = getattr(self.reference, "positions", self.reference)  # a Demonstration works too
        try:
            arr = np.array(ref, dtype=float, copy=True)
        except (TypeError, ValueError):
            raise ValueError("Tube: reference must be an (R, d) array of points") from None
        if arr.ndim != 2 or arr.shape[0] < 2 or not np.isfinite(arr).all():
            raise ValueError(f"Tube: reference must be a finite (R, d) array with R >= 2, got shape {arr.shape}")
        arr.setflags(write=False)
        object.__setattr__(self, "reference", arr)
        object.__setattr__(self, "radius", checked_number(self.radius, "Tube: radius", strict=True))
        object.__setattr__(self, "nodes", check_node_selection(self.nodes, "Tube"))

    @property
    def dim(self) -> int:
        """Dimension d of the data (the columns of ``reference``)."""
        return self.reference.shape[1]

    def node_indices(self, n_nodes: int) -> np.ndarray:
        """Indices (n,) of the nodes this acts on in a map of ``n_nodes`` nodes (None: all; negative: from the end)."""
        return select_nodes(self.nodes, n_nodes, repr(self))

    def centres(self, n_nodes: int) -> np.ndarray:
        """The reference resampled to ``n_nodes`` points uniformly in arc length (N, d)."""
        seg = np.sqrt(np.sum(np.diff(self.reference, axis=0) ** 2, axis=1))
        s = np.concatenate([[0.0], np.cumsum(seg)])
        if s[-1] == 0:
            return np.repeat(self.reference[:1], n_nodes, axis=0)
        t = np.linspace(0.0, s[-1], n_nodes)
        return np.column_stack([np.interp(t, s, self.reference[:, k]) for k in range(self.dim)])

    def __repr__(self) -> str:
        return f"Tube(reference of {self.reference.shape[0]} points, radius={self.radius:g}{nodes_repr(self.nodes)})"
