"""Speed of the orientation elastic map (beyond the paper) against the position-only fit, BLAS pinned to
one thread.

    python benchmarks/bench_orientation_map.py [--repeats 3] [--recordings pressing.h5,pushing_1.h5]

Per UR5e recording (N = 100, lambda = 0.01, mu = 0.001; pressing with start, presses and end as hard
via-points): the median time per fit of ``elmap_cvx.fit`` (positions only, the paper's method; Slerp
is extra) and of ``fit_orientation_map`` (combined E-step; position E-step; with the tool-vertical cone
at the presses on pressing), the ratio to the position-only fit measured in the same run, the EM
iterations, and where the orientation map's time goes (E-step, position M-step, orientation M-step).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from threadpoolctl import threadpool_limits
from tqdm import tqdm

from _timing import median_time  # benchmarks/_timing.py (run as a script: its folder is on sys.path)

import elmap_cvx as em
from elmap_cvx.core import compiled
from elmap_cvx.core.keypoints import press_points, via_points_at_samples
from elmap_cvx.core.orientation_map import ToolAxisWithin, fit_orientation_map
from elmap_cvx.paper.orientation_experiment import (DEFAULT_DATA, DOWN, LENGTH_SCALE, MAX_ANGLE, RECORDINGS,
                                                    ROTATION_SETTINGS, SETTINGS, down_axis)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--recordings", default=",".join(RECORDINGS))
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_orientation_map.md")))
    args = ap.parse_args()
    compiled.warm_up()
    load_before = os.getloadavg()[0]
    lines = []
    with threadpool_limits(limits=1):
        for name in tqdm(args.recordings.split(","), desc="recordings", unit="file"):
            demo = em.datasets.ur5e(Path(args.data) / name)[0]
            vias, cases = [], []
            if name.startswith("pressing"):
                vias = via_points_at_samples(demo, press_points(demo), SETTINGS["n_nodes"])
                cone = ToolAxisWithin(MAX_ANGLE, DOWN, down_axis(demo.extras["quaternion_xyzw"]),
                                      nodes=tuple(v.node_index(SETTINGS["n_nodes"]) for v in vias[1:-1]))
            base_s, base = median_time(lambda: em.fit(demo, constraints=vias, **SETTINGS), args.repeats)
            common = dict(constraints=vias, length_scale=LENGTH_SCALE, **ROTATION_SETTINGS, **SETTINGS)
            cases.append(("orientation map (combined E-step)", lambda: fit_orientation_map(demo, **common)))
            cases.append(("orientation map (position E-step)",
                          lambda: fit_orientation_map(demo, estep="position", **common)))
            if vias:
                cases.append(("orientation map + vertical cone at the presses",
                              lambda: fit_orientation_map(demo, orientation_constraints=[cone], **common)))
            lines.append(f"| {name} | position-only `fit` (paper) | {1e3 * base_s:.1f} | 1.0 | {base.iterations} "
                         f"| {1e3 * base_s / base.iterations:.2f} | - | - | - |")
            for label, fn in cases:
                sec, rep = median_time(fn, args.repeats)
                t = rep.timings
                lines.append(f"| {name} | {label} | {1e3 * sec:.1f} | {sec / base_s:.1f} | {rep.iterations} | "
                             f"{1e3 * sec / rep.iterations:.2f} | {1e3 * t['e_step']:.0f} | "
                             f"{1e3 * t['m_step_positions']:.0f} | {1e3 * t['m_step_orientations']:.0f} |")
    cmd = "python benchmarks/bench_orientation_map.py" + (f" --repeats {args.repeats}" if args.repeats != 3 else "")
    text = ["# Benchmark: orientation elastic maps (beyond the paper)", "",
            f"Command: `{cmd}`; BLAS pinned to one thread; median of {args.repeats} runs per fit, the ratio "
            "against the position-only fit of the same recording measured in the same run. N = "
            f"{SETTINGS['n_nodes']}, lambda = {SETTINGS['lam']}, mu = {SETTINGS['mu']}; orientation map: "
            f"s = {LENGTH_SCALE} m/rad, lambda_rot = {ROTATION_SETTINGS['lam_rot']}, mu_rot = "
            f"{ROTATION_SETTINGS['mu_rot']}. Pressing: start, presses and end as hard via-points in every fit. "
            "The last three columns split the orientation map's last run. Load average (1 min) "
            f"{load_before:.1f} before and {os.getloadavg()[0]:.1f} after the run on this 2-core machine shared "
            "by several sessions: absolute times are inflated by the load, the ratios are within one run.", "",
            "| recording | fit | ms per fit | x position-only | EM iterations | ms per iteration | E-step [ms] | "
            "position M-step [ms] | orientation M-step [ms] |", "|---|---|---|---|---|---|---|---|---|"] + lines
    text += ["", "Where the time goes: the combined E-step finds each point's candidates with a k-d tree over the "
             "nodes (the 8 nearest by position within the reference node's combined distance) and computes "
             "their exact geodesic angles, where the position E-step of `fit` is a compiled search; the "
             "orientation M-step solves the 3-D chart QP "
             "(one banded solve, or the active-set QP with the cone's half-spaces) and evaluates the exact energy "
             "in its line search. The position M-step is the same as `fit`'s."]
    Path(args.out).write_text("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
