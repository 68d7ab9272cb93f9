"""The combined E-step of an orientation elastic map (:mod:`elmap_cvx.core.orientation_map`): every data
point to the node minimising ||g_j - y_i||^2 + s^2 theta(Q_j, R_i)^2, exactly (candidates pruned by position,
exact angles)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .so3 import qangle as _qangle, qrel as _qrel, quat as _quat


def _combined_estep(G, qQ, Y, R, s2: float, previous: np.ndarray | None, k: int = 8):
    """argmin_i ||g_j - y_i||^2 + s^2 theta(Q_j, R_i)^2 for every j, and that distance (exact).

    The combined distance of a reference node (the previous one, else the nearest by position) bounds
    the answer, so only nodes no farther than that by position are candidates: the ``k`` nearest within
    the bound from a k-d tree (all nodes within it, from the dense distance matrix, for the points whose
    k slots all fill). Their exact angles decide, and a tie keeps the reference, so the data term never
    increases."""
    M, N = G.shape[0], Y.shape[0]
    qR = _quat(R)

    def exact(a, rows=slice(None)):
        return np.sum((G[rows] - Y[a]) ** 2, axis=1) + s2 * _qangle(_qrel(qQ[rows], qR[a])) ** 2

    tree = cKDTree(Y)
    ref = tree.query(G)[1] if previous is None else previous
    dr = exact(ref)
    k = min(k, N)
    bound = np.sqrt(dr) * (1.0 + 1e-9) + 1e-12 * (1.0 + np.abs(G).max())
    dd, idx = tree.query(G, k=k)
    dd, idx = dd.reshape(M, k), idx.reshape(M, k)
    found = dd <= bound[:, None]
    fr, fc = np.nonzero(found)
    val = np.full((M, k), np.inf)
    val[fr, fc] = exact(idx[fr, fc], fr)  # only the pairs within the bound
    cand = np.where(found.any(axis=1), idx[np.arange(M), np.argmin(val, axis=1)], ref)
    crowded = np.flatnonzero(found[:, -1])  # maybe more than k candidates: all nodes within the bound
    if crowded.size:
        d2 = np.sum((G[crowded, None, :] - Y[None, :, :]) ** 2, axis=2)
        r_, c_ = np.nonzero(d2 <= (bound[crowded] ** 2)[:, None])
        v = exact(c_, crowded[r_])
        order = np.lexsort((v, r_))
        first = np.unique(r_[order], return_index=True)[1]
        cand[crowded[r_[order[first]]]] = c_[order[first]]
    dist = exact(cand)
    keep = dr <= dist
    return np.where(keep, ref, cand), np.where(keep, dr, dist)
