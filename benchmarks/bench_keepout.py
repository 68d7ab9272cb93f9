"""Time per fit with a keep-out region against the same fit without it (issue 17), BLAS pinned to one thread.

    python benchmarks/bench_keepout.py [--shapes Angle,Sine] [--repeats 3] [--solvers qpsolvers:daqp,osqp]

The cases of ``experiments/keepout.py`` (elmap_cvx.paper.keepout_experiment): each LASA shape's first
demo, N = 100, lambda = 0.1, mu = 0.01, hard start and end, a disc of radius 10 % of the extent on the
middle of the path (margin 1 %). Per case the median over ``repeats`` of the seconds per fit and per
M-step, with the keep-out (the default ``solver="auto"``, and each of ``--solvers``) and without it
(the same via-points, ``solver="auto"``), measured in the same run; the table gives medians over
shapes and the ratios to the fit without the keep-out.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.paper.keepout_experiment import LASA_SETTINGS, disc_on_demo

DEFAULT_SOLVERS = ("osqp", "qpsolvers:daqp", "qpsolvers:quadprog")


def _timed(X, constraints, repeats: int, **kw) -> tuple[float, float, int, str]:
    """Median seconds per fit and per M-step over ``repeats`` fits, the iterations and the solver used."""
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        rep = em.fit(X, constraints=constraints, **LASA_SETTINGS, **kw)
        runs.append((time.perf_counter() - t0, rep.iterations))
    sec = statistics.median(r[0] for r in runs)
    return sec, sec / max(runs[0][1], 1), runs[0][1], rep.solver


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--solvers", default=",".join(DEFAULT_SOLVERS))
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_keepout.md")))
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    solvers = ["auto"] + [s for s in args.solvers.split(",") if s and s in em.solvers.available()]
    compiled.warm_up()
    per = {s: [] for s in ["without"] + solvers}
    with threadpool_limits(limits=1):
        for shape in tqdm(shapes, desc="keep-out benchmark", unit="shape"):
            X = em.datasets.lasa(shape)[0].positions
            vias = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1)]
            per["without"].append(_timed(X, vias, args.repeats))
            for s in solvers:
                per[s].append(_timed(X, vias + [disc_on_demo(X)], args.repeats, solver=s))
    base = statistics.median(p[0] for p in per["without"])
    base_step = statistics.median(p[1] for p in per["without"])
    ratios = {s: statistics.median(a[0] / b[0] for a, b in zip(per[s], per["without"])) for s in per}
    lines = ["# Benchmark: keep-out regions (issue 17, part 1)", "",
             f"Command: `python benchmarks/bench_keepout.py --repeats {args.repeats}`"
             + (f" --shapes {args.shapes}" if args.shapes else "") + "; BLAS pinned to one thread, compiled "
             f"kernels warmed up. {len(shapes)} LASA shapes (first demo), N = 100, lambda = 0.1, mu = 0.01, "
             "hard start and end; with keep-out: a disc of radius 10 % of the extent on the middle of the path, "
             "margin 1 %. Medians over shapes of the per-shape median over repeats; the ratio column is the "
             "median over shapes of (with / without) per shape, both measured in the same run.", "",
             "| fit | solver used | ms per fit | ms per M-step | EM iterations (median) "
             "| x without (per shape, median) |",
             "|---|---|---|---|---|---|"]
    for s in per:
        ms = 1e3 * statistics.median(p[0] for p in per[s])
        step = 1e3 * statistics.median(p[1] for p in per[s])
        its = statistics.median(p[2] for p in per[s])
        label = "without keep-out" if s == "without" else "with keep-out"
        used = ", ".join(sorted({p[3] for p in per[s]}))
        used = f"auto ({used})" if s in ("without", "auto") else used
        lines.append(f"| {label} | {used} | {ms:.1f} | {step:.3f} | {its:g} | {ratios[s]:.1f} |")
    lines += ["", f"Without the keep-out a fit takes {1e3 * base:.1f} ms ({1e3 * base_step:.3f} ms per M-step: one "
              "banded KKT solve). With it every M-step is a dense-in-the-constraints QP with one tangent plane per "
              "node and two per segment near the disc, solved and certified in the unit-free frame, and EM runs "
              "more iterations (the map slides along the disc until the planes settle).", ""]
    text = "\n".join(lines)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
