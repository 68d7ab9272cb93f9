"""Speed of the EM fit against a literal Algorithm 1, timed in the same run.

Workload (issue 2): the 26 LASA shapes, first demonstration (M = 1000), N = 100, lambda = 0.01,
mu = 0.001, distance-based initialisation, curvature weights. For each shape the median over
``--repeats`` runs; the table reports medians over shapes and the ratio literal / elmap_cvx.
A second workload: N = 1000 nodes on M = 10 000 points (a LASA shape, 7 demos resampled...
here: the first demonstration resampled to 10 000 points).

BLAS is pinned to one thread (threadpoolctl): on this 2-core machine small dense and banded LAPACK calls
run 4-5x slower and noisier with two threads.

    python benchmarks/bench_fit.py [--repeats 5] [--shapes Angle,CShape] [--out benchmarks/results_fit.md]
"""

from __future__ import annotations

import argparse
import platform
import statistics
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from _timing import median_time  # benchmarks/_timing.py (run as a script: its folder is on sys.path)

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.core.reference import algorithm1

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")


def bench_lasa(shapes: list[str], repeats: int) -> list[dict]:
    rows = []
    compiled.warm_up()   # Numba loads its cached kernels once per process (~0.2 s): not part of a fit
    for shape in tqdm(shapes, desc="LASA shapes", unit="shape"):
        X = em.datasets.lasa(shape)[0]
        t_fast, rep = median_time(lambda: em.fit(X, **SETTINGS), repeats)
        with compiled.disabled():
            t_numpy, rep_numpy = median_time(lambda: em.fit(X, **SETTINGS), repeats)
        assert np.array_equal(rep_numpy.assignment, rep.assignment)
        # the literal version gets the same stacked data, weights and initial nodes (its set-up is not timed)
        t_lit, (Y, _, iters) = median_time(
            lambda: algorithm1(rep.data, rep.weights, rep.initial_nodes, SETTINGS["lam"], SETTINGS["mu"]),
            max(1, repeats // 2))
        rows.append(dict(shape=shape, fast=t_fast, numpy=t_numpy, literal=t_lit, iterations=rep.iterations,
                         literal_iterations=iters, max_diff=float(np.abs(Y - rep.nodes).max()),
                         e_step=rep.timings["e_step"], m_step=rep.timings["m_step"]))
    return rows


def bench_large(repeats: int) -> dict:
    X = em.datasets.lasa("Sshape")[0].resampled(10_000)
    t, rep = median_time(lambda: em.fit(X, n_nodes=1000, lam=0.01, mu=0.001), repeats)
    return dict(time=t, iterations=rep.iterations, e_step=rep.timings["e_step"], m_step=rep.timings["m_step"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_fit.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    with threadpool_limits(limits=1):
        rows = bench_lasa(shapes, args.repeats)
        large = bench_large(max(1, args.repeats // 2))
    med = lambda key: statistics.median(r[key] for r in rows)  # noqa: E731
    ratios = [r["literal"] / r["fast"] for r in rows]
    lines = [
        "# Benchmark: EM fit (issue 2)", "",
        f"Command: `python benchmarks/bench_fit.py --repeats {args.repeats}`; BLAS pinned to 1 thread; "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}.", "",
        f"LASA, {len(rows)} shapes, first demo (M = 1000), N = 100, lambda = 0.01, mu = 0.001, "
        "distance init, curvature weights. Medians over shapes of per-shape medians.", "",
        "| | elmap_cvx.fit | same, NumPy kernels (`compiled.disabled()`) | literal Algorithm 1 (dense) | "
        "ratio literal / elmap_cvx |", "|---|---|---|---|---|",
        f"| ms per fit | {1e3 * med('fast'):.2f} | {1e3 * med('numpy'):.2f} | {1e3 * med('literal'):.2f} | "
        f"{statistics.median(ratios):.1f}x (min {min(ratios):.1f}x) |",
        f"| EM iterations | {med('iterations'):.0f} | {med('iterations'):.0f} | {med('literal_iterations'):.0f} | |",
        f"| ms in E-step / M-step | {1e3 * med('e_step'):.2f} / {1e3 * med('m_step'):.2f} | | | |", "",
        f"The compiled kernels (Numba, `elmap_cvx/core/compiled.py`) make the fit "
        f"{statistics.median(r['numpy'] / r['fast'] for r in rows):.2f}x faster than the NumPy versions "
        "(median over shapes, same assignments). The published 2022 code took 21.6 ms per fit on this "
        f"workload and machine kind (paper_facts.md): {21.6e-3 / med('fast'):.0f}x the median above.", "",
        f"Largest node difference between the two over all shapes: {max(r['max_diff'] for r in rows):.2e}.", "",
        f"N = 1000 nodes on M = 10 000 points (Sshape demo 0 resampled): {1e3 * large['time']:.0f} ms per fit, "
        f"{large['iterations']} EM iterations (E-step {1e3 * large['e_step']:.0f} ms, "
        f"M-step {1e3 * large['m_step']:.0f} ms).", "",
        "| shape | ms per fit | NumPy kernels ms | literal ms | ratio | iterations |", "|---|---|---|---|---|---|",
    ]
    lines += [f"| {r['shape']} | {1e3 * r['fast']:.2f} | {1e3 * r['numpy']:.2f} | {1e3 * r['literal']:.1f} | "
              f"{r['literal'] / r['fast']:.1f} | {r['iterations']} |" for r in rows]
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
