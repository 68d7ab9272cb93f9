"""The ``elmap-cvx`` command line: ``fit`` one input, ``execute`` a UR5e recording as a joint trajectory,
``run`` / ``check`` a task file, ``demo`` the LASA figure of ``make demo``.

Exit codes (every subcommand): 0 success; 2 bad input or an infeasible task, with one
``elmap-cvx: error: ...`` line; 1 an internal error, one line with a hint to report it; 130 / 143
interrupted by SIGINT / SIGTERM, one line saying what was written. ``--debug`` shows the traceback
instead. Every output path and format is checked before anything is computed, and the outputs of a
command are written as one set (:class:`~elmap_cvx.tasks.atomic.AtomicBatch`): on an error or an
interrupt the previous files stay as they were and no temporary file is left.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from . import datasets
from .core.em import STOP_RULES, fit
from .core.initialisation import INITIALISERS
from .core.weights import WEIGHTINGS
from .constraints import Box, Capsule, KeepOut, Sphere, ViaPoint
from .tasks.atomic import AtomicBatch
from .tasks.outputs import check_distinct, check_output, guarded

NODE_FORMATS = (".csv", ".npy", ".npz")
#: the map zig-zags when its length exceeds the demonstrations' mean length by this factor: on the 26 LASA
#: shapes the 1-demo maps at the paper's (0.01, 0.001) reach at most 0.99, the 7-demo maps at (0.1, 0.01) at
#: most 1.29 (Line, visibly wavy) and 12 of 26 exceed it at (0.01, 0.001) (Angle 1.32: the zig-zag of issue 16)
ZIGZAG_FACTOR = 1.2
FIGURE_FORMATS = (".png", ".pdf", ".svg")


def _version() -> str:
    """The installed package's version (the source tree's when it is not installed)."""
    try:
        from importlib.metadata import version

        return version("elmap_cvx")
    except Exception:   # not installed (run from a source tree)
        from . import __version__

        return __version__


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="elmap-cvx", description="Elastic maps for robot learning from demonstration.",
                                epilog="exit status: 0 ok, 2 bad input or infeasible, 1 internal error, "
                                       "130/143 interrupted (SIGINT/SIGTERM)")
    p.add_argument("--debug", action="store_true", default=False, help="show Python tracebacks of errors")
    p.add_argument("--version", action="version", version=f"elmap-cvx {_version()}")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show Python tracebacks of errors")
    sub = p.add_subparsers(dest="command", required=True)

    def add(name, **kwargs):
        return sub.add_parser(name, parents=[common], **kwargs)

    f = add("fit", help="fit an elastic map to demonstrations in a file or a LASA shape",
            description="Fit an elastic map (Algorithm 1) to the demonstrations of INPUT. The default stiffness "
                        "depends on the number D of demonstrations used: lambda = 0.01, mu = 0.001 for D = 1 (the "
                        "paper's values), lambda = 0.1, mu = 0.01 for D >= 2 (softer maps zig-zag between the "
                        "demonstrations). A warning suggests stiffer settings when the map is more than "
                        f"{ZIGZAG_FACTOR:g} times as long as the demonstrations on average.")
    f.add_argument("input", help="a .csv/.npy/.npz/.mat/.h5 file, or lasa:SHAPE (e.g. lasa:Angle)")
    f.add_argument("--nodes", type=int, default=100, help="number of nodes N (default 100)")
    f.add_argument("--lam", type=float, default=None,
                   help="stretching stiffness lambda (default: 0.01 for one demonstration, 0.1 for two or more)")
    f.add_argument("--mu", type=float, default=None,
                   help="bending stiffness mu (default: 0.001 for one demonstration, 0.01 for two or more)")
    f.add_argument("--via", action="append", default=[], metavar="NODE:X,Y[,Z]",
                   help="a hard via-point: node NODE (0 the first, N-1 or -1 the last) passes exactly through the "
                        "point X,Y[,Z] [data units] (repeatable)")
    f.add_argument("--keep-out", action="append", default=[], metavar="KIND:VALUES",
                   help="a region the map (nodes and segments) stays outside of [data units] (repeatable): "
                        "sphere:C1,..,Cd,R[,MARGIN], capsule:A1,..,Ad,B1,..,Bd,R[,MARGIN] or "
                        "box:L1,..,Ld,U1,..,Ud[,MARGIN]")
    f.add_argument("--solver", default="auto",
                   help="M-step solver, a name of elmap_cvx.solvers.available() (default auto: the cheapest "
                        "that enforces the via-points)")
    f.add_argument("--init", default="distance", choices=sorted(INITIALISERS),
                   help="initialisation (default distance; cloud, where listed: for unordered point clouds)")
    f.add_argument("--weights", default="curvature", choices=sorted(WEIGHTINGS), help="data weighting")
    f.add_argument("--demos", default=None,
                   help="which demonstrations of the input to use, e.g. '0' or '0,2,3' (default: all)")
    f.add_argument("--max-iter", type=int, default=1000, help="EM iteration cap (default 1000)")
    f.add_argument("--stop", default="assignment", choices=list(STOP_RULES),
                   help="stopping rule: assignment (no point changes node: the published rule, default), movement "
                        "(also when no node moved more than the tolerance), energy (the energy fell by no more "
                        "than --energy-tol over the last 10 iterations: large noisy data)")
    f.add_argument("--energy-tol", type=float, default=1e-9,
                   help="relative energy decrease of --stop energy (default 1e-9)")
    f.add_argument("--accelerate", action="store_true",
                   help="safeguarded over-relaxation of the EM iterates (fewer iterations, on LASA not less time)")
    f.add_argument("--out", default=None,
                   help="write the nodes to this file: .csv (header x,y[,z]), .npy or .npz (array 'nodes')")
    f.add_argument("--plot", default=None, help="write a figure of demos and map to this .png (.pdf, .svg)")

    x = add("execute", help="fit a UR5e recording, then IK + TOPP-RA into a 500 Hz joint trajectory")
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
    x.add_argument("--velocity-scale", type=float, default=1.0,
                   help="fraction 0 < s <= 1 of the joint velocity limits (default 1)")
    x.add_argument("--acceleration-scale", type=float, default=1.0,
                   help="fraction 0 < s <= 1 of the acceleration limits (default 1)")
    x.add_argument("--timing", default="jerk-limited", choices=["jerk-limited", "toppra"],
                   help="jerk-limited (continuous acceleration, default) or toppra (time-optimal, acceleration jumps)")
    x.add_argument("--jerk-limit", type=float, default=None,
                   help="joint jerk limit [rad/s^3] (default 50: UR publishes none)")
    x.add_argument("--jerk-scale", type=float, default=1.0, help="fraction 0 < s <= 1 of the jerk limit")
    x.add_argument("--from-joints", default=None, metavar="Q1,...,Q6",
                   help="the robot's current joints [rad]: an approach move from there starts the trajectory "
                        "(default: the recording's first joint sample; 'none': no approach)")
    x.add_argument("--retreat", action="store_true", help="end with a move back to the --from-joints joints")
    x.add_argument("--table-z", type=float, default=None,
                   help="table plane height [m] in the base frame for the collision check (default -0.05)")
    x.add_argument("--no-table", action="store_true", help="no table plane in the collision check")
    x.add_argument("--obstacle", action="append", default=[], metavar="X0,Y0,Z0,X1,Y1,Z1",
                   help="an axis-aligned box obstacle, lower and upper corner [m] (repeatable)")
    x.add_argument("--no-collision-check", action="store_true", help="skip the collision check")
    x.add_argument("--tool-length", type=float, default=0.0,
                   help="a tool (cylinder, radius 4 cm) this long [m] along tool0 z in the collision check")
    x.add_argument("--max-node-step", type=float, default=0.5,
                   help="largest joint change between consecutive nodes [rad] before it is a branch flip (default 0.5)")
    x.add_argument("--path-tolerance", type=float, default=0.01,
                   help="largest distance [m] of the tool from the node polyline (default 0.01)")
    x.add_argument("--tool-down-within", type=float, default=None, metavar="DEG",
                   help="keep the tool axis within DEG degrees of straight down on the path (node orientations "
                        "moved into the cone, every sample checked)")
    x.add_argument("--fixed-orientation", default=None, metavar="QX,QY,QZ,QW",
                   help="one tool orientation (quaternion xyzw, base frame) for every node, instead of --orientation")
    x.add_argument("--tcp", default=None, metavar="X,Y,Z,RX,RY,RZ",
                   help="tool centre point for set_tcp in a .script export [m, rad]")
    x.add_argument("--payload", type=float, default=None, help="payload [kg] for set_payload in a .script export")
    x.add_argument("--script-mode", default=None, choices=["servoj", "movej"],
                   help="a .script export: servoj stream at 500 Hz (default) or a coarse movej program "
                        "(every 50th sample, 1 cm blend)")
    x.add_argument("--urdf", default=None, help="a robot URDF instead of the built-in UR5e (frames base, tool0)")
    x.add_argument("--out", default="trajectory.csv",
                   help="trajectory file; the extension picks the format: .csv, .npz (with the limits), .script "
                        "(URScript: movej + servoj at 500 Hz), .yaml (ROS 2 JointTrajectory), .mcap (the same as "
                        "an MCAP bag) (default trajectory.csv)")
    x.add_argument("--plot", default=None,
                   help="figure of the path and q, qd, qdd against the limits (.png, .pdf, .svg)")

    r = add("run", help="run a task file (fit, optional IK + TOPP-RA) and write its outputs")
    r.add_argument("task", help="a TOML task file (schema: examples/README.md)")
    r.add_argument("--out", default=None, help="output folder (default: the task's outputs.dir)")
    c = add("check", help="validate a task file without running it")
    c.add_argument("task", help="a TOML task file")

    d = add("demo", help="fit the 26 LASA shapes as in the paper's Fig. 6 and write the figure")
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


def _write_nodes(tmp: Path, nodes: np.ndarray) -> None:
    """Nodes in the format of the extension (.csv, .npy or .npz) of ``tmp`` (a batch's temporary file)."""
    suffix = tmp.suffix.lower()
    if suffix == ".npy":
        np.save(tmp, nodes)
    elif suffix == ".npz":
        np.savez(tmp, nodes=nodes)
    else:
        header = ",".join("xyz"[k] if nodes.shape[1] <= 3 else f"x{k}" for k in range(nodes.shape[1]))
        np.savetxt(tmp, nodes, delimiter=",", header=header, comments="", fmt="%.17g")


def _check_outputs(args: argparse.Namespace, out_formats: Sequence[str]) -> None:
    """Every output path and format, before anything is loaded or computed."""
    if args.out is not None:
        check_output(args.out, out_formats, "--out")
    if args.plot is not None:
        check_output(args.plot, FIGURE_FORMATS, "--plot")
    check_distinct([("--out", args.out), ("--plot", args.plot)])


def default_stiffness(n_demos: int) -> tuple[float, float]:
    """(lambda, mu) for a fit of ``n_demos`` demonstrations: the paper's (0.01, 0.001) for one, (0.1, 0.01) for more.

    Measured on the 26 LASA shapes (100 nodes, curvature weights): one demonstration at (0.01, 0.001) gives
    maps 0.98 (median) of the demonstration's length; two to seven at (0.1, 0.01) give 0.94-0.95 (median,
    at most 1.29), where (0.01, 0.001) gives 1.17 for seven (at most 2.31: the map hops between demos).

    Parameters
    ----------
    n_demos : int
        Number D >= 1 of demonstrations in the fit.

    Returns
    -------
    tuple of float
        (lambda, mu), the stretching and bending stiffness of eqs. (2)-(3).
    """
    if n_demos < 1:
        raise ValueError(f"n_demos must be at least 1, got {n_demos}")
    return (0.01, 0.001) if n_demos == 1 else (0.1, 0.01)


def length_ratio(nodes: np.ndarray, demos: Sequence) -> float:
    """Polyline length of the map over the demonstrations' mean polyline length: sum_i |y_{i+1} - y_i| / mean L_d.

    Parameters
    ----------
    nodes : (N, d) array
        The map's nodes [data units].
    demos : sequence of Demonstration
        The demonstrations it was fitted to.

    Returns
    -------
    float
        The ratio (dimensionless); above :data:`ZIGZAG_FACTOR` the map zig-zags.
    """
    def length(x: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())

    mean = float(np.mean([length(np.asarray(d.positions)) for d in demos]))
    return length(np.asarray(nodes)) / mean if mean > 0 else float("inf")


def _parse_via(text: str, n_nodes: int, dim: int) -> ViaPoint:
    """``NODE:X,Y[,Z]`` -> ViaPoint(position, node=NODE), checked against N nodes in d dimensions."""
    node_text, sep, point_text = text.partition(":")
    if not sep:
        raise ValueError(f"--via must be NODE:X,Y[,Z] (node index, then the point), got {text!r}")
    try:
        node = int(node_text)
    except ValueError:
        raise ValueError(f"--via {text!r}: the node {node_text!r} is not an integer index") from None
    if not -n_nodes <= node < n_nodes:
        raise ValueError(f"--via {text!r}: node {node} out of range for --nodes {n_nodes} "
                         f"(0..{n_nodes - 1}, or -{n_nodes}..-1 from the end)")
    point = _floats(point_text, dim, f"--via {text!r}: the point (the demonstrations have d={dim} coordinates)")
    if not np.isfinite(point).all():
        raise ValueError(f"--via {text!r}: the point must be finite")
    return ViaPoint(np.array(point), node=node % n_nodes)


KEEP_OUT_KINDS = ("sphere", "capsule", "box")


def _parse_keep_out(text: str, dim: int) -> KeepOut:
    """``sphere:C,R[,MARGIN]``, ``capsule:A,B,R[,MARGIN]`` or ``box:L,U[,MARGIN]`` (d coordinates per point)."""
    kind, sep, values_text = text.partition(":")
    kind = kind.strip().lower()
    if not sep or kind not in KEEP_OUT_KINDS:
        raise ValueError(f"--keep-out must be KIND:VALUES with KIND one of {', '.join(KEEP_OUT_KINDS)}, got {text!r}")
    try:
        v = [float(x) for x in values_text.split(",")]
    except ValueError:
        raise ValueError(f"--keep-out {text!r}: the values must be comma-separated numbers") from None
    if not np.isfinite(v).all():
        raise ValueError(f"--keep-out {text!r}: the values must be finite")
    size = {"sphere": dim + 1, "capsule": 2 * dim + 1, "box": 2 * dim}[kind]
    layout = {"sphere": "C1..Cd,R", "capsule": "A1..Ad,B1..Bd,R", "box": "L1..Ld,U1..Ud"}[kind]
    if len(v) not in (size, size + 1):
        raise ValueError(f"--keep-out {text!r}: {kind} takes {layout}[,MARGIN] with d={dim}: {size} or "
                         f"{size + 1} numbers, got {len(v)}")
    margin = v[size] if len(v) > size else 0.0
    region: Sphere | Capsule | Box
    if kind == "sphere":
        region = Sphere(np.array(v[:dim]), v[dim])
    elif kind == "capsule":
        region = Capsule(np.array(v[:dim]), np.array(v[dim:2 * dim]), v[2 * dim])
    else:
        region = Box(np.array(v[:dim]), np.array(v[dim:2 * dim]))
    return KeepOut(region, margin=margin)


def _check_solver(name: str) -> None:
    from .solvers import available

    known = ["auto", *available()]
    if name not in known:
        import difflib

        close = difflib.get_close_matches(name, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"--solver: unknown solver {name!r}{hint}; installed: {', '.join(known)}")


def _cmd_fit(args: argparse.Namespace) -> int:
    _check_outputs(args, NODE_FORMATS)
    if args.nodes < 2:
        raise ValueError(f"--nodes: n_nodes must be at least 2, got {args.nodes}")
    if args.max_iter < 1:
        raise ValueError(f"--max-iter: must be at least 1, got {args.max_iter}")
    for flag in ("lam", "mu"):
        value = getattr(args, flag)
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise ValueError(f"--{flag} must be a finite number >= 0, got {value}")
    _check_solver(args.solver)
    demos = _select(datasets.load(args.input), args.demos)
    dim = int(np.asarray(demos[0].positions).shape[1])
    T = max(int(np.asarray(d.positions).shape[0]) for d in demos)
    if args.nodes > len(demos) * T:   # (demonstrations of different lengths are resampled to the longest)
        raise ValueError(f"--nodes: {args.nodes} exceeds the number of data points M = {len(demos) * T} "
                         f"(read as {len(demos)} demonstration(s) of {T} samples in {dim}-D)")
    vias: list[object] = [_parse_via(text, args.nodes, dim) for text in args.via]
    keep_out = [_parse_keep_out(text, dim) for text in args.keep_out]
    lam0, mu0 = default_stiffness(len(demos))
    lam = lam0 if args.lam is None else args.lam
    mu = mu0 if args.mu is None else args.mu
    if not (np.isfinite(args.energy_tol) and args.energy_tol >= 0):
        raise ValueError(f"--energy-tol must be a finite number >= 0, got {args.energy_tol}")
    rep = fit(demos, n_nodes=args.nodes, lam=lam, mu=mu, init=args.init, weights=args.weights,
              max_iter=args.max_iter, constraints=vias + keep_out, solver=args.solver, stop=args.stop,
              energy_tol=args.energy_tol, accelerate=args.accelerate)
    print(f"{len(demos)} demonstration(s), M={rep.data.shape[0]} points, N={rep.n_nodes} nodes, "
          f"lambda={lam:g}, mu={mu:g}: {rep.iterations} EM iterations ({rep.stop_reason}), "
          f"energy {rep.energies[-1]:.6g}, {1e3 * rep.timings['total']:.1f} ms")
    if vias:
        print(f"{len(vias)} via-point(s), solver {rep.solver}, largest via-point error {rep.max_constraint_error:.2e}")
    if keep_out:
        print(f"{len(keep_out)} keep-out region(s), solver {rep.solver}: nodes and segments outside by the margin")
    ratio = length_ratio(rep.nodes, demos)
    if ratio > ZIGZAG_FACTOR:
        print(f"elmap-cvx: warning: the map is {ratio:.2f} times as long as the demonstrations on average "
              f"(more than {ZIGZAG_FACTOR:g}): it zig-zags; try stiffer settings, e.g. --lam {3 * lam:.3g} "
              f"--mu {3 * mu:.3g}", file=sys.stderr)
    if not (args.out or args.plot):
        return 0
    with AtomicBatch() as batch:
        if args.out:
            _write_nodes(batch.path(args.out), rep.nodes)
        if args.plot:
            from .plotting import save_reproduction

            save_reproduction(batch.path(args.plot), demos, rep.nodes, title=f"{args.input}, N={rep.n_nodes}")
    if args.out:
        print(f"nodes written to {args.out}")
    if args.plot:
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


def _floats(text: str, n: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(";", ",").split(",")]
    except ValueError:
        raise ValueError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n:
        raise ValueError(f"{what} must have {n} numbers, got {len(values)} in {text!r}")
    return values


def _cmd_execute(args: argparse.Namespace) -> int:
    from . import robot
    from .core.keypoints import press_points, via_points_at_positions
    from .robot.collision import DEFAULT_TABLE_Z, CollisionChecker, Environment, ObstacleBox
    from .robot.export import EXPORT_FORMATS, save_trajectory
    from .robot.plotting import save_plan_figure
    from .robot.timing import check_scale

    for name in ("velocity_scale", "acceleration_scale", "jerk_scale"):
        check_scale("--" + name.replace("_", "-"), getattr(args, name))
    _check_outputs(args, EXPORT_FORMATS)
    suffix = Path(args.out).suffix.lower()
    export_options = {}
    if args.tcp is not None or args.payload is not None or args.script_mode is not None:
        if suffix != ".script":
            raise ValueError("--tcp, --payload and --script-mode go into a URScript export: use --out FILE.script")
        if args.script_mode is not None:
            export_options["mode"] = args.script_mode
        if args.tcp is not None:
            export_options["tcp"] = _floats(args.tcp, 6, "--tcp")
        if args.payload is not None:
            export_options["payload"] = args.payload
    demo = datasets.ur5e(args.input)[0]
    labelled: list[tuple[str, list[float]]] = []
    for k, v in enumerate(args.via):
        labelled.append((f"--via {k} ({v})", _parse_point(v)))
    if args.via_file:
        arr = np.loadtxt(args.via_file, delimiter=",", ndmin=2)
        if arr.shape[1] != 3:
            raise ValueError(f"--via-file {args.via_file}: expected 3 columns x,y,z, got {arr.shape[1]}")
        labelled += [(f"--via-file row {k}", row) for k, row in enumerate(arr.tolist())]
    if args.presses:
        labelled += [(f"press {k}", p) for k, p in enumerate(demo.positions[press_points(demo)].tolist())]
    points = np.array([p for _, p in labelled], dtype=float).reshape(-1, 3)
    vias = via_points_at_positions(demo, points, args.nodes, with_ends=not args.no_ends)
    labels = [name for name, _ in labelled]
    if not args.no_ends:
        labels = ["start of the recording"] + labels + ["end of the recording"]
    solver = args.solver or ("kkt" if vias else "closed-form")
    rep = fit(demo, n_nodes=args.nodes, lam=args.lam, mu=args.mu, constraints=vias, solver=solver)
    print(f"fit: {rep.iterations} EM iterations ({rep.stop_reason}), {len(vias)} via-points, "
          f"max via-point error {rep.max_constraint_error:.2e} m")
    model = robot.RobotModel.from_urdf(args.urdf) if args.urdf else None
    q_start: str | np.ndarray | None
    if args.from_joints is None:
        q_start = "demonstration"
    elif args.from_joints.strip().lower() == "none":
        q_start = None
    else:
        n = 6 if model is None else model.n_joints
        q_start = np.array(_floats(args.from_joints, n, "--from-joints"))
    if args.retreat and q_start is None:
        raise ValueError("--retreat moves back to --from-joints; it cannot be 'none'")
    collision: Environment | CollisionChecker | None = None
    if not args.no_collision_check:
        if args.no_table and args.table_z is not None:
            raise ValueError("--no-table and --table-z exclude each other")
        boxes = []
        for k, text in enumerate(args.obstacle):
            v = _floats(text, 6, f"--obstacle {k}")
            boxes.append(ObstacleBox(tuple(v[:3]), tuple(v[3:]), f"obstacle {k}"))
        table = None if args.no_table else (DEFAULT_TABLE_Z if args.table_z is None else args.table_z)
        collision = Environment(table, tuple(boxes))
        if model is not None and "<collision" not in model.urdf:
            print(f"collision check skipped: {args.urdf} has no <collision> geometry")
            collision = None
        elif model is not None or args.tool_length:
            collision = CollisionChecker(model or robot.UR5e(), collision, tool_length=args.tool_length)
    elif args.obstacle or args.table_z is not None:
        raise ValueError("--obstacle/--table-z need the collision check (remove --no-collision-check)")
    orientation = None if args.orientation == "position-only" else args.orientation
    if args.fixed_orientation is not None:
        quat = np.array(_floats(args.fixed_orientation, 4, "--fixed-orientation"))
        if np.linalg.norm(quat) < 1e-9:
            raise ValueError("--fixed-orientation must not be the zero quaternion")
        orientation = quat / np.linalg.norm(quat)
    limit = None
    if args.tool_down_within is not None:
        from .robot.orientation_limits import ToolAxisCone

        limit = ToolAxisCone(args.tool_down_within)
    plan = robot.plan_demonstration(rep, demo, model, orientation=orientation, orientation_limit=limit,
                                    velocity_scale=args.velocity_scale, acceleration_scale=args.acceleration_scale,
                                    timing=args.timing, jerk_limit=args.jerk_limit, jerk_scale=args.jerk_scale,
                                    q_start=q_start, retreat=True if args.retreat else None,
                                    via_points=list(zip(labels, vias)), max_node_step=args.max_node_step,
                                    path_tolerance=args.path_tolerance, collision=collision)
    print(plan.summary())
    with AtomicBatch() as batch:
        save_trajectory(plan.trajectory, batch.path(args.out), **export_options)
        if args.plot:
            save_plan_figure(batch.path(args.plot), plan, demo.positions, vias,
                             f"{args.input}: {plan.trajectory.duration:.2f} s")
    print(f"trajectory written to {args.out}")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .paper.lasa_figure import make_figure

    shapes = [s.strip() for s in args.shapes.split(",")] if args.shapes is not None else None
    if shapes is not None:
        known = datasets.lasa_shapes()
        bad = [s for s in shapes if s not in known]
        if bad or not shapes:
            import difflib

            close = difflib.get_close_matches(bad[0], known, n=1) if bad else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"--shapes: unknown LASA shape {bad[0] if bad else ''!r}{hint}; valid shapes: "
                             f"{', '.join(known)}")
    if not args.out.strip():
        raise ValueError("--out: give an output folder")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: exists and is not a folder")
    png = make_figure(args.out, shapes, progress=not args.quiet)
    print(f"figure written to {png}")
    return 0


def _dispatch(args: argparse.Namespace) -> int:
    if args.command in ("run", "check"):
        from .tasks import commands

        return commands.cli_run(args.task, args.out) if args.command == "run" else commands.cli_check(args.task)
    return {"fit": _cmd_fit, "execute": _cmd_execute, "demo": _cmd_demo}[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """The ``elmap-cvx`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 ok, 2 bad input or infeasible, 1 internal error, 130 / 143 interrupted.
    """
    try:
        args = _parser().parse_args(_join_negative_vias(sys.argv[1:] if argv is None else list(argv)))
    except SystemExit as exc:  # argparse: usage error (2) or --help (0), already printed
        return exc.code if isinstance(exc.code, int) else 2
    return guarded(lambda: _dispatch(args), debug=args.debug)


def _join_negative_vias(argv: list[str]) -> list[str]:
    """``--via -1:X,Y`` as ``--via=-1:X,Y``: argparse reads a value starting with "-" as an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] == "--via" and i + 1 < len(argv) and re.match(r"-\d+:", argv[i + 1]):
            out.append(f"--via={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


def console_main() -> None:
    """The ``elmap-cvx`` command: :func:`main`, then exit with its status. After SIGINT or SIGTERM the
    process ends without interpreter finalisation (``os._exit``, stdout and stderr flushed first): a
    worker thread of Numba, BLAS or tqdm still running at shutdown made Python abort ("PyThreadState_Get:
    the function must be called with the GIL held") about once in 30 interrupts. Nothing is lost: outputs
    are written whole or not at all (:mod:`elmap_cvx.tasks.atomic`)."""
    code = main()
    if code in (128 + int(signal.SIGINT), 128 + int(signal.SIGTERM)):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    console_main()
