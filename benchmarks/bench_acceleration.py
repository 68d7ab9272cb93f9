"""Plain against accelerated EM (issue 14), side by side in one run.

Workloads (N = 100, lambda = 0.01, mu = 0.001, distance initialisation, curvature weights unless said):

A. the hard-constrained LASA tasks of :func:`elmap_cvx.paper.solver_comparison.lasa_task` (3 via-points
   and a box, active-set): fit time against the unconstrained fit of the same demonstration, for Angle
   and as the median over the 26 shapes; constraint residuals and final energies;
B. all 7 demonstrations of each of the 26 LASA shapes (M = 7,000): iterations and time;
C. 100,000 noisy 3-D points along a helix, shuffled (an unordered cloud, uniform weights), N = 100 and
   N = 1000: plain EM (published rule, ``--max-iter``), plain EM with ``stop="energy"``, the
   accelerated fit, and both from ``init="cloud"`` (an ordered initial map for unordered clouds) for
   ``--seeds``;
D. single LASA fits (first demonstration, M = 1,000): time.

Every time is the median of ``--repeats`` runs (C: one run); BLAS is pinned to one thread
(threadpoolctl), as in bench_fit.py. The accelerated fit uses the defaults of
``elmap_cvx.core.acceleration.DEFAULTS`` (SQUAREM since 5ef5902; results_acceleration.md was measured
with the former default, over-relaxation) unless ``--method`` says otherwise. The load averages at the
start and the end are written into the report.

    python benchmarks/bench_acceleration.py [--repeats 3] [--max-iter 1000] [--skip-large] [--method M]
        [--skip-lasa] [--cloud-only] [--sizes 100,1000] [--seeds 0,1,2,3,4]
        [--out benchmarks/results_acceleration.md]

``--skip-lasa`` runs workload C only; ``--cloud-only`` leaves out C's runs from the distance init (1,000
slow plain iterations each) and compares with plain EM from the same cloud init. Files:
results_acceleration_small.md (``--skip-large``, default method), results_acceleration_overrelax_small.md
(``--skip-large --method overrelax``), results_acceleration_cloud.md and ..._cloud_overrelax.md
(``--skip-lasa --cloud-only``), results_acceleration_helix.md (``--skip-lasa --max-iter 5000 --repeats 1``: plain EM
from "distance" run to its fixed point, 1509 / 3232 iterations), results_acceleration.md (everything,
over-relaxation, an earlier run).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from _timing import median_time  # benchmarks/_timing.py (run as a script: its folder is on sys.path)

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.core.acceleration import DEFAULTS
from elmap_cvx.core.cloud_init import cloud_nodes
from elmap_cvx.paper.provenance import markdown as provenance_markdown
from elmap_cvx.paper.solver_comparison import lasa_task

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")


def noisy_helix(M=100_000, noise=0.05, turns=2, seed=0):
    """M points along a 3-D helix of radius 1 and height 2 with Gaussian noise, in random order."""
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0.0, 1.0, M))
    X = np.c_[np.cos(2 * turns * np.pi * s), np.sin(2 * turns * np.pi * s), 2 * s]
    X = X + noise * rng.standard_normal(X.shape)
    return X[rng.permutation(M)]


def rel(a, b):
    return (a - b) / abs(b)


def bench_lasa(repeats, acc):
    rows = []
    for shape in em.datasets.lasa_shapes():
        task = lasa_task(shape)
        demos = [d.positions for d in em.datasets.lasa(shape)]
        hard = dict(constraints=task.hard, solver="active-set")
        r = dict(shape=shape)
        for key, kw in (("single", dict(demos=task.demo)), ("hard", dict(demos=task.demo, **hard)),
                        ("seven", dict(demos=demos))):
            tp, rp = median_time(lambda: em.fit(**kw, **SETTINGS), repeats)
            ta, ra = median_time(lambda: em.fit(**kw, **SETTINGS, accelerate=True, acceleration_options=acc), repeats)
            r[key] = dict(tp=tp, ta=ta, ip=rp.iterations, ia=ra.iterations, Ep=rp.energies[-1], Ea=ra.energies[-1],
                          res_p=rp.max_constraint_error, res_a=ra.max_constraint_error,
                          viol_p=rp.max_constraint_violation, viol_a=ra.max_constraint_violation,
                          stop_a=ra.stop_reason)
        rows.append(r)
        print(shape, {k: (round(1e3 * v["tp"], 2), round(1e3 * v["ta"], 2), v["ip"], v["ia"]) for k, v in r.items()
                      if k != "shape"}, flush=True)
    return rows


def _cloud_init(seed):
    """init="cloud" with a given seed (the subsample and k-means seeding of elmap_cvx.core.cloud_init)."""
    return lambda G, n: cloud_nodes(G, n, seed=seed)


def bench_large(max_iter, acc, sizes, seeds, cloud_only=False):
    X = noisy_helix()
    out = []
    for N in sizes:
        runs = {}
        cases = [] if cloud_only else [
            ("plain", dict(max_iter=max_iter)),
            ("plain, stop=energy", dict(max_iter=max_iter, stop="energy")),
            ("accelerated", dict(max_iter=max_iter, accelerate=True, acceleration_options=acc))]
        for seed in seeds:
            cases += [(f"cloud init (seed {seed}), plain", dict(max_iter=max_iter, init=_cloud_init(seed))),
                      (f"cloud init (seed {seed}), accelerated",
                       dict(max_iter=max_iter, init=_cloud_init(seed), accelerate=True, acceleration_options=acc))]
        for name, kw in cases:
            t0 = time.perf_counter()
            rep = em.fit(X, n_nodes=N, weights="uniform", **kw)
            runs[name] = dict(t=time.perf_counter() - t0, it=rep.iterations, E=rep.energies[-1],
                              stop=rep.stop_reason, stats=rep.acceleration)
            print(N, name, runs[name], flush=True)
        out.append((N, runs))
    return out


def med(rows, key, f):
    return statistics.median(f(r[key]) for r in rows)


def report(rows, large, args, acc) -> str:
    lines = ["# Plain against accelerated EM (issue 14)", "",
             f"Command: `python benchmarks/bench_acceleration.py --repeats {args.repeats} --max-iter {args.max_iter}"
             f"{' --skip-large' if args.skip_large else ''}{' --method ' + args.method if args.method else ''}"
             f"{' --skip-lasa' if args.skip_lasa else ''}{' --cloud-only' if args.cloud_only else ''}"
             f"{' --sizes ' + args.sizes + ' --seeds ' + args.seeds if not args.skip_large else ''}`"
             f" (load averages at the start and the end: {args.load_start}, {args.load_end}); accelerated with "
             f"`acceleration_options={acc or {}}` over the defaults "
             f"`{DEFAULTS}`. BLAS pinned to one thread; "
             f"{platform.processor() or platform.machine()}, Python {platform.python_version()}; medians of "
             f"{args.repeats} runs per fit. Ratios are plain / accelerated (> 1: the accelerated fit is faster)"
             " unless said.", "", provenance_markdown("python benchmarks/bench_acceleration.py"), ""]
    if not rows:  # --skip-lasa
        return "\n".join(lines + report_large(large, args)) + "\n"
    angle = next(r for r in rows if r["shape"] == "Angle")
    lines += ["## A. Hard constraints (3 via-points + box, active-set) against the unconstrained fit", "",
              "| | plain | accelerated |", "|---|---|---|",
              f"| Angle: iterations (unconstrained {angle['single']['ip']}) | {angle['hard']['ip']} | {angle['hard']['ia']} |",
              f"| Angle: fit time [ms] (unconstrained {1e3 * angle['single']['tp']:.2f}) | {1e3 * angle['hard']['tp']:.2f} | "
              f"{1e3 * angle['hard']['ta']:.2f} |",
              f"| Angle: hard / unconstrained time | {angle['hard']['tp'] / angle['single']['tp']:.1f}x | "
              f"{angle['hard']['ta'] / angle['single']['tp']:.1f}x |",
              f"| Angle: largest via-point residual | {angle['hard']['res_p']:.1e} | {angle['hard']['res_a']:.1e} |",
              f"| Angle: final energy (accelerated relative to plain) | {angle['hard']['Ep']:.8g} | "
              f"{rel(angle['hard']['Ea'], angle['hard']['Ep']):+.2e} |",
              f"| 26 shapes, median hard / unconstrained time | {med(rows, 'hard', lambda v: v['tp']) / med(rows, 'single', lambda v: v['tp']):.1f}x "
              f"(median of ratios {statistics.median(r['hard']['tp'] / r['single']['tp'] for r in rows):.1f}x) | "
              f"{statistics.median(r['hard']['ta'] / r['single']['tp'] for r in rows):.1f}x (median of ratios) |",
              f"| 26 shapes, median iterations | {med(rows, 'hard', lambda v: v['ip'])} | {med(rows, 'hard', lambda v: v['ia'])} |",
              f"| 26 shapes, largest constraint violation | {max(r['hard']['viol_p'] for r in rows):.1e} | "
              f"{max(r['hard']['viol_a'] for r in rows):.1e} |",
              f"| 26 shapes, accelerated final energy relative to plain: median / worst | | "
              f"{med(rows, 'hard', lambda v: rel(v['Ea'], v['Ep'])):+.2e} / {max(rel(r['hard']['Ea'], r['hard']['Ep']) for r in rows):+.2e} |",
              ""]
    lines += ["## B, D. Iterations and time over the 26 LASA shapes (medians of per-shape ratios)", "",
              "| workload | plain iterations | accelerated iterations | iteration ratio | time ratio | "
              "energy accel. vs plain (median / worst / best) | accelerated ended by |", "|---|---|---|---|---|---|---|"]
    for key, label in (("single", "single demonstration (M = 1,000)"), ("seven", "7 demonstrations (M = 7,000)"),
                       ("hard", "single, hard constraints")):
        ratios_i = [r[key]["ip"] / r[key]["ia"] for r in rows]
        ratios_t = [r[key]["tp"] / r[key]["ta"] for r in rows]
        dE = [rel(r[key]["Ea"], r[key]["Ep"]) for r in rows]
        stops = sorted({r[key]["stop_a"] for r in rows})
        lines.append(f"| {label} | {med(rows, key, lambda v: v['ip'])} | {med(rows, key, lambda v: v['ia'])} | "
                     f"{statistics.median(ratios_i):.2f}x | {statistics.median(ratios_t):.2f}x | "
                     f"{statistics.median(dE):+.1e} / {max(dE):+.1e} / {min(dE):+.1e} | {', '.join(stops)} |")
    lines += ["", "Per shape (ms; iterations in brackets):", "",
              "| shape | single plain | single accel. | 7 demos plain | 7 demos accel. | hard plain | hard accel. |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = []
        for key in ("single", "seven", "hard"):
            v = r[key]
            cells += [f"{1e3 * v['tp']:.2f} ({v['ip']})", f"{1e3 * v['ta']:.2f} ({v['ia']})"]
        lines.append(f"| {r['shape']} | " + " | ".join(cells) + " |")
    return "\n".join(lines + report_large(large, args)) + "\n"


def report_large(large, args) -> list:
    """Workload C's tables (empty without it). With --cloud-only the reference of the energies and of the
    iteration ratio is plain EM from the same cloud init (the first seed's energy, the seeds' median
    iterations), not plain EM from the distance init."""
    lines: list = []
    if large:
        lines += ["", "## C. 100,000 noisy 3-D points along a helix (shuffled, uniform weights)", "",
                  f"max_iter = {args.max_iter}; `stop=\"energy\"` with the defaults energy_tol = 1e-9, energy_window = 10. "
                  "Energy relative to plain EM's final energy at the same N. \"cloud init\": `init=\"cloud\"` "
                  "(elmap_cvx/core/cloud_init.py: k-means centres along the longest path of their minimum spanning "
                  "tree) with the seed given, instead of the default \"distance\" init, which walks the rows in "
                  "their (here shuffled) order. `accelerated, stop=energy` is left out: in the previous run it was "
                  "identical to `accelerated` (the energy rule did not fire) and took 6 minutes.", "",
                  "| N | run | iterations | ended by | time [s] | s / iteration | energy rel. to plain | accel. counts |",
                  "|---|---|---|---|---|---|---|---|"]
        summary = ["", "Cloud init over the seeds: median (worst) iterations, iteration ratio plain EM (default "
                   "init) / this, and energy relative to plain EM.", "",
                   "| N | run | iterations, median (worst) | plain iterations / median | energy rel. to plain, worst | "
                   "all ended on the published rule |", "|---|---|---|---|---|---|"]
        for N, runs in large:
            cloud_plain = [v for name, v in runs.items() if name.startswith("cloud init") and name.endswith("plain")]
            E0 = runs["plain"]["E"] if "plain" in runs else cloud_plain[0]["E"]
            it0 = runs["plain"]["it"] if "plain" in runs else statistics.median(v["it"] for v in cloud_plain)
            for name, v in runs.items():
                lines.append(f"| {N} | {name} | {v['it']} | {v['stop']} | {v['t']:.2f} | {v['t'] / max(v['it'], 1):.4f} | "
                             f"{rel(v['E'], E0):+.2e} | {v['stats'] or ''} |")
            for kind in ("plain", "accelerated"):
                vs = [v for name, v in runs.items() if name.startswith("cloud init") and name.endswith(kind)]
                if vs:
                    its = [v["it"] for v in vs]
                    summary.append(f"| {N} | cloud init, {kind} ({len(vs)} seeds) | {statistics.median(its):.0f} ({max(its)}) | "
                                   f"{it0 / statistics.median(its):.1f}x | "
                                   f"{max(rel(v['E'], E0) for v in vs):+.2e} | "
                                   f"{all(v['stop'] == 'assignment' for v in vs)} |")
        lines += summary
        if args.cloud_only:
            lines += ["", "(--cloud-only: energies relative to the first seed's plain fit from the cloud init, "
                      "iteration ratio against the median of the plain fits from the cloud init.)"]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-iter", type=int, default=1000)
    ap.add_argument("--sizes", default="100,1000", help="N for workload C")
    ap.add_argument("--method", default=None, help="acceleration method (overrelax, anderson, squarem)")
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--skip-lasa", action="store_true", help="workload C only")
    ap.add_argument("--cloud-only", action="store_true", help="workload C from the cloud init only (no 1000-iteration"
                    " plain runs from the distance init)")
    ap.add_argument("--seeds", default="0,1,2,3,4", help="seeds of the cloud init in workload C")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_acceleration.md")))
    args = ap.parse_args()
    acc = dict(method=args.method) if args.method else None
    compiled.warm_up()
    args.load_start = " / ".join(f"{x:.1f}" for x in os.getloadavg())  # 1, 5, 15 minutes
    with threadpool_limits(1):
        rows = [] if args.skip_lasa else bench_lasa(args.repeats, acc)
        large = [] if args.skip_large else bench_large(args.max_iter, acc, [int(s) for s in args.sizes.split(",")],
                                                         [int(s) for s in args.seeds.split(",")], args.cloud_only)
    args.load_end = " / ".join(f"{x:.1f}" for x in os.getloadavg())
    text = report(rows, large, args, acc)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
