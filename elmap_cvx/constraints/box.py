"""Box constraints: coordinate-wise bounds on the selected nodes (a workspace)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numerics.validate import NodeSelection, check_node_selection, finite_vector, nodes_repr, select_nodes
from .infeasible import InfeasibleConstraints
from ._value import value_semantics


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
class Box:
    """lower <= y_i <= upper coordinate-wise for the selected nodes (a workspace).

    Parameters
    ----------
    lower, upper : (d,) array_like [data units]; -inf / +inf leaves a side open
    nodes : None (all), slice or sequence of int (negative from the end)
    """

    lower: np.ndarray
    upper: np.ndarray
    nodes: NodeSelection = None

    def __post_init__(self) -> None:
        lo = finite_vector(self.lower, "Box: lower", allow_inf=True)
        hi = finite_vector(self.upper, "Box: upper", allow_inf=True)
        if lo.shape != hi.shape:
            raise ValueError(f"Box: lower and upper have different lengths ({lo.size} and {hi.size})")
        if np.any(lo > hi):
            k = int(np.argmax(lo > hi))
            raise InfeasibleConstraints(f"Box: lower > upper in coordinate {k} ({lo[k]:g} > {hi[k]:g})")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "nodes", check_node_selection(self.nodes, "Box"))

    @property
    def dim(self) -> int:
        """Dimension d of the data (the length of ``lower`` and ``upper``)."""
        return self.lower.shape[0]

    def node_indices(self, n_nodes: int) -> np.ndarray:
        """Indices (n,) of the nodes this acts on in a map of ``n_nodes`` nodes (None: all; negative: from the end)."""
        return select_nodes(self.nodes, n_nodes, repr(self))

    def __repr__(self) -> str:
        return f"Box({self.lower.tolist()}, {self.upper.tolist()}{nodes_repr(self.nodes)})"
