"""Beyond the paper: order-preserving E-steps on the RAIL figure's four scenarios (issue 17, item 3).

    python experiments/monotone.py [--data ../shared/data/rail] [--ur5e ../shared/data/ur5e] [--out paper_figures]
        [--format pdf,png] [--scenarios pushing:2,pushing:3,reaching:2,reaching:3] [--assignments nearest,...]

Each scenario of ``experiments/rail_generalization.py`` (one RAIL slot, users 1-5) is fitted at the paper's
settings (N = 100, lambda = 0.01, mu = 0.1, distance init, curvature weights) with each E-step of
``fit(assignment=...)``: the paper's nearest node and the order-preserving kinds of
``elmap_cvx/core/monotone.py`` (the core: ``elmap_cvx.paper.rail_experiment.compare_assignments``),
without constraints and with hard start (the held-out user's) and end; and the three UR5e pushing
recordings of Table III (``pushing_{1,2,3}.h5``) at the same settings, without constraints. Writes ``monotone.md`` (path
lengths over the mean demonstration's, Fréchet distances, iterations, time), ``monotone.{pdf,png}`` and
``timings/monotone.json``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from elmap_cvx import datasets
from elmap_cvx.core import compiled, monotone
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.paper.rail_experiment import (
    ASSIGNMENTS,
    DEFAULT_DATA,
    DEFAULT_SCENARIOS,
    PAPER_SETTINGS,
    Scenario,
    assignment_runs,
    compare_assignments,
)
from elmap_cvx.plotting import _pyplot

DEFAULT_UR5E = Path(__file__).resolve().parents[2] / "shared" / "data" / "ur5e"
#: the path-length target of issue 17 (map / mean demonstration)
TARGET = 1.2
COLOURS = {"nearest": "tab:red", "monotone": "tab:orange", "monotone-onto": "tab:purple", "monotone-shared": "black"}


def plot(results, stem: Path, command: str, formats) -> None:
    plt = _pyplot()
    n = len(results)
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(3.7 * cols, 3.1 * rows + 0.9))
    for k, (label, demos, runs) in enumerate(results):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        for j, d in enumerate(demos):
            ax.plot(*d.positions.T, color="0.7", lw=0.8, label="demonstrations" if j == 0 else None)
        for r in runs:
            ax.plot(
                *r.free.nodes.T,
                color=COLOURS.get(r.assignment, None),
                lw=1.6 if r.assignment == "monotone-shared" else 1.0,
                label=f'assignment="{r.assignment}"',
            )
        ratios = ", ".join(f"{r.assignment.removeprefix('monotone-')} {r.free_ratio:.2f}" for r in runs)
        ax.set_title(f"{label}\npath / mean demo: {ratios}", fontsize=6.5)
        for axis, name in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), "xyz"):
            axis(f"{name} [m]", fontsize=7)
        ax.tick_params(labelsize=6)
    h, lab = fig.axes[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, frameon=False, fontsize=7)
    fig.suptitle(
        "Beyond the paper: order-preserving E-steps on the RAIL scenarios and the UR5e pushing recordings "
        "(λ = 0.01, μ = 0.1, no constraints)",
        fontsize=8.5,
        y=0.995,
    )
    fig.text(0.5, 0.955, f"made by: {command}", fontsize=6, color="0.4", ha="center")
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    save_figure(fig, stem, formats, command=command, title="Beyond the paper: order-preserving assignment (RAIL)")
    plt.close(fig)


def markdown(results, command: str) -> str:
    s = PAPER_SETTINGS
    lines = [
        "# Beyond the paper: order-preserving E-steps on the RAIL scenarios",
        "",
        f"Made by `{command}` (one free fit's time per row in `timings/monotone.json`; per-fit medians in "
        "`benchmarks/results_monotone.md`).",
        "",
        "Not in the paper (issue 17, item 3). The scenarios of Fig. 9 (`rail_generalization.md`: one RAIL slot, the "
        f"demonstrations of users 1-5) at the paper's settings N = {s['n_nodes']}, lambda = {s['lam']}, mu = "
        f"{s['mu']}, {s['init']} init, {s['weights']} weights, with each E-step of `fit(assignment=...)` "
        "(`elmap_cvx/core/monotone.py`). Each is the exact minimiser of the weighted squared distance over its set "
        "of assignments (dynamic programming, tested against brute-force enumeration), so EM's energy never rises "
        "with any of them:",
        "",
        '- `"nearest"`: every point to its nearest node (the paper);',
        '- `"monotone"`: each demonstration\'s points to non-decreasing node indices;',
        '- `"monotone-onto"`: the same, and every node gets points of every demonstration (steps of 0 or 1 node);',
        '- `"monotone-shared"`: one non-decreasing assignment for all demonstrations (sample t of each, after '
        "resampling to a common length, to the same node): the same as the monotone DP on the weighted sample-wise "
        "mean of the demonstrations, so the map follows them at equal phase.",
        "",
        "Path: the map's path length over that of the sample-wise mean demonstration (over the mean of the "
        f"demonstrations' own lengths in brackets); issue 17 asks for at most {TARGET:g}. Fréchet [m]: discrete "
        "Fréchet distance from the free map to each fitted demonstration (largest / mean) and to the mean demo. "
        "Held-out: hard (kkt) start at the held-out user's start and the demonstrated end; Fréchet to that user's "
        "demonstration. Last rows: the three UR5e pushing recordings of Table III (6193-7482 samples, resampled "
        "to the longest), same settings, no held-out recording.",
        "",
        "| scenario | assignment | path / mean demo, free | Fréchet to the demos, largest / mean | Fréchet to "
        "mean demo | EM iterations | energy monotone | held-out start: path / mean demo | held-out: "
        "Fréchet to its demo |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, _, runs in results:
        for r in runs:
            lines.append(
                f"| {label} | `{r.assignment}` | {r.free_ratio:.2f} ({r.free_ratio_to_demos:.2f}) | "
                f"{max(r.frechet_demos):.3f} / {np.mean(r.frechet_demos):.3f} | {r.frechet_mean:.3f} | "
                f"{r.free.iterations} | {'yes' if r.energy_monotone else 'NO'} | "
                + (f"{r.held_out_ratio:.2f} | {r.frechet_held_out:.3f} |" if r.held_out is not None else "- | - |")
            )
    kinds = [r.assignment for r in results[0][2]]
    rail = [runs for label, _, runs in results if not label.startswith("UR5e")]
    if rail:
        lines += ["", f"Largest path ratio over the {len(rail)} RAIL scenarios (free map):", ""]
        for j, kind in enumerate(kinds):
            worst = max(runs[j].free_ratio for runs in rail)
            lines.append(f"- `{kind}`: {worst:.2f} ({'within' if worst <= TARGET else 'above'} {TARGET:g})")
    lines += [
        "",
        "Reading: at lambda = 0.01, mu = 0.1 the loops of the nearest-node map are optima of the energy, not a "
        "failure of EM (the authors' code gives the same path ratios, `rail_generalization.md`). Restricting each "
        "demonstration to an in-order assignment removes only part of them: nodes can still alternate between "
        "demonstrations, since each may skip nodes (`monotone`) or dwell on some with its heavy, curvature-weighted "
        "points (`monotone-onto`). With one assignment shared by all demonstrations every node is the weighted mean "
        "of one phase interval of all of them, and the map follows the bundle. The price: demonstrations with "
        "different timing are averaged at equal sample index (no time warping between them), so the shared map "
        "is a smoothed weighted mean demonstration; use it for several demonstrations of one motion at similar "
        "pace.",
        "",
        "![order-preserving E-steps](monotone.png)",
        "",
        "*Beyond the paper: one panel per RAIL scenario and one for the UR5e pushing recordings, axes in metres. "
        "Grey: the demonstrations; one line per E-step, without constraints, at the paper's settings.*",
        "",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--data", default=str(DEFAULT_DATA), help="folder with pushing/ and reaching/ (default: %(default)s)"
    )
    ap.add_argument("--out", default="paper_figures", help="output folder (default: %(default)s)")
    ap.add_argument("--ur5e", default=str(DEFAULT_UR5E), help="folder with pushing_{1,2,3}.h5; 'none' to skip")
    default = ",".join(f"{s.skill}:{s.slot}" for s in DEFAULT_SCENARIOS)
    ap.add_argument("--scenarios", default=default, help="SKILL:SLOT items (default: %(default)s)")
    ap.add_argument("--assignments", default=",".join(ASSIGNMENTS), help="E-steps (default: %(default)s)")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    args = ap.parse_args(argv)
    argv = list(argv) if argv is not None else sys.argv[1:]
    command = "python experiments/monotone.py" + (" " + shlex.join(argv) if argv else "")
    formats = check_formats(args.format)
    scenarios = []
    for item in args.scenarios.split(","):
        skill, _, slot = item.strip().partition(":")
        if not slot.strip().isdigit():
            raise SystemExit(f"--scenarios: expected SKILL:SLOT items such as pushing:2, got {item!r}")
        scenarios.append(Scenario(skill.strip(), int(slot)))
    kinds = [k.strip() for k in args.assignments.split(",") if k.strip()]
    compiled.warm_up()
    monotone.warm_up()  # the timed fits must not include compiling the dynamic programme
    t0 = time.perf_counter()
    with threadpool_limits(limits=1):
        results = []
        for s in scenarios:
            base, runs = compare_assignments(s, args.data, kinds)
            results.append((base.scenario.label, base.demos, runs))
        if args.ur5e != "none":  # the three UR5e pushing recordings of Table III, no held-out one
            demos = [datasets.ur5e(Path(args.ur5e) / f"pushing_{k}.h5")[0] for k in (1, 2, 3)]
            results.append(("UR5e pushing (3 recordings)", demos, assignment_runs(demos, kinds)))
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    style()
    plot(results, out / "monotone", command, formats)
    text = markdown(results, command) + provenance.markdown(command)
    (out / "monotone.md").write_text(text)
    seconds = {f"{label}, {r.assignment}": r.seconds for label, _, runs in results for r in runs}
    timings.write(out, "monotone", {**seconds, "all scenarios": elapsed}, command)
    print(text)


if __name__ == "__main__":
    main()
