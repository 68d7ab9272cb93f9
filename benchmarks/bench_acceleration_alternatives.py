"""What else was tried to cut EM iterations on 7-demonstration LASA fits (issue 14), side by side in one run.

The issue asks for >= 3x fewer iterations *and* time than plain EM (median over the 26 shapes) at the
same or lower energy. ``fit(accelerate=True)`` (safeguarded over-relaxation) gives ~1.9x fewer
iterations and no time (results_acceleration.md). This script measures five other strategies on the
same fits, so that the next attempt starts from numbers rather than from the same ideas:

* ``overrelax``: ``fit(accelerate=True)`` as shipped.
* ``lbfgs``: limited-memory quasi-Newton on the true energy E(Y) = sum_j w_j min_i |g_j - y_i|^2 / b +
  internal, with the M-step matrix A = K + diag(v) / b as the initial inverse-Hessian (so its first step
  *is* the EM step: EM is gradient descent preconditioned by A^-1, the quasi-Newton pairs add the
  curvature the E-step's boundary moves contribute; Jamshidian & Jennrich 1997 for EM), safeguarded like
  the shipped method (accepted only when the energy is not above the current one; else the EM step),
  ending on the published rule. Memory 10.
* ``data-coarse-to-fine``: EM on every 16th, then every 4th sample, then all (each level warm-starts
  the next), the multiscale idea for large M.
* ``nodes-coarse-to-fine``: EM with N/8, N/4, N/2 nodes, each map linearly prolonged to twice the
  nodes, then N (the growing principal-curve idea; the diffusive slow mode of EM on a chain of nodes
  decays in O(N^2) iterations, a coarse chain needs fewer).
* ``mean-first``: EM on the mean demonstration (1/7 of the data), then on all seven.

Iterations are counted as full-data EM iterations: a level on a fraction f of the data counts f per
iteration. Energies are relative to plain EM's final energy (negative: lower). BLAS pinned to one thread.

Run: ``python benchmarks/bench_acceleration_alternatives.py`` (about two minutes; ``--shapes Angle,Sine``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.core.demonstration import as_demonstrations, common_length, interleave
from elmap_cvx.core.estep import nearest_nodes
from elmap_cvx.core.initialisation import initial_nodes
from elmap_cvx.core.model import ElasticMap, cluster_sums
from elmap_cvx.core.weights import data_weights
from elmap_cvx.numerics.bands import band_matvec
from elmap_cvx.paper.provenance import markdown as provenance_markdown
from elmap_cvx.solvers.banded import banded_solve

LAM, MU, N = 0.01, 0.001, 100


def lbfgs_em(G: np.ndarray, w: np.ndarray, Y0: np.ndarray, memory: int = 10, max_iter: int = 1000):
    """Safeguarded L-BFGS on the EM energy with the M-step matrix as preconditioner (module docstring).
    Returns (nodes, iterations, final energy); iterations = E-steps run (each a pass over the data)."""
    n, d = Y0.shape
    emap = ElasticMap.create(n, LAM, MU)
    K = emap.stiffness_band()
    b = float(w.sum())
    e_step = nearest_nodes(G)
    Y = Y0.copy()
    a, dist = e_step(Y)
    E = float(w @ dist**2) / b + emap.internal_energy(Y)
    S: list = []
    Z: list = []
    prev = None
    passes = 1
    for _ in range(max_iter):
        V, C = cluster_sums(G, w, a, n)
        ab = K.copy()
        ab[2] += V / b
        g = band_matvec(ab, Y) - C / b            # half the gradient of E at Y
        Y_em = banded_solve(ab, C / b)            # the EM (M-) step = Y - A^-1 g
        if prev is not None:
            s, z = (Y - prev[0]).ravel(), (g - prev[1]).ravel()
            if s @ z > 1e-12 * np.linalg.norm(s) * np.linalg.norm(z):
                S.append(s)
                Z.append(z)
                del S[:-memory], Z[:-memory]
        q = g.ravel().copy()
        coef = []
        for s, z in zip(reversed(S), reversed(Z)):
            rho = 1.0 / (s @ z)
            alpha = rho * (s @ q)
            q -= alpha * z
            coef.append((rho, alpha, s, z))
        r = banded_solve(ab, q.reshape(n, d)).ravel()
        for rho, alpha, s, z in reversed(coef):
            r += s * (alpha - rho * (z @ r))
        accepted = False
        if S:
            Y_c = Y - r.reshape(n, d)
            a_c, d_c = e_step(Y_c)
            passes += 1
            E_c = float(w @ d_c**2) / b + emap.internal_energy(Y_c)
            if E_c <= E and not np.array_equal(a_c, a):
                prev, Y, a, E, accepted = (Y, g), Y_c, a_c, E_c, True
        if not accepted:
            a_p, d_p = e_step(Y_em)
            passes += 1
            E_p = float(w @ d_p**2) / b + emap.internal_energy(Y_em)
            if np.array_equal(a_p, a):
                return Y_em, passes, E_p
            prev, Y, a, E = (Y, g), Y_em, a_p, E_p
    return Y, passes, E


def prolong(Y: np.ndarray, n: int) -> np.ndarray:
    """Linear interpolation of a map (m, d) to n nodes at equal index spacing."""
    t, s = np.linspace(0.0, 1.0, len(Y)), np.linspace(0.0, 1.0, n)
    return np.column_stack([np.interp(s, t, Y[:, k]) for k in range(Y.shape[1])])


def strategies(P: list[np.ndarray]) -> dict:
    """name -> function returning (iterations in full-data units, final energy)."""
    T = P[0].shape[0]
    w = data_weights("curvature", P)
    G = interleave(P)
    Y0 = initial_nodes("distance", G, N)

    def plain():
        r = em.fit(P, N, LAM, MU)
        return r.iterations, r.energies[-1]

    def overrelax():
        r = em.fit(P, N, LAM, MU, accelerate=True)
        return r.iterations, r.energies[-1]

    def lbfgs():
        _, passes, E = lbfgs_em(G, w, Y0)
        return passes, E

    def data_levels():
        Y, work = Y0, 0.0
        for k in (16, 4, 1):
            r = em.fit([p[::k] for p in P], None, LAM, MU, init=Y, weights=w.reshape(T, len(P))[::k].T)
            Y, work = r.nodes, work + r.iterations / k
        return work, r.energies[-1]

    def node_levels():
        Y, work = initial_nodes("distance", G, N // 8), 0.0
        for n in (N // 8, N // 4, N // 2, N):
            r = em.fit(P, None, LAM, MU, init=prolong(Y, n) if len(Y) != n else Y)
            Y, work = r.nodes, work + r.iterations
        return work, r.energies[-1]

    def mean_first():
        r0 = em.fit(np.mean(P, axis=0), N, LAM, MU)
        r = em.fit(P, None, LAM, MU, init=r0.nodes)
        return r0.iterations / len(P) + r.iterations, r.energies[-1]

    return {"plain": plain, "overrelax": overrelax, "lbfgs": lbfgs, "data-coarse-to-fine": data_levels,
            "nodes-coarse-to-fine": node_levels, "mean-first": mean_first}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per fit (median)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_acceleration_alternatives.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    compiled.warm_up()
    rows = {}
    with threadpool_limits(limits=1):
        for shape in tqdm(shapes, desc="7-demo fits"):
            P = [d.positions for d in common_length(as_demonstrations(em.datasets.lasa(shape)))]
            out = {}
            for name, run in strategies(P).items():
                times = []
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    its, E = run()
                    times.append(time.perf_counter() - t0)
                out[name] = (its, statistics.median(times), E)
            rows[shape] = out
    names = list(next(iter(rows.values())))
    lines = ["# Other ways to cut EM iterations on 7-demonstration LASA fits (issue 14)", "",
             f"Command: `python benchmarks/bench_acceleration_alternatives.py --repeats {args.repeats}`"
             f"{' --shapes ' + args.shapes if args.shapes else ''}. N = {N}, lambda = {LAM}, mu = {MU}, curvature "
             "weights, distance init; BLAS pinned to one thread; medians over the shapes of per-shape ratios "
             "plain / method (> 1: fewer iterations, faster). What each method is: the script's docstring.", "",
             provenance_markdown("python benchmarks/bench_acceleration_alternatives.py"), "",
             "| method | iterations (full-data units), median | iteration ratio | time ratio | energy vs plain: median / worst | shapes with ratio >= 3 (time) |",
             "|---|---|---|---|---|---|"]
    for name in names:
        its = [rows[s][name][0] for s in rows]
        it_ratio = [rows[s]["plain"][0] / rows[s][name][0] for s in rows]
        t_ratio = [rows[s]["plain"][1] / rows[s][name][1] for s in rows]
        rel = [(rows[s][name][2] - rows[s]["plain"][2]) / rows[s]["plain"][2] for s in rows]
        lines.append(f"| {name} | {statistics.median(its):.1f} | {statistics.median(it_ratio):.2f}x | "
                     f"{statistics.median(t_ratio):.2f}x | {statistics.median(rel):+.1e} / {max(rel):+.1e} | "
                     f"{sum(r >= 3 for r in t_ratio)} of {len(rows)} |")
    lines += ["", "Per shape: iterations (full-data units) / ms.", "",
              "| shape | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for s, out in rows.items():
        lines.append(f"| {s} | " + " | ".join(f"{out[n][0]:.0f} / {1e3 * out[n][1]:.1f}" for n in names) + " |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:len(names) + 8]))


if __name__ == "__main__":
    main()
