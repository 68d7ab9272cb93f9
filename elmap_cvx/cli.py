"""The ``elmap-cvx`` command line: ``fit`` one input, ``execute`` a UR5e recording as a joint trajectory,
``run`` / ``check`` a task file, ``demo`` the LASA figure of ``make demo``.

Errors print one line, ``elmap-cvx: error: ...``, and exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from . import datasets
from .core.em import fit
from .core.initialisation import INITIALISERS
from .core.weights import WEIGHTINGS


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="elmap-cvx", description="Elastic maps for robot learning from demonstration.")
    sub = p.add_subparsers(dest="command", required=True)

    f = sub.add_parser("fit", help="fit an elastic map to demonstrations in a file or a LASA shape")
    f.add_argument("input", help="a .csv/.npy/.npz/.mat/.h5 file, or lasa:SHAPE (e.g. lasa:Angle)")
    f.add_argument("--nodes", type=int, default=100, help="number of nodes N (default 100)")
    f.add_argument("--lam", type=float, default=0.01, help="stretching stiffness lambda (default 0.01)")
    f.add_argument("--mu", type=float, default=0.001, help="bending stiffness mu (default 0.001)")
    f.add_argument("--init", default="distance", choices=sorted(INITIALISERS), help="initialisation")
    f.add_argument("--weights", default="curvature", choices=sorted(WEIGHTINGS), help="data weighting")
    f.add_argument("--demos", default=None,
                   help="which demonstrations of the input to use, e.g. '0' or '0,2,3' (default: all)")
    f.add_argument("--max-iter", type=int, default=1000, help="EM iteration cap (default 1000)")
    f.add_argument("--out", default=None, help="write the nodes to this .csv (or .npy)")
    f.add_argument("--plot", default=None, help="write a figure of demos and map to this .png")

    x = sub.add_parser("execute", help="fit a UR5e recording, then IK + TOPP-RA into a 500 Hz joint trajectory")
    x.add_argument("input", help="a UR5e .h5 recording (format of ../shared/data/ur5e)")
    x.add_argument("--via", action="append", default=[], metavar="X,Y,Z",
                   help="a hard via-point [m] on the nearest node of the initial map (repeatable)")
    x.add_argument("--via-file", default=None, help="a .csv of via-points, one x,y,z per row [m]")
    x.add_argument("--presses", action="store_true",
                   help="add the demonstration's button presses (local minima in z) as via-points")
    x.add_argument("--no-ends", action="store_true", help="do not pin the start and end of the demonstration")
    x.add_argument("--nodes", type=int, default=100, help="number of nodes N (default 100)")
    x.add_argument("--lam", type=float, default=0.01, help="stretching stiffness lambda (default 0.01)")
    x.add_argument("--mu", type=float, default=0.01, help="bending stiffness mu (default 0.01)")
    x.add_argument("--solver", default=None, help="M-step solver (default: kkt, or closed-form without via-points)")
    x.add_argument("--orientation", default="monotone", choices=["monotone", "nearest", "phase", "position-only"],
                   help="orientations: recorded quaternions Slerp-ed at matched times, or position-only IK")
    x.add_argument("--velocity-scale", type=float, default=1.0, help="fraction of the joint velocity limits")
    x.add_argument("--acceleration-scale", type=float, default=1.0, help="fraction of the acceleration limits")
    x.add_argument("--urdf", default=None, help="a robot URDF instead of the built-in UR5e (frames base, tool0)")
    x.add_argument("--out", default="trajectory.csv", help="trajectory file, .csv or .npz (default trajectory.csv)")
    x.add_argument("--plot", default=None, help="figure of the path and q, qd, qdd against the limits (.png)")

    r = sub.add_parser("run", help="run a task file (fit, optional IK + TOPP-RA) and write its outputs")
    r.add_argument("task", help="a TOML task file (schema: examples/README.md)")
    r.add_argument("--out", default=None, help="output folder (default: the task's outputs.dir)")
    c = sub.add_parser("check", help="validate a task file without running it")
    c.add_argument("task", help="a TOML task file")

    d = sub.add_parser("demo", help="fit the 26 LASA shapes as in the paper's Fig. 6 and write the figure")
    d.add_argument("--out", default="paper_figures", help="output folder (default paper_figures)")
    d.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _select(demos: list, which: str | None) -> list:
    if which is None:
        return demos
    try:
        idx = [int(k) for k in which.split(",")]
    except ValueError:
        raise ValueError(f"--demos must be comma-separated integers, got {which!r}") from None
    bad = [k for k in idx if not 0 <= k < len(demos)]
    if bad:
        raise ValueError(f"--demos: index {bad[0]} out of range, the input has {len(demos)} demonstrations")
    return [demos[k] for k in idx]


def _write_nodes(path: str, nodes: np.ndarray) -> None:
    p = Path(path)
    if p.suffix == ".npy":
        np.save(p, nodes)
        return
    header = ",".join("xyz"[k] if nodes.shape[1] <= 3 else f"x{k}" for k in range(nodes.shape[1]))
    np.savetxt(p, nodes, delimiter=",", header=header, comments="")


def _cmd_fit(args: argparse.Namespace) -> int:
    demos = _select(datasets.load(args.input), args.demos)
    rep = fit(demos, n_nodes=args.nodes, lam=args.lam, mu=args.mu, init=args.init, weights=args.weights,
              max_iter=args.max_iter)
    print(f"{len(demos)} demonstration(s), M={rep.data.shape[0]} points, N={rep.n_nodes} nodes: "
          f"{rep.iterations} EM iterations ({rep.stop_reason}), energy {rep.energies[-1]:.6g}, "
          f"{1e3 * rep.timings['total']:.1f} ms")
    if args.out:
        _write_nodes(args.out, rep.nodes)
        print(f"nodes written to {args.out}")
    if args.plot:
        from .plotting import save_reproduction

        save_reproduction(args.plot, demos, rep.nodes, title=f"{args.input}, N={rep.n_nodes}")
        print(f"figure written to {args.plot}")
    return 0


def _parse_point(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(";", ",").split(",")]
    except ValueError:
        raise ValueError(f"--via must be x,y,z in metres, got {text!r}") from None
    if len(values) != 3:
        raise ValueError(f"--via must have 3 coordinates x,y,z, got {text!r}")
    return values


def _cmd_execute(args: argparse.Namespace) -> int:
    from . import robot
    from .core.keypoints import press_points, via_points_at_positions
    from .robot.plotting import save_plan_figure

    demo = datasets.ur5e(args.input)[0]
    points = [_parse_point(v) for v in args.via]
    if args.via_file:
        arr = np.loadtxt(args.via_file, delimiter=",", ndmin=2)
        if arr.shape[1] != 3:
            raise ValueError(f"--via-file {args.via_file}: expected 3 columns x,y,z, got {arr.shape[1]}")
        points += arr.tolist()
    if args.presses:
        points += demo.positions[press_points(demo)].tolist()
    vias = via_points_at_positions(demo, np.array(points).reshape(-1, 3), args.nodes, with_ends=not args.no_ends)
    solver = args.solver or ("kkt" if vias else "closed-form")
    rep = fit(demo, n_nodes=args.nodes, lam=args.lam, mu=args.mu, constraints=vias, solver=solver)
    print(f"fit: {rep.iterations} EM iterations ({rep.stop_reason}), {len(vias)} via-points, "
          f"max via-point error {rep.max_constraint_error:.2e} m")
    model = robot.RobotModel.from_urdf(args.urdf) if args.urdf else None
    plan = robot.plan_demonstration(rep, demo, model,
                                    orientation=None if args.orientation == "position-only" else args.orientation,
                                    velocity_scale=args.velocity_scale, acceleration_scale=args.acceleration_scale)
    print(plan.summary())
    path = plan.trajectory.save(args.out)
    print(f"trajectory written to {path}")
    if args.plot:
        save_plan_figure(args.plot, plan, demo.positions, vias, f"{args.input}: {plan.trajectory.duration:.2f} s")
        print(f"figure written to {args.plot}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .paper.lasa_figure import make_figure

    shapes = args.shapes.split(",") if args.shapes else None
    png = make_figure(args.out, shapes, progress=not args.quiet)
    print(f"figure written to {png}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command in ("run", "check"):
            from .tasks import commands

            return commands.cli_run(args.task, args.out) if args.command == "run" else commands.cli_check(args.task)
        return {"fit": _cmd_fit, "execute": _cmd_execute, "demo": _cmd_demo}[args.command](args)
    except (ValueError, FileNotFoundError, ImportError, OSError, RuntimeError) as exc:
        print(f"elmap-cvx: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
