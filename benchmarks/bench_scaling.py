"""How the cost of a fit grows with the number of data points M and of nodes N (issue 14).

Data: one demonstration of M points along a 3-D helix (radius 1, height 2, two turns) with Gaussian
noise 0.02, in time order; lambda = 0.01, mu = 0.001, distance initialisation, uniform weights.
Hard constraints: via-points at the first, middle (phase 0.5) and last point and a box that cuts the
helix at y <= 0.8 (active-set M-step). Four variants: plain / accelerated (``accelerate=True``, the
defaults of ``elmap_cvx.core.acceleration.DEFAULTS``) x unconstrained / hard-constrained.

Sweeps: M = 1e3 .. ``--max-m`` (default 3e5: the 1e6 runs take minutes per variant on this shared 2-core
machine; pass ``--max-m 1e6`` for them) at N = 100; N = 10 .. 3000 at M = 3e4. Each fit runs to the
published rule or ``--max-iter`` (default 200) M-steps; time per fit and per M-step (iteration), with
growth exponents fitted by least squares on log-log axes. Median of 3 runs for fits under 0.2 s, one
run otherwise. BLAS pinned to one thread.

    python benchmarks/bench_scaling.py [--max-m 3e5] [--max-iter 200]
        [--out benchmarks/results_scaling.md] [--figure benchmarks/scaling.png]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.core.acceleration import DEFAULTS
from elmap_cvx.paper.provenance import markdown as provenance_markdown

VARIANTS = (("plain", False, False), ("accelerated", True, False), ("plain, hard", False, True),
            ("accelerated, hard", True, True))


def helix(M: int, noise: float = 0.02, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, M)
    X = np.c_[np.cos(4 * np.pi * s), np.sin(4 * np.pi * s), 2 * s]
    return X + noise * rng.standard_normal(X.shape)


def hard_constraints(X: np.ndarray) -> list:
    vias = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[len(X) // 2], phase=0.5), em.ViaPoint(X[-1], node=-1)]
    lo, hi = X.min(axis=0), X.max(axis=0)
    ext = hi - lo
    lower, upper = lo - 0.1 * ext, hi + 0.1 * ext
    upper[1] = max(0.8, max(v.position[1] for v in vias))
    return vias + [em.Box(lower, upper)]


def run(M: int, N: int, max_iter: int) -> dict:
    X = helix(M)
    cons = hard_constraints(X)
    out = {}
    for name, acc, hard in VARIANTS:
        kw = dict(constraints=cons, solver="active-set") if hard else {}
        times = []
        while len(times) < (1 if times and times[0] > 0.2 else 3):
            t0 = time.perf_counter()
            rep = em.fit(X, n_nodes=N, lam=0.01, mu=0.001, init="distance", weights="uniform", max_iter=max_iter,
                         accelerate=acc, **kw)
            times.append(time.perf_counter() - t0)
            if times[0] > 0.2:
                break
        t = float(np.median(times))
        out[name] = dict(t=t, it=rep.iterations, per_it=t / max(rep.iterations, 1), stop=rep.stop_reason,
                         E=rep.energies[-1])
    print(M, N, {k: (round(v["t"], 3), v["it"]) for k, v in out.items()}, flush=True)
    return out


def exponent(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def table(title, key, sizes, rows) -> list[str]:
    lines = [f"## {title}", "",
             f"| {key} | " + " | ".join(f"{n}: s / fit (iterations, ended by)" for n, _, _ in VARIANTS) + " | "
             + " | ".join(f"{n}: ms / iteration" for n, _, _ in VARIANTS) + " |",
             "|---" * (1 + 2 * len(VARIANTS)) + "|"]
    for size, r in zip(sizes, rows):
        lines.append(f"| {size:g} | " + " | ".join(f"{r[n]['t']:.3f} ({r[n]['it']}, {r[n]['stop']})" for n, _, _ in VARIANTS)
                     + " | " + " | ".join(f"{1e3 * r[n]['per_it']:.3f}" for n, _, _ in VARIANTS) + " |")
    lines.append("| growth exponent | " + " | ".join(f"{exponent(sizes, [r[n]['t'] for r in rows]):.2f}" for n, _, _ in VARIANTS)
                 + " | " + " | ".join(f"{exponent(sizes, [r[n]['per_it'] for r in rows]):.2f}" for n, _, _ in VARIANTS) + " |")
    return lines + [""]


def figure(path, Ms, rows_m, Ns, rows_n, command):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from elmap_cvx.paper.provenance import figure_metadata

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, sizes, rows, label in ((axes[0], Ms, rows_m, "data points M (N = 100)"),
                                   (axes[1], Ns, rows_n, "nodes N (M = 3e4)")):
        for (name, acc, hard), colour in zip(VARIANTS, ("C0", "C1", "C2", "C3")):
            t = [r[name]["t"] for r in rows]
            ax.loglog(sizes, t, "o-", color=colour, label=f"{name} per fit ({exponent(sizes, t):.2f})")
            p = [r[name]["per_it"] for r in rows]
            ax.loglog(sizes, p, "s--", color=colour, alpha=0.6, label=f"{name} per iteration ({exponent(sizes, p):.2f})")
        ax.set_xlabel(label)
        ax.set_ylabel("seconds")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Cost of a fit: plain and accelerated EM (growth exponents in brackets)")
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata=figure_metadata(command, "bench_scaling"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-m", type=float, default=3e5)
    ap.add_argument("--max-iter", type=int, default=200)
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_scaling.md")))
    ap.add_argument("--figure", default=str(Path(__file__).with_name("scaling.png")))
    args = ap.parse_args()
    Ms = [m for m in (1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000) if m <= args.max_m]
    Ns = [10, 30, 100, 300, 1000, 3000]
    command = f"python benchmarks/bench_scaling.py --max-m {args.max_m:g} --max-iter {args.max_iter}"
    compiled.warm_up()
    with threadpool_limits(1):
        rows_m = [run(M, 100, args.max_iter) for M in Ms]
        rows_n = [run(30_000, N, args.max_iter) for N in Ns]
    lines = ["# How the cost of a fit grows with M and N", "",
             f"Command: `{command}`. Accelerated: `{DEFAULTS}`. {platform.processor() or platform.machine()}, "
             f"Python {platform.python_version()}, BLAS pinned to one thread, median of 3 runs for fits under 0.2 s; max_iter = "
             f"{args.max_iter} (a fit that reaches it reads \"max_iter\"). M stops at {max(Ms):g}"
             + (" (1e6 left out to keep the run short on this shared 2-core machine)" if max(Ms) < 1e6 else "") + ".",
             "", provenance_markdown(command), ""]
    lines += table("Against M (N = 100)", "M", Ms, rows_m)
    lines += table("Against N (M = 30,000)", "N", Ns, rows_n)
    lines += [f"Figure: `{Path(args.figure).name}`.", ""]
    Path(args.out).write_text("\n".join(lines))
    figure(args.figure, Ms, rows_m, Ns, rows_n, command)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
