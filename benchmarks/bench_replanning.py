"""Re-planning speed (issue 16): a new goal for a learned elastic map against a fit from scratch and a DMP.

    python benchmarks/bench_replanning.py [--shapes Angle,CShape] [--repeats 5] [--shift 0.1]

26 LASA shapes, first demonstration (M = 1000), N = 100, lambda = 0.01, mu = 0.001 (Table I's settings).
Per shape, median over repeats of: one unconstrained fit from scratch (``elmap_cvx.fit``); the learned
map's ``reproduce(goal=g)`` (g = the demonstration's end moved by ``--shift`` (10 %) of its extent; EM
from the learned map retargeted onto g, :func:`elmap_cvx.baselines.elmap.retarget_map`, with the goal as a
hard constraint, sampled at 1000 phases); the previous re-plan (EM from the learned nodes with only the
end node moved to g, what ``reproduce`` did before) for comparison; and a movement_primitives DMP's
``reproduce(goal=g)`` (a rollout of the same 1000 steps). Medians over shapes, ratios in the same run.
Checks per shape: the re-planned end's distance to g, that the re-plan is a fixed point of EM (one more
E-step and certified M-step from it moves no node by more than 1e-9 of the extent and keeps the
assignment), and its energy against the previous re-plan's. BLAS pinned to one thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx import baselines
from elmap_cvx.constraints import ViaPoint
from elmap_cvx.core import compiled

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001)


def _times(fns, repeats):
    """Median wall-clock and CPU seconds of each function, timed in turn (round robin) so that load changes
    hit all alike; the CPU time (this process's) is the steadier of the two on a loaded machine."""
    wall, cpu = [[] for _ in fns], [[] for _ in fns]
    for _ in range(repeats):
        for k, fn in enumerate(fns):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            c1, t1 = time.process_time(), time.perf_counter()
            wall[k].append(t1 - t0)
            cpu[k].append(c1 - c0)
    return [statistics.median(v) for v in wall], [statistics.median(v) for v in cpu]


def fixed_point_step(demo, rep, pins) -> float:
    """Largest node movement [data units] of one more EM iteration from ``rep`` (inf if its assignment changes)."""
    again = em.fit(demo, n_nodes=None, lam=SETTINGS["lam"], mu=SETTINGS["mu"], init=rep.nodes, constraints=pins)
    if again.iterations != 1 or again.stop_reason != "assignment":
        return float("inf")
    return float(np.abs(again.nodes - rep.nodes).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--shift", type=float, default=0.1, help="goal shift as a fraction of the shape's extent")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_replanning.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    compiled.warm_up()
    rows = []
    with threadpool_limits(limits=1):
        for shape in tqdm(shapes, desc="shapes", unit="shape"):
            demo = em.datasets.lasa(shape)[0]
            X = demo.positions
            g = X[-1] + args.shift * np.ptp(X, axis=0)
            pins = [ViaPoint(g, node=-1)]
            model = baselines.make("elmap", **SETTINGS).fit(demo)
            dmp = baselines.make("dmp").fit(demo)

            def previous():
                return em.fit(demo, n_nodes=None, lam=0.01, mu=0.001, init=model.nodes_, constraints=pins)

            (scratch, replan, before, rollout), cpu = _times(
                [
                    lambda: em.fit(demo, **SETTINGS),
                    lambda: model.reproduce(goal=g),
                    previous,
                    lambda: dmp.reproduce(goal=g),
                ],
                args.repeats,
            )
            err = float(np.abs(model.reproduce(goal=g)[-1] - g).max())
            rep, old = model.last_reproduction_, previous()
            moved = fixed_point_step(demo, rep, pins) / float(np.linalg.norm(np.ptp(X, axis=0)))
            de = (rep.energies[-1] - old.energies[-1]) / old.energies[-1]
            rows.append(
                (
                    shape,
                    scratch,
                    replan,
                    before,
                    rollout,
                    err,
                    rep.iterations,
                    old.iterations,
                    moved,
                    rep.energies[-1],
                    old.energies[-1],
                    de,
                    *cpu,
                )
            )
    med = [statistics.median(r[k] for r in rows) for k in (1, 2, 3, 4)]
    cpu_med = [statistics.median(r[k] for r in rows) for k in (12, 13, 14, 15)]
    load = os.getloadavg()
    des = [r[11] for r in rows]
    lines = [
        "# Benchmark: re-planning for a new goal (issue 16)",
        "",
        f"Command: `python benchmarks/bench_replanning.py --repeats {args.repeats}"
        + (f" --shift {args.shift:g}" if args.shift != 0.1 else "")
        + f"`; BLAS pinned to one thread; {len(rows)} LASA shapes, N = 100, lambda = 0.01, mu = 0.001, goal moved "
        f"by {100 * args.shift:g} % of each shape's extent; medians over shapes; load average at the end "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1 / 5 / 15 min) on {os.cpu_count()} cores.",
        "",
        "| | fit from scratch | elastic map reproduce(goal=g) | previous re-plan (learned nodes, end moved) "
        "| movement_primitives DMP reproduce(goal=g) |",
        "|---|---|---|---|---|",
        f"| ms (median, wall clock) | {1e3 * med[0]:.2f} | {1e3 * med[1]:.2f} | {1e3 * med[2]:.2f} "
        f"| {1e3 * med[3]:.2f} |",
        f"| x fit from scratch | 1.00 | {med[1] / med[0]:.2f} | {med[2] / med[0]:.2f} | {med[3] / med[0]:.2f} |",
        f"| ms (median, CPU time) | {1e3 * cpu_med[0]:.2f} | {1e3 * cpu_med[1]:.2f} | {1e3 * cpu_med[2]:.2f} "
        f"| {1e3 * cpu_med[3]:.2f} |",
        f"| x fit from scratch (CPU) | 1.00 | {cpu_med[1] / cpu_med[0]:.2f} | {cpu_med[2] / cpu_med[0]:.2f} "
        f"| {cpu_med[3] / cpu_med[0]:.2f} |",
        "",
        f"EM iterations of the re-plan: median {statistics.median(r[6] for r in rows):.0f}, max "
        f"{max(r[6] for r in rows)} (previous: median {statistics.median(r[7] for r in rows):.0f}, max "
        f"{max(r[7] for r in rows)}). Largest distance of the re-planned end to g: {max(r[5] for r in rows):.1e}. "
        f"Fixed point: one more EM iteration from each re-plan keeps the assignment and moves no node by more than "
        f"{max(r[8] for r in rows):.1e} x the extent. Energy against the previous re-plan: median "
        f"{100 * statistics.median(des):+.2f} %, highest {100 * max(des):+.2f} %, lowest {100 * min(des):+.2f} % "
        f"(lower in {sum(d < 0 for d in des)} of {len(des)}).",
        "",
        "| shape | fit [ms] | reproduce(goal) [ms] | previous [ms] | DMP [ms] | EM iterations (previous) "
        "| energy (previous) |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r[0]} | {1e3 * r[1]:.2f} | {1e3 * r[2]:.2f} | {1e3 * r[3]:.2f} | {1e3 * r[4]:.2f} | {r[6]} ({r[7]}) "
        f"| {r[9]:.5f} ({r[10]:.5f}) |"
        for r in rows
    ]
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
