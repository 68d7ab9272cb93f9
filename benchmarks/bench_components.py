"""Speed of the building blocks against the issue's targets, BLAS pinned to one thread.

    python benchmarks/bench_components.py

Douglas-Peucker (N = 100 of 1000 points; target well under 10 ms, the published one took 0.46 s),
distance-based initialisation, curvature weights and the discrete Fréchet distance (1000 x 100;
target a few ms), each the median of 50 calls on LASA Angle demo 0.
"""

from __future__ import annotations

import statistics
import time

from threadpoolctl import threadpool_limits

import elmap_cvx as em
from elmap_cvx.core import initialisation, weights
from elmap_cvx import metrics


def median_ms(fn, repeats: int = 50) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    X = em.datasets.lasa("Angle")[0].positions
    nodes = em.fit(X, n_nodes=100).nodes
    with threadpool_limits(limits=1):
        rows = [
            ("Douglas-Peucker, N = 100 of M = 1000", median_ms(lambda: initialisation.douglas_peucker(X, 100))),
            ("distance-based init, N = 100", median_ms(lambda: initialisation.distance(X, 100))),
            ("curvature weights, T = 1000", median_ms(lambda: weights.curvature(X))),
            ("discrete Fréchet, 1000 x 100", median_ms(lambda: metrics.frechet(X, nodes))),
            ("angular dissimilarity, 1000 x 100", median_ms(lambda: metrics.angular_dissimilarity(X, nodes))),
        ]
    print("| operation (BLAS 1 thread, median of 50) | ms |\n|---|---|")
    for name, ms in rows:
        print(f"| {name} | {ms:.3f} |")


if __name__ == "__main__":
    main()
