"""Run every experiment and rebuild ``paper_figures/README.md``, the report of all tables and figures.

    python experiments/reproduce_all.py [--jobs 2] [--skip n_sweep,solver_comparison] [--report-only]

Each experiment script runs in its own process (as a user would run it) and writes its Markdown and
figures to ``paper_figures/``; the report then stitches those files together, with a paragraph per
experiment on where and why our numbers differ from the paper's, and the measured wall time of each.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: (script, extra arguments, Markdown it writes, what the paper shows, where and why we differ)
EXPERIMENTS = [
    ("lasa_reproductions.py", ["--jobs", "{jobs}", "--format", "{format}"], "lasa_reproductions.md", "Fig. 6",
     "The stated lambda = 0.1, mu = 0.01 work for one and for seven demonstrations. The constrained column uses "
     "the authors' constraints (first and middle points of G moved 30 % outward, the last point as is) and their "
     "lambda = mu = 1e-5: the soft points carry all but about 1e-4 of the total weight b, which shrinks the data "
     "term by that factor, so 1e-5 still smooths the map. The same points hard need the stated 0.1 / 0.01 (at "
     "1e-5 the hard map winds between the seven demos, path about 4.7 x the mean demo's)."),
    ("n_sweep.py", ["--jobs", "{jobs}", "--format", "{format}"], "n_sweep.md", "Fig. 7",
     "The Fréchet distance falls with N on a log scale as in the paper. The paper's time grows with N; the "
     "literal dense Algorithm 1, timed across N beside ours in the figure, grows the same way (an N x N dense "
     "solve and an M x N distance matrix per iteration), ours does not (banded solve, local E-step). Measured "
     "times are in timings/n_sweep.md."),
    ("init_weight_table.py", [], "table1.md", "Table I",
     "With the published-code conventions (the 2022 jerk stencil for the 'Jerk' weighting and the total-jerk "
     "metric, the published initialisation rules) every metric cell matches to within 0.005. With the "
     "paper's printed jerk formula the 'Jerk' rows change completely (the printed stencil is a third "
     "difference, the code's is about 8 x speed), which shows the table was made with the code's stencil. "
     "The time cells are in timings/table1.md."),
    ("rail_generalization.py", ["--format", "{format}"], "rail_generalization.md", "Fig. 9",
     "At the stated settings the paper's soft constraints collapse the map to a straight segment and, without "
     "constraints, the map winds between the users' demonstrations; the authors' own 2022 EM gives the same "
     "numbers on the same scenarios (table in the section). A labelled variant with lambda, mu chosen from the "
     "demonstrations follows them."),
    ("dmp_comparison.py", ["--format", "{format}"], "table2.md", "Table II, Figs. 10-11",
     "Table II on eel.h5 (the authors' writing demo, most likely the paper's) with the paper's DMP (Pastor 2009, "
     "20 LWR kernels, K = 50, D = K/4, our implementation) at its native 1000 points: the unconstrained raw cells "
     "agree with the authors' own code to 0.3 %. The constrained scenario is ours (the paper's was not "
     "published). With the paper's DMP the box corners stay rounded at every K from 25 to 5000, as the paper "
     "says; movement_primitives' DMP (a second, labelled row) reaches them when stiff."),
    ("multi_demo_comparison.py", ["--format", "{format}"], "table3.md", "Table III, Fig. 12",
     "The three recordings are the paper's; its lambda, mu, baseline implementations and settings were not "
     "published. The pattern matches (elastic maps worst on Fréchet, best on angular dissimilarity, highest "
     "jerk); cells differ by up to 0.15, and by 0.11 at the grid setting closest to the paper (a labelled "
     "sensitivity study)."),
    ("solver_comparison.py", ["--format", "{format}"], "solver_comparison.md", "(new) M-step backends",
     "Not in the paper: every M-step backend on the same fixed M-step QPs recorded from LASA, RAIL and UR5e "
     "fits (qpbenchmark's success rates, shifted geometric mean of runtime, residuals, at three accuracy "
     "settings), and on whole constrained LASA fits, where every answer is certified."),
    ("pressing_ur5e.py", ["--format", "{format}"], "pressing_ur5e.md", "Fig. 1 / Sec. V-D (pressing on the UR5e)",
     "The authors' pressing settings (soft points 5 mm below two recorded presses, lambda = 1e-7, mu = 1e-6) "
     "beside ours (hard start, presses and end at the stated lambda = mu = 0.01), both planned on the UR5e. The "
     "authors' soft points miss by 1e-5 mm at their settings and by 0.44 mm at the stated ones (where the map "
     "also collapses); hard via-points are exact."),
    ("keepout.py", ["--format", "{format}"], "keepout.md", "(beyond the paper) keep-out regions",
     "Not in the paper: a disc on the middle of each LASA demo and a sphere on a UR5e path, kept out by sequential "
     "convex programming (nodes and segments outside by the margin, via-points exact, energy monotone)."),
    ("orientation_map.py", ["--format", "{format}"], "orientation_map.md",
     "(beyond the paper) orientation elastic maps",
     "Not in the paper (it Slerps recorded quaternions, Sec. V-D): node orientations fitted with the positions, "
     "against Slerp at matched times on the pressing and pushing recordings, and a tool-vertical cone at the "
     "presses."),
    ("monotone.py", ["--format", "{format}"], "monotone.md", "(beyond the paper) order-preserving assignment",
     "Not in the paper (its E-step sends every point to its nearest node): on the Fig. 9 RAIL scenarios at the "
     "paper's settings, exact order-preserving E-steps (each demonstration in order, also onto every node, or one "
     "in-order assignment shared by all demonstrations) against the nearest node; only the shared one keeps the "
     "map within 1.2 x the mean demonstration's length on all four scenarios."),
]

#: the verdict table: (experiment, the paper's claim, ours, verdict, why, backed by a measurement)
VERDICTS = [
    ("Fig. 6 (LASA)", "one or several demos reproduced accurately; the constrained reproduction adheres to "
     "initial, final and via-point constraints (lambda = 0.1, mu = 0.01 stated)",
     "1 demo: mean Fréchet 1.92 mm; 7 demos: 5.00 mm; the authors' x1.3 constraints: soft residual < 1e-4 mm at "
     "their lambda = mu = 1e-5, hard residual 0 at 0.1 / 0.01",
     "partly: matches with the authors' lambda = mu = 1e-5, not with the stated 0.1 / 0.01 for soft points",
     "the soft points hold all but 7e-5 to 3e-4 of b (measured per shape), so the data term shrinks by that "
     "factor; at 0.1 / 0.01 the soft map collapses onto the via-points"),
    ("Fig. 7 (N sweep)", "time grows with N, dissimilarity falls (log scale)",
     "Fréchet 27.4 mm (N = 1) to 0.29 mm (N = 300); the literal dense Algorithm 1 grows by about two orders of "
     "magnitude from N = 2 to 300 (1-2 ms to about 140 ms per fit), ours stays between 1 and 10 ms",
     "matches (dissimilarity, and the time trend of the published algorithm); our own time is flat by design",
     "measured side by side in the figure: O(N^3) dense solve + O(MN) distances per iteration in Algorithm 1, "
     "banded solve and local E-step in ours (timings/n_sweep.md). The certified M-steps (c8a3887) first made a "
     "fit 2.7 x slower; certifying in one compiled pass (00a7e6e) brought it back within 5 % (0.85 vs 0.82 ms "
     "per fit, median of the 26 shapes, same run); the sweep's speed-up is in timings/n_sweep.md"),
    ("Table I", "distance init + curvature weights best overall; 27 metric cells as printed",
     "all 27 metric cells within 0.005 (published conventions); times about 20-120 x below the published "
     "(timings/table1.md)",
     "matches", "the 2022 code's jerk stencil and initialisation rules reproduce the cells; the printed stencil "
     "changes the Jerk rows by up to 0.21 (table1.md)"),
    ("Fig. 9 (RAIL)", "pushing and reaching reproduced from novel initial points at lambda = 0.01, mu = 0.1",
     "at those settings the soft map is a straight line (within 0.05 mm), the unconstrained map winds (path "
     "1.14-2.16 x the mean demo's); hard constraints meet the new starts exactly but wind (1.15-2.24 x)",
     "differs", "the authors' own 2022 EM gives the same path ratios (2.155 / 1.141 / 1.605 / 2.122) and the same "
     "collapse on the same scenarios; a labelled variant with lambda, mu from the demos stays 1.02-1.31 x; beyond "
     "the paper, at the stated settings, one order-preserving assignment shared by all demos keeps the "
     "unconstrained map at 0.98-1.10 x (monotone.md)"),
    ("Table II (DMP)", "unconstrained: map better than DMP in Fréchet (0.15 vs 0.46), angular (0.03 vs 0.20), "
     "jerk (0.95 vs 0.97); constrained: map better except angular",
     "eel.h5, the paper's DMP at 1000 points: unconstrained 0.11 vs 0.31, 0.04 vs 0.81, 0.93 vs 0.93 (raw jerk "
     "12.05 vs 12.03); constrained (our scenario) Fréchet tie 1.00 / 1.00, angular 0.53 vs 1.00, jerk 1.00 vs 0.88",
     "partly: unconstrained Fréchet and angular match in order, jerk ties; the constrained half differs",
     "the unconstrained raw values equal the authors' code's on eel.h5 to 0.3 % (0.0122 / 0.0097 / 12.05 and "
     "0.0336 / 0.2152 / 12.03); the constrained scenario was not published: of 20 scenarios tried (end points "
     "moved 2-20 %, with or without a middle via-point, one end only; DMP native or resampled) none gives more "
     "than 2 of the 3 published constrained orderings, the map's jerk being the larger in all 20"),
    ("Figs. 10-11 (corners)", "no DMP tuning keeps the box corners; elastic maps can keep or round them",
     "the paper's DMP: mean corner distance 0.017-0.023 at K = 25..5000 (7-10 x the small-lambda map's 0.0023); "
     "movement_primitives' DMP: 0.0014 at K = 1600, D = 80",
     "matches with the paper's DMP; the library DMP, a different formulation, does not",
     "stiff, the paper's DMP tracks its 20-kernel regression of the drawing (corner distance does not fall with "
     "K), the library's global least-squares weights follow the slow pen through the corners"),
    ("Table III (pushing)", "cells as printed; the map worst on Fréchet, best on angular, highest jerk",
     "same pattern; largest cell difference 0.15 (0.11 at the closest setting of a 189-combination grid, "
     "labelled as tuned)", "partly",
     "same recordings (byte-identical); lambda, mu, baselines and their sampling were not published; the "
     "angular advantage flips with arc-length sampling of the baselines (table3.md)"),
    ("Fig. 1 (pressing)", "the reproduction satisfies the via-point constraints at lambda = mu = 0.01",
     "hard via-points: error 0, TOPP-RA plan passes the checks; the authors' soft points: 1.4e-5 mm at lambda = "
     "1e-7, mu = 1e-6, 0.44 mm at 0.01 / 0.01 where the map also collapses (Fréchet 579 mm, no plan)",
     "partly: holds with hard via-points or the authors' unstated settings, not with soft points at the stated ones",
     "the two soft points hold all but 9e-6 of b (measured), so lambda, mu must shrink by that factor"),
    ("M-step backends (new)", "-", "every backend on the same fixed M-step QPs and on whole constrained fits, "
     "every answer certified (solver_comparison.md)", "-", "-"),
]


def verdict_table() -> list[str]:
    lines = ["## Verdicts", "",
             "One row per experiment: the paper's claim, what we measured, the verdict, and the measurement that "
             "explains a difference (details in each section below).", "",
             "| experiment | the paper's claim | ours | verdict | why (measured) |", "|---|---|---|---|---|"]
    for row in VERDICTS:
        lines.append("| " + " | ".join(x.replace("|", "/") for x in row) + " |")
    return lines + [""]


def run_all(jobs: int, skip: set[str], out: Path, formats: str = "pdf,png") -> dict[str, float]:
    seconds = {}
    for script, extra, *_ in EXPERIMENTS:
        name = script.removesuffix(".py")
        if name in skip:
            continue
        args = [a.format(jobs=jobs, format=formats) for a in extra]
        cmd = [sys.executable, f"experiments/{script}", "--out", str(out), *args]
        print(f"== {' '.join(cmd[1:])}", flush=True)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT)
        seconds[name] = time.perf_counter() - t0
    return seconds


def build_report(out: Path, seconds: dict[str, float], command: str) -> Path:
    lines = ["# Reproducing the elastic-maps paper", "",
             f"Made by `{command}`. Each section below is the Markdown an experiment script wrote, "
             "with the command that made it; figures are beside this file.", ""]
    report = out / "README.md"
    if seconds:
        total = sum(seconds.values())
        lines += [f"Wall time of this run on this 2-core machine: **{total / 60:.1f} min** "
                  "(" + ", ".join(f"{k} {v:.0f} s" for k, v in seconds.items()) + ").", ""]
    elif report.exists():
        # --report-only runs nothing: keep the timing of the last full run, saying so
        old = [l for l in report.read_text().splitlines() if l.startswith("Wall time of")]
        if old:
            timing = old[0].split(": ", 1)[-1]
            lines += [f"Wall time of the last full run (`python experiments/reproduce_all.py`, kept by "
                      f"`--report-only`): {timing}", ""]
    lines += ["| experiment | paper | report |", "|---|---|---|"]
    for script, _, md, paper, _ in EXPERIMENTS:
        lines.append(f"| `experiments/{script}` | {paper} | [{md}]({md}) |")
    lines.append("")
    lines += verdict_table()
    lines += ["Figures are written as vector PDF and PNG (>= 200 dpi) beside each report (`--format`); each "
              "report and figure records the command, git commit and library versions that made it; measured "
              "times are kept in `timings/` so the tables do not change when only timings do.", ""]
    for script, _, md, paper, why in EXPERIMENTS:
        path = out / md
        lines += [f"## {paper}: `experiments/{script}`", "", f"**Where and why we differ.** {why}", ""]
        if path.exists():
            body = path.read_text().splitlines()
            # demote the section's own headings one level
            lines += [("#" + l) if l.startswith("#") else l for l in body]
        else:
            lines.append(f"*(not run: `python experiments/{script}` writes {md})*")
        lines.append("")
    from elmap_cvx.paper import provenance

    lines.append(provenance.markdown(command))
    report.write_text("\n".join(lines))
    return report


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2, help="processes for the sweeps (default 2)")
    ap.add_argument("--skip", default="", help="comma-separated experiment names to skip")
    ap.add_argument("--report-only", action="store_true", help="only rebuild README.md from existing outputs")
    ap.add_argument("--out", default="paper_figures", help="output folder, relative to the project root")
    ap.add_argument("--format", default="pdf,png", help="figure formats passed to the experiments (default pdf,png)")
    args = ap.parse_args(argv)
    out = Path(args.out) if Path(args.out).is_absolute() else ROOT / args.out
    out.mkdir(parents=True, exist_ok=True)
    skip = {s for s in args.skip.split(",") if s}
    seconds = {} if args.report_only else run_all(args.jobs, skip, Path(args.out), args.format)
    if seconds:
        from elmap_cvx.paper import timings

        timings.write(out, "reproduce_all", {**seconds, "total": sum(seconds.values())},
                      "python experiments/reproduce_all.py")
    command = "python experiments/reproduce_all.py" + (" --report-only" if args.report_only else "")
    print(f"report written to {build_report(out, seconds, command)}")


if __name__ == "__main__":
    main()
