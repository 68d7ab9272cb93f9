"""Every M-step backend on the 26 LASA shapes with hard via-points and a workspace box (issue 3).

    python experiments/solver_comparison.py [--shapes Angle,CShape] [--solvers active-set,osqp] [--out paper_figures]

Task (elmap_cvx.paper.solver_comparison.lasa_task): first demonstration, N = 100, lambda = 0.01, mu = 0.001,
distance init, curvature weights; hard via-points at start, middle and end, and a box cutting 15 % into
the demonstration. Each backend fits every shape; the paper's soft via-points (closed form, box not
expressible) are fitted too. Writes ``solver_comparison.md`` and ``solver_comparison.png``.
BLAS is pinned to one thread.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

import elmap_cvx as em
from elmap_cvx.paper.solver_comparison import lasa_task, run
from elmap_cvx.solvers import SolverError, UnsupportedConstraint

SOFT = "soft via-points (paper)"


def _fit_all(tasks, solvers, constrained):
    runs, failures = defaultdict(dict), defaultdict(list)
    jobs = [(s, t) for s in solvers for t in tasks]
    for solver, task in tqdm(jobs, desc="constrained" if constrained else "unconstrained", unit="fit"):
        name = SOFT if solver == SOFT else solver
        try:
            runs[name][task.shape] = run(task, "closed-form" if solver == SOFT else solver,
                                         constrained=constrained, soft=solver == SOFT)
        except UnsupportedConstraint:
            failures[name].append("unsupported")
        except (SolverError, ValueError) as exc:
            failures[name].append(f"{task.shape}: {exc}")
    return runs, failures


def _scale(task) -> float:
    return float(np.ptp(task.demo, axis=0).max())


def constrained_table(tasks, runs, failures) -> tuple[list[str], dict]:
    best = {t.shape: min(r[t.shape].rep.energies[-1] for n, r in runs.items() if n != SOFT and t.shape in r)
            for t in tasks}
    ref = runs.get("active-set", {})
    lines = ["| backend | ms per M-step | ms per fit | EM iterations | stop reasons | worst violation [mm] | "
             "energy gap to best (median / max, relative) | max node diff to active-set [mm] | failures |",
             "|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    order = sorted(runs, key=lambda n: np.median([r.ms_per_m_step for r in runs[n].values()]))
    for name in order:
        rs = list(runs[name].values())
        gaps = [(r.rep.energies[-1] - best[r.shape]) / abs(best[r.shape]) for r in rs]
        diffs = [np.abs(r.rep.nodes - ref[r.shape].rep.nodes).max() for r in rs if r.shape in ref]
        reasons = defaultdict(int)
        for r in rs:
            reasons[r.rep.stop_reason] += 1
        row = dict(ms_step=np.median([r.ms_per_m_step for r in rs]), ms_fit=1e3 * np.median([r.seconds for r in rs]),
                   iters=np.median([r.rep.iterations for r in rs]), viol=max(r.violation for r in rs))
        summary[name] = row
        lines.append(
            f"| {name} | {row['ms_step']:.3f} | {row['ms_fit']:.1f} | {row['iters']:.0f} | "
            + ", ".join(f"{k} {v}" for k, v in sorted(reasons.items()))
            + f" | {row['viol']:.1e} | "
            + ("- (other data term)" if name == SOFT else f"{np.median(gaps):.1e} / {max(gaps):.1e}") + " | "
            + (f"{max(diffs):.1e}" if diffs else "-") + f" | {len(failures.get(name, []))} |")
    for name, fl in failures.items():
        if name not in runs:
            lines.append(f"| {name} | - | - | - | - | - | - | - | {fl[0] if fl[0] == 'unsupported' else len(fl)} |")
    return lines, summary


def unconstrained_table(tasks, runs) -> list[str]:
    ref = runs["closed-form"]
    lines = ["| backend | ms per M-step | max node diff to closed-form (relative to data extent) | "
             "same EM iteration count |", "|---|---|---|---|"]
    for name in sorted(runs):
        rs = runs[name]
        diff = max(np.abs(rs[s].rep.nodes - ref[s].rep.nodes).max() / _scale(t) for s, t in
                   ((t.shape, t) for t in tasks) if s in rs)
        same = sum(rs[s].rep.iterations == ref[s].rep.iterations for s in rs)
        lines.append(f"| {name} | {np.median([r.ms_per_m_step for r in rs.values()]):.3f} | {diff:.1e} | "
                     f"{same}/{len(rs)} |")
    return lines


def plot(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary)
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.35 * len(names) + 1.5), sharey=True)
    y = np.arange(len(names))
    axes[0].barh(y, [summary[n]["ms_step"] for n in names], color="tab:blue")
    axes[0].set_xscale("log")
    axes[0].set_xlabel("median ms per M-step")
    axes[1].barh(y, [max(summary[n]["viol"], 1e-16) for n in names], color="tab:red")
    axes[1].set_xscale("log")
    axes[1].set_xlabel("worst constraint violation [mm] (1e-16 = exact)")
    axes[0].set_yticks(y, names, fontsize=8)
    axes[0].invert_yaxis()
    fig.suptitle("M-step backends on 26 LASA shapes, 3 hard via-points + box "
                 "(made by `python experiments/solver_comparison.py`)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--solvers", default=None, help="comma-separated backends (default: all available)")
    ap.add_argument("--out", default="paper_figures")
    args = ap.parse_args()
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    solvers = args.solvers.split(",") if args.solvers else em.solvers.available()
    tasks = [lasa_task(s) for s in shapes]
    with threadpool_limits(limits=1):
        hard_runs, hard_fail = _fit_all(tasks, [s for s in solvers if s != "closed-form"] + [SOFT], True)
        free_runs, _ = _fit_all(tasks, sorted(set(solvers) | {"closed-form"}), False)
    lines, summary = constrained_table(tasks, hard_runs, hard_fail)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = "python experiments/solver_comparison.py" + (f" --shapes {args.shapes}" if args.shapes else "") \
        + (f" --solvers {args.solvers}" if args.solvers else "")
    text = ["# M-step backends compared", "", f"Made by `{cmd}` (BLAS pinned to one thread, this 2-core machine).",
            "", f"{len(tasks)} LASA shapes, first demonstration, N = 100, lambda = 0.01, mu = 0.001, distance init, "
            "curvature weights. Hard constraints: via-points at start, middle (phase 0.5) and end, and a box 15 % "
            "into the demonstration. Medians over shapes. Violation: the largest over shapes of the worst "
            "via-point distance or box excess. Energy gap: final energy minus the lowest any hard backend reached "
            "on that shape (EM paths may end in different local optima when M-steps differ slightly).", "",
            "## With constraints", "", *lines, "",
            "The soft row is the paper's method: via-points as heavy data points (closed form); it cannot "
            "express the box, so its violation includes how far the map leaves the box.", "",
            "## Without constraints (every backend must agree with closed-form)", "",
            *unconstrained_table(tasks, free_runs), "", "![backends](solver_comparison.png)", ""]
    (out / "solver_comparison.md").write_text("\n".join(text))
    plot(summary, out / "solver_comparison.png")
    print("\n".join(text))


if __name__ == "__main__":
    main()
