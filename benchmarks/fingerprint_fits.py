"""A bit-exact fingerprint of 25 plain fits: has a change left the published iteration untouched?

SHA-256 over the nodes, energies, assignment, weights, iteration count and energy terms of: the first
demonstration of 12 LASA shapes; the hard-constrained tasks (3 via-points + box, active-set) of every
5th shape; all 7 demonstrations of Angle and Sine; GShape with the jerk, uniform and jerk-published
weights; a noisy 3-D helix far from the origin (+1e3) with ``stop="movement"`` and with
``stop="energy"``. All with ``accelerate=False`` (the default). Run it before and after a change that
should not alter results; equal hashes mean equal bits.

    python benchmarks/fingerprint_fits.py

Recorded: 25 fits b7c18aad9f6eff4f8e9d3b297a87d2d63eced8007f6b7a205388a9d46696ae9e (4f01892 to 90b00b4,
x86_64, numpy 2.4.6, OpenBLAS on one thread). Rounding depends on the CPU and the libraries, so compare
hashes made on one machine.
"""

from __future__ import annotations

import hashlib

import numpy as np
from threadpoolctl import threadpool_limits

import elmap_cvx as em
from elmap_cvx.paper.solver_comparison import lasa_task

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001)


def fits():
    """The 25 Reproductions, in a fixed order."""
    shapes = em.datasets.lasa_shapes()
    for s in shapes[:12]:
        yield em.fit(em.datasets.lasa(s)[0], **SETTINGS)
    for s in shapes[::5]:
        task = lasa_task(s)
        yield em.fit(task.demo, **SETTINGS, constraints=task.hard, solver="active-set")
    for s in ("Angle", "Sine"):
        yield em.fit([d.positions for d in em.datasets.lasa(s)], **SETTINGS)
    for weights in ("jerk", "uniform", "jerk-published"):
        yield em.fit(em.datasets.lasa("GShape")[0], **SETTINGS, weights=weights)
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 500)
    X = np.c_[np.cos(6 * t), np.sin(6 * t), t] + 0.01 * rng.standard_normal((500, 3)) + 1e3
    yield em.fit(X, n_nodes=40, stop="movement")
    yield em.fit(X, n_nodes=40, stop="energy", init="naive")


def main() -> None:
    h = hashlib.sha256()
    n = 0
    with threadpool_limits(1):
        for r in fits():
            terms = np.array([r.energy.approximation, r.energy.stretching, r.energy.bending])
            for a in (r.nodes, r.energies, r.assignment, r.weights, np.array([r.iterations]), terms):
                h.update(np.ascontiguousarray(a).tobytes())
            n += 1
    print(n, "fits", h.hexdigest())


if __name__ == "__main__":
    main()
