"""The compiled form of the hard constraints for N nodes in d dimensions, which the M-step solvers consume."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence, Union

import numpy as np

from ..numerics.onepass import any_finite
from .box import Box
from .custom import CvxpyConstraint
from .half_space import HalfSpace
from .infeasible import _conflict
from .keep_out import KeepOut
from .precheck import _check_cheap_infeasibility
from .tube import Tube
from .via_point import ViaPoint

Constraint = Union[ViaPoint, Box, HalfSpace, Tube, KeepOut, CvxpyConstraint]
CONSTRAINT_TYPES = (ViaPoint, Box, HalfSpace, Tube, KeepOut, CvxpyConstraint)


@dataclass
class ConstraintSet:
    """Hard constraints resolved for a map of N nodes in d dimensions, in the form solvers consume.
    pins: node -> exact position (d,) (via-points with radius 0, merged when two pin the same node to the same place).
    balls: (node, centre (d,), radius). lower, upper (N, d): intersection of all boxes (+-inf where free). halfspaces:
    (nodes (n,), normal (d,), offset). tubes: (nodes (n,), centres (n, d), radius). custom: CvxpyConstraint objects.
    keep_outs: KeepOut objects (EM turns them into half-spaces, so they count as "halfspaces" in :meth:`kinds`).
    objects: the user's constraint objects."""

    n_nodes: int
    dim: int
    pins: dict = field(default_factory=dict)
    balls: list = field(default_factory=list)
    lower: np.ndarray = None  # type: ignore[assignment]  # (N, d); None: -inf, filled by __post_init__
    upper: np.ndarray = None  # type: ignore[assignment]  # (N, d); None: +inf, filled by __post_init__
    halfspaces: list = field(default_factory=list)
    tubes: list = field(default_factory=list)
    custom: list = field(default_factory=list)
    keep_outs: list = field(default_factory=list)
    objects: tuple = ()

    def __post_init__(self) -> None:
        if self.lower is None:
            self.lower = np.full((self.n_nodes, self.dim), -np.inf)
        if self.upper is None:
            self.upper = np.full((self.n_nodes, self.dim), np.inf)

    @property
    def has_bounds(self) -> bool:
        """True when some node has a finite lower or upper bound (a box or an axis-aligned half-space)."""
        return any_finite(self.lower) or any_finite(self.upper)

    def kinds(self) -> set[str]:
        """Which kinds are present: "pins", "bounds", "halfspaces", "balls", "tubes", "custom"."""
        present = {
            "pins": bool(self.pins),
            "bounds": self.has_bounds,
            "halfspaces": bool(self.halfspaces),
            "balls": bool(self.balls),
            "tubes": bool(self.tubes),
            "custom": bool(self.custom),
        }
        present["halfspaces"] |= bool(self.keep_outs)
        return {k for k, v in present.items() if v}

    @property
    def pinned_nodes(self) -> np.ndarray:
        """The pinned node indices (p,), ascending."""
        return np.array(sorted(self.pins), dtype=int)

    def pinned_positions(self) -> np.ndarray:
        """The pinned positions (p, d) [data units], in the order of :attr:`pinned_nodes`."""
        return np.array([self.pins[k] for k in sorted(self.pins)], dtype=float).reshape(-1, self.dim)

    def halfspace_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All half-space constraints as rows: node index (r,), normal (r, d), offset (r,)."""
        if not self.halfspaces:
            return np.zeros(0, int), np.zeros((0, self.dim)), np.zeros(0)
        nodes = np.concatenate([h[0] for h in self.halfspaces])
        normals = np.vstack([np.repeat(h[1][None], len(h[0]), axis=0) for h in self.halfspaces])
        offsets = np.concatenate([np.full(len(h[0]), h[2]) for h in self.halfspaces])
        return nodes, normals, offsets

    def make_feasible(self, Y: np.ndarray, rounds: int = 100) -> tuple[np.ndarray, bool]:
        """A copy of Y moved into the constraint set, and whether that succeeded.

        Every kind here constrains nodes one at a time, so each node is projected on its own: pins are
        copied in, boxes clipped (the exact projection); with half-spaces, balls or tubes too, cyclic
        projections onto each set (which converge to a point of the intersection) run for ``rounds``
        sweeps. Custom CVXPY constraints cannot be projected: the map is then reported as not feasible."""
        Z = np.clip(np.array(Y, dtype=float, copy=True), self.lower, self.upper)
        for k, p in self.pins.items():
            Z[k] = p
        if self.halfspaces or self.balls or self.tubes:
            for _ in range(rounds):
                for nodes, normal, offset in self.halfspaces:
                    excess = np.maximum(Z[nodes] @ normal - offset, 0.0) / (normal @ normal)
                    Z[nodes] -= excess[:, None] * normal
                for k, centre, r in self.balls:
                    gap = np.linalg.norm(Z[k] - centre)
                    if gap > r:
                        Z[k] = centre + (Z[k] - centre) * (r / gap)
                for nodes, centres, r in self.tubes:
                    diff = Z[nodes] - centres
                    gap = np.linalg.norm(diff, axis=1)
                    far = gap > r
                    Z[nodes[far]] = centres[far] + diff[far] * (r / gap[far])[:, None]
                Z = np.clip(Z, self.lower, self.upper)
                if self.violation(Z, keep_out=False) <= 1e-12 * (1.0 + np.abs(Z).max()):
                    break
        scale = 1.0 + float(np.abs(Z).max())
        return Z, not self.custom and self.violation(Z, keep_out=False) <= 1e-9 * scale

    def violation(self, Y: np.ndarray, keep_out: bool = True) -> float:
        """Largest violation of any hard constraint by nodes Y (N, d) [data units]; 0 when all hold.
        Keep-out regions count their nodes only (segments: :func:`elmap_cvx.core.keepout.clearances`)."""
        worst = 0.0
        for k in self.keep_outs if keep_out else ():
            worst = max(worst, -float(k.clearance(Y).min()))
        for k, p in self.pins.items():
            worst = max(worst, float(np.linalg.norm(Y[k] - p)))
        for k, c, r in self.balls:
            worst = max(worst, float(np.linalg.norm(Y[k] - c)) - r)
        worst = max(worst, float(np.max(self.lower - Y, initial=0.0)), float(np.max(Y - self.upper, initial=0.0)))
        for nodes, normal, offset in self.halfspaces:
            worst = max(worst, float(np.max((Y[nodes] @ normal - offset) / np.linalg.norm(normal))))
        for nodes, centres, r in self.tubes:
            worst = max(worst, float(np.max(np.linalg.norm(Y[nodes] - centres, axis=1))) - r)
        return max(worst, 0.0)


def compile_constraints(constraints: Sequence[object], n_nodes: int, dim: int) -> ConstraintSet:
    """Resolve hard constraints for N nodes and d dimensions, and detect cheap infeasibilities.

    Raises ValueError for wrong types, dimensions or node indices, and :class:`InfeasibleConstraints`
    (naming the constraints) when two via-points pin one node to different places, a via-point lies
    outside a box, half-space or tube on its node, or boxes on one node do not intersect."""
    cs = ConstraintSet(n_nodes, dim, objects=tuple(constraints))
    pin_source: dict[int, ViaPoint] = {}
    box_source: list[tuple[Box, np.ndarray]] = []
    for c in constraints:
        if not isinstance(c, CONSTRAINT_TYPES):
            raise ValueError(
                f"constraints: expected ViaPoint, Box, HalfSpace, Tube, KeepOut or CvxpyConstraint, "
                f"got {type(c).__name__}"
            )
        if c.dim is not None and c.dim != dim:
            raise ValueError(f"constraints: {c!r} has dimension {c.dim} but the data has d={dim}")
        if isinstance(c, ViaPoint):
            k = c.node_index(n_nodes)
            if c.soft:
                continue
            if c.radius > 0:
                cs.balls.append((k, c.position, c.radius))
            elif k in cs.pins:
                if not np.allclose(cs.pins[k], c.position, rtol=0, atol=1e-12 * (1 + np.abs(c.position).max())):
                    raise _conflict(f"two via-points pin node {k} to different positions", pin_source[k], c)
            else:
                cs.pins[k], pin_source[k] = c.position, c
        elif isinstance(c, Box):
            idx = c.node_indices(n_nodes)
            cs.lower[idx] = np.maximum(cs.lower[idx], c.lower)
            cs.upper[idx] = np.minimum(cs.upper[idx], c.upper)
            box_source.append((c, idx))
        elif isinstance(c, HalfSpace):
            cs.halfspaces.append((c.node_indices(n_nodes), c.normal, c.offset))
        elif isinstance(c, Tube):
            idx = c.node_indices(n_nodes)
            cs.tubes.append((idx, c.centres(n_nodes)[idx], c.radius))
        elif isinstance(c, KeepOut):
            cs.keep_outs.append(c)
        else:
            cs.custom.append(c)
    _check_cheap_infeasibility(cs, pin_source, box_source, constraints)
    return cs
