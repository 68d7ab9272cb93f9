"""Where the iterations of hard-constrained fits go, and what the pin-aware start saves (issue 14).

Workload: the hard-constrained LASA tasks of :func:`elmap_cvx.paper.solver_comparison.lasa_task` (3
via-points, at the first, middle and last sample, and a box; active-set), N = 100, lambda = 0.01,
mu = 0.001, curvature weights, for the 26 shapes, and the unconstrained fit of the same
demonstration. Four fits each, side by side in one run:

* plain: ``fit(...)`` from the published distance start (what the paper's algorithm does);
* plain, pinned start: plain EM from :func:`elmap_cvx.core.pinned_start.pinned_start` (passed as init);
* accelerated, given start: ``accelerate=True, acceleration_options={"start": "init"}``;
* accelerated: ``accelerate=True`` (SQUAREM from the pinned start, the default).

Times are medians of ``--repeats`` runs, BLAS pinned to one thread (threadpoolctl); the load averages
at the start and the end are in the report. Ratios: time over the unconstrained fit's time, measured
in the same loop.

    python benchmarks/bench_pinned_start.py [--repeats 15] [--out benchmarks/results_pinned_start.md]
"""

from __future__ import annotations

import argparse
import os
import statistics
from pathlib import Path

from threadpoolctl import threadpool_limits
from tqdm import tqdm

from _timing import median_time  # benchmarks/_timing.py (run as a script: its folder is on sys.path)

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.core.pinned_start import pinned_start
from elmap_cvx.paper.provenance import markdown as provenance_markdown
from elmap_cvx.paper.solver_comparison import lasa_task

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
KINDS = ("plain", "plain, pinned start", "accelerated, given start", "accelerated")


def fits(task):
    """The four constrained fits of one task (KINDS) and the unconstrained one, as callables."""
    hard = dict(constraints=task.hard, solver="active-set")
    pins = em.fit(task.demo, **SETTINGS, **hard, max_iter=1).hard_constraints.pins
    start = pinned_start(task.demo, SETTINGS["n_nodes"], pins)
    pinned = {**SETTINGS, "init": start} if start is not None else SETTINGS
    return {
        "unconstrained": lambda: em.fit(task.demo, **SETTINGS),
        "plain": lambda: em.fit(task.demo, **SETTINGS, **hard),
        "plain, pinned start": lambda: em.fit(task.demo, **pinned, **hard),
        "accelerated, given start": lambda: em.fit(
            task.demo, **SETTINGS, **hard, accelerate=True, acceleration_options={"start": "init"}
        ),
        "accelerated": lambda: em.fit(task.demo, **SETTINGS, **hard, accelerate=True),
    }


def run(repeats: int) -> list[dict]:
    rows = []
    for shape in tqdm(em.datasets.lasa_shapes(), desc="shapes"):
        row = {"shape": shape}
        for kind, fn in fits(lasa_task(shape)).items():
            t, r = median_time(fn, repeats)
            row[kind] = dict(t=t, it=r.iterations, E=float(r.energies[-1]), viol=r.max_constraint_violation)
        rows.append(row)
    return rows


def report(rows: list[dict], repeats: int, loads: tuple) -> str:
    med = statistics.median
    lines = [
        "# Hard-constrained fits: the pin-aware start (issue 14)",
        "",
        f"Command: `python benchmarks/bench_pinned_start.py --repeats {repeats}`; load averages at the start "
        f"{' / '.join(f'{x:.1f}' for x in loads[0])} and the end {' / '.join(f'{x:.1f}' for x in loads[1])}. "
        "BLAS pinned to one thread; times are medians of the repeats; ratios are over the unconstrained fit "
        "of the same demonstration, measured in the same loop; energies relative to the plain fit's.",
        "",
        provenance_markdown("python benchmarks/bench_pinned_start.py"),
        "",
        "| fit | Angle: iterations | Angle: ms | Angle: time / unconstrained | 26 shapes: median iterations "
        "| median of time / unconstrained | energy vs plain: median / worst | largest violation |",
        "|---|---|---|---|---|---|---|---|",
    ]
    angle = next(r for r in rows if r["shape"] == "Angle")
    lines.append(
        f"| unconstrained | {angle['unconstrained']['it']} | {1e3 * angle['unconstrained']['t']:.2f} | 1.0x "
        f"| {med(r['unconstrained']['it'] for r in rows):.1f} | 1.0x | | |"
    )
    for kind in KINDS:
        ratio = [r[kind]["t"] / r["unconstrained"]["t"] for r in rows]
        dE = [(r[kind]["E"] - r["plain"]["E"]) / abs(r["plain"]["E"]) for r in rows]
        lines.append(
            f"| {kind} | {angle[kind]['it']} | {1e3 * angle[kind]['t']:.2f} "
            f"| {angle[kind]['t'] / angle['unconstrained']['t']:.1f}x | {med(r[kind]['it'] for r in rows):.1f} "
            f"| {med(ratio):.1f}x | {med(dE):+.1e} / {max(dE):+.1e} | {max(r[kind]['viol'] for r in rows):.1e} |"
        )
    lines += ["", "Per shape: iterations / ms.", "", "| shape | unconstrained | " + " | ".join(KINDS) + " |"]
    lines.append("|---|" + "---|" * (len(KINDS) + 1))
    for r in rows:
        cells = [f"{r[k]['it']} / {1e3 * r[k]['t']:.2f}" for k in ("unconstrained",) + KINDS]
        lines.append(f"| {r['shape']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results_pinned_start.md"))
    args = ap.parse_args()
    compiled.warm_up()
    start_load = os.getloadavg()
    with threadpool_limits(limits=1):
        rows = run(args.repeats)
    text = report(rows, args.repeats, (start_load, os.getloadavg()))
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
