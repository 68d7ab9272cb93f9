"""Speed of the M-step backends on the constrained LASA task (issue 3), BLAS pinned to one thread.

    python benchmarks/bench_constrained.py [--shapes Angle,CShape] [--solvers active-set,osqp] [--repeats 3]

Per backend: median ms per M-step and per fit over the 26 shapes (3 hard via-points + box, N = 100),
the ratio of each to active-set, and, for the cvxpy backends, the DPP re-solve against rebuilding the
problem every iteration. The literal unconstrained Algorithm 1 is timed in the same run as the yardstick
a hard-constrained fit should beat.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx.core.reference import algorithm1
from elmap_cvx.paper.solver_comparison import SETTINGS, lasa_task, run
from elmap_cvx.solvers import SolverError, UnsupportedConstraint


def _median_run(task, solver, repeats, **options):
    runs = [run(task, solver, **options) for _ in range(repeats)]
    return statistics.median(r.ms_per_m_step for r in runs), 1e3 * statistics.median(r.seconds for r in runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--solvers", default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_constrained.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    solvers = args.solvers.split(",") if args.solvers else [s for s in em.solvers.available()
                                                            if s not in ("closed-form", "kkt")]
    tasks = [lasa_task(s) for s in shapes]
    rows, literal = {}, []
    with threadpool_limits(limits=1):
        for task in tqdm(tasks, desc="literal Algorithm 1", unit="shape"):
            rep = em.fit(task.demo, **SETTINGS)
            t0 = time.perf_counter()
            algorithm1(rep.data, rep.weights, rep.initial_nodes, SETTINGS["lam"], SETTINGS["mu"])
            literal.append(1e3 * (time.perf_counter() - t0))
        for solver in tqdm(solvers, desc="backends", unit="solver"):
            try:
                per = [_median_run(t, solver, args.repeats) for t in tasks]
            except (UnsupportedConstraint, SolverError, ValueError) as exc:
                rows[solver] = str(exc).split(";")[0]
                continue
            rows[solver] = (statistics.median(p[0] for p in per), statistics.median(p[1] for p in per))
            if solver.startswith("cvxpy:"):
                rebuilt = [_median_run(t, solver, 1, solver_options={"rebuild": True}) for t in tasks[:5]]
                rows[solver + " (rebuild every iteration)"] = (statistics.median(p[0] for p in rebuilt),
                                                               statistics.median(p[1] for p in rebuilt))
    base = rows.get("active-set")
    lit = statistics.median(literal)
    lines = ["# Benchmark: constrained M-steps (issue 3)", "",
             f"Command: `python benchmarks/bench_constrained.py --repeats {args.repeats}`; BLAS pinned to one thread. "
             f"{len(tasks)} LASA shapes, N = 100, 3 hard via-points + box; medians over shapes "
             "(rebuild rows: first 5 shapes).", "",
             f"Literal unconstrained Algorithm 1 (dense), same run: **{lit:.1f} ms** per fit.", "",
             "| backend | ms per M-step | x active-set | ms per fit | x active-set |", "|---|---|---|---|---|"]
    for name, val in sorted(rows.items(), key=lambda kv: kv[1][0] if isinstance(kv[1], tuple) else 1e9):
        if not isinstance(val, tuple):
            lines.append(f"| {name} | {val} | | | |")
            continue
        r1 = f"{val[0] / base[0]:.1f}" if isinstance(base, tuple) else "-"
        r2 = f"{val[1] / base[1]:.1f}" if isinstance(base, tuple) else "-"
        lines.append(f"| {name} | {val[0]:.3f} | {r1} | {val[1]:.1f} | {r2} |")
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
