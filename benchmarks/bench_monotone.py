"""Speed of the order-preserving E-steps (beyond the paper) against the nearest-node E-step, BLAS pinned to
one thread.

    python benchmarks/bench_monotone.py [--repeats 5] [--scenarios pushing:2,pushing:3,reaching:2,reaching:3]
        [--ur5e ../shared/data/ur5e | none]

Per RAIL scenario of the Fig. 9 experiment (users 1-5, one slot) and on the three UR5e pushing recordings
(N = 100, lambda = 0.01, mu = 0.1, distance init, curvature weights, no constraints): the median time per
``elmap_cvx.fit`` with each ``assignment`` (``"nearest"``: the paper's E-step; ``"monotone"``, ``"monotone-onto"``,
``"monotone-shared"``: :mod:`elmap_cvx.core.monotone`), its ratio to the nearest-node fit of the same
scenario measured in the same run, the EM iterations, the time per iteration and the E-step's share.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from threadpoolctl import threadpool_limits

from _timing import median_time  # benchmarks/_timing.py (run as a script: its folder is on sys.path)

import elmap_cvx as em
from elmap_cvx.core import compiled, monotone
from elmap_cvx.paper.rail_experiment import ASSIGNMENTS, DEFAULT_DATA, DEFAULT_SCENARIOS, PAPER_SETTINGS, Scenario
from elmap_cvx.paper.rail_experiment import load_scenario

DEFAULT_UR5E = Path(__file__).resolve().parents[2] / "shared" / "data" / "ur5e"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    default = ",".join(f"{s.skill}:{s.slot}" for s in DEFAULT_SCENARIOS)
    ap.add_argument("--scenarios", default=default)
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--ur5e", default=str(DEFAULT_UR5E), help="folder with pushing_{1,2,3}.h5; 'none' to skip")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_monotone.md")))
    args = ap.parse_args()
    compiled.warm_up()
    monotone.warm_up()
    load_before = os.getloadavg()[0]
    lines = []
    with threadpool_limits(limits=1):
        cases = []
        for item in args.scenarios.split(","):
            skill, _, slot = item.partition(":")
            scenario = Scenario(skill, int(slot))
            cases.append((scenario.label, load_scenario(scenario, args.data)[0]))
        if args.ur5e != "none":
            ur = [em.datasets.ur5e(Path(args.ur5e) / f"pushing_{k}.h5")[0] for k in (1, 2, 3)]
            cases.append(("UR5e pushing (3 recordings)", ur))
        for label, demos in cases:
            base_s = None
            for kind in ASSIGNMENTS:
                sec, rep = median_time(lambda: em.fit(demos, assignment=kind, **PAPER_SETTINGS), args.repeats)
                base_s = sec if kind == "nearest" else base_s
                share = rep.timings["e_step"] / rep.timings["total"]
                lines.append(
                    f"| {label} | `{kind}` | {1e3 * sec:.0f} | {sec / base_s:.2f} | {rep.iterations} | "
                    f"{1e3 * sec / rep.iterations:.2f} | {100 * share:.0f} % |"
                )
    load_after = os.getloadavg()[0]
    cmd = "python benchmarks/bench_monotone.py" + (f" --repeats {args.repeats}" if args.repeats != 5 else "")
    text = [
        "# Benchmark: order-preserving E-steps (beyond the paper)",
        "",
        f"Command: `{cmd}`; BLAS pinned to one thread; median of {args.repeats} fits each, the ratio against the "
        "nearest-node fit (the paper's E-step) of the same scenario measured in the same run. RAIL scenarios of "
        f"Fig. 9 (5 demonstrations of 1000 samples) and the three UR5e pushing recordings of Table III "
        "(6193-7482 samples, resampled to the longest), "
        f"N = {PAPER_SETTINGS['n_nodes']}, lambda = "
        f"{PAPER_SETTINGS['lam']}, mu = {PAPER_SETTINGS['mu']}, {PAPER_SETTINGS['init']} init, "
        f"{PAPER_SETTINGS['weights']} weights, no constraints. Load average {load_before:.1f} before, "
        f"{load_after:.1f} after (2 cores, shared).",
        "",
        "| scenario | assignment | time per fit [ms] | ratio to nearest | EM iterations | ms per iteration | "
        "E-step share |",
        "|---|---|---|---|---|---|---|",
        *lines,
        "",
        "The per-demonstration dynamic programmes (`monotone`, `monotone-onto`) cost O(T N) per demonstration and "
        "iteration against the nearest-node E-step's few candidate nodes per point (its bounds skip most points), "
        "so an iteration costs more; `monotone-shared` runs one programme on the weighted mean of the "
        "demonstrations and needs fewer iterations. Path lengths and Fréchet distances of these fits: "
        "`paper_figures/monotone.md`.",
        "",
    ]
    Path(args.out).write_text("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
