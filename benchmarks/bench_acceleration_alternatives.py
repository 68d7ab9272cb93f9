"""What else was tried to cut EM iterations on 7-demonstration LASA fits (issue 14), side by side in one run.

The issue asks for >= 3x fewer iterations *and* time than plain EM (median over the 26 shapes) at the
same or lower energy. ``fit(accelerate=True)`` (safeguarded over-relaxation) gives ~1.9x fewer
iterations and no time (results_acceleration.md). This script measures five other strategies on the
same fits, so that the next attempt starts from numbers rather than from the same ideas:

* ``overrelax``: ``fit(accelerate=True, acceleration_options={"method": "overrelax"})`` as shipped (the
  default method until 5ef5902).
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
* ``squarem``: ``fit(accelerate=True, acceleration_options={"method": "squarem"})`` as shipped
  (safeguarded SQUAREM, :mod:`elmap_cvx.core.acceleration`, the default method since 5ef5902).
* ``squarem-tangential``: SQUAREM with two step lengths, one for the part of the step along the map's
  tangent at each node (y_{i+1} - y_{i-1}) and one for the rest (the slow mode of principal-curve EM is
  tangential sliding), same safeguard; ends with a plain fit from its map (the published rule). Its
  M-steps are raw banded solves (no certificate), so its time is flattered against ``fit``'s.
* ``hartigan``: point-by-point reassignment (Hartigan's k-means, made exact for the elastic map): in G
  order, each point is moved to the nearest other node within 3 node indices when that lowers the
  *re-optimised* energy E*(a) = const - tr(c^T A^-1 c), computed exactly by Sherman-Morrison-Woodbury on
  the two changed diagonal entries of A and rows of c, with the nodes and A^-1 updated after each move
  (dense A^-1, N = 100); one sweep = one exact M-step, the sweep, one E-step; counted as one iteration
  (generous: a sweep is more than one pass). Ends with a plain fit from its map (the published rule).
  Raw banded solves too (no certificate).

Iterations are counted as full-data EM iterations: a level on a fraction f of the data counts f per
iteration. Energies are relative to plain EM's final energy (negative: lower). BLAS pinned to one thread.

Run: ``python benchmarks/bench_acceleration_alternatives.py`` (about two minutes; ``--shapes Angle,Sine``,
``--methods plain,squarem,hartigan``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numba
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
from elmap_cvx.numerics.bands import band_matvec, band_to_dense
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
        g = band_matvec(ab, Y) - C / b  # half the gradient of E at Y
        Y_em = banded_solve(ab, C / b)  # the EM (M-) step = Y - A^-1 g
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


def _tangents(Y: np.ndarray) -> np.ndarray:
    """Unit tangents (N, d) of a map: central differences inside, one-sided at the ends."""
    T = np.empty_like(Y)
    T[1:-1] = Y[2:] - Y[:-2]
    T[0], T[-1] = Y[1] - Y[0], Y[-1] - Y[-2]
    return T / np.maximum(np.linalg.norm(T, axis=1, keepdims=True), 1e-300)


def _s3(r: np.ndarray, v: np.ndarray, cap: float = 16.0) -> float:
    nv = float(np.linalg.norm(v))
    return min(max(-float(np.linalg.norm(r)) / nv if nv > 0 else -cap, -cap), -1.0)


def squarem_tangential(G: np.ndarray, w: np.ndarray, Y0: np.ndarray, max_iter: int = 1000):
    """SQUAREM with separate tangential / normal step lengths (module docstring). Returns (nodes, M-steps)."""
    n = Y0.shape[0]
    emap = ElasticMap.create(n, LAM, MU)
    K, b = emap.stiffness_band(), float(w.sum())
    e_step = nearest_nodes(G)
    origin = (w @ G) / b
    const = float(w @ np.sum((G - origin) ** 2, axis=1))

    def m_step(a):
        V, C = cluster_sums(G, w, a, n)
        ab = K.copy()
        ab[2] += V / b
        return banded_solve(ab, C / b), V, C

    def bound(Y, V, C):  # E(Y | a) from the cluster sums
        Z, Cc = Y - origin, C - V[:, None] * origin
        u = const - 2.0 * float(np.sum(Cc * Z)) + float(V @ np.einsum("ij,ij->i", Z, Z))
        return max(u, 0.0) / b + emap.internal_energy(Y)

    Y = Y0.copy()
    a, _ = e_step(Y)
    steps = 0
    while steps < max_iter:
        Y1, _, _ = m_step(a)
        a1, d1 = e_step(Y1)
        steps += 1
        if np.array_equal(a1, a):
            return Y1, steps
        Y2, V2, C2 = m_step(a1)
        steps += 1
        upper = min(bound(Y2, V2, C2), float(w @ d1**2) / b + emap.internal_energy(Y1))
        r, v = Y1 - Y, (Y2 - Y1) - (Y1 - Y)
        T = _tangents(Y1)
        rt, vt = np.sum(r * T, 1, keepdims=True) * T, np.sum(v * T, 1, keepdims=True) * T
        at, an = _s3(rt, vt), _s3(r - rt, v - vt)
        cand = Y - 2 * at * rt + at * at * vt - 2 * an * (r - rt) + an * an * (v - vt)
        a_c, d_c = e_step(cand)
        if float(w @ d_c**2) / b + emap.internal_energy(cand) <= upper:
            Y, a = cand, a_c
            continue
        a2, _ = e_step(Y2)
        if np.array_equal(a2, a1):
            return Y2, steps
        Y, a = Y2, a2
    return Y, steps


@numba.njit(cache=True)
def _hartigan_sweep(G, w, b, a, Ainv, Y, W):  # pragma: no cover - compiled
    """One sweep in G order; Ainv (N, N) = A^-1 and Y = A^-1 c updated in place after each move."""
    M, d = G.shape
    N = Y.shape[0]
    moves = 0
    Q0 = np.empty(d)
    Q1 = np.empty(d)
    for j in range(M):
        p = a[j]
        om = w[j] / b
        if om <= 0.0:
            continue
        q, dq_best = -1, np.inf
        for i in range(max(0, p - W), min(N, p + W + 1)):
            if i != p:
                dq = 0.0
                for k in range(d):
                    dq += (G[j, k] - Y[i, k]) ** 2
                if dq < dq_best:
                    q, dq_best = i, dq
        if q < 0:
            continue
        hpp, hpq, hqq = Ainv[p, p], Ainv[p, q], Ainv[q, q]
        s00, s01, s11 = -1.0 / om + hpp, hpq, 1.0 / om + hqq  # S = D^-1 + U^T A^-1 U, D = diag(-om, om)
        det = s00 * s11 - s01 * s01
        if det == 0.0:
            continue
        i00, i01, i11 = s11 / det, -s01 / det, s00 / det
        dE = 0.0
        for k in range(d):
            F0, F1 = -om * G[j, k], om * G[j, k]
            R0 = Y[p, k] + hpp * F0 + hpq * F1
            R1 = Y[q, k] + hpq * F0 + hqq * F1
            Q0[k] = F0 - (i00 * R0 + i01 * R1)
            Q1[k] = F1 - (i01 * R0 + i11 * R1)
            dE -= Y[p, k] * Q0[k] + Y[q, k] * Q1[k] + F0 * Y[p, k] + F1 * Y[q, k]
            dE -= F0 * (hpp * Q0[k] + hpq * Q1[k]) + F1 * (hpq * Q0[k] + hqq * Q1[k])
        if dE < -1e-13:  # an exact decrease of the re-optimised energy (beyond rounding)
            cp, cq = Ainv[:, p].copy(), Ainv[:, q].copy()
            for i in range(N):
                for k in range(d):
                    Y[i, k] += cp[i] * Q0[k] + cq[i] * Q1[k]
            for i in range(N):
                u0, u1 = i00 * cp[i] + i01 * cq[i], i01 * cp[i] + i11 * cq[i]
                for m in range(N):
                    Ainv[i, m] -= u0 * cp[m] + u1 * cq[m]
            a[j] = q
            moves += 1
    return moves


def hartigan(G: np.ndarray, w: np.ndarray, Y0: np.ndarray, window: int = 3, max_sweeps: int = 1000):
    """Exact point-by-point reassignment sweeps (module docstring). Returns (nodes, sweeps)."""
    n = Y0.shape[0]
    K, b = ElasticMap.create(n, LAM, MU).stiffness_band(), float(w.sum())
    e_step = nearest_nodes(G)
    a, _ = e_step(Y0)
    a = a.copy()
    Y = Y0
    for sweep in range(1, max_sweeps + 1):
        V, C = cluster_sums(G, w, a, n)
        ab = K.copy()
        ab[2] += V / b
        Y = banded_solve(ab, C / b)  # exact, resets the rounding of the updates
        Ainv = np.linalg.inv(band_to_dense(ab))
        moves = _hartigan_sweep(G, w, b, a, Ainv, Y, window)
        a2, _ = e_step(Y)
        if moves == 0 and np.array_equal(a2, a):
            return Y, sweep
        a = a2.copy()
    return Y, max_sweeps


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
        r = em.fit(P, N, LAM, MU, accelerate=True, acceleration_options={"method": "overrelax"})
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

    def squarem():
        r = em.fit(P, N, LAM, MU, accelerate=True, acceleration_options={"method": "squarem"})
        return r.iterations, r.energies[-1]

    def finish(Y, work):  # the published rule from the method's map (usually one more iteration)
        r = em.fit(P, None, LAM, MU, init=Y)
        return work + r.iterations, r.energies[-1]

    def tangential():
        return finish(*squarem_tangential(G, w, Y0))

    def sweeps():
        return finish(*hartigan(G, w, Y0))

    return {
        "plain": plain,
        "overrelax": overrelax,
        "lbfgs": lbfgs,
        "data-coarse-to-fine": data_levels,
        "nodes-coarse-to-fine": node_levels,
        "mean-first": mean_first,
        "squarem": squarem,
        "squarem-tangential": tangential,
        "hartigan": sweeps,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per fit (median)")
    ap.add_argument("--methods", default=None, help="comma-separated subset (plain is always run)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_acceleration_alternatives.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    compiled.warm_up()
    rows = {}
    with threadpool_limits(limits=1):
        for shape in tqdm(shapes, desc="7-demo fits"):
            P = [d.positions for d in common_length(as_demonstrations(em.datasets.lasa(shape)))]
            out = {}
            chosen = strategies(P)
            if args.methods:
                keep = {"plain", *args.methods.split(",")}
                chosen = {k: v for k, v in chosen.items() if k in keep}
            for name, run in chosen.items():
                times = []
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    its, E = run()
                    times.append(time.perf_counter() - t0)
                out[name] = (its, statistics.median(times), E)
            rows[shape] = out
    names = list(next(iter(rows.values())))
    lines = [
        "# Other ways to cut EM iterations on 7-demonstration LASA fits (issue 14)",
        "",
        f"Command: `python benchmarks/bench_acceleration_alternatives.py --repeats {args.repeats}"
        f"{' --shapes ' + args.shapes if args.shapes else ''}"
        f"{' --methods ' + args.methods if args.methods else ''}`."
        f" N = {N}, lambda = {LAM}, mu = {MU}, curvature "
        "weights, distance init; BLAS pinned to one thread; medians over the shapes of per-shape ratios "
        "plain / method (> 1: fewer iterations, faster). What each method is: the script's docstring.",
        "",
        provenance_markdown("python benchmarks/bench_acceleration_alternatives.py"),
        "",
        "| method | iterations (full-data units), median | iteration ratio | time ratio | "
        "energy vs plain: median / worst | shapes with ratio >= 3 (time) |",
        "|---|---|---|---|---|---|",
    ]
    for name in names:
        its = [rows[s][name][0] for s in rows]
        it_ratio = [rows[s]["plain"][0] / rows[s][name][0] for s in rows]
        t_ratio = [rows[s]["plain"][1] / rows[s][name][1] for s in rows]
        rel = [(rows[s][name][2] - rows[s]["plain"][2]) / rows[s]["plain"][2] for s in rows]
        lines.append(
            f"| {name} | {statistics.median(its):.1f} | {statistics.median(it_ratio):.2f}x | "
            f"{statistics.median(t_ratio):.2f}x | {statistics.median(rel):+.1e} / {max(rel):+.1e} | "
            f"{sum(r >= 3 for r in t_ratio)} of {len(rows)} |"
        )
    lines += [
        "",
        "Per shape: iterations (full-data units) / ms.",
        "",
        "| shape | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for s, out in rows.items():
        lines.append(f"| {s} | " + " | ".join(f"{out[n][0]:.0f} / {1e3 * out[n][1]:.1f}" for n in names) + " |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines[: len(names) + 8]))


if __name__ == "__main__":
    main()
