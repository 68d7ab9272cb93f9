"""``elmap-cvx execute`` (a UR5e recording as a joint trajectory) and ``elmap-cvx demo`` (the LASA
figure of ``make demo``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import datasets
from ..core.em import fit
from ..tasks.atomic import AtomicBatch
from .fit_command import check_fit_numbers, check_onto, em_options, em_summary
from .outputs import _check_outputs, _floats, _make_folders, _parse_point

if TYPE_CHECKING:
    from ..robot.model import RobotModel


def _check_robot_numbers(args: argparse.Namespace) -> None:
    """The numeric robot options, checked before the fit so that a typo costs no EM run."""
    bounds = (
        ("--jerk-limit", args.jerk_limit, 0.0, False),
        ("--tool-length", args.tool_length, 0.0, True),
        ("--max-node-step", args.max_node_step, 0.0, False),
        ("--path-tolerance", args.path_tolerance, 0.0, False),
    )
    for option, value, low, inclusive in bounds:
        if value is None:
            continue
        if not np.isfinite(value) or value < low or (value == low and not inclusive):
            relation = ">=" if inclusive else ">"
            raise ValueError(f"{option}: must be a finite number {relation} {low:g}, got {value:g}")
    if args.tool_down_within is not None and not 0.0 <= args.tool_down_within < 180.0:
        raise ValueError(f"--tool-down-within: must be an angle in [0, 180) degrees, got {args.tool_down_within:g}")


def _check_reach(model: RobotModel, labels: list[str], vias: list) -> None:
    """Every via-point within the arm's reach of its first joint, before the fit (as ``elmap-cvx check`` does
    for task files): a point out of reach would otherwise be found by IK only after EM, at a node near it."""
    from ..robot.guards import beyond_reach

    for label, via in zip(labels, vias):
        why = beyond_reach(model, via.position, via.radius)
        if why is not None:
            raise ValueError(f"{label} on node {via.node}: {why}")


def _cmd_execute(args: argparse.Namespace) -> int:
    from .. import robot
    from ..core.keypoints import press_points, via_points_at_positions
    from ..robot.collision import DEFAULT_TABLE_Z, CollisionChecker, Environment, ObstacleBox
    from ..robot.export import EXPORT_FORMATS, save_trajectory
    from ..robot.plotting import save_plan_figure
    from ..robot.timing import check_scale

    for name in ("velocity_scale", "acceleration_scale", "jerk_scale"):
        check_scale("--" + name.replace("_", "-"), getattr(args, name))
    _check_robot_numbers(args)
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
            if not np.isfinite(export_options["tcp"]).all():
                raise ValueError(f"--tcp must be 6 finite numbers x,y,z [m],rx,ry,rz [rad], got {args.tcp!r}")
        if args.payload is not None:  # (the export checks the same, but only after the fit, IK and timing)
            if not (np.isfinite(args.payload) and 0.0 <= args.payload <= 5.0):
                raise ValueError(f"--payload must be in [0, 5] kg (the UR5e's rated payload), got {args.payload:g}")
            export_options["payload"] = args.payload
    options = em_options(args)
    check_fit_numbers(args)
    labelled: list[tuple[str, list[float]]] = []
    for k, v in enumerate(args.via):
        point = _parse_point(v)
        if not np.isfinite(point).all():
            raise ValueError(f"--via {k} ({v}): the point must be finite")
        labelled.append((f"--via {k} ({v})", point))
    try:
        demo = datasets.ur5e(args.input)[0]
    except ValueError as exc:  # (a missing file stays a FileNotFoundError: its message is clear)
        # the hint only for a file that is no UR5e recording at all (datasets.ur5e's two messages for that); a
        # recording with a content problem keeps its own message, which names what to mend
        if "not a readable HDF5 file" not in str(exc) and "no demoN groups" not in str(exc):
            raise
        raise ValueError(
            f"{exc} (execute takes a UR5e .h5 recording with demoN groups, as in ../shared/data/ur5e; "
            "elmap-cvx fit takes any demonstration file)"
        ) from None
    if args.nodes > demo.n_samples:
        raise ValueError(
            f"--nodes: {args.nodes} exceeds the number of data points M = {demo.n_samples} of {args.input}"
        )
    check_onto(args.assignment, demo.n_samples, args.nodes)
    if args.via_file:
        from ..datasets.plain_files import read_table
        from ..numerics.validate import existing_file

        try:
            _, arr = read_table(existing_file(args.via_file))
        except (ValueError, FileNotFoundError) as exc:
            raise ValueError(f"--via-file: {exc}") from None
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
    model = robot.RobotModel.from_urdf(args.urdf) if args.urdf else None
    arm = model or robot.UR5e()  # for the checks before planning (plan gets model: None means the UR5e)
    _check_reach(arm, labels, vias)
    q_start: str | np.ndarray | None
    if args.from_joints is None:
        q_start = "demonstration"
    elif args.from_joints.strip().lower() == "none":
        q_start = None
    else:
        n = 6 if model is None else model.n_joints
        q_start = np.array(_floats(args.from_joints, n, "--from-joints"))
        from ..robot.pipeline import _within_limits  # the check plan() makes, here before the fit

        _within_limits(arm, q_start, "--from-joints")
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
            collision = CollisionChecker(arm, collision, tool_length=args.tool_length)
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
        from ..robot.orientation_limits import ToolAxisCone

        limit = ToolAxisCone(args.tool_down_within)
    solver = args.solver or ("kkt" if vias else "closed-form")
    rep = fit(demo, n_nodes=args.nodes, lam=args.lam, mu=args.mu, constraints=vias, solver=solver, **options)
    print(
        f"fit: {rep.iterations} EM iterations ({rep.stop_reason}), {len(vias)} via-points, "
        f"max via-point error {rep.max_constraint_error:.2e} m"
    )
    summary = em_summary(args, rep)
    if summary:
        print(f"fit: {summary}")
    plan = robot.plan_demonstration(
        rep,
        demo,
        model,
        orientation=orientation,
        orientation_limit=limit,
        velocity_scale=args.velocity_scale,
        acceleration_scale=args.acceleration_scale,
        timing=args.timing,
        jerk_limit=args.jerk_limit,
        jerk_scale=args.jerk_scale,
        q_start=q_start,
        retreat=True if args.retreat else None,
        via_points=list(zip(labels, vias)),
        max_node_step=args.max_node_step,
        path_tolerance=args.path_tolerance,
        collision=collision,
    )
    print(plan.summary())
    _make_folders(args)
    with AtomicBatch() as batch:
        save_trajectory(plan.trajectory, batch.path(args.out), **export_options)
        if args.plot:
            save_plan_figure(
                batch.path(args.plot), plan, demo.positions, vias, f"{args.input}: {plan.trajectory.duration:.2f} s"
            )
    print(f"trajectory written to {args.out}")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from ..paper.lasa_figure import make_figure

    shapes = [s.strip() for s in args.shapes.split(",")] if args.shapes is not None else None
    if shapes is not None:
        known = datasets.lasa_shapes()
        bad = [s for s in shapes if s not in known]
        if bad or not shapes:
            import difflib

            close = difflib.get_close_matches(bad[0], known, n=1) if bad else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(
                f"--shapes: unknown LASA shape {bad[0] if bad else ''!r}{hint}; valid shapes: {', '.join(known)}"
            )
        twice = next((s for k, s in enumerate(shapes) if s in shapes[:k]), None)
        if twice is not None:
            raise ValueError(f"--shapes: {twice!r} is listed twice")
    if not args.out.strip():
        raise ValueError("--out: give an output folder")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: exists and is not a folder")
    png = make_figure(args.out, shapes, progress=not args.quiet)
    print(f"figure written to {png}")
    return 0
