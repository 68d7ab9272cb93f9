"""Resolving a task into what a fit needs (``Task.check``): the demonstrations, the constraint objects
with the key each came from, the compiled hard constraints (conflicts named by key), the solver and
the robot. :class:`CheckedTask` is the result; nothing here fits or writes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import (
    TYPE_CHECKING,
    Any,
    Optional,
)

import numpy as np

from .. import datasets
from ..constraints import (
    Box,
    Capsule,
    ConstraintSet,
    HalfSpace,
    KeepOut,
    Sphere,
    Tube,
    ViaPoint,
)
from ..core.demonstration import Demonstration, common_length, interleave
from ..core.initialisation import initial_nodes
from ..core.model import ElasticMap
from ..core.weights import data_weights
from .conflicts import _compile
from .data import _LOAD_ERRORS, _load_demos
from .errors import ConstraintConflict, DataError, MissingFileError, SolverUnsupported, TaskError
from .robot_setup import _build_robot
from .schema import (
    BoxSpec,
    HalfSpaceSpec,
    KeepOutSpec,
    OrientationViaPointSpec,
    PressesSpec,
    ToolAxisWithinSpec,
    TubeSpec,
    ViaPointSpec,
)
from .solver_choice import _choose_solver
from .values import _coeff, _describe, _fmt_coeff, node_slice, show

if TYPE_CHECKING:
    from .task import Task


@dataclass
class CheckedTask:
    """What :meth:`Task.check` established; the robot fields are None without a robot step.

    Attributes
    ----------
    task : Task
        The task checked.
    demos : list of Demonstration
        The selected demonstrations, as loaded.
    reference : Demonstration
        The reference demonstration (``demonstrations.reference``).
    dim : int
        Dimension d of the data.
    n_samples : int
        The common length T the demonstrations are resampled to.
    n_data : int
        The stacked data size M (all demonstrations' samples).
    initial_nodes : (N, d) ndarray
        The initial map (``map.init``) [data units].
    constraints : tuple
        The library constraint objects (:mod:`elmap_cvx.constraints`).
    constraint_keys : tuple of str
        The key of the task entry each constraint came from (``"constraints[i]"``).
    hard_constraints : ConstraintSet
        The compiled hard constraints.
    solver : str
        The M-step solver to use.
    solver_auto : bool
        Whether it was chosen by ``solver.name = "auto"``.
    model : RobotModel or None
        The robot model.
    q_seed : (n_joints,) ndarray or None
        The joint seed of the inverse kinematics [rad].
    orientation : object or None
        The orientation argument of the robot step.
    presses : dict
        Constraint key -> sample indices of the presses found.
    orientation_constraints : tuple
        The ToolAxisWithin and OrientationViaPoint objects of an orientation map
        (``map.orientations = true``).
    orientation_constraint_keys : tuple of str
        Their task keys.
    """

    task: Task
    demos: list
    reference: Demonstration
    dim: int
    n_samples: int
    n_data: int
    initial_nodes: np.ndarray
    constraints: tuple
    constraint_keys: tuple
    hard_constraints: ConstraintSet
    solver: str
    solver_auto: bool
    model: Any = None
    q_seed: Optional[np.ndarray] = None
    orientation: Any = None
    presses: dict = field(default_factory=dict)
    orientation_constraints: tuple = ()
    orientation_constraint_keys: tuple = ()

    def summary(self) -> str:
        """A few lines for ``elmap-cvx check``."""
        t = self.task
        m = t.map
        lines = [
            f"{t.source or t.name}: OK",
            f"  demonstrations: {len(self.demos)} selected ({', '.join(d.name for d in self.demos[:4])}"
            f"{', ...' if len(self.demos) > 4 else ''}), {self.n_samples} samples each, d = {self.dim}, "
            f"M = {self.n_data} data points",
            f"  map: N = {m.n_nodes}, lambda = {_fmt_coeff(m.lam)}, mu = {_fmt_coeff(m.mu)}, init = {m.init}, "
            f"weights = {m.weights}",
            f"       E-step {m.assignment}, stop = {m.stop}"
            + (f" (tol {m.tol:g})" if m.stop == "movement" else "")
            + f", max_iter = {m.max_iter}, acceleration: "
            + (m.acceleration_method if m.accelerate else "off"),
        ]
        if m.orientations:
            lines.append(
                f"  orientations: fitted (length scale {m.length_scale:g} m/rad, lambda_rot = "
                f"{_fmt_coeff(m.lam if m.lam_rot is None else m.lam_rot)}, mu_rot = "
                f"{_fmt_coeff(m.mu if m.mu_rot is None else m.mu_rot)}, E-step {m.estep}), "
                f"{len(self.orientation_constraints)} orientation constraint(s)"
            )
        kinds: dict = {}
        for c in self.constraints:
            label = _describe(c)
            kinds[label] = kinds.get(label, 0) + 1
        lines.append(
            f"  constraints: {len(self.constraints)}"
            + (" (" + ", ".join(f"{k}: {n}" for k, n in kinds.items()) + ")" if kinds else "")
        )
        for key, samples in self.presses.items():
            lines.append(f"    {key}: {len(samples)} presses at samples {list(map(int, samples))}")
        lines.append(f"  solver: {self.solver}" + (" (auto)" if self.solver_auto else ""))
        if t.robot is None:
            lines.append("  robot: none (no robot step)")
        else:
            r = t.robot
            ori = {
                "slerp": f"Slerp of the recorded quaternions ({r.match} matching)",
                "fixed": f"fixed {list(r.quaternion_xyzw or ())}",
                "position-only": "position-only IK",
                "map": "the orientation map's node orientations",
            }[r.orientation]
            assert self.q_seed is not None, "a task with a robot step has a joint seed"
            lines.append(
                f"  robot: {self.model!r}, {ori}, seed {np.round(self.q_seed, 4).tolist()}, "
                f"velocity x{r.velocity_scale:g}, acceleration x{r.acceleration_scale:g}"
            )
        files = ", ".join(t.outputs.files().values()) or "none"
        lines.append(f"  outputs -> {t.output_dir()}: {files}")
        return "\n".join(lines)


def _node_arg(sel, key: str, n_nodes: int):
    """A node selection of the task as the argument of Box/HalfSpace/Tube, checked against N."""
    if sel is None:
        return None
    if isinstance(sel, str):
        s = node_slice(sel)
        if np.arange(n_nodes)[s].size == 0:
            raise TaskError(f"{key}.nodes", f"the slice {show(sel)} selects no node of a map of {n_nodes} nodes")
        return s
    for j, k in enumerate(sel):
        if not -n_nodes <= k < n_nodes:
            raise TaskError(
                f"{key}.nodes[{j}]",
                f"node {k} is out of range for a map of {n_nodes} nodes "
                f"(valid: 0..{n_nodes - 1}, or negative from the end)",
            )
    return list(sel)


def _check_dim(values: tuple, key: str, dim: int, what: str = "coordinates") -> None:
    if len(values) != dim:
        raise TaskError(key, f"has {len(values)} {what} but the data is {dim}-D")


def _resolve_constraints(task: Task, ref: Demonstration, dim: int, Y0: np.ndarray) -> tuple:
    """Library constraint objects, their keys, and the presses found (key -> samples)."""
    N = Y0.shape[0]
    objs: list = []
    keys: list = []
    presses: dict = {}
    pending: list = []  # (slot, key, position, spec) for via-points placed on the nearest free node
    used: set = set()
    for c in task.constraints:
        k = c.key
        if isinstance(c, ViaPointSpec):
            if isinstance(c.position, str):
                pos = ref.positions[0] if c.position == "start" else ref.positions[-1]
            else:
                _check_dim(c.position, f"{k}.position", dim)
                pos = np.array(c.position)
            if c.node is not None:
                if not -N <= c.node < N:
                    raise TaskError(
                        f"{k}.node",
                        f"node {c.node} is out of range for a map of {N} nodes "
                        f"(valid: 0..{N - 1}, or negative from the end)",
                    )
                obj = ViaPoint(pos, node=c.node, radius=c.radius, soft=c.soft, weight=c.weight)
            elif c.phase is not None:
                obj = ViaPoint(pos, phase=c.phase, radius=c.radius, soft=c.soft, weight=c.weight)
            else:
                pending.append((len(objs), k, pos, c))
                objs.append(None)
                keys.append(k)
                continue
            used.add(obj.node_index(N))
            objs.append(obj)
            keys.append(k)
        elif isinstance(c, PressesSpec):
            if c.axis >= dim:
                raise TaskError(f"{k}.axis", f"axis {c.axis} does not exist in {dim}-D data (axes 0..{dim - 1})")
            from ..core.keypoints import press_points

            samples = press_points(ref, prominence=c.prominence, axis=c.axis)
            name = "xyz"[c.axis] if c.axis < 3 else f"coordinate {c.axis}"
            if samples.size == 0:
                span = float(np.ptp(ref.positions[:, c.axis]))
                raise TaskError(
                    k,
                    f"no presses found: no local minimum of {name} in {ref.name!r} stands out by "
                    f"prominence = {c.prominence:g} (its {name} range is {span:.4g})",
                )
            if c.expect is not None and samples.size != c.expect:
                raise TaskError(
                    f"{k}.expect",
                    f"expected {c.expect} presses, found {samples.size} at samples "
                    f"{samples.tolist()} (change prominence or expect)",
                )
            presses[k] = samples
            for j in samples:
                label = f"{k} (press at sample {int(j)})"
                pending.append((len(objs), label, ref.positions[j], c))
                objs.append(None)
                keys.append(label)
        elif isinstance(c, BoxSpec):
            _check_dim(c.lower, f"{k}.lower", dim, "entries")
            _check_dim(c.upper, f"{k}.upper", dim, "entries")
            objs.append(
                Box(np.asarray(c.lower, dtype=float), np.asarray(c.upper, dtype=float), _node_arg(c.nodes, k, N))
            )
            keys.append(k)
        elif isinstance(c, HalfSpaceSpec):
            _check_dim(c.normal, f"{k}.normal", dim, "entries")
            objs.append(HalfSpace(np.asarray(c.normal, dtype=float), c.offset, _node_arg(c.nodes, k, N)))
            keys.append(k)
        elif isinstance(c, TubeSpec):
            if c.reference == "demonstration":
                reference = ref.positions
            else:
                reference = _tube_reference(task, c)
            if reference.shape[1] != dim:
                raise TaskError(f"{k}.reference", f"the reference is {reference.shape[1]}-D but the data is {dim}-D")
            try:
                objs.append(Tube(reference, c.radius, _node_arg(c.nodes, k, N)))
            except ValueError as exc:
                raise DataError(f"{k}.reference", str(exc)) from None
            keys.append(k)
        elif isinstance(c, KeepOutSpec):
            objs.append(_keep_out(c, dim))
            keys.append(k)
        elif isinstance(c, (ToolAxisWithinSpec, OrientationViaPointSpec)):
            continue  # node orientations: resolved by _orientation_constraints
        else:  # pragma: no cover - parse_task only makes the types above
            raise TaskError(k, f"unknown constraint {c!r}")
    for slot, label, pos, c in pending:
        order = np.argsort(np.linalg.norm(Y0 - pos, axis=1), kind="stable")
        node = next((int(i) for i in order if int(i) not in used), None)
        if node is None:
            raise TaskError(c.key, f"more via-points than the {N} nodes of the map")
        used.add(node)
        objs[slot] = ViaPoint(pos, node=node, radius=c.radius, soft=c.soft, weight=c.weight)
    return tuple(objs), tuple(keys), presses


def _keep_out(c: KeepOutSpec, dim: int) -> KeepOut:
    """The KeepOut object of a ``type = "keep-out"`` entry, its vectors checked against the data's d."""
    names = {"sphere": ("centre",), "capsule": ("a", "b"), "box": ("lower", "upper")}[c.shape]
    for n in names:
        _check_dim(getattr(c, n), f"{c.key}.{n}", dim, "entries")
    vec = {n: np.asarray(getattr(c, n), dtype=float) for n in names}  # the schema filled these for the shape
    region: Sphere | Capsule | Box
    if c.shape == "sphere":
        assert c.radius is not None, "the schema requires a sphere's radius"
        region = Sphere(vec["centre"], c.radius)
    elif c.shape == "capsule":
        assert c.radius is not None, "the schema requires a capsule's radius"
        region = Capsule(vec["a"], vec["b"], c.radius)
    else:
        region = Box(vec["lower"], vec["upper"])
    return KeepOut(region, c.margin)


def _tube_reference(task: Task, c: TubeSpec) -> np.ndarray:
    p = Path(c.reference)
    key = f"{c.key}.reference"
    if not p.exists():
        raise MissingFileError(key, f"no such file: {p}")
    try:
        demos = datasets.load(p)
    except FileNotFoundError as exc:
        raise MissingFileError(key, str(exc)) from None
    except _LOAD_ERRORS as exc:
        raise DataError(key, str(exc)) from None
    if c.reference_demo >= len(demos):
        raise TaskError(
            f"{c.key}.reference_demo",
            f"index {c.reference_demo} is out of range: {p} holds {len(demos)} demonstration(s)",
        )
    return np.asarray(demos[c.reference_demo].positions, dtype=float)


def _orientation_constraints(task: Task, demos: list, dim: int, objs, keys, presses: dict, N: int) -> tuple:
    """The ToolAxisWithin / OrientationViaPoint objects and their keys; the data must carry orientations."""
    from ..core.orientation_map import OrientationViaPoint, ToolAxisWithin, geodesic_angles

    if not task.map.orientations:
        return (), ()
    if dim != 3:
        raise TaskError("map.orientations", f"an orientation map needs 3-D positions [m], the data is {dim}-D")
    for d in demos:
        if "quaternion_xyzw" not in d.extras:
            raise TaskError(
                "map.orientations",
                f"demonstration {d.name!r} has no recorded orientations "
                f"(extras['quaternion_xyzw']; UR5e .h5 files have them)",
            )
    press_nodes = sorted(
        o.node_index(N) for o, k in zip(objs, keys) if any(k.startswith(f"{p} (press") for p in presses)
    )
    out: list = []
    out_keys: list = []
    for c in task.constraints:
        k = c.key
        try:
            if isinstance(c, OrientationViaPointSpec):
                if not -N <= c.node < N:
                    raise TaskError(
                        f"{k}.node",
                        f"node {c.node} is out of range for a map of {N} nodes "
                        f"(valid: 0..{N - 1}, or negative from the end)",
                    )
                out.append(OrientationViaPoint(np.asarray(c.quaternion_xyzw, dtype=float), node=c.node))
            elif isinstance(c, ToolAxisWithinSpec):
                nodes = None
                if c.at == "presses":
                    if not press_nodes:
                        raise TaskError(f"{k}.at", '"presses" needs a presses constraint')
                    nodes = tuple(press_nodes)
                elif isinstance(c.at, tuple):
                    _node_arg(c.at, f"{k}.at", N)
                    nodes = c.at
                out.append(ToolAxisWithin(c.max_angle, tuple(c.direction), tuple(c.tool_axis), nodes=nodes))
            else:
                continue
        except TaskError as exc:
            raise TaskError(exc.key.replace(".at.nodes", ".at"), exc.problem) from None
        except ValueError as exc:
            raise TaskError(k, str(exc)) from None
        out_keys.append(k)
    # cheap conflicts: two orientation via-points on one node, a pinned orientation outside a cone on its node
    pinned: dict = {}
    for o, k in zip(out, out_keys):
        if isinstance(o, OrientationViaPoint):
            n = o.node_index(N)
            if n in pinned and geodesic_angles(pinned[n][0].rotation[None], o.rotation[None])[0] > 1e-12:
                raise ConstraintConflict(
                    k, f"conflicts with {pinned[n][1]}: both fix node {n}, to different orientations"
                )
            pinned[n] = (o, k)
    for o, k in zip(out, out_keys):
        if isinstance(o, ToolAxisWithin):
            for n in sorted(set(o.node_indices(N).tolist()) & set(pinned)):
                phi = float(np.degrees(o.angles(pinned[n][0].rotation)[0]))
                if phi > o.max_angle + 1e-10:
                    raise ConstraintConflict(
                        k,
                        f"conflicts with {pinned[n][1]}: it fixes node {n} with the tool "
                        f"axis {phi:.3f} deg from the direction, beyond max_angle = "
                        f"{o.max_angle:g}",
                    )
    return tuple(out), tuple(out_keys)


def _check_orientation_solver(solver: Optional[str], ori_objs: tuple, ori_keys: tuple, emap: ElasticMap) -> None:
    """The orientation chart M-steps need a solver of pins (orientation via-points), boxes and oblique
    half-spaces (tool-axis cones, by SCP): the named one (``solver``), or with None ("auto") any."""
    from .. import solvers as solver_registry
    from ..constraints import compile_constraints
    from ..core.orientation_map import OrientationViaPoint

    N = emap.n_nodes
    probe: list = []
    for o, k in zip(ori_objs, ori_keys):
        probe += (
            [ViaPoint(np.zeros(3), node=0)]
            if isinstance(o, OrientationViaPoint)
            else [Box(-np.ones(3), np.ones(3), nodes=[1]), HalfSpace(np.ones(3), 1.0, nodes=[1])]
        )
        try:
            able = solver_registry.candidates(
                solver_registry.MStepProblem(emap.stiffness_band(), 3, compile_constraints(probe, N, 3), {})
            )
        except solver_registry.UnsupportedConstraint:
            able = []
        if solver is None and not able:
            raise SolverUnsupported(
                k,
                "no installed M-step solver can solve its orientation M-steps (pins, boxes "
                "and oblique half-spaces; e.g. osqp, piqp)",
            )
        if solver is not None and solver not in able:
            raise SolverUnsupported(
                "solver.name",
                f"solver {solver!r} cannot solve the orientation M-steps of "
                f"{k} (pins, boxes and oblique half-spaces); installed solvers "
                f"that can: {', '.join(able) or 'none'} [{k}]",
            )


def _check(task: Task) -> CheckedTask:
    demos, _ = _load_demos(task)
    ref = demos[task.demonstrations.reference]
    common = common_length(demos)
    dim = common[0].dim
    positions = [d.positions for d in common]
    G = interleave(positions)
    M, N = G.shape[0], task.map.n_nodes
    if N > M:
        raise TaskError("map.n_nodes", f"{N} nodes exceed the number of data points M = {M}")
    if task.map.assignment == "monotone-onto" and common[0].n_samples < N:
        raise TaskError(
            "map.assignment",
            f'"monotone-onto" gives every node points of every demonstration: it needs at least as many samples '
            f"per demonstration ({common[0].n_samples}) as nodes (map.n_nodes = {N})",
        )
    try:
        data_weights(task.map.weights, positions)
    except ValueError as exc:
        raise TaskError("map.weights", str(exc)) from None
    try:
        Y0 = np.asarray(initial_nodes(task.map.init, G, N), dtype=float)
    except ValueError as exc:
        raise TaskError("map.init", str(exc)) from None
    try:
        emap = ElasticMap.create(N, _coeff(task.map.lam), _coeff(task.map.mu), task.map.bending)
    except ValueError as exc:
        raise TaskError("map", str(exc)) from None
    objs, keys, presses = _resolve_constraints(task, ref, dim, Y0)
    hard = _compile(objs, keys, N, dim)
    solver, auto = _choose_solver(task, objs, keys, hard, emap.stiffness_band(), dim)
    if hard.keep_outs:  # the M-steps get oblique tangent half-spaces: a solver that takes them
        from ..core.keepout import linearised_solvers
        from ..solvers.base import MStepProblem

        able = linearised_solvers(MStepProblem(emap.stiffness_band(), dim, hard))
        if auto:
            solver = able[0]
        elif solver not in able:
            raise SolverUnsupported(
                "solver.name",
                f"solver {solver!r} cannot enforce the tangent half-spaces of "
                "keep-out constraints; installed solvers that can: " + ", ".join(able),
            )
    model = q_seed = orientation = None
    if task.robot is not None:
        model, q_seed, orientation = _build_robot(task, ref, dim, objs, keys)
    ori_objs, ori_keys = _orientation_constraints(task, demos, dim, objs, keys, presses, N)
    if ori_objs:
        _check_orientation_solver(None if auto else solver, ori_objs, ori_keys, emap)
    return CheckedTask(
        task,
        demos,
        ref,
        dim,
        common[0].n_samples,
        M,
        Y0,
        objs,
        keys,
        hard,
        solver,
        auto,
        model,
        q_seed,
        orientation,
        presses,
        ori_objs,
        ori_keys,
    )
