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
    ("lasa_reproductions.py", ["--jobs", "{jobs}"], "lasa_reproductions.md", "Fig. 6",
     "The paper's stated lambda = 0.1, mu = 0.01 work for one and for seven demonstrations; with soft "
     "via-points they collapse the map onto the via-points, because the inserted points' weights dominate "
     "the total weight b. The authors' constrained runs used lambda = mu = 1e-5; we show that column and, "
     "beside it, the same via-points as hard constraints at the paper's lambda, mu, which need no retuning."),
    ("n_sweep.py", ["--jobs", "{jobs}"], "n_sweep.md", "Fig. 7",
     "The Fréchet distance falls with N on a log scale as in the paper. The paper's time grows with N (its "
     "dense solve and full distance matrix cost O(N^3) and O(MN) per iteration); ours stays between about 1 "
     "and 2 ms per fit: below N = 100 the fits need more EM iterations (about 18 at N = 10, 9 at N = 100), "
     "above it the per-iteration cost grows slowly with N (banded solve, local E-step). The speed-up "
     "against the published-equivalent code is measured on a subset and extrapolated, as stated in the "
     "section."),
    ("init_weight_table.py", [], "table1.md", "Table I",
     "With the published-code conventions (the 2022 jerk stencil for the 'Jerk' weighting and the total-jerk "
     "metric, the published initialisation rules) every metric cell matches to within 0.005. With the "
     "paper's printed jerk formula the 'Jerk' rows change completely (the printed stencil is a third "
     "difference, the code's is about 8 x speed), which shows the table was made with the code's stencil."),
    ("rail_generalization.py", [], "rail_generalization.md", "Fig. 9",
     "Qualitative in the paper; we add the constraint residuals: hard via-points are met exactly, the "
     "paper's soft ones only approximately."),
    ("dmp_comparison.py", [], "table2.md", "Table II, Figs. 10-11",
     "The paper's writing demonstration was not published, so Table II is computed on our writing data; "
     "the unconstrained half follows the paper's ordering on most files, the constrained half depends on "
     "the file (all ten files are reported). Stiff DMPs keep the box corners as well, contrary to the "
     "paper's claim; elastic maps can keep or round them by lambda, mu."),
    ("multi_demo_comparison.py", [], "table3.md", "Table III, Fig. 12",
     "Our three UR5e pushing demonstrations are not the paper's; the pattern matches (elastic maps worst on "
     "Fréchet, best on angular dissimilarity, highest jerk), cells differ by up to 0.15."),
    ("solver_comparison.py", [], "solver_comparison.md", "(new) M-step backends",
     "Not in the paper: every M-step backend on the same constrained LASA task."),
    ("pressing_ur5e.py", [], "pressing_ur5e.md", "Fig. 1 / Sec. V-D (pressing on the UR5e)",
     "The paper executes the pressing reproduction with a low-level controller; we produce and check the "
     "time-parameterised joint trajectory. Soft via-points (the paper's way) miss by about a millimetre, "
     "hard ones not at all."),
]


def run_all(jobs: int, skip: set[str], out: Path) -> dict[str, float]:
    seconds = {}
    for script, extra, *_ in EXPERIMENTS:
        name = script.removesuffix(".py")
        if name in skip:
            continue
        args = [a.format(jobs=jobs) for a in extra]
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
    report.write_text("\n".join(lines))
    return report


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2, help="processes for the sweeps (default 2)")
    ap.add_argument("--skip", default="", help="comma-separated experiment names to skip")
    ap.add_argument("--report-only", action="store_true", help="only rebuild README.md from existing outputs")
    ap.add_argument("--out", default="paper_figures", help="output folder, relative to the project root")
    args = ap.parse_args(argv)
    out = Path(args.out) if Path(args.out).is_absolute() else ROOT / args.out
    out.mkdir(parents=True, exist_ok=True)
    skip = {s for s in args.skip.split(",") if s}
    seconds = {} if args.report_only else run_all(args.jobs, skip, Path(args.out))
    command = "python experiments/reproduce_all.py" + (" --report-only" if args.report_only else "")
    print(f"report written to {build_report(out, seconds, command)}")


if __name__ == "__main__":
    main()
