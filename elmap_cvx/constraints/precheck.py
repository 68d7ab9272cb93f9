"""The cheap infeasibility pre-check of compiled constraints: conflicts found without solving anything."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .box import Box
from .half_space import HalfSpace
from .infeasible import _conflict
from .tube import Tube
from .via_point import ViaPoint

if TYPE_CHECKING:
    from .constraint_set import ConstraintSet


def _check_cheap_infeasibility(cs: ConstraintSet, pin_source, box_source, constraints) -> None:
    if box_source and (empty := np.argwhere(cs.lower > cs.upper)).size:  # only boxes move lower, upper off -+inf
        node = int(empty[0, 0])
        boxes = [b for b, idx in box_source if node in idx]
        raise _conflict(f"the boxes on node {node} do not intersect", *boxes)
    tol = 1e-12
    for k, p in cs.pins.items():
        src = pin_source[k]
        for b, idx in box_source:
            if k in idx and (np.any(p < b.lower - tol) or np.any(p > b.upper + tol)):
                raise _conflict(f"via-point on node {k} lies outside the box", src, b)
    vias = [(c.node_index(cs.n_nodes), c) for c in constraints if isinstance(c, ViaPoint) and not c.soft]
    for k, v in vias:
        for other in cs.keep_outs:  # a ball via-point inside the region by more than its radius cannot hold
            if other.clearance(v.position)[0] < -v.radius - tol * (1.0 + np.abs(v.position).max()):
                raise _conflict(f"via-point on node {k} lies inside the keep-out region", v, other)
        for other in constraints:
            if isinstance(other, HalfSpace) and k in other.node_indices(cs.n_nodes):
                gap = (other.normal @ v.position - other.offset) / np.linalg.norm(other.normal)
                if gap > v.radius + tol:
                    raise _conflict(f"via-point on node {k} lies outside the half-space", v, other)
            if isinstance(other, Tube):
                idx = other.node_indices(cs.n_nodes)
                if k in idx:
                    centre = other.centres(cs.n_nodes)[k]
                    if np.linalg.norm(v.position - centre) > other.radius + v.radius + tol:
                        raise _conflict(f"via-point on node {k} lies outside the tube", v, other)
            if isinstance(other, Box) and v.radius > 0 and k in other.node_indices(cs.n_nodes):
                nearest = np.clip(v.position, other.lower, other.upper)
                if np.linalg.norm(nearest - v.position) > v.radius + tol:
                    raise _conflict(f"the via-point ball on node {k} does not meet the box", v, other)
    for i, (k1, v1) in enumerate(vias):
        for k2, v2 in vias[i + 1 :]:
            if (
                k1 == k2
                and np.linalg.norm(v1.position - v2.position) > v1.radius + v2.radius + tol
                and (v1.radius > 0 or v2.radius > 0)
            ):
                raise _conflict(f"two via-points on node {k1} cannot both hold", v1, v2)
