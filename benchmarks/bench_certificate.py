"""Cost of the M-step certificate (issue 11), BLAS pinned to one thread.

    python benchmarks/bench_certificate.py [--shapes Angle,CShape] [--solvers active-set,osqp,piqp]

Every M-step answer is certified (primal violation, multipliers, stationarity, complementarity,
duality gap; :mod:`elmap_cvx.solvers.certificate`) and polished when it fails. On the constrained
LASA task (26 shapes, N = 100, 3 hard via-points and a box) this reports, per backend, the median over
shapes of the backend's solve time per M-step, the certificate's time per M-step and their ratio,
the share of M-steps that needed polishing and the polish time per polished M-step. All numbers
come from ``Reproduction.m_steps`` of the same fits.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.paper.solver_comparison import SETTINGS, lasa_task

DEFAULT_SOLVERS = ("active-set", "osqp", "piqp", "qpsolvers:clarabel", "qpsolvers:quadprog", "cvxpy:CLARABEL")


def _per_fit(rep) -> tuple[float, float, float, float]:
    steps = rep.m_steps
    solve = sum(m.solve_seconds for m in steps) / len(steps)
    cert = sum(m.certificate_seconds for m in steps) / len(steps)
    polished = [m for m in steps if m.polished]
    polish = sum(m.polish_seconds for m in polished) / len(polished) if polished else 0.0
    return solve, cert, len(polished) / len(steps), polish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--solvers", default=",".join(DEFAULT_SOLVERS))
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_certificate.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    names = [s for s in args.solvers.split(",") if s in em.solvers.available()]
    tasks = [lasa_task(s) for s in shapes]
    compiled.warm_up()
    rows = {}
    with threadpool_limits(limits=1):
        for name in tqdm(names, desc="backends", unit="solver"):
            per = []
            for task in tasks:
                rep = em.fit(task.demo, constraints=task.hard, solver=name, **SETTINGS)
                per.append(_per_fit(rep))
            rows[name] = tuple(statistics.median(p[k] for p in per) for k in range(4))
    lines = ["# Benchmark: the M-step certificate (issue 11)", "",
             f"Command: `python benchmarks/bench_certificate.py`; BLAS pinned to one thread. {len(tasks)} LASA "
             "shapes, N = 100, 3 hard via-points + box (the solver comparison's task); medians over shapes of "
             "per-fit means, from `Reproduction.m_steps`.", "",
             "| backend | backend solve [ms / M-step] | certificate [ms / M-step] | certificate / solve | "
             "M-steps polished | polish [ms / polished M-step] |", "|---|---|---|---|---|---|"]
    for name, (solve, cert, share, polish) in rows.items():
        lines.append(f"| {name} | {1e3 * solve:.3f} | {1e3 * cert:.3f} | {cert / solve:.2f} | "
                     f"{100 * share:.0f} % | {1e3 * polish:.2f} |")
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
