"""Running a checked task (``Task.run``): fit, robot step, metrics, then every output rendered in memory
and written as one atomic batch (:mod:`elmap_cvx.tasks.atomic`), so a failure leaves the folder as it was.
"""

from __future__ import annotations

import io
import json
import math
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import (
    TYPE_CHECKING,
    Any,
    Callable,
    Iterator,
)

import numpy as np

from .. import metrics as em_metrics
from .. import solvers as solver_registry
from ..constraints import InfeasibleConstraints, KeepOut, ViaPoint, compile_constraints
from ..core.em import Reproduction, fit
from .atomic import AtomicBatch
from .errors import (
    ConstraintConflict,
    FitError,
    KeepOutCollision,
    RobotError,
    TaskError,
    UnreachableError,
)
from .summary import _summary_figure
from .values import _coeff, _describe

if TYPE_CHECKING:
    from .resolve import CheckedTask
    from .task import Task


@dataclass
class TaskResult:
    """The outcome of :meth:`Task.run`.

    Attributes
    ----------
    task : Task
        The task run.
    checked : CheckedTask
        What :meth:`Task.check` established.
    reproduction : Reproduction or OrientationReproduction
        The fitted map (an :class:`~elmap_cvx.core.orientation_map.OrientationReproduction` with
        ``map.orientations = true``, node orientations in ``reproduction.rotations``).
    plan : object or None
        The robot plan (None without a robot step).
    out_dir : Path
        The output folder.
    files : dict
        The files written: output name -> path.
    metrics : dict
        The key numbers, also written as the JSON report.
    """

    task: Task
    checked: CheckedTask
    reproduction: Any  # Reproduction or OrientationReproduction
    plan: Any
    out_dir: Path
    files: dict
    metrics: dict

    @property
    def nodes(self) -> np.ndarray:
        """The fitted nodes (N, d) [data units]."""
        return self.reproduction.nodes


def _fit(task: Task, checked: CheckedTask) -> Any:
    """The elastic map (:func:`elmap_cvx.fit`), or with ``map.orientations = true`` the orientation map
    (:func:`elmap_cvx.fit_orientation_map`: positions and node orientations)."""
    m = task.map
    if m.orientations:
        return _fit_orientations(task, checked)
    with _fit_errors(checked):
        return fit(
            checked.demos,
            **_map_arguments(task, checked),
            solver=checked.solver,
            bending=m.bending,
            stop=m.stop,
            tol=m.tol,
            solver_options=dict(task.solver.options),
            assignment=m.assignment,
            accelerate=m.accelerate,
            acceleration_options={"method": m.acceleration_method} if m.accelerate else None,
        )


def _fit_orientations(task: Task, checked: CheckedTask):
    from ..core.orientation_map import OrientationMapError, fit_orientation_map

    m = task.map
    with _fit_errors(checked):
        try:
            return fit_orientation_map(
                checked.demos,
                **_map_arguments(task, checked),
                orientation_constraints=checked.orientation_constraints,
                length_scale=m.length_scale,
                lam_rot=None if m.lam_rot is None else _coeff(m.lam_rot),
                mu_rot=None if m.mu_rot is None else _coeff(m.mu_rot),
                estep=m.estep,
                solver="auto" if checked.solver_auto else checked.solver,  # auto: per problem (positions, chart)
            )
        except OrientationMapError as exc:
            raise FitError("map.orientations", f"the orientation map failed its own check: {exc}") from None


def _map_arguments(task: Task, checked: CheckedTask) -> dict:
    """The keyword arguments of ``[map]`` that fit and fit_orientation_map share (the map, its start, the
    data weights, the position constraints, the iteration cap)."""
    m = task.map
    return dict(
        n_nodes=m.n_nodes,
        lam=_coeff(m.lam),
        mu=_coeff(m.mu),
        init=m.init,
        weights=m.weights,
        constraints=checked.constraints,
        max_iter=m.max_iter,
    )


@contextmanager
def _fit_errors(checked: CheckedTask) -> Iterator[None]:
    """The fit's errors as task errors: infeasible hard constraints (ConstraintConflict), a failed M-step
    (FitError, key solver.name), any other ValueError (TaskError, key map); task errors pass unchanged."""
    try:
        yield
    except TaskError:
        raise
    except InfeasibleConstraints as exc:
        raise ConstraintConflict(
            "constraints", f"solver {checked.solver!r} found the hard constraints infeasible: {exc}"
        ) from None
    except solver_registry.SolverError as exc:
        raise FitError("solver.name", f"the M-step failed: {exc}") from None
    except ValueError as exc:
        raise TaskError("map", str(exc)) from None


def _fit_numbers(checked: CheckedTask, rep) -> dict:
    """Energy terms, the largest hard-constraint violation and via-point residual, for either kind of map."""
    if isinstance(rep, Reproduction):
        return {
            "energy_terms": {
                "approximation": rep.energy.approximation,
                "stretching": rep.energy.stretching,
                "bending": rep.energy.bending,
            },
            "max_constraint_violation": rep.max_constraint_violation,
            "max_via_point_residual": rep.max_constraint_error,
        }
    res = np.asarray(rep.constraint_residuals, dtype=float)
    return {
        "energy_terms": dict(rep.energy),
        "max_constraint_violation": checked.hard_constraints.violation(rep.nodes),
        "max_via_point_residual": float(res.max()) if res.size else 0.0,
    }


def _orientation_rows(checked: CheckedTask, rep) -> list:
    """Per orientation constraint: its nodes and the achieved angle [deg] (the fit raises if one fails)."""
    from ..core.orientation_map import OrientationViaPoint, geodesic_angles

    rows, cones = [], iter(rep.cone_angles)
    for obj, key in zip(checked.orientation_constraints, checked.orientation_constraint_keys):
        if isinstance(obj, OrientationViaPoint):
            k = obj.node_index(rep.n_nodes)
            err = float(np.degrees(geodesic_angles(rep.rotations[k][None], obj.rotation[None])[0]))
            rows.append({"key": key, "type": "orientation via-point", "node": k, "angle_error_deg": err})
        else:
            ang = next(cones)
            rows.append(
                {
                    "key": key,
                    "type": "tool axis within",
                    "nodes": obj.node_indices(rep.n_nodes).tolist(),
                    "max_angle": obj.max_angle,
                    "achieved_max_angle_deg": float(np.max(ang)),
                }
            )
    return rows


def _plan(task: Task, checked: CheckedTask, rep: Reproduction):
    from .. import robot as robot_pkg
    from ..robot.collision import CollisionChecker, CollisionError, Environment, ObstacleBox
    from ..robot.orientation_limits import ToolAxisCone

    spec = task.robot
    if spec is None:
        raise TaskError("robot", "the task has no [robot] table")
    ref = checked.reference
    if spec.from_joints == "none":
        q_start = None
    elif spec.from_joints == "demonstration":
        q_start = np.asarray(ref.extras["joint_positions"][0], dtype=float) if "joint_positions" in ref.extras else None
    else:
        q_start = np.array(spec.from_joints, dtype=float)
        if q_start.shape != (checked.model.n_joints,):
            raise TaskError(
                "robot.from_joints", f"has {q_start.size} entries but the model has {checked.model.n_joints} joints"
            )
    collision: CollisionChecker | None = None
    auto = spec.collision_check is None
    # robot.keep_out_links: the task's keep-out regions are also obstacles for the links ("keep-out[i]")
    region_keys = [k for obj, k in zip(checked.constraints, checked.constraint_keys) if isinstance(obj, KeepOut)]
    regions = tuple(obj for obj in checked.constraints if isinstance(obj, KeepOut)) if spec.keep_out_links else ()
    if auto and not isinstance(checked.model, robot_pkg.UR5e) and "<collision" not in checked.model.urdf:
        if spec.keep_out_links:
            raise TaskError("robot.keep_out_links", "the URDF has no <collision> geometry to check the links with")
        # a URDF without collision geometry: nothing to check unless asked for (then it is an error)
    elif spec.collision_check is not False:
        try:
            boxes = tuple(ObstacleBox(lo, hi, name) for lo, hi, name in spec.obstacles)
            env = Environment(spec.table_z, boxes, regions)
            collision = CollisionChecker(checked.model, env, tool_length=spec.tool_length)
        except ValueError as exc:
            raise TaskError("robot.collision_check", str(exc)) from None
    vias = [
        (k, obj)
        for obj, k in zip(checked.constraints, checked.constraint_keys)
        if isinstance(obj, ViaPoint) and not obj.soft
    ]
    jerk = np.asarray(spec.jerk_limit, dtype=np.float64) if isinstance(spec.jerk_limit, tuple) else spec.jerk_limit
    try:
        return robot_pkg.plan_demonstration(
            rep,
            ref,
            checked.model,
            orientation=checked.orientation,
            q_seed=checked.q_seed,
            velocity_scale=spec.velocity_scale,
            acceleration_scale=spec.acceleration_scale,
            check=spec.check,
            timing=spec.timing,
            jerk_limit=jerk,
            jerk_scale=spec.jerk_scale,
            q_start=q_start,
            retreat=True if spec.retreat else None,
            via_points=vias,
            max_node_step=spec.max_node_step,
            path_tolerance=spec.path_tolerance,
            collision=collision,
            orientation_limit=None if spec.tool_down_within is None else ToolAxisCone(spec.tool_down_within),
        )
    except robot_pkg.UnreachablePoseError as exc:
        key = "robot"
        via = getattr(exc, "via_point", None)
        if via is not None and via.label:
            key = via.label
        else:
            for obj, k in zip(checked.constraints, checked.constraint_keys):
                if isinstance(obj, ViaPoint) and not obj.soft and obj.node_index(rep.n_nodes) == exc.node:
                    key = k
                    break
        raise UnreachableError(key, f"IK: {exc}", exc.node) from None
    except CollisionError as exc:
        hit = [b for b in exc.bodies if b.startswith("keep-out[")]
        if hit:  # the n-th region of the environment is the n-th keep-out constraint
            key = region_keys[int(hit[0][len("keep-out[") : -1])]
            raise KeepOutCollision(
                key,
                f"{str(exc).replace(hit[0], f'the keep-out region {key}')} (robot.keep_out_links = true: "
                "the region is an obstacle for the arm's links, not only for the tool point)",
            ) from None
        key = exc.via_point.label if exc.via_point is not None and exc.via_point.label else "robot"
        raise RobotError(key, str(exc)) from None
    except (robot_pkg.IKError, robot_pkg.TimeParameterizationError, robot_pkg.TrajectoryCheckError, ValueError) as exc:
        raise RobotError("robot", str(exc)) from None


def _constraint_rows(checked: CheckedTask, Y: np.ndarray) -> list:
    N, d = Y.shape
    rows = []
    for obj, key in zip(checked.constraints, checked.constraint_keys):
        row: dict = {"key": key, "type": _describe(obj)}
        if isinstance(obj, ViaPoint):
            k = obj.node_index(N)
            row.update(
                node=k,
                position=obj.position.tolist(),
                radius=obj.radius,
                residual=float(np.linalg.norm(Y[k] - obj.position)),
            )
        if isinstance(obj, ViaPoint) and obj.soft:
            row["violation"] = None
        else:
            row["violation"] = compile_constraints([obj], N, d).violation(Y)
        rows.append(row)
    return rows


def _finite(x: Any) -> Any:
    """JSON-safe numbers (NaN and inf become None)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    return x


def _metrics(task: Task, checked: CheckedTask, rep: Reproduction, plan, files: dict) -> dict:
    Y = rep.nodes
    m = task.map
    out = {
        "task": task.name,
        "description": task.spec.description,
        "demonstrations": [d.name for d in checked.demos],
        "samples_per_demonstration": checked.n_samples,
        "dim": checked.dim,
        "data_points": checked.n_data,
        "map": {
            "n_nodes": m.n_nodes,
            "lam": m.lam,
            "mu": m.mu,
            "init": m.init,
            "weights": m.weights,
            "bending": m.bending,
            "assignment": m.assignment,
            "stop": m.stop,
            "tol": m.tol,
            "max_iter": m.max_iter,
            "accelerate": m.accelerate,
            "acceleration_method": m.acceleration_method if m.accelerate else None,
        },
        "solver": checked.solver,
        "iterations": rep.iterations,
        # counts of the accelerated EM (Reproduction.acceleration: proposed, accepted, ..., e_steps)
        "acceleration": dict(rep.acceleration) if m.accelerate else None,
        "stop_reason": rep.stop_reason,
        "converged": rep.converged,
        "energy_initial": float(rep.energies[0]),
        "energy_final": float(rep.energies[-1]),
        **_fit_numbers(checked, rep),
        "constraints": _constraint_rows(checked, Y),
        "presses": {k: [int(s) for s in v] for k, v in checked.presses.items()},
        "frechet_to_reference": em_metrics.frechet(checked.reference.positions, Y),
        "path_length": em_metrics.path_length(Y),
        "reference_path_length": em_metrics.path_length(checked.reference.positions),
        "robot": None,
        "files": sorted(files),
    }
    if m.orientations:
        out["orientation_map"] = {
            "length_scale": m.length_scale,
            "lam_rot": m.lam if m.lam_rot is None else m.lam_rot,
            "mu_rot": m.mu if m.mu_rot is None else m.mu_rot,
            "estep": m.estep,
            "orientation_constraints": _orientation_rows(checked, rep),
        }
    if plan is not None:
        traj, rpt = plan.trajectory, plan.report
        out["robot"] = {
            "model": repr(checked.model),
            "orientation": task.robot.orientation if task.robot is not None else None,
            "duration": traj.duration,
            "samples": traj.n_samples,
            "sample_rate": 1.0 / traj.sample_period,
            "ik_max_position_error": plan.ik.max_position_error,
            "max_joint_step": plan.max_joint_step,
            "velocity_ratio": None if rpt is None else rpt.velocity_ratio,
            "acceleration_ratio": None if rpt is None else rpt.acceleration_ratio,
            "node_position_error": None if rpt is None else rpt.node_position_error,
            "node_orientation_error": None if rpt is None else rpt.node_orientation_error,
            "path_deviation": None if rpt is None else rpt.path_deviation,
            "checks": None if rpt is None else ("passed" if rpt.ok else list(rpt.failures)),
            "timing": plan.timing,
            "toppra_duration": plan.toppra_duration,
            "path_duration": plan.path_duration,
            "approach_duration": plan.approach_duration,
            "retreat_duration": plan.retreat_duration,
            "jerk_ratio": None if rpt is None else rpt.fd_jerk_ratio,
            "min_singular_value": None if plan.singular_values is None else float(plan.singular_values.min()),
            "collision_clearance": None if plan.collisions is None else plan.collisions.min_distance,
            "closest_bodies": None if plan.collisions is None else list(plan.collisions.closest_pair),
        }
    return _finite(out)


def _figure_bytes(draw: Callable[[Any], None], suffix: str, key: str) -> bytes:
    """Run a drawing function that saves to a file object; return the bytes (format from suffix).
    A drawing that fails is a TaskError naming the output."""
    import matplotlib

    buf = io.BytesIO()
    try:
        with matplotlib.rc_context({"savefig.format": suffix.lstrip(".").lower()}):
            draw(buf)
    except Exception as exc:  # noqa: BLE001 - any plotting failure, reported with the output's key
        raise TaskError(
            key, f"the figure could not be drawn ({type(exc).__name__}: {exc}); set {key} = false to skip it"
        ) from exc
    return buf.getvalue()


def _nodes_bytes(nodes: np.ndarray, suffix: str) -> bytes:
    buf = io.BytesIO()
    if suffix.lower() == ".npy":
        np.save(buf, nodes)
        return buf.getvalue()
    d = nodes.shape[1]
    header = ",".join("xyz"[k] if d <= 3 else f"x{k}" for k in range(d))
    text = io.StringIO()
    np.savetxt(text, nodes, delimiter=",", header=header, comments="", fmt="%.17g")
    return text.getvalue().encode()


def _check_targets(out: Path, names: dict) -> None:
    """Before fitting: no output leaves the output folder through a symlink, none is a folder."""
    from .outputs import inside_folder

    for name, fname in names.items():
        key = f"outputs.{name}"
        try:
            inside_folder(out, fname, key)
        except ValueError as exc:
            raise TaskError(key, str(exc).split(": ", 1)[1]) from None
        if (out / fname).is_dir():
            raise TaskError(key, f"{out / fname} is a folder, not a file")


def _run(task: Task, out_dir) -> TaskResult:
    checked = task.check()
    out = task.output_dir(out_dir)
    if out.exists() and not out.is_dir():
        raise TaskError("outputs.dir", f"{out} exists and is not a folder")
    _check_targets(out, task.outputs.files())
    rep = _fit(task, checked)
    plan = _plan(task, checked, rep) if task.robot is not None else None
    names = task.outputs.files()
    metrics = _metrics(task, checked, rep, plan, names)
    # render everything in memory first: nothing touches the output folder until all of it worked
    blobs: dict = {}
    via = [c for c in checked.constraints if isinstance(c, ViaPoint)]
    title = f"{task.name}: N = {rep.n_nodes}, {rep.iterations} EM iterations ({rep.stop_reason})"
    for name, fname in names.items():
        suffix = Path(fname).suffix
        if name == "nodes":
            blobs[name] = _nodes_bytes(rep.nodes, suffix)
        elif name == "report":
            blobs[name] = (json.dumps(metrics, indent=2) + "\n").encode()
        elif name == "figure":
            from ..plotting import save_reproduction

            blobs[name] = _figure_bytes(
                lambda f: save_reproduction(f, checked.demos, rep.nodes, via, title), suffix, "outputs.figure"
            )
        elif name == "summary":
            blobs[name] = _figure_bytes(
                lambda f: _summary_figure(f, task, checked, rep, plan, metrics), suffix, "outputs.summary"
            )
        elif name == "robot_figure":
            from ..robot.plotting import save_plan_figure

            if plan is None:
                raise TaskError("outputs.robot_figure", "needs the robot step: add a [robot] table")
            robot_plan = plan

            rtitle = f"{task.name}: IK + TOPP-RA, {plan.trajectory.duration:.2f} s"
            blobs[name] = _figure_bytes(
                lambda f: save_plan_figure(f, robot_plan, checked.reference.positions, via, rtitle),
                suffix,
                "outputs.robot_figure",
            )
    try:
        out.mkdir(parents=True, exist_ok=True)
        files = {}
        with AtomicBatch() as batch:
            for name, fname in names.items():
                target = out / fname
                target.parent.mkdir(parents=True, exist_ok=True)
                if name == "trajectory":
                    if plan is None:
                        raise TaskError("outputs.trajectory", "needs the robot step: add a [robot] table")
                    plan.trajectory.save(batch.path(target))
                else:
                    batch.write(target, blobs[name])
                files[name] = target
    except OSError as exc:
        raise TaskError("outputs.dir", f"cannot write the outputs to {out}: {exc}") from None
    return TaskResult(task, checked, rep, plan, out, files, metrics)
