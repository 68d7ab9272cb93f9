"""Re-planning speed (issue 16): a new goal for a learned elastic map against a fit from scratch and a DMP.

    python benchmarks/bench_replanning.py [--shapes Angle,CShape] [--repeats 5]

26 LASA shapes, first demonstration (M = 1000), N = 100, lambda = 0.01, mu = 0.001 (Table I's settings).
Per shape, median over repeats of: one unconstrained fit from scratch (``elmap_cvx.fit``); the learned
map's ``reproduce(goal=g)`` (g = the demonstration's end moved 10 % of its extent; a refit from the
learned nodes with the goal as a hard constraint, sampled at 1000 phases); and a movement_primitives
DMP's ``reproduce(goal=g)`` (a rollout of the same 1000 steps). Medians over shapes, ratios in the same
run. BLAS pinned to one thread.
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
from elmap_cvx import baselines
from elmap_cvx.core import compiled

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001)


def _time(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_replanning.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    compiled.warm_up()
    rows = []
    with threadpool_limits(limits=1):
        for shape in tqdm(shapes, desc="shapes", unit="shape"):
            demo = em.datasets.lasa(shape)[0]
            X = demo.positions
            g = X[-1] + 0.1 * np.ptp(X, axis=0)
            model = baselines.make("elmap", **SETTINGS).fit(demo)
            dmp = baselines.make("dmp").fit(demo)
            scratch = _time(lambda: em.fit(demo, **SETTINGS), args.repeats)
            replan = _time(lambda: model.reproduce(goal=g), args.repeats)
            rollout = _time(lambda: dmp.reproduce(goal=g), args.repeats)
            err = float(np.abs(model.reproduce(goal=g)[-1] - g).max())
            rows.append((shape, scratch, replan, rollout, err, model.last_reproduction_.iterations))
    med = [statistics.median(r[k] for r in rows) for k in (1, 2, 3)]
    lines = ["# Benchmark: re-planning for a new goal (issue 16)", "",
             f"Command: `python benchmarks/bench_replanning.py --repeats {args.repeats}`; BLAS pinned to one thread; "
             f"{len(rows)} LASA shapes, N = 100, lambda = 0.01, mu = 0.001; medians over shapes.", "",
             "| | fit from scratch | elastic map reproduce(goal=g) | movement_primitives DMP reproduce(goal=g) |",
             "|---|---|---|---|",
             f"| ms (median) | {1e3 * med[0]:.2f} | {1e3 * med[1]:.2f} | {1e3 * med[2]:.2f} |",
             f"| x fit from scratch | 1.00 | {med[1] / med[0]:.2f} | {med[2] / med[0]:.2f} |", "",
             f"Largest distance of the re-planned end to g: {max(r[4] for r in rows):.1e} mm; EM iterations of the "
             f"re-plan: median {statistics.median(r[5] for r in rows):.0f}.", "",
             "| shape | fit [ms] | reproduce(goal) [ms] | DMP reproduce(goal) [ms] | EM iterations |", "|---|---|---|---|---|"]
    lines += [f"| {r[0]} | {1e3 * r[1]:.2f} | {1e3 * r[2]:.2f} | {1e3 * r[3]:.2f} | {r[5]} |" for r in rows]
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
