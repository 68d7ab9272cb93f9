"""The initial map of a fit with keep-out regions (:mod:`elmap_cvx.core.keepout`): every stretch that
enters a region routed onto a circular detour around it (:func:`route_around`), and :class:`KeepOutError`,
which the routing and the M-step of :mod:`elmap_cvx.core.keepout` raise."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..constraints import KeepOut
from .keepout_geometry import _bounding_ball, clearances

__all__ = ["KeepOutError", "route_around", "DELTA"]

#: relative (to the frame's half extent L) extra clearance of every plane of core.keepout and of the routed map
DELTA = 1e-6


class KeepOutError(RuntimeError):
    """Keep-out regions could not be honoured (no initial map around them, a wrong M-step, or EM did not
    settle within max_iter).

    Parameters
    ----------
    message : str
    nodes : (N, d) array_like
        The closest iterate: the last feasible one (or the routed initial map) [data units]; kept as a copy.
    iteration : int; its EM iteration
    energy : float; its energy [data units^2] (NaN when unknown)

    Attributes
    ----------
    nodes : (N, d) ndarray
    iteration : int
    energy : float
    """

    def __init__(self, message: str, nodes: np.ndarray, iteration: int = 0, energy: float = np.nan) -> None:
        super().__init__(message)
        self.nodes, self.iteration, self.energy = np.array(nodes, dtype=float), iteration, energy


def route_around(Y: np.ndarray, keep_outs: Sequence[KeepOut], pinned: Sequence[int], length: float) -> np.ndarray:
    """A copy of the initial map Y (N, d) with every stretch that enters a region (a node or a
    segment closer than the margin) moved onto a detour around the region's bounding ball B(c, R)
    (R = 1.01 (radius + margin)): the stretch's nodes go on a circular arc in the plane of c and the
    two clean nodes at its ends, at radius R / cos(pi / 12), at most pi / 6 apart, so every new segment
    keeps distance >= R from c (a chord between points at radii >= R / cos(D / 2), D apart, does).
    Stretches are widened until their end nodes lie beyond that radius. Raises KeepOutError when a
    stretch holds a pinned node or the whole map, when d = 1, or when the routed map still cuts a region.

    Parameters
    ----------
    Y : (N, d) ndarray, the initial map [data units]
    keep_outs : sequence of KeepOut
    pinned : sequence of int, nodes that must not move
    length : float, the data's length scale L [data units] (stretches closer than DELTA L are routed)

    Returns
    -------
    (N, d) ndarray, the routed map
    """
    Y = np.array(Y, dtype=float, copy=True)
    N, dim = Y.shape
    held = set(int(k) for k in pinned)
    step = np.pi / 6
    for keep in keep_outs:
        node_c, seg_c = clearances(Y, [keep])
        bad = node_c < DELTA * length
        bad[:-1] |= seg_c < DELTA * length
        bad[1:] |= seg_c < DELTA * length
        if not bad.any():
            continue
        if dim < 2:
            raise KeepOutError(f"keep-out: a 1-D map cannot pass {keep!r}", Y)
        centre, rho = _bounding_ball(keep.region)
        R = 1.01 * (rho + keep.margin) + DELTA * length
        R_arc = R / np.cos(step / 2)
        i = 0
        while i < N:
            if not bad[i]:
                i += 1
                continue
            j = i
            while j + 1 < N and bad[j + 1]:
                j += 1
            i0, j0 = i, j
            i, j = _widen(Y, i, j, centre, R_arc, step)
            if any(i <= k <= j for k in held):
                raise KeepOutError(
                    f"keep-out: cannot route the initial map around {keep!r} without moving a "
                    f"pinned node (nodes {i}..{j}): the region may be unavoidable between the "
                    "via-points; otherwise give init= a map outside it",
                    Y,
                )
            if i == 0 and j == N - 1:  # every node in it, or a detour (an arc of 6 steps) needs them all
                few = f"the initial map enters {keep!r} at nodes {i0}..{j0} and has too few nodes ({N}) to go around"
                why = (
                    f"the whole initial map lies in {keep!r};" if (node_c <= 0).all() else few + ": use more nodes, or"
                )
                raise KeepOutError(f"keep-out: {why} give init= a map outside the region", Y)
            Y[i : j + 1] = _arc(Y, i, j, centre, R_arc)
            bad[i : j + 1] = False
            i = j + 1
    node_c, seg_c = clearances(Y, keep_outs)
    if min(node_c.min(), seg_c.min(initial=np.inf)) < 0:
        raise KeepOutError(
            "keep-out: the initial map routed around the regions still cuts one (regions "
            "too close to each other?); give init= a map outside them",
            Y,
        )
    return Y


def _widen(Y, i, j, centre, R_arc, step):
    """Widen the stretch i..j until its outside neighbours lie beyond R_arc and the arc between them
    needs steps of at most ``step``."""
    N = Y.shape[0]
    while True:
        grow = False
        if i > 0 and np.linalg.norm(Y[i - 1] - centre) < R_arc * (1 + 1e-9):
            i, grow = i - 1, True
        if j < N - 1 and np.linalg.norm(Y[j + 1] - centre) < R_arc * (1 + 1e-9):
            j, grow = j + 1, True
        if not grow:
            n_steps = (j - i + 2) - (i == 0) - (j == N - 1)
            if n_steps * step >= np.pi or (i == 0 and j == N - 1):
                return i, j
            i, j = max(i - 1, 0), min(j + 1, N - 1)


def _arc(Y, i, j, centre, R_arc):
    """Nodes i..j on the arc of radius R_arc from the direction of node i-1 (or node i) to that of
    node j+1 (or node j), in their plane through the centre."""
    N, dim = Y.shape
    start = Y[i - 1] if i > 0 else Y[i]
    end = Y[j + 1] if j < N - 1 else Y[j]
    u1 = _unit(start - centre, dim)
    w = (end - centre) - ((end - centre) @ u1) * u1
    if np.linalg.norm(w) < 1e-9 * np.linalg.norm(end - centre):  # opposite sides: the stretch's side
        w = np.mean(Y[i : j + 1] - centre, axis=0)
        w = w - (w @ u1) * u1
        if np.linalg.norm(w) < 1e-9 * R_arc:
            w = np.eye(dim)[int(np.argmin(np.abs(u1)))]
            w = w - (w @ u1) * u1
    u2 = w / np.linalg.norm(w)
    phi = float(np.arctan2((end - centre) @ u2, (end - centre) @ u1))
    k = j - i + 1
    first = 1 if i > 0 else 0
    n_steps = k + (i > 0) + (j < N - 1) - 1
    theta = phi * (np.arange(k) + first) / n_steps
    return centre + R_arc * (np.cos(theta)[:, None] * u1 + np.sin(theta)[:, None] * u2)


def _unit(v, dim):
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.eye(dim)[0]
