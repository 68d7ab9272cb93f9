"""The summary figure of a task run: task space with the constraints drawn, energy trace, and the joint
trajectory against its limits when there is a robot step.
"""

from __future__ import annotations

from typing import (
    TYPE_CHECKING,
    Any,
)

import numpy as np

from ..constraints import Box, HalfSpace, Tube, ViaPoint
from ..core.em import Reproduction
from .values import _fmt_coeff

if TYPE_CHECKING:
    from .resolve import CheckedTask
    from .schema import MapSpec
    from .task import Task


def _bounds(demos, nodes) -> tuple:
    pts = np.vstack([d.positions for d in demos] + [nodes])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * np.maximum(hi - lo, 1e-9)
    return lo - pad, hi + pad


def _draw_box(ax, box: Box, lo, hi, three_d: bool) -> None:
    a = np.where(np.isfinite(box.lower), box.lower, lo[: box.dim])
    b = np.where(np.isfinite(box.upper), box.upper, hi[: box.dim])
    style = dict(color="tab:blue", lw=0.9, alpha=0.8)
    if not three_d:
        xs = [a[0], b[0], b[0], a[0], a[0]]
        ys = [a[1], a[1], b[1], b[1], a[1]]
        ax.plot(xs, ys, **style)
        return
    corners = np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(corners[i] != corners[j]) == 1:
                ax.plot(*corners[[i, j]].T, **style)


def _draw_halfspace(ax, h: HalfSpace, lo, hi, three_d: bool) -> None:
    n, c = h.normal, h.offset
    style = dict(color="tab:green", alpha=0.25)
    if not three_d:
        k = int(np.argmax(np.abs(n[:2])))
        o = 1 - k
        t = np.linspace(lo[o], hi[o], 2)
        v = (c - n[o] * t) / n[k]
        pts = np.zeros((2, 2))
        pts[:, o], pts[:, k] = t, v
        ax.plot(*pts.T, color="tab:green", lw=1.2, ls="--")
        return
    k = int(np.argmax(np.abs(n[:3])))
    rest = [i for i in range(3) if i != k]
    u, v = np.meshgrid(np.linspace(lo[rest[0]], hi[rest[0]], 2), np.linspace(lo[rest[1]], hi[rest[1]], 2))
    w = (c - n[rest[0]] * u - n[rest[1]] * v) / n[k]
    grid: list[Any] = [None] * 3
    grid[rest[0]], grid[rest[1]], grid[k] = u, v, w
    ax.plot_surface(*grid, **style)


def _summary_figure(fobj, task: Task, checked: CheckedTask, rep: Reproduction, plan, metrics: dict) -> None:
    from matplotlib.figure import Figure

    dim = checked.dim
    three_d = dim >= 3
    fig = Figure(figsize=(11.69, 8.27))
    ax = fig.add_subplot(2, 2, 1, projection="3d" if three_d else None)
    if dim == 1:
        _task_space_1d(ax, checked, rep)
    else:
        _task_space(ax, checked, rep, plan)
    _other_panels(fig, task, checked, rep, plan, metrics)
    title = task.name + (f": {task.spec.description}" if task.spec.description else "")
    fig.suptitle(title if len(title) <= 120 else title[:117] + "...", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(fobj, dpi=100)


def _task_space_1d(ax, checked: CheckedTask, rep: Reproduction) -> None:
    """1-D data: the coordinate against normalised time (demonstrations) and node index / (N - 1) (map)."""
    N = rep.n_nodes
    for i, d in enumerate(checked.demos):
        ax.plot(d.phase(), d.positions[:, 0], color="0.6", lw=0.9, label="demonstrations" if i == 0 else None)
    u = np.linspace(0.0, 1.0, N)
    ax.plot(u, rep.nodes[:, 0], color="tab:red", lw=1.6, marker=".", ms=2.5, label="elastic map")
    for c in checked.constraints:
        if isinstance(c, ViaPoint):
            ax.scatter(
                [c.node_index(N) / (N - 1)],
                c.position[:1],
                s=22,
                zorder=5,
                facecolor="white" if c.soft else "black",
                edgecolor="black",
            )
        elif isinstance(c, Box):
            for v in (c.lower[0], c.upper[0]):
                if np.isfinite(v):
                    ax.axhline(v, color="tab:blue", lw=0.9)
        elif isinstance(c, HalfSpace):
            ax.axhline(c.offset / c.normal[0], color="tab:green", lw=1.2, ls="--")
    ax.set_xlabel("phase (demonstrations) / node index / (N - 1) (map)")
    ax.set_ylabel("x")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("task space", fontsize=9)
    ax.tick_params(labelsize=7)


def _task_space(ax, checked: CheckedTask, rep: Reproduction, plan) -> None:
    dim = checked.dim
    three_d = dim >= 3
    cols = 3 if three_d else 2
    for i, d in enumerate(checked.demos):
        ax.plot(*d.positions[:, :cols].T, color="0.6", lw=0.9, label="demonstrations" if i == 0 else None)
    initial = getattr(rep, "initial_nodes", checked.initial_nodes)  # an orientation map keeps none
    ax.plot(*initial[:, :cols].T, color="tab:orange", lw=0.8, ls=":", label="initial map")
    ax.plot(*rep.nodes[:, :cols].T, color="tab:red", lw=1.6, marker=".", ms=2.5, label="elastic map")
    lo, hi = _bounds(checked.demos, rep.nodes)
    hard = [c.position[:cols] for c in checked.constraints if isinstance(c, ViaPoint) and not c.soft]
    soft = [c.position[:cols] for c in checked.constraints if isinstance(c, ViaPoint) and c.soft]
    if hard:
        ax.scatter(*np.array(hard).T, color="black", s=22, zorder=5, label="hard via-points")
    if soft:
        ax.scatter(*np.array(soft).T, facecolor="white", edgecolor="black", s=22, zorder=5, label="soft via-points")
    for c in checked.constraints:
        if isinstance(c, Box) and dim in (2, 3):
            _draw_box(ax, c, lo, hi, three_d)
        elif isinstance(c, HalfSpace) and dim in (2, 3):
            _draw_halfspace(ax, c, lo, hi, three_d)
        elif isinstance(c, Tube):
            ax.plot(*c.centres(rep.n_nodes)[:, :cols].T, color="tab:purple", ls="--", lw=0.8)
    if plan is not None:
        p, _ = checked.model.fk_batch(plan.trajectory.q[:: max(1, plan.trajectory.n_samples // 400)])
        ax.plot(*p.T, color="tab:blue", lw=0.8, alpha=0.7, label="tool path (FK)")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    if three_d:
        ax.set_zlim(lo[2], hi[2])
        span = hi[:3] - lo[:3]
        ax.set_box_aspect(tuple(np.maximum(span, 0.3 * span.max())))
        from matplotlib.ticker import MaxNLocator

        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    else:
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("task space", fontsize=9)
    ax.tick_params(labelsize=7)


def _other_panels(fig, task: Task, checked: CheckedTask, rep: Reproduction, plan, metrics: dict) -> None:
    ax2 = fig.add_subplot(2, 2, 2)
    E = rep.energies
    ax2.plot(np.arange(E.size), E, color="tab:red", marker=".", ms=3)
    if np.all(E > 0):
        ax2.set_yscale("log")
    ax2.set_xlabel("EM iteration (M-steps)")
    ax2.set_ylabel("total energy")
    ax2.set_title(f"energy: {E[0]:.4g} -> {E[-1]:.4g} ({rep.stop_reason})", fontsize=9)
    ax2.grid(alpha=0.3)
    ax2.tick_params(labelsize=7)

    ax3 = fig.add_subplot(2, 2, 3)
    if plan is not None:
        traj = plan.trajectory
        vmax = traj.velocity_limit if traj.velocity_limit is not None else checked.model.limits.velocity
        amax = traj.acceleration_limit if traj.acceleration_limit is not None else checked.model.limits.acceleration
        names = traj.joint_names or tuple(f"q{j}" for j in range(traj.n_joints))
        for j in range(traj.n_joints):
            ax3.plot(traj.t, np.abs(traj.qd[:, j]) / vmax[j], lw=1.0, label=names[j])
        ax3.plot(
            traj.t, (np.abs(traj.qdd) / amax).max(axis=1), lw=0.5, color="black", alpha=0.45, label="max |qdd| / limit"
        )
        ax3.axhline(1.0, color="black", lw=0.8, ls="--")
        ax3.set_xlabel("t [s]")
        ax3.set_ylabel("|qd| / velocity limit")
        ax3.set_title(f"joint trajectory: {traj.duration:.2f} s at {1 / traj.sample_period:.0f} Hz", fontsize=9)
        ax3.legend(fontsize=6, ncol=3, loc="upper right")
    else:
        from scipy.spatial import cKDTree

        dist, _ = cKDTree(np.vstack([d.positions for d in checked.demos])).query(rep.nodes)
        ax3.plot(np.arange(rep.n_nodes), dist, color="tab:red", lw=1.0)
        for c in checked.constraints:
            if isinstance(c, ViaPoint):
                ax3.axvline(c.node_index(rep.n_nodes), color="black", lw=0.6, ls="--" if c.soft else "-")
        ax3.set_xlabel("node")
        ax3.set_ylabel("distance to the nearest demonstration sample")
        ax3.set_title("fit along the map (vertical lines: via-point nodes)", fontsize=9)
    ax3.grid(alpha=0.3)
    ax3.tick_params(labelsize=7)

    ax4 = fig.add_subplot(2, 2, 4)
    ax4.axis("off")
    ax4.text(
        0.0,
        1.0,
        "\n".join(_summary_lines(task, checked, rep, metrics)),
        family="monospace",
        fontsize=7.2,
        va="top",
        ha="left",
        transform=ax4.transAxes,
    )


def _summary_lines(task: Task, checked: CheckedTask, rep: Reproduction, metrics: dict) -> list:
    m = task.map
    lines = [
        f"demonstrations   {len(checked.demos)} x {checked.n_samples} samples, d = {checked.dim}, M = {checked.n_data}",
        f"map              N = {m.n_nodes}, lambda = {_fmt_coeff(m.lam)}, mu = {_fmt_coeff(m.mu)}",
        f"                 init = {m.init}, weights = {m.weights}",
        *_em_settings_lines(m, rep),
        f"solver           {checked.solver}" + (" (auto)" if checked.solver_auto else ""),
        f"EM               {rep.iterations} iterations, stop: {rep.stop_reason}",
        *_energy_lines(rep.energies[-1], metrics["energy_terms"]),
        f"Frechet to ref.  {metrics['frechet_to_reference']:.4g}",
        f"max violation    {metrics['max_constraint_violation']:.3g} (hard constraints)",
        "",
        "constraints",
    ]
    rows = metrics["constraints"]
    for row in rows[:14]:
        where = f"node {row['node']:>3}" if "node" in row else "        "
        val = (
            f"residual {row['residual']:.3g}"
            if "residual" in row
            else f"violation {row['violation']:.3g}"
            if row["violation"] is not None
            else ""
        )
        lines.append(f"  {row['key'][:40]:<40} {row['type'][:17]:<17} {where}  {val}")
    if len(rows) > 14:
        lines.append(f"  ... and {len(rows) - 14} more")
    for row in (metrics.get("orientation_map") or {}).get("orientation_constraints", [])[:4]:
        val = (
            f"angle error {row['angle_error_deg']:.3g} deg"
            if "angle_error_deg" in row
            else f"max {row['achieved_max_angle_deg']:.3g} <= {row['max_angle']:g} deg"
        )
        lines.append(f"  {row['key'][:40]:<40} {row['type'][:17]:<17}           {val}")
    r = metrics.get("robot")
    if r:
        lines += [
            "",
            "robot",
            f"  {r['model'][:70]}",
            f"  orientation {r['orientation']}, duration {r['duration']:.3f} s, {r['samples']} samples",
            f"  peak speed / limit {_opt(r['velocity_ratio'], '.3f')}, "
            f"peak acceleration / limit {_opt(r['acceleration_ratio'], '.3f')}",
            f"  FK at nodes {_opt(r['node_position_error'], '.2e')} m, "
            f"path deviation {_opt(r['path_deviation'], '.2e')} m",
            f"  checks: {r['checks'] if isinstance(r['checks'], str) else 'FAILED'}",
        ]
    return lines


def _em_settings(m: MapSpec, rep: Reproduction) -> list:
    """The EM settings that are not fit's defaults (E-step, stopping rule, acceleration with its counts), as
    short phrases; none for the paper's EM (the summary figure and ``elmap-cvx run`` print them)."""
    parts = []
    if m.assignment != "nearest":
        parts.append(f"E-step {m.assignment}")
    if m.stop != "assignment":
        parts.append(f"stop = {m.stop}" + (f" (tol {m.tol:g})" if m.stop == "movement" else ""))
    if m.accelerate:
        acc = getattr(rep, "acceleration", None) or {}
        parts.append(
            f"accelerated: {m.acceleration_method}, {acc.get('accepted', 0)} of {acc.get('proposed', 0)} "
            f"steps accepted, {acc.get('e_steps', 0)} E-steps"
        )
    return parts


def _em_settings_lines(m: MapSpec, rep: Reproduction) -> list:
    """The summary figure's line on :func:`_em_settings` (none for the paper's EM)."""
    parts = _em_settings(m, rep)
    return [f"                 {', '.join(parts)}"] if parts else []


def _energy_lines(total: float, e: dict) -> list:
    """The energy and its terms (positions [data units^2]; an orientation map's rotations [rad^2] too)."""
    if "approximation" in e:
        return [
            f"energy           {total:.6g} (fit {e['approximation']:.3g}, stretch {e['stretching']:.3g}, "
            f"bend {e['bending']:.3g})"
        ]
    return [
        f"energy           {total:.6g} (positions: fit {e['position_data']:.3g}, stretch "
        f"{e['position_stretching']:.3g}, bend {e['position_bending']:.3g}",
        f"                 rotations [rad^2]: fit {e['rotation_data']:.3g}, stretch "
        f"{e['rotation_stretching']:.3g}, bend {e['rotation_bending']:.3g})",
    ]


def _opt(x, fmt: str) -> str:
    return "n/a" if x is None else format(x, fmt)
