"""The hard EM tail of 7-demonstration LASA fits from annealed starts, and what those starts cost (issue 14).

Issue 14 asks for >= 3x fewer iterations than plain EM on the 7-demonstration fits (median over the 26
shapes). Every accelerated method here ends on the published rule: its last iterations are plain hard
EM steps, until the assignment repeats. This script measures how long that hard tail is when the start
is an optimum of a smoothed problem, what reaching that optimum costs, and what it does to the energy.

For each shape (N = 100, lambda = 0.01, mu = 0.001, curvature weights, as in bench_acceleration.py):

* ``plain``: ``fit`` from the published start (the distance rule on the interleaved data G): I_p
  iterations, energy E_p.
* annealed starts: deterministic annealing (Rose, Proc. IEEE 86(11), 1998) of the data term. The E-step
  gives every point to every node with Gaussian responsibilities
  r_ji = exp(-|g_j - y_i|^2 / (2 sigma^2)) / sum_k exp(-|g_j - y_k|^2 / (2 sigma^2)) (no truncation: with
  the 24 nearest nodes only, up to 0.8 % of a point's weight was dropped at sigma = 2 spacings, and a
  truncated free energy is not smooth). The soft M-step
  solves the usual banded system with V_ii = sum_j w_j r_ji and C_i = sum_j w_j r_ji g_j. Both descend the
  free energy F_sigma(Y) = -(2 sigma^2 / b) sum_j w_j log sum_i exp(-|g_j - y_i|^2 / (2 sigma^2)) + U_E + U_G
  [data units^2], which tends to the elastic-map energy as sigma -> 0. Stages sigma = f h, h = the mean
  demonstration's arc length / (N - 1) [data units], each until no node moves by more than 1e-3 h:

  - ``anneal-partial`` (f = 2, 1) and ``anneal-full`` (f = 2, 1, 0.5, 0.25), each stage by safeguarded
    SQUAREM on the soft EM map (Varadhan & Roland 2008, step S3, |alpha| <= 16, the extrapolated
    candidate kept only when F_sigma is lower than after the two plain steps);
  - ``anneal-newton`` (f = 2, 1, 0.5, 0.25), each stage by Newton's method on F_sigma with its exact
    Hessian, damped Levenberg-Marquardt style by the soft EM matrix (H + tau D, tau raised until H + tau D
    is positive definite and the step lowers F_sigma, lowered after a success).

  Then ``fit(init=that map)`` runs the hard tail to the published rule: I_t iterations, energy E_t.

Work is counted in passes over the data: every E-step (plain, soft, or a candidate's energy) is one
pass, and so is every gradient-and-Hessian assembly of Newton's method. So ``fit``'s I_p iterations are
I_p + 1 passes, and a method's are its soft passes plus the tail's.
Reported: passes and their ratio to plain EM's, the tail alone against I_p (what a method could reach
if everything before its hard tail were free), and E_t against E_p.

Run: ``python benchmarks/bench_hard_tail.py`` (about 15 minutes; ``--shapes Angle,PShape``,
``--methods plain,anneal-full``). BLAS pinned to one thread; the counts and energies do not depend on the
machine's load. Dense Hessians: N = 100 only.
"""

from __future__ import annotations

import argparse
import os
import statistics
from pathlib import Path

import numpy as np
from scipy.special import logsumexp
from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx.core.demonstration import interleave
from elmap_cvx.core.initialisation import initial_nodes
from elmap_cvx.core.model import ElasticMap
from elmap_cvx.core.weights import data_weights
from elmap_cvx.numerics.bands import band_to_dense
from elmap_cvx.paper.provenance import markdown as provenance_markdown
from elmap_cvx.solvers.banded import banded_solve

N, LAM, MU = 100, 0.01, 0.001
SETTINGS = dict(n_nodes=N, lam=LAM, mu=MU, init="distance", weights="curvature")
MOVE_TOL = 1e-3  # of h
MAX_CYCLES = 300  # per stage
MAX_STEP = 16.0
METHODS = {  # name -> (stages sigma / h, stage solver)
    "plain": ((), ""),
    "anneal-partial": ((2.0, 1.0), "squarem"),
    "anneal-full": ((2.0, 1.0, 0.5, 0.25), "squarem"),
    "anneal-newton": ((2.0, 1.0, 0.5, 0.25), "newton"),
}


class SoftProblem:
    """The free energy F_sigma of the module docstring for data G (M, d) with weights w (M,), counting passes."""

    def __init__(self, G: np.ndarray, w: np.ndarray) -> None:
        self.G, self.w, self.b = G, w, float(w.sum())
        self.emap = ElasticMap.create(N, LAM, MU)
        self.band = self.emap.stiffness_band()
        self.K = band_to_dense(self.band)  # E + S, dense: the internal energy is tr(Y^T K Y)
        self.passes = 0
        self.steps = 0

    def e_step(self, Y: np.ndarray, sigma: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """F_sigma(Y); the node indices (M, N), the responsibilities (M, N) and the distances (M, N)."""
        self.passes += 1
        dist = np.sqrt(np.sum((self.G[:, None, :] - Y[None, :, :]) ** 2, axis=2))  # (M, N): every node
        idx = np.broadcast_to(np.arange(N), dist.shape)
        z = -(dist * dist) / (2.0 * sigma * sigma)
        lse = logsumexp(z, axis=1)
        F = float(self.w @ (-2.0 * sigma * sigma * lse)) / self.b + self.emap.internal_energy(Y)
        return F, idx, np.exp(z - lse[:, None]), dist

    def shares(self, idx: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V (N,) and C (N, d) of the soft assignment (``idx`` is every node for every point)."""
        wr = self.w[:, None] * r
        return wr.sum(axis=0), wr.T @ self.G

    def m_step(self, idx: np.ndarray, r: np.ndarray) -> np.ndarray:
        """The nodes minimising the soft upper bound: (diag(V) / b + E + S) Y = C / b."""
        self.steps += 1
        V, C = self.shares(idx, r)
        A = self.band.copy()
        A[-1] += V / self.b
        return banded_solve(A, C / self.b)

    def gradient_hessian(self, Y: np.ndarray, idx: np.ndarray, r: np.ndarray, sigma: float):
        """grad F_sigma (N d,) and its Hessian (N d, N d), nodes major. With u_ji = y_i - g_j:
        grad_i = (2/b) sum_j w_j r_ji u_ji + 2 (K Y)_i;
        H_ik = (2/b) [delta_ik (V_i I - sigma^-2 sum_j w_j r_ji u_ji u_ji^T) + sigma^-2 sum_j w_j r_ji r_jk u_ji u_jk^T]
        + 2 K_ik I."""
        self.passes += 1  # a pass over the data, as an E-step
        M, d = self.G.shape
        U = Y[None, :, :] - self.G[:, None, :]  # (M, N, d)
        wr = self.w[:, None] * r
        V, C = self.shares(idx, r)
        grad = (2.0 / self.b) * (V[:, None] * Y - C) + 2.0 * self.K @ Y
        blocks = V[:, None, None] * np.eye(d) - np.einsum("ji,jia,jib->iab", wr, U, U) / sigma**2
        H = np.zeros((N, d, N, d))
        H[np.arange(N), :, np.arange(N), :] = (2.0 / self.b) * blocks
        H = H.reshape(N * d, N * d)
        W = (np.sqrt(self.w)[:, None, None] * r[:, :, None] * U).reshape(M, N * d)  # the cross term is W^T W
        H += (2.0 / self.b) / sigma**2 * (W.T @ W)
        H += 2.0 * np.kron(self.K, np.eye(d))
        return grad.ravel(), H, V

    def squarem_stage(self, Y: np.ndarray, sigma: float, tol: float) -> np.ndarray:
        """Safeguarded SQUAREM cycles until no node moves by more than ``tol`` [data units]."""
        F, idx, r, _ = self.e_step(Y, sigma)
        for _ in range(MAX_CYCLES):
            Y1 = self.m_step(idx, r)
            _, idx1, r1, _ = self.e_step(Y1, sigma)
            Y2 = self.m_step(idx1, r1)
            best = (Y2, *self.e_step(Y2, sigma)[:3])
            step, curve = Y1 - Y, Y2 - 2.0 * Y1 + Y
            if np.linalg.norm(curve) > 0.0:
                alpha = -min(max(np.linalg.norm(step) / np.linalg.norm(curve), 1.0), MAX_STEP)
                Yc = Y - 2.0 * alpha * step + alpha * alpha * curve
                cand = (Yc, *self.e_step(Yc, sigma)[:3])
                if cand[1] < best[1]:
                    best = cand
            Y_new, F_new, idx, r = best
            if F_new > F + 1e-12 * abs(F):
                raise RuntimeError(f"the soft EM energy rose at sigma = {sigma}: {F} -> {F_new}")
            moved = float(np.max(np.abs(Y_new - Y)))
            Y, F = Y_new, F_new
            if moved < tol:
                break
        return Y

    def newton_stage(self, Y: np.ndarray, sigma: float, tol: float) -> np.ndarray:
        """Damped Newton (module docstring) until no node moves by more than ``tol`` [data units]."""
        d = Y.shape[1]
        F, idx, r, _ = self.e_step(Y, sigma)
        tau = 1e-3
        for _ in range(MAX_CYCLES):
            g, H, V = self.gradient_hessian(Y, idx, r, sigma)
            D = 2.0 * np.kron(np.diag(V / self.b) + self.K, np.eye(d))
            Y_new = None
            while tau < 1e4 and Y_new is None:
                try:
                    L = np.linalg.cholesky(H + tau * D)
                except np.linalg.LinAlgError:
                    tau *= 4.0
                    continue
                p = -np.linalg.solve(L.T, np.linalg.solve(L, g)).reshape(Y.shape)
                cand = self.e_step(Y + p, sigma)
                if cand[0] < F:
                    Y_new, (F, idx, r, _) = Y + p, cand
                    tau = max(tau / 4.0, 1e-8)
                    self.steps += 1
                else:
                    tau *= 4.0
            if Y_new is None:  # no damping helped: the soft EM step, which always descends
                Y_new = self.m_step(idx, r)
                F, idx, r, _ = self.e_step(Y_new, sigma)
                tau = 1.0
            moved = float(np.max(np.abs(Y_new - Y)))
            Y = Y_new
            if moved < tol:
                break
        return Y


def one_shape(shape: str, methods: list[str]) -> dict:
    P = [d.positions for d in em.datasets.lasa(shape)]
    plain = em.fit(P, **SETTINGS)
    first = dict(passes=plain.iterations + 1, tail=plain.iterations, E=float(plain.energies[-1]))
    out = {"shape": shape, "plain": first}
    G, w = interleave(P), data_weights("curvature", P)
    h = float(np.mean([np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)) for p in P])) / (N - 1)
    for name in methods:
        stages, solver = METHODS[name]
        if not stages:
            continue
        soft = SoftProblem(G, w)
        Y = initial_nodes("distance", G, N)
        for f in stages:
            stage = soft.newton_stage if solver == "newton" else soft.squarem_stage
            Y = stage(Y, f * h, MOVE_TOL * h)
        tail = em.fit(P, **{**SETTINGS, "n_nodes": None, "init": Y})
        out[name] = dict(
            soft_passes=soft.passes,
            soft_steps=soft.steps,
            tail=tail.iterations,
            passes=soft.passes + tail.iterations + 1,
            E=float(tail.energies[-1]),
            stop=tail.stop_reason,
        )
    return out


def _summary(vals: list[float], fmt: str) -> str:
    return " | ".join(format(v, fmt) for v in (statistics.median(vals), min(vals), max(vals)))


def report(rows: list[dict], methods: list[str], command: str) -> str:
    load = os.getloadavg()
    lines = [
        "# The hard tail of 7-demonstration fits from annealed starts (issue 14)",
        "",
        f"Command: `{command}`. N = {N}, lambda = {LAM}, mu = {MU}, curvature weights; BLAS pinned to one thread; "
        f"load at the end {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (counts and energies do not depend on it). "
        "What is measured: the script's docstring. Ratios are plain / method (> 1: less work); medians, min, max "
        "over the shapes of the per-shape values.",
        "",
        provenance_markdown(command),
        "",
        "| method | passes over the data | ratio to plain | soft steps | hard tail | I_p / tail | energy vs plain |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in methods:
        P = [r[name]["passes"] for r in rows]
        ratio = [r["plain"]["passes"] / r[name]["passes"] for r in rows]
        tail = [r[name]["tail"] for r in rows]
        tail_ratio = [r["plain"]["tail"] / max(r[name]["tail"], 1) for r in rows]
        dE = [(r[name]["E"] - r["plain"]["E"]) / r["plain"]["E"] for r in rows]
        steps = [r[name].get("soft_steps", 0) for r in rows]
        lines.append(
            f"| {name} | {statistics.median(P):.1f} ({min(P)}-{max(P)}) | {statistics.median(ratio):.2f}x "
            f"({min(ratio):.2f}-{max(ratio):.2f}) | {statistics.median(steps):.0f} | {statistics.median(tail):.1f} "
            f"({min(tail)}-{max(tail)}) | {statistics.median(tail_ratio):.2f}x | {statistics.median(dE):+.2e} "
            f"(worst {max(dE):+.2e}, best {min(dE):+.2e}) |"
        )
    lines += ["", "Per shape: passes / hard tail / energy relative to plain.", ""]
    lines.append("| shape | " + " | ".join(methods) + " |")
    lines.append("|---|" + "---|" * len(methods))
    for r in rows:
        cells = []
        for name in methods:
            m = r[name]
            dE = (m["E"] - r["plain"]["E"]) / r["plain"]["E"]
            cells.append(f"{m['passes']} / {m['tail']} / {dE:+.1e}")
        lines.append(f"| {r['shape']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    parser.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, from {list(METHODS)}")
    parser.add_argument("--out", default=str(Path(__file__).with_name("results_hard_tail.md")))
    args = parser.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    unknown = sorted(set(shapes) - set(em.datasets.lasa_shapes()))
    if unknown:
        parser.error(f"unknown LASA shapes {unknown}; choose from {em.datasets.lasa_shapes()}")
    methods = ["plain"] + [m for m in args.methods.split(",") if m != "plain"]
    bad = sorted(set(methods) - set(METHODS))
    if bad:
        parser.error(f"unknown methods {bad}; choose from {list(METHODS)}")
    with threadpool_limits(limits=1):
        rows = [one_shape(s, methods) for s in tqdm(shapes, desc="shapes")]
    command = "python benchmarks/bench_hard_tail.py"
    if args.shapes:
        command += f" --shapes {args.shapes}"
    if args.methods != ",".join(METHODS):
        command += f" --methods {args.methods}"
    text = report(rows, methods, command)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
