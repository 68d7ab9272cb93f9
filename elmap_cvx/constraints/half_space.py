"""Half-space constraints: one linear inequality on each selected node (a table, a wall)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numerics.validate import (
    NodeSelection,
    check_node_selection,
    checked_number,
    finite_vector,
    nodes_repr,
    select_nodes,
)
from ._value import value_semantics


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
class HalfSpace:
    """normal . y_i <= offset for the selected nodes (a table, a wall).

    Parameters
    ----------
    normal : (d,) array_like, not zero
    offset : float [data units x |normal|]; a table at height z0 to stay above: HalfSpace([0, 0, -1], -z0)
    nodes : None (all), slice or sequence of int (negative from the end)
    """

    normal: np.ndarray
    offset: float
    nodes: NodeSelection = None

    def __post_init__(self) -> None:
        n = finite_vector(self.normal, "HalfSpace: normal")
        if not np.any(n):
            raise ValueError("HalfSpace: normal must not be the zero vector")
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "offset", checked_number(self.offset, "HalfSpace: offset", minimum=-np.inf))
        object.__setattr__(self, "nodes", check_node_selection(self.nodes, "HalfSpace"))

    @property
    def dim(self) -> int:
        """Dimension d of the data (the length of ``normal``)."""
        return self.normal.shape[0]

    def node_indices(self, n_nodes: int) -> np.ndarray:
        """Indices (n,) of the nodes this acts on in a map of ``n_nodes`` nodes (None: all; negative: from the end)."""
        return select_nodes(self.nodes, n_nodes, repr(self))

    def __repr__(self) -> str:
        return f"HalfSpace({self.normal.tolist()}, {self.offset:g}{nodes_repr(self.nodes)})"
