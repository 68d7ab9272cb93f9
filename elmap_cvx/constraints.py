"""Constraints on the nodes of an elastic map, and their compiled form for the M-step solvers.

Every constraint works in any dimension d and names the nodes it acts on (each class below gives its equation).
Soft constraints (``ViaPoint(..., soft=True)``) are what the paper does (Sec. IV-B and its published code): node k of
the initial map is moved onto the point, and the point is inserted into the data G with a heavy weight, by default the
published rule ``w_c = (M + n) d`` (M demonstration points, n the number of constraint points inserted so far, this one
included, d the dimension: 2002 for one 1000 x 2 demo). The point then pulls on whichever node is nearest, so it is met
only approximately. Hard constraints (the default) are enforced exactly by the M-step solver at every EM iteration."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence, Union

import numpy as np

from .numerics.onepass import any_finite
from .numerics.validate import (
    NodeSelection,
    check_node_selection,
    checked_number,
    finite_vector,
    nodes_repr,
    select_nodes,
)


class InfeasibleConstraints(ValueError):
    """The hard constraints cannot all hold; the message names the constraints in conflict."""


@dataclass(frozen=True, repr=False)
class ViaPoint:
    """Node k passes through ``position``, exactly (radius 0) or within ``radius`` (a second-order cone).

    Parameters
    ----------
    position : (d,) array_like [data units]
    node, phase : int (node k, -1: the last) or float (phase s in [0, 1], k = round(s (N-1))); give exactly one
    radius : float >= 0 [data units]; > 0: the node only has to stay within that ball around position
    soft : bool; True inserts the point as heavy-weight data the way the paper does (module docstring)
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


@dataclass(frozen=True, repr=False)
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


@dataclass(frozen=True, repr=False)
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


@dataclass(frozen=True, repr=False)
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


@dataclass(frozen=True, repr=False)
class CvxpyConstraint:
    """Extra constraints written in CVXPY, DPP-compliant and convex; only ``cvxpy:*`` solvers take them.

    Parameters
    ----------
    function : callable
        ``function(Y)`` gets the (N, d) node expression (affine in the backend's unit-free Variable, used like
        a Variable) and returns a list of CVXPY constraints.
    name : str, a label for messages
    """

    function: Callable
    name: str = ""

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise ValueError(f"CvxpyConstraint: function must be callable, got {self.function!r}")

    dim = None  # any dimension

    def __repr__(self) -> str:
        return f"CvxpyConstraint({self.name or getattr(self.function, '__name__', 'function')})"


@dataclass(frozen=True, repr=False)
class Sphere:
    """The ball ||x - centre|| <= radius; a disc in 2-D.

    Parameters
    ----------
    centre : (d,) array_like [data units]
    radius : float > 0 [data units]"""

    centre: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", finite_vector(self.centre, "Sphere: centre"))
        object.__setattr__(self, "radius", checked_number(self.radius, "Sphere: radius", strict=True))

    @property
    def dim(self) -> int:
        """Dimension d of the space the ball lives in."""
        return self.centre.shape[0]

    def signed_distance(self, X: np.ndarray) -> np.ndarray:
        """||x - centre|| - radius for points X (k, d): > 0 outside, < 0 inside [data units]."""
        return np.linalg.norm(np.atleast_2d(X) - self.centre, axis=1) - self.radius

    def __repr__(self) -> str:
        return f"Sphere({np.round(self.centre, 6).tolist()}, {self.radius:g})"


@dataclass(frozen=True, repr=False)
class Capsule:
    """Points within ``radius`` of the segment [a, b]: a rod, an arm link.

    Parameters
    ----------
    a, b : (d,) array_like [data units]
    radius : float > 0 [data units]"""

    a: np.ndarray
    b: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", finite_vector(self.a, "Capsule: a"))
        object.__setattr__(self, "b", finite_vector(self.b, "Capsule: b"))
        if self.a.shape != self.b.shape:
            raise ValueError(f"Capsule: a and b have different lengths ({self.a.size} and {self.b.size})")
        object.__setattr__(self, "radius", checked_number(self.radius, "Capsule: radius", strict=True))

    @property
    def dim(self) -> int:
        """Dimension d of the space the capsule lives in."""
        return self.a.shape[0]

    def axis_points(self, X: np.ndarray) -> np.ndarray:
        """The nearest point of the segment [a, b] to each point of X (k, d)."""
        X, ab = np.atleast_2d(X), self.b - self.a
        t = np.clip((X - self.a) @ ab / ab.dot(ab), 0.0, 1.0) if ab.any() else np.zeros(X.shape[0])
        return self.a + t[:, None] * ab

    def signed_distance(self, X: np.ndarray) -> np.ndarray:
        """dist(x, [a, b]) - radius for points X (k, d) [data units]."""
        return np.linalg.norm(np.atleast_2d(X) - self.axis_points(X), axis=1) - self.radius

    def __repr__(self) -> str:
        return f"Capsule({np.round(self.a, 6).tolist()}, {np.round(self.b, 6).tolist()}, {self.radius:g})"


@dataclass(frozen=True, repr=False)
class KeepOut:
    """Every node and every segment between nodes stays at least ``margin`` outside ``region``.

    Parameters
    ----------
    region : Sphere, Capsule or Box (bounded, without nodes)
    margin : float >= 0 [data units]; not convex: EM uses tangent half-spaces before every M-step (core.keepout)
    """

    region: Union[Sphere, Capsule, Box]
    margin: float = 0.0

    def __post_init__(self) -> None:
        r = self.region
        if not isinstance(r, (Sphere, Capsule, Box)):
            raise ValueError(f"KeepOut: region must be a Sphere, Capsule or Box, got {type(r).__name__}")
        if isinstance(r, Box) and (
            r.nodes is not None
            or not (np.isfinite(r.lower).all() and np.isfinite(r.upper).all())
            or np.any(r.lower == r.upper)
        ):
            raise ValueError(f"KeepOut: a Box region must be bounded with lower < upper and no nodes, got {r!r}")
        object.__setattr__(self, "margin", checked_number(self.margin, "KeepOut: margin"))

    @property
    def dim(self) -> int:
        """Dimension d of the region."""
        return self.region.dim

    def clearance(self, X: np.ndarray) -> np.ndarray:
        """Signed distance of points X (k, d) to the region minus the margin: >= 0 where allowed [data
        units]. For a box, q = |x - centre| - half: ||max(q, 0)|| outside, max_k q_k (< 0) inside."""
        r = self.region
        if not isinstance(r, Box):
            return r.signed_distance(X) - self.margin
        q = np.abs(np.atleast_2d(X) - 0.5 * (r.lower + r.upper)) - 0.5 * (r.upper - r.lower)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0) - self.margin

    def __repr__(self) -> str:
        return f"KeepOut({self.region!r}, margin={self.margin:g})"


Constraint = Union[ViaPoint, Box, HalfSpace, Tube, KeepOut, CvxpyConstraint]
CONSTRAINT_TYPES = (ViaPoint, Box, HalfSpace, Tube, KeepOut, CvxpyConstraint)


# ------------------------------------------------------------------------------------------------
# compiled form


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


def _conflict(message: str, *objects: object) -> InfeasibleConstraints:
    return InfeasibleConstraints(f"{message}: " + " and ".join(repr(o) for o in objects))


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


# ------------------------------------------------------------------------------------------------
# soft constraints as the paper does them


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
