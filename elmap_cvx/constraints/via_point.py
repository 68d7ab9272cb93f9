"""Via-points: node k passes through a position, exactly, within a ball, or softly as heavy-weight data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numerics.validate import checked_number, finite_vector
from ._value import value_semantics


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
class ViaPoint:
    """Node k passes through ``position``, exactly (radius 0) or within ``radius`` (a second-order cone).

    Parameters
    ----------
    position : (d,) array_like [data units]
    node, phase : int (node k, -1: the last) or float (phase s in [0, 1], k = round(s (N-1))); give exactly one
    radius : float >= 0 [data units]; > 0: the node only has to stay within that ball around position
    soft : bool; True inserts the point as heavy-weight data the way the paper does (see elmap_cvx.constraints)
    weight : float or None; a soft point's weight, None: the published rule (M + n) d
    """

    position: np.ndarray
    node: int | None = None
    phase: float | None = None
    radius: float = 0.0
    soft: bool = False
    weight: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", finite_vector(self.position, "ViaPoint: position"))
        if (self.node is None) == (self.phase is None):
            raise ValueError("ViaPoint: give exactly one of node=k or phase=s")
        if self.node is not None and (isinstance(self.node, bool) or not isinstance(self.node, (int, np.integer))):
            raise ValueError(f"ViaPoint: node must be an integer index, got {self.node!r}")
        if self.phase is not None:
            phase = checked_number(self.phase, "ViaPoint: phase")
            if phase > 1.0:
                raise ValueError(f"ViaPoint: phase must be a number in [0, 1], got {self.phase!r}")
        object.__setattr__(self, "radius", checked_number(self.radius, "ViaPoint: radius"))
        if not isinstance(self.soft, (bool, np.bool_)):  # soft="no" was truthy: a soft via-point
            raise ValueError(f"ViaPoint: soft must be True or False, got {self.soft!r}")
        object.__setattr__(self, "soft", bool(self.soft))
        if self.weight is not None:
            if not self.soft:
                raise ValueError("ViaPoint: weight only applies to soft constraints (soft=True)")
            object.__setattr__(self, "weight", checked_number(self.weight, "ViaPoint: weight", strict=True))
        if self.soft and self.radius > 0:
            raise ValueError("ViaPoint: a soft via-point has no radius (it is a weighted data point)")

    @property
    def dim(self) -> int:
        """Dimension d of the data (the length of ``position``)."""
        return self.position.shape[0]

    def node_index(self, n_nodes: int) -> int:
        """The node this constraint acts on, for a map of ``n_nodes`` nodes."""
        if self.phase is not None:
            return int(round(float(self.phase) * (n_nodes - 1)))
        assert self.node is not None, "ViaPoint: __post_init__ requires node or phase"
        k = int(self.node)
        if not -n_nodes <= k < n_nodes:
            raise ValueError(
                f"ViaPoint: node {k} is out of range for a map of {n_nodes} nodes "
                f"(valid: 0..{n_nodes - 1}, or negative from the end)"
            )
        return k % n_nodes

    def __repr__(self) -> str:
        where = f"node={self.node}" if self.node is not None else f"phase={self.phase}"
        extra = (f", radius={self.radius:g}" if self.radius else "") + (", soft" if self.soft else "")
        return f"ViaPoint({np.round(self.position, 6).tolist()}, {where}{extra})"
