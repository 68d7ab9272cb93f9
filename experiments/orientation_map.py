"""Beyond the paper: orientation elastic maps against Slerp at matched times on the UR5e recordings.

    python experiments/orientation_map.py [--data ../shared/data/ur5e] [--out paper_figures] [--format pdf,png]

The paper models positions only (Sec. V-D); this fits each node's orientation together with its
position (:mod:`elmap_cvx.core.orientation_map`) and compares it with the paper's method (recorded
quaternions Slerp-ed at the nodes' matched times) on ``pressing.h5`` and ``pushing_{1,2,3}.h5``: angular
error to the recorded orientations, angular jerk, IK success, executed duration; on pressing also a
"tool vertical at the presses" constraint and the achieved angle (:mod:`elmap_cvx.paper.orientation_experiment`).
Writes ``orientation_map.md``, ``orientation_map.{pdf,png}`` and ``timings/orientation_map.json``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from elmap_cvx import datasets
from elmap_cvx.core import compiled
from elmap_cvx.core.orientation_map import ToolAxisWithin
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.paper.orientation_experiment import (DEFAULT_DATA, DOWN, LENGTH_SCALE, MAX_ANGLE, ROTATION_SETTINGS,
                                                    SETTINGS, down_axis, orientation_comparison)
from elmap_cvx.plotting import _pyplot

LABELS = {"slerp": "Slerp at matched times (paper)", "map": "orientation map",
          "map-6d": "orientation map, one 6-D stiffness", "slerp+project": "Slerp, press nodes turned vertical",
          "map+cone": "orientation map + vertical cone at the presses"}
COLOURS = {"slerp": "tab:blue", "map": "tab:red", "map-6d": "tab:orange", "slerp+project": "tab:purple",
           "map+cone": "tab:green"}


def plot(rows, stem: Path, command: str, formats, axis) -> None:
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(7.4, 3.2), gridspec_kw={"width_ratios": [1.5, 1]})
    cone = ToolAxisWithin(MAX_ANGLE, DOWN, axis)
    for r in rows:
        if r["recording"] != "pressing.h5" or r["method"] == "map-6d":
            continue
        ang = np.degrees(cone.angles(r["curve"]))
        ax1.plot(np.arange(len(ang)), ang, color=COLOURS[r["method"]], lw=1.2, label=LABELS[r["method"]])
    for r in rows:
        if r["method"] == "map+cone":
            for k in r["press_nodes"]:
                ax1.axvline(k, color="0.7", lw=0.6, ls="--")
    ax1.axhline(MAX_ANGLE, color="0.4", ls=":", lw=0.8)
    ax1.set_xlabel("node")
    ax1.set_ylabel("tool axis from vertical [deg]")
    ax1.set_title("pressing: tool axis at the nodes", fontsize=8)
    ax1.legend(fontsize=6, frameon=False)
    names = list(dict.fromkeys(r["recording"] for r in rows))
    methods = ["slerp", "map-6d", "map"]
    width = 0.8 / len(methods)
    for m_i, m in enumerate(methods):
        vals = [next(r["angular_jerk_rad"] for r in rows if r["recording"] == n and r["method"] == m) for n in names]
        ax2.bar(np.arange(len(names)) + (m_i - 1) * width, vals, width, color=COLOURS[m], label=LABELS[m])
    ax2.set_yscale("log")
    ax2.set_xticks(np.arange(len(names)), [n.replace(".h5", "") for n in names], fontsize=7)
    ax2.set_ylabel("angular jerk of the node orientations [rad]")
    ax2.set_title("angular jerk (third differences)", fontsize=8)
    ax2.legend(fontsize=6, frameon=False)
    fig.suptitle("Beyond the paper: orientation elastic maps vs Slerp (UR5e recordings)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, stem, formats, command=command, title="Beyond the paper: orientation elastic maps")
    plt.close(fig)


def _fmt(r: dict) -> str:
    robot = (f"yes | {r['ik_orientation_error_deg']:.1e} | {r['path_duration']:.2f}" if r.get("ik_ok")
             else f"no: {r.get('why', '').replace('|', '/')} | - | -")
    press = ""
    if "press_angle_deg" in r:
        ex = r.get("press_angle_executed_deg")
        press = " | " + ", ".join(f"{a:.2f}" for a in r["press_angle_deg"]) + " | " + \
            (", ".join(f"{a:.2f}" for a in ex) if ex else "-")
    return (f"| {r['recording']} | {LABELS[r['method']]} | {r['iterations']} | {r['fit_seconds']:.2f} | "
            f"{r['angular_error_mean_deg']:.2f} / {r['angular_error_p95_deg']:.2f} | {r['angular_jerk_rad']:.3f} | "
            f"{robot}{press} |")


def _findings(rows) -> str:
    """One paragraph of what the table shows, from its numbers."""
    by = {(r["recording"], r["method"]): r for r in rows}
    names = list(dict.fromkeys(r["recording"] for r in rows))
    jerk = [by[(n, "slerp")]["angular_jerk_rad"] / by[(n, "map")]["angular_jerk_rad"] for n in names]
    err = [by[(n, "map")]["angular_error_mean_deg"] - by[(n, "slerp")]["angular_error_mean_deg"] for n in names]
    dur = [by[(n, "map")].get("path_duration", np.nan) / by[(n, "slerp")].get("path_duration", np.nan) for n in names]
    text = (f"What it shows: the orientation map's node orientations have {min(jerk):.0f}-{max(jerk):.0f} x less "
            f"angular jerk than Slerp at matched times, at {min(err):.2f}-{max(err):.2f} deg more mean angular error "
            "to the recording (Slerp copies the recording, noise and all); "
            + ("every map plans (IK and checks pass)" if all(by[(n, "map")].get("ik_ok") for n in names)
               else "not every map plans (see the table)")
            + f" and its TOPP-RA path takes {min(dur):.2f}-{max(dur):.2f} x Slerp's time.")
    cone, proj = by.get(("pressing.h5", "map+cone")), by.get(("pressing.h5", "slerp+project"))
    if cone is not None and proj is not None:
        text += (f" Tool vertical at the presses: the map with the cone reaches "
                 f"{max(cone['press_angle_deg']):.2f} deg (limit {MAX_ANGLE}) "
                 + ("and plans" if cone.get("ik_ok") else "but does not plan") +
                 f"; turning the Slerp-ed press nodes alone reaches {max(proj['press_angle_deg']):.2f} deg with "
                 f"{proj['angular_jerk_rad'] / cone['angular_jerk_rad']:.0f} x the angular jerk, and "
                 + ("plans." if proj.get("ik_ok") else f"IK refuses it ({proj.get('why', '')[:60]}...).") +
                 " The price is a larger angular error to the recording near the presses (the recorded tool was "
                 "tilted there).")
    return text


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--out", default="paper_figures")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    args = ap.parse_args(argv)
    formats = check_formats(args.format)
    argv = list(argv) if argv is not None else sys.argv[1:]
    cmd = "python experiments/orientation_map.py" + (" " + shlex.join(argv) if argv else "")
    compiled.warm_up()
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        rows = orientation_comparison(Path(args.data), progress=lambda x: tqdm(x, desc="recordings", unit="file"))
        seconds = {"fits and robot plans": time.perf_counter() - t0}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    axis = down_axis(datasets.ur5e(Path(args.data) / "pressing.h5")[0].extras["quaternion_xyzw"])
    style()
    plot(rows, out / "orientation_map", cmd, formats, axis)
    s = ROTATION_SETTINGS
    text = ["# Beyond the paper: orientation elastic maps vs Slerp at matched times", "",
            f"Made by `{cmd}` (times in `timings/orientation_map.json`).", "",
            "The paper models positions only and Slerps the recorded quaternions at the nodes' matched times (Sec. "
            "V-D). Here every node also carries an orientation, fitted with its position by EM "
            "(`elmap_cvx.core.orientation_map`: tangent chart at the current nodes, re-centred every iteration; "
            f"combined E-step on ||g - y||^2 + s^2 theta^2 with s = {LENGTH_SCALE} m/rad). "
            f"N = {SETTINGS['n_nodes']}, lambda = {SETTINGS['lam']}, mu = {SETTINGS['mu']} for positions; "
            f"orientation stiffness lambda_rot = {s['lam_rot']}, mu_rot = {s['mu_rot']} ('orientation map') or the "
            "positions' ('one 6-D stiffness'). Pressing: start, presses (local minima in z) and end as hard "
            "position via-points in every fit. 'Tool vertical at the "
            f"presses': the tool axis {tuple(int(a) for a in axis)} (the tool-frame axis that points most nearly down "
            f"over the recording) within {MAX_ANGLE} deg of straight down at the two press nodes, as a cone "
            "constraint of the map (SCP) or by turning the Slerp-ed orientations of those nodes (the naive fix).", "",
            "Angular error: angle between every recorded orientation and that of the node nearest its position (mean "
            "/ 95th percentile). Angular jerk: `metrics.total_jerk(stencil='third-difference')` of the node "
            "orientations unrolled into one tangent space (a timing-free measure on the map). IK and duration: "
            "`robot.plan_demonstration` (Pinocchio IK seeded from the recorded joints, TOPP-RA, the package's "
            "checks); path duration without the approach move. Press angles: tool axis from vertical at the press "
            "nodes, on the map and on the executed joints (FK).", "",
            "| recording | method | EM iterations | fit [s] | angular error mean / p95 [deg] | angular jerk [rad] | "
            "IK and checks | IK orientation error [deg] | path duration [s] | press angle, map [deg] | "
            "press angle, executed [deg] |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    text += [_fmt(r) + ("" if "press_angle_deg" in r else " - | - |") for r in rows]
    text += ["", _findings(rows)]
    text += ["", "![orientation map](orientation_map.png)", "",
             "*Beyond the paper. Left: the tool axis' angle from vertical at the nodes of the pressing map (dashed: "
             "the press nodes; dotted: "
             f"the {MAX_ANGLE} deg cone); the Slerp curve carries the recording's 42 and 16 deg at the presses, the "
             "projected Slerp jumps to 3 deg at the two press nodes, the map with the cone turns the tool over the "
             "neighbouring nodes. Right: angular jerk of the node orientations per recording (log scale).*", ""]
    text.append(provenance.markdown(cmd))
    (out / "orientation_map.md").write_text("\n".join(text))
    timings.write(out, "orientation_map", seconds, cmd)
    print("\n".join(text))


if __name__ == "__main__":
    main()
