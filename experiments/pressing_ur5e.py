"""The pressing task end to end on the UR5e (paper Sec. V-D, Fig. 1), with exact via-points.

    python experiments/pressing_ur5e.py [--data ../shared/data/ur5e/pressing.h5] [--out paper_figures]

The demonstration's button presses are its local minima in z (prominence 2 cm); they and the start and
end become hard via-points (kkt M-step) on the nearest nodes of the initial map. Elastic map with the
paper's N = 100, lambda = mu = 0.01; orientations by Slerp of the recorded quaternions; IK seeded from
the recorded joints; TOPP-RA under the UR5e limits (velocity pi rad/s, acceleration 5 rad/s^2). The paper's
soft via-points are fitted too, for their residual. Writes ``pressing_ur5e.png`` and ``pressing_ur5e.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path


import elmap_cvx as em
from elmap_cvx import robot
from elmap_cvx.core.keypoints import press_points, via_points_at_samples
from elmap_cvx.robot.plotting import save_plan_figure

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "ur5e" / "pressing.h5"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--out", default="paper_figures")
    ap.add_argument("--nodes", type=int, default=100)
    args = ap.parse_args()
    demo = em.datasets.ur5e(args.data)[0]
    presses = press_points(demo)
    vias = via_points_at_samples(demo, presses, args.nodes)
    settings = dict(n_nodes=args.nodes, lam=0.01, mu=0.01, init="distance", weights="curvature")
    rep = em.fit(demo, constraints=vias, solver="kkt", **settings)
    soft = em.fit(demo, constraints=[em.ViaPoint(v.position, node=v.node, soft=True) for v in vias], **settings)
    plan = robot.plan_demonstration(rep, demo)
    traj, report = plan.trajectory, plan.report
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = "python experiments/pressing_ur5e.py"
    save_plan_figure(str(out / "pressing_ur5e.png"), plan, demo.positions, vias,
                     f"Pressing on a UR5e: elastic map with {len(presses)} presses as hard via-points, IK + TOPP-RA "
                     f"({traj.duration:.2f} s); made by `{cmd}`")
    rows = [("presses found (local minima in z)", f"{len(presses)} at samples {presses.tolist()}"),
            ("EM iterations (hard / soft)", f"{rep.iterations} / {soft.iterations}"),
            ("max via-point error, hard (kkt) [mm]", f"{1e3 * rep.max_constraint_error:.2e}"),
            ("max via-point error, soft as in the paper [mm]", f"{1e3 * soft.max_constraint_error:.3f}"),
            ("trajectory duration [s]", f"{traj.duration:.3f}"),
            ("recorded demonstration duration [s]", f"{demo.times[-1] - demo.times[0]:.3f}"),
            ("peak joint speed / limit", f"{report.velocity_ratio:.3f}"),
            ("peak joint acceleration / limit", f"{report.acceleration_ratio:.3f}"),
            ("max FK deviation from the reproduction at the nodes [mm]", f"{1e3 * report.node_position_error:.4f}"),
            ("max FK orientation error at the nodes [rad]", f"{report.node_orientation_error:.2e}"),
            ("max tool deviation from the node polyline between nodes [mm]", f"{1e3 * report.path_deviation:.2f}"),
            ("largest joint step between nodes [rad]", f"{plan.max_joint_step:.4f}"),
            ("checks", "passed" if report.ok else "; ".join(report.failures))]
    text = ["# Pressing on the UR5e", "", f"Made by `{cmd}`.", "",
            "Elastic map N = 100, lambda = mu = 0.01, distance init, curvature weights; start, presses and end as "
            "hard via-points; orientations by Slerp; IK seeded from the recorded joints; TOPP-RA, 500 Hz.", "",
            "| quantity | value |", "|---|---|", *[f"| {k} | {v} |" for k, v in rows], "",
            "![pressing](pressing_ur5e.png)", ""]
    (out / "pressing_ur5e.md").write_text("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
