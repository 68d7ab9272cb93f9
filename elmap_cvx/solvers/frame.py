"""The unit-free frame every M-step is posed in: data centred and scaled to unit half-extent.

Data come in millimetres, metres or pixels; solver tolerances, regularisation and the LP checks do
not. With o (d,) the centre of the data's bounding box and L a power of two near its half extent,

    Y = 1 o^T + L Z,

and since E and S annihilate constant columns (they are built from differences),

    tr(Y^T A Y) - 2 tr(c^T Y) = L^2 [ tr(Z^T A Z) - 2 tr(c'^T Z) ] + const,   c' = (c - v o^T) / L,

so the M-step in Z has the same matrix A = diag(v) + E + S, the centres c' and the constraints
mapped to Z: pins and box bounds (p - o) / L, half-spaces with unit normals n^ = n / |n| and offsets
(h - n . o) / (|n| L), balls and tubes with centres (c - o) / L and radii r / L. L is a power of two,
so scaling adds no rounding of its own; only the translation does.

:func:`scaled_constraints` also removes rows that say nothing new, which some QP solvers cannot
take (an equality and an active bound on the same coordinate are linearly dependent): box bounds,
half-spaces, balls and tubes on pinned nodes (the pin is checked to satisfy them when the constraints
are compiled), and repeated half-spaces on one node (same unit normal: the tightest offset is kept).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..constraints import ConstraintSet, CvxpyConstraint

__all__ = ["Frame", "frame_of", "scaled_constraints"]


@dataclass(frozen=True)
class Frame:
    """Y = o + L Z: ``origin`` o (d,) [data units], ``length`` L [data units], a power of two."""

    origin: np.ndarray
    length: float

    def to_unit(self, Y: np.ndarray) -> np.ndarray:
        """Z = (Y - o) / L for nodes or points (..., d)."""
        return (np.asarray(Y, dtype=float) - self.origin) / self.length

    def from_unit(self, Z: np.ndarray) -> np.ndarray:
        """Y = o + L Z."""
        return self.origin + self.length * np.asarray(Z, dtype=float)

    def centres(self, v: np.ndarray, c: np.ndarray) -> np.ndarray:
        """c' = (c - v o^T) / L: the weighted cluster centres of the M-step in Z."""
        return (np.asarray(c, dtype=float) - np.asarray(v, dtype=float)[:, None] * self.origin) / self.length

    @property
    def dim(self) -> int:
        """d, the dimension of the data."""
        return self.origin.shape[0]


def frame_of(points: np.ndarray) -> Frame:
    """The frame of a point set (M, d): o the centre of its bounding box, L the power of two nearest
    its largest half extent (1 for a single point at the origin; |o| rounded for a single point)."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2:
        P = P.reshape(0, 1)
    elif not np.isfinite(P).all():
        P = P[np.isfinite(P).all(axis=1)]
    if P.size == 0:
        return Frame(np.zeros(P.shape[1] if P.ndim == 2 else 1), 1.0)
    lo, hi = P.min(axis=0), P.max(axis=0)
    origin = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo))
    if not half > 0:
        half = max(float(np.abs(origin).max()), 1.0) if np.abs(origin).max() > 0 else 1.0
    return Frame(origin, float(2.0 ** np.round(np.log2(half))))


def _custom_in_frame(c: CvxpyConstraint, frame: Frame) -> CvxpyConstraint:
    """The user's ``function(Y)`` called on the node expression o + L Z built from Z."""
    origin, length, fn = frame.origin.copy(), frame.length, c.function

    def in_data_units(Z: Any) -> Any:  # a cvxpy expression (N, d) in, the user's constraint(s) out
        return fn(length * Z + np.tile(origin, (Z.shape[0], 1)))

    return CvxpyConstraint(in_data_units, name=c.name or getattr(fn, "__name__", "function"))


def scaled_constraints(cs: ConstraintSet, frame: Frame) -> ConstraintSet:
    """The hard constraints of ``cs`` in the unit-free frame, with redundant rows removed (module
    docstring). ``objects`` keeps the user's constraint objects (for messages)."""
    o, L = frame.origin, frame.length
    pinned = np.zeros(cs.n_nodes, dtype=bool)
    pinned[list(cs.pins)] = True
    out = ConstraintSet(cs.n_nodes, cs.dim, objects=cs.objects)
    out.pins = {k: (np.asarray(p, dtype=float) - o) / L for k, p in cs.pins.items()}
    out.lower = (cs.lower - o) / L
    out.upper = (cs.upper - o) / L
    out.lower[pinned] = -np.inf
    out.upper[pinned] = np.inf
    seen: dict[tuple[Any, ...], int] = {}  # (unit normal..., (nodes...)) -> index in out.halfspaces
    for nodes, normal, offset in cs.halfspaces:
        norm = float(np.linalg.norm(normal))
        unit = np.asarray(normal, dtype=float) / norm
        h = (float(offset) - float(normal @ o)) / (norm * L)
        keep = nodes[~pinned[nodes]]
        if keep.size == 0:
            continue
        key = tuple(np.round(unit, 12)) + (tuple(keep.tolist()),)
        if key in seen:  # the same half-space on the same nodes: keep the tighter offset
            i = seen[key]
            out.halfspaces[i] = (out.halfspaces[i][0], out.halfspaces[i][1], min(out.halfspaces[i][2], h))
            continue
        seen[key] = len(out.halfspaces)
        out.halfspaces.append((keep, unit, h))
    out.balls = [(k, (np.asarray(c, dtype=float) - o) / L, r / L) for k, c, r in cs.balls if not pinned[k]]
    for nodes, centres, r in cs.tubes:
        keep = ~pinned[nodes]
        if keep.any():
            out.tubes.append((nodes[keep], (centres[keep] - o) / L, r / L))
    out.custom = [_custom_in_frame(c, frame) for c in cs.custom]
    return out
