"""Keep-out regions (Sphere, Capsule, bounded Box) that every node and segment of the map stays outside."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from ..numerics.validate import checked_number, finite_vector
from .box import Box
from ._value import value_semantics


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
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


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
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


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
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
