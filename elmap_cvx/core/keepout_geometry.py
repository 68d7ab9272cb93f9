"""Geometry of keep-out regions (:mod:`elmap_cvx.core.keepout`): the nearest point of a region and its
supporting plane (:func:`support`), the point of a segment nearest a region (:func:`segment_nearest`), the
least clearance of every node and segment of a map (:func:`clearances`) and a ball holding a region."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..constraints import Box, Capsule, KeepOut, Sphere

__all__ = ["support", "segment_nearest", "clearances"]

_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)


def support(region: object, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest points of ``region`` to points X outside or on it, and the outward unit normals there: the
    plane n . (y - p) = 0 supports the region at p. Another region type is a ValueError.

    Parameters
    ----------
    region : Sphere, Capsule or Box
    X : (k, d) array_like, points outside or on the region [data units]

    Returns
    -------
    P : (k, d) ndarray, the nearest points [data units]
    n : (k, d) ndarray, the outward unit normals
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if isinstance(region, Sphere):
        diff = X - region.centre
        n = diff / np.linalg.norm(diff, axis=1)[:, None]
        return region.centre + region.radius * n, n
    if isinstance(region, Capsule):
        s = region.axis_points(X)
        diff = X - s
        n = diff / np.linalg.norm(diff, axis=1)[:, None]
        return s + region.radius * n, n
    if isinstance(region, Box):
        P = np.clip(X, region.lower, region.upper)
        diff = X - P
        gap = np.linalg.norm(diff, axis=1)
        n = np.zeros_like(X)
        out = gap > 0
        n[out] = diff[out] / gap[out, None]
        if (~out).any():  # on the surface: the normal of the face it lies on
            centre, half = 0.5 * (region.lower + region.upper), 0.5 * (region.upper - region.lower)
            q = (X[~out] - centre) / half
            k = np.argmax(np.abs(q), axis=1)
            rows = np.flatnonzero(~out)
            n[rows, k] = np.sign(q[np.arange(rows.size), k])
        return P, n
    raise ValueError(f"keep-out: unknown region {region!r}")


def segment_nearest(keep: KeepOut, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For segments [A_s, B_s]: the point nearest the region, and the clearance there.

    The signed distance to a convex set is convex along a segment: exact for a sphere (projection of
    the centre), golden-section search to 1e-16 in t for capsules and boxes, both ends compared.

    Parameters
    ----------
    keep : KeepOut
    A, B : (s, d) ndarray, the segments' ends [data units]

    Returns
    -------
    t : (s,) ndarray, the parameter in [0, 1] of the nearest point A + t (B - A)
    clearance : (s,) ndarray, the least clearance along each segment [data units]
    """
    A, B = np.atleast_2d(A), np.atleast_2d(B)
    D = B - A
    if isinstance(keep.region, Sphere):
        dd = np.einsum("ij,ij->i", D, D)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(dd > 0, np.einsum("ij,ij->i", keep.region.centre - A, D) / dd, 0.0)
        t = np.clip(t, 0.0, 1.0)
        return t, keep.clearance(A + t[:, None] * D)

    def f(t):
        return keep.clearance(A + t[:, None] * D)

    lo, hi = np.zeros(A.shape[0]), np.ones(A.shape[0])
    c, d = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(80):
        left = fc < fd
        hi, lo = np.where(left, d, hi), np.where(left, lo, c)
        c_new, d_new = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
        # one of the two interior points carries over; recomputing both keeps the code short
        c, d, fc, fd = c_new, d_new, f(c_new), f(d_new)
    t = 0.5 * (lo + hi)
    cand = np.column_stack([np.zeros_like(t), t, np.ones_like(t)])
    vals = np.column_stack([f(cand[:, 0]), f(t), f(cand[:, 2])])
    best = np.argmin(vals, axis=1)
    rows = np.arange(t.size)
    return cand[rows, best], vals[rows, best]


def clearances(nodes: np.ndarray, keep_outs: Sequence[KeepOut]) -> tuple[np.ndarray, np.ndarray]:
    """Least clearance over all regions, dist(., K) - margin, of every node and of every segment: >= 0 when
    the keep-outs hold (negative: how deep inside).

    Parameters
    ----------
    nodes : (N, d) array_like [data units]
    keep_outs : sequence of KeepOut

    Returns
    -------
    node : (N,) ndarray [data units]
    segment : (N-1,) ndarray [data units]
    """
    Y = np.asarray(nodes, dtype=float)
    node = np.full(Y.shape[0], np.inf)
    seg = np.full(max(Y.shape[0] - 1, 0), np.inf)
    for k in keep_outs:
        node = np.minimum(node, k.clearance(Y))
        if seg.size:
            seg = np.minimum(seg, segment_nearest(k, Y[:-1], Y[1:])[1])
    return node, seg


def _bounding_ball(region: Sphere | Capsule | Box) -> tuple[np.ndarray, float]:
    """A ball (centre (d,), radius [data units]) holding the region."""
    if isinstance(region, Sphere):
        return region.centre, region.radius
    if isinstance(region, Capsule):
        return 0.5 * (region.a + region.b), 0.5 * float(np.linalg.norm(region.b - region.a)) + region.radius
    return 0.5 * (region.lower + region.upper), 0.5 * float(np.linalg.norm(region.upper - region.lower))
