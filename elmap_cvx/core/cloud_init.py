"""An initial map for an unordered point cloud: k-means centres along the longest path of their
minimum spanning tree (``fit(..., init="cloud")``).

The paper's initialisations ("naive", "distance", ...) walk the rows of G in their order, which is the
time order of a demonstration. A cloud without that order (a point cloud from a depth camera, shuffled
samples of many noisy demonstrations) gives them a map that jumps back and forth across the data, and
EM then spends hundreds of iterations unfolding it (on 100,000 noisy points along a helix, N = 100: more
than 1,000 iterations, see benchmarks/results_acceleration.md). The principal-curve literature starts from
a tree instead (e.g. Kegl et al.'s polygonal line algorithm grows a curve; ElPiGraph and SimplePPT start
from the minimum spanning tree of cluster centres). Here:

1. ``coarse`` centres by k-means (k-means++ seeding, a few Lloyd iterations with the exact E-step of
   :mod:`elmap_cvx.core.estep`) on a random subsample of the cloud (at most 50 points per centre);
   ``coarse`` = min(n_nodes, 100) by default, coarse enough that neighbouring centres are further apart
   than the noise, so the tree follows the curve rather than the noise;
2. the minimum spanning tree of the centres (complete graph, Euclidean edge lengths), and its longest
   path (two sweeps of shortest paths: the farthest centre from any centre is one end of a longest path);
3. that path, oriented to start at the end nearer the first row of G, resampled to ``n_nodes`` nodes at
   equal arc length [data units].

Centres off the longest path (short side branches of the tree) are left out: the map is a curve. The
result depends on ``seed`` (the subsample and the seeding), not on the units: translating or scaling the
cloud translates or scales the map.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree, shortest_path
from scipy.spatial.distance import pdist, squareform

from .estep import nearest_nodes

__all__ = ["cloud_nodes", "kmeans_centres", "longest_tree_path"]


def kmeans_centres(S: np.ndarray, k: int, rng: np.random.Generator, iterations: int = 10) -> np.ndarray:
    """k-means centres of the points S: k-means++ seeding (Arthur & Vassilvitskii 2007), then ``iterations``
    Lloyd steps (nearest centre, mean).

    Parameters
    ----------
    S : (n, d) ndarray
        The points [data units].
    k : int
        The number of centres asked for.
    rng : numpy.random.Generator
        For the seeding.
    iterations : int
        Lloyd steps.

    Returns
    -------
    (k', d) ndarray
        k' <= k centres (empty clusters dropped).
    """
    n = len(S)
    k = min(k, n)
    centres = np.empty((k, S.shape[1]))
    centres[0] = S[rng.integers(n)]
    d2 = np.sum((S - centres[0]) ** 2, axis=1)
    for j in range(1, k):
        total = float(d2.sum())
        if total <= 0.0:  # fewer distinct points than k
            centres = centres[:j]
            break
        centres[j] = S[rng.choice(n, p=d2 / total)]
        d2 = np.minimum(d2, np.sum((S - centres[j]) ** 2, axis=1))
    for _ in range(iterations):
        labels, _ = nearest_nodes(S)(centres)
        counts = np.bincount(labels, minlength=len(centres))
        sums = np.zeros_like(centres)
        np.add.at(sums, labels, S)
        keep = counts > 0
        new = sums[keep] / counts[keep, None]
        if new.shape == centres.shape and np.array_equal(new, centres):
            break
        centres = new
    return centres


def longest_tree_path(points: np.ndarray) -> np.ndarray:
    """Indices of the longest path (by Euclidean length) of the minimum spanning tree of ``points``.

    Parameters
    ----------
    points : (k, d) ndarray

    Returns
    -------
    ndarray of int
        The path's point indices, end to end (all points when k < 2).
    """
    if len(points) < 2:
        return np.arange(len(points))
    tree = minimum_spanning_tree(squareform(pdist(points)))
    tree = tree + tree.T
    far = shortest_path(tree, directed=False, indices=0)
    a = int(np.argmax(far))
    dist, pred = shortest_path(tree, directed=False, indices=a, return_predecessors=True)
    b = int(np.argmax(dist))
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return np.array(path[::-1])


def _resample(P: np.ndarray, n: int) -> np.ndarray:
    """n points at equal arc length along the polyline P (m, d)."""
    s = np.concatenate([[0.0], np.cumsum(np.sqrt(np.sum(np.diff(P, axis=0) ** 2, axis=1)))])
    if s[-1] <= 0.0:
        return np.repeat(P[:1], n, axis=0)
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, P[:, j]) for j in range(P.shape[1])])


def cloud_nodes(
    G: np.ndarray, n_nodes: int, coarse: int | None = None, seed: int = 0, lloyd_iterations: int = 10
) -> np.ndarray:
    """Initial nodes for an unordered cloud: the module docstring.

    Parameters
    ----------
    G : (M, d) array_like
        The cloud, M >= 2 [data units].
    n_nodes : int
        N.
    coarse : int, optional
        Number of k-means centres, >= 2 (default min(n_nodes, 100)).
    seed : int
        Seed of the subsample and of the seeding.
    lloyd_iterations : int
        Lloyd steps of the k-means.

    Returns
    -------
    (N, d) ndarray
        The nodes [data units].

    Raises
    ------
    ValueError
        G not (M, d) with M >= 2, or ``coarse`` not an integer >= 2.
    """
    G = np.asarray(G, dtype=float)
    if G.ndim != 2 or len(G) < 2:
        raise ValueError(f"init 'cloud': G must be (M, d) with M >= 2, got shape {G.shape}")
    if coarse is None:
        coarse = min(n_nodes, 100)
    if isinstance(coarse, bool) or not isinstance(coarse, (int, np.integer)) or coarse < 2:
        raise ValueError(f"init 'cloud': coarse must be an integer >= 2, got {coarse!r}")
    rng = np.random.default_rng(seed)
    m = min(len(G), 50 * int(coarse))
    S = G[np.sort(rng.choice(len(G), m, replace=False))] if m < len(G) else G
    centres = kmeans_centres(S, int(coarse), rng, lloyd_iterations)
    P = centres[longest_tree_path(centres)]
    if len(P) > 1 and np.sum((P[-1] - G[0]) ** 2) < np.sum((P[0] - G[0]) ** 2):
        P = P[::-1]
    return _resample(P, n_nodes)
