"""Every M-step backend on fixed QP instances (issue 11) and on whole fits of the 26 LASA shapes (issue 3).

    python experiments/solver_comparison.py [--record] [--instances benchmarks/qp_instances]
        [--shapes Angle,CShape] [--solvers active-set,osqp] [--out paper_figures] [--format pdf,png]

Part 1, fixed instances (elmap_cvx.paper.qp_instances / solver_benchmark): real M-step QPs recorded once
from LASA, RAIL and UR5e fits (``--record`` re-records them into ``--instances``), each solved once,
cold, by every backend that supports it at three accuracy settings; qpbenchmark's success rate,
shifted geometric mean of runtime and residuals.

Part 2, whole fits:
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
from elmap_cvx.core import compiled
from elmap_cvx.paper import provenance, qp_instances, solver_benchmark
from elmap_cvx.paper.figures import check_formats, save_figure
from elmap_cvx.paper.solver_comparison import lasa_task, run
from elmap_cvx.solvers import SolverError, UnsupportedConstraint

ROOT = Path(__file__).resolve().parents[1]
#: qpbenchmark's "known solver timeouts": measured on ur5e-pressing N = 1000 (3000 variables), one cold
#: solve takes 16-56 s (HiGHS 55 s, DAQP 16-42 s, quadprog 18 s) against the 10 s time limit; such runs
#: on instances with more than 1000 variables are skipped and counted as failures charged the limit
KNOWN_TIMEOUTS = ("qpsolvers:quadprog", "qpsolvers:daqp", "cvxpy:DAQP", "qpsolvers:highs", "cvxpy:HIGHS")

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


def cpu() -> str:
    """The processor model and core count, for the report."""
    import os
    import platform

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def instance_benchmark(instances, backends) -> list:
    jobs = [(i, b, st) for i in instances for b in backends if solver_benchmark.supports(b, i)
            for st in solver_benchmark.SETTINGS]
    results = []
    for inst, backend, setting in tqdm(jobs, desc="fixed instances", unit="solve"):
        if backend in KNOWN_TIMEOUTS and inst.n_nodes * inst.dim > 1000:
            results.append(solver_benchmark.Result(inst.name, backend, setting, False, solver_benchmark.TIME_LIMIT,
                                                   np.inf, np.inf, np.inf, np.inf, False,
                                                   "skipped: a known timeout (> 10 s) at this size"))
            continue
        results.append(solver_benchmark.run_instance(inst, backend, setting))
    return results


def instance_tables(instances, results) -> list[str]:
    lines = ["| instance | source | N | d | constraints | variables | pins | bounds | half-spaces | cones |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for i in instances:
        cs = i.constraints
        nb = int(np.isfinite(cs.lower).sum() + np.isfinite(cs.upper).sum())
        lines.append(f"| {i.name} | {i.source} | {i.n_nodes} | {i.dim} | {i.kinds} | {i.n_nodes * i.dim} | "
                     f"{len(cs.pins)} | {nb} | {cs.halfspace_rows()[0].size} | {len(cs.balls) + sum(len(t[0]) for t in cs.tubes)} |")
    for setting in solver_benchmark.SETTINGS:
        tol = solver_benchmark.TOLERANCES[setting]
        rows = solver_benchmark.summarise(results, setting)
        lines += ["", f"### Setting `{setting}` (success: primal, dual residual and gap below {tol:g})", "",
                  "| backend | instances | success | certified as returned | runtime shm (x best) | median ms | "
                  "worst primal | worst dual | worst gap | worst error to reference |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for name, r in sorted(rows.items(), key=lambda kv: (-kv[1]["success"], kv[1]["shm_ratio"])):
            lines.append(f"| {name} | {r['n']} | {r['success']:.0f} % | {r['certified']:.0f} % | "
                         f"{r['shm_ratio']:.2f} | {r['median_ms']:.2f} | {r['primal']:.1e} | {r['dual']:.1e} | "
                         f"{r['gap']:.1e} | {r['error']:.1e} |")
    fails = [r for r in results if not r.success and r.setting == "high_accuracy"]
    if fails:
        lines += ["", "Failures at `high_accuracy` (first 12):", ""]
        lines += [f"- {r.backend} on {r.instance}: " + (r.note or f"primal {r.primal:.1e}, dual {r.dual:.1e}, "
                                                         f"gap {r.gap:.1e}") for r in fails[:12]]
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
    fig.suptitle("M-step backends on 26 LASA shapes, 3 hard via-points + box (whole fits)", fontsize=9)
    fig.tight_layout()
    return fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None)
    ap.add_argument("--solvers", default=None, help="comma-separated backends (default: all available)")
    ap.add_argument("--out", default="paper_figures")
    ap.add_argument("--format", default="pdf,png", help="figure formats (pdf, png, svg)")
    ap.add_argument("--instances", default=str(ROOT / "benchmarks" / "qp_instances"),
                    help="folder of recorded M-step instances (.npz)")
    ap.add_argument("--record", action="store_true", help="record the instances anew from ../shared/data")
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data"))
    args = ap.parse_args()
    formats = check_formats(args.format)
    shapes = args.shapes.split(",") if args.shapes else em.datasets.lasa_shapes()
    solvers = args.solvers.split(",") if args.solvers else em.solvers.available()
    tasks = [lasa_task(s) for s in shapes]
    inst_dir = Path(args.instances)
    if args.record or not any(inst_dir.glob("*.npz")):
        recorded = []
        for rec in tqdm(qp_instances.default_recordings(Path(args.data)), desc="recording", unit="fit"):
            recorded += qp_instances.record(rec)
        qp_instances.save_all(recorded, inst_dir)
    instances = qp_instances.load_all(inst_dir)
    with threadpool_limits(limits=1):
        compiled.warm_up()
        inst_results = instance_benchmark(instances, [s for s in solvers if s != "closed-form"])
        hard_runs, hard_fail = _fit_all(tasks, [s for s in solvers if s != "closed-form"] + [SOFT], True)
        free_runs, _ = _fit_all(tasks, sorted(set(solvers) | {"closed-form"}), False)
    lines, summary = constrained_table(tasks, hard_runs, hard_fail)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = "python experiments/solver_comparison.py" + (f" --shapes {args.shapes}" if args.shapes else "") \
        + (f" --solvers {args.solvers}" if args.solvers else "")
    text = ["# M-step backends compared", "", f"Made by `{cmd}` (BLAS pinned to one thread, this 2-core machine).",
            "", provenance.markdown(cmd), "", f"CPU: {cpu()}; BLAS pinned to one thread.", "",
            "## 1. Fixed M-step instances (the same QPs for every backend)", "",
            f"{len(instances)} M-step QPs recorded from real fits (`elmap_cvx/paper/qp_instances.py`; files in "
            f"`{Path(args.instances).relative_to(ROOT) if Path(args.instances).is_relative_to(ROOT) else args.instances}`): the first, middle "
            "and last M-step of each fit, in the unit-free frame (unit half extent), with a certified reference "
            "solution. Each backend solves each instance once, cold, from the previous nodes; its raw answer (no "
            "polish) is measured: primal residual (largest violation), dual residual (stationarity with multipliers "
            "recovered from the answer) and duality gap (to the Lagrangian dual bound), absolute as in qpbenchmark; "
            "success needs all three below the setting's tolerance. `certified as returned`: the answer passes the "
            "package's relative certificate without polishing (in a fit, the others are polished or refused). "
            "Runtime shm: shifted geometric mean with qpbenchmark's shift of 10 s, failures charged its 10 s time "
            "limit, divided by the best backend's: with millisecond solves this is close to an arithmetic mean and "
            "any failure dominates it. HiGHS, DAQP and quadprog take 16-56 s per cold solve at 3000 variables "
            "(measured), beyond the 10 s limit: on instances of more than 1000 variables they are skipped and "
            "counted as failures, as qpbenchmark's known timeouts are. The instances are also a qpbenchmark test set: "
            "`benchmarks/qpbenchmark/elmap_msteps.py` (dense) and `elmap_msteps_sparse.py`.", "",
            *instance_tables(instances, inst_results), "",
            "## 2. Whole fits", "",
            f"{len(tasks)} LASA shapes, first demonstration, N = 100, lambda = 0.01, mu = 0.001, distance init, "
            "curvature weights. Hard constraints: via-points at start, middle (phase 0.5) and end, and a box 15 % "
            "into the demonstration. Medians over shapes. Violation: the largest over shapes of the worst "
            "via-point distance or box excess. Energy gap: final energy minus the lowest any hard backend reached "
            "on that shape (EM paths may end in different local optima when M-steps differ slightly).", "",
            "### With constraints", "", *lines, "",
            "The soft row is the paper's method: via-points as heavy data points (closed form); it cannot "
            "express the box, so its violation includes how far the map leaves the box.", "",
            "### Without constraints (every backend must agree with closed-form)", "",
            *unconstrained_table(tasks, free_runs), "", "![backends](solver_comparison.png)", ""]
    (out / "solver_comparison.md").write_text("\n".join(text))
    import matplotlib.pyplot as plt

    fig = plot(summary, out / "solver_comparison.png")
    save_figure(fig, out / "solver_comparison", formats, command=cmd, title="M-step backends")
    plt.close(fig)
    print("\n".join(text))


if __name__ == "__main__":
    main()
