"""Beyond the paper (issue 17 item 4): orientation elastic maps against Slerp at matched times on the
UR5e pressing and pushing recordings. Returns data; ``experiments/orientation_map.py`` writes the files.

Per recording and method:

* ``slerp``: the paper's method, :func:`elmap_cvx.fit` positions, recorded quaternions Slerp-ed at the
  nodes' monotone-matched times (:mod:`elmap_cvx.robot.orientation`);
* ``map``: :func:`~elmap_cvx.core.orientation_map.fit_orientation_map`, positions and orientations
  fitted together (combined E-step, length scale ``length_scale`` [m/rad]), orientation stiffness
  :data:`ROTATION_SETTINGS`; ``map-6d``: the same with the positions' stiffness (one 6-D map);
* pressing only, "tool vertical at the presses": the tool axis (the tool-frame axis that points most
  nearly down over the recording, :func:`down_axis`) within ``max_angle`` [deg] of straight down at the
  press nodes (start, presses and end hard position via-points in every pressing fit): ``slerp+project``
  (Slerp, then each press node's orientation turned into the cone by the smallest rotation: the naive
  fix) and ``map+cone`` (the cone as a constraint of the orientation map, by SCP).

Measures: angular error [deg] between every recorded orientation and the orientation of its nearest node
(by position; mean and 95th percentile); angular jerk: ``metrics.total_jerk(..., "third-difference")``
of the node orientations unrolled into one tangent space [rad] (timing-free, per map); IK success and
the largest orientation error of IK [deg]; the executed trajectory's path duration (TOPP-RA) [s]; the
tool-axis angle from vertical at the press nodes, on the map and on the executed joints (FK) [deg].
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from .. import datasets, metrics
from ..core.em import fit
from ..core.keypoints import press_points, via_points_at_samples
from ..core.orientation_map import (
    ToolAxisWithin,
    fit_orientation_map,
    geodesic_angles,
    rotate_into_cone,
    unrolled_rotation_vectors,
)
from ..robot.orientation import orientations_from_demonstration
from ..robot.pipeline import plan_demonstration

DEFAULT_DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "ur5e"
RECORDINGS = ("pressing.h5", "pushing_1.h5", "pushing_2.h5", "pushing_3.h5")
SETTINGS: dict[str, Any] = dict(n_nodes=100, lam=0.01, mu=0.001)
LENGTH_SCALE = 0.1  # [m/rad]: 1 rad of orientation error weighs like 10 cm of position error
MAX_ANGLE = 3.0  # [deg] "tool vertical at the presses"
#: orientation stiffness of the map rows: stiffer than the positions' (0.01, 0.001), so that a turn the
#: cone forces at a press spreads over the neighbouring nodes instead of one or two (IK joint steps)
ROTATION_SETTINGS: dict[str, Any] = dict(lam_rot=0.1, mu_rot=1.0)
DOWN = (0.0, 0.0, -1.0)


def down_axis(quaternions_xyzw: np.ndarray) -> tuple:
    """The tool-frame axis (+-x, +-y, +-z) with the smallest median angle to straight down.

    Parameters
    ----------
    quaternions_xyzw : (T, 4) ndarray
        The recorded tool orientations [x, y, z, w] in the base frame.

    Returns
    -------
    tuple of float
        The axis, e.g. (0.0, 1.0, 0.0).
    """
    R = Rotation.from_quat(quaternions_xyzw).as_matrix()
    best: tuple[float, tuple[float, ...]] | None = None
    for k in range(3):
        for sign in (1.0, -1.0):
            ang = np.median(np.arccos(np.clip(-sign * R[:, 2, k], -1.0, 1.0)))
            if best is None or ang < best[0]:
                best = (float(ang), tuple(float(sign) if j == k else 0.0 for j in range(3)))
    assert best is not None  # three axes, two signs: always set
    return best[1]


def angular_error(demo, nodes: np.ndarray, rotations: np.ndarray) -> tuple[float, float]:
    """Mean and 95th percentile [deg] of the angle between each recorded orientation and that of the node
    nearest to its recorded position.

    Parameters
    ----------
    demo : Demonstration
        The recording, quaternions in ``extras["quaternion_xyzw"]``.
    nodes : (N, 3) ndarray
        The node positions [m].
    rotations : (N, 3, 3) ndarray
        The node orientations.
    """
    Q = Rotation.from_quat(demo.extras["quaternion_xyzw"]).as_matrix()
    k = cKDTree(nodes).query(demo.positions)[1]
    ang = np.degrees(geodesic_angles(Q, rotations[k]))
    return float(ang.mean()), float(np.percentile(ang, 95))


def angular_jerk(rotations: np.ndarray) -> float:
    """Sum of |third differences| of the unrolled node orientations [rad].

    Parameters
    ----------
    rotations : (N, 3, 3) ndarray
        The node orientations.
    """
    return metrics.total_jerk(unrolled_rotation_vectors(rotations), stencil="third-difference")


def _execute(rep, demo, quats, model=None):
    """plan_demonstration with these node orientations: a dict of the robot measures (or the failure)."""
    from ..robot.model import UR5e

    model = UR5e() if model is None else model
    try:
        plan = plan_demonstration(rep.nodes, demo, model, orientation=quats)
    except Exception as exc:  # a failed IK or check is a result here, reported in the table
        return {"ik_ok": False, "why": f"{type(exc).__name__}: {str(exc).splitlines()[0][:120]}"}, None
    return {
        "ik_ok": True,
        "ik_orientation_error_deg": float(np.degrees(plan.ik.orientation_error.max())),
        "path_duration": float(plan.path_duration),
        "why": "",
    }, plan


def compare_recording(
    path: Path,
    n_nodes: int = SETTINGS["n_nodes"],
    length_scale: float = LENGTH_SCALE,
    max_angle: float = MAX_ANGLE,
    robot: bool = True,
    every: int = 1,
    rotation_settings: dict | None = None,
) -> list[dict]:
    """Rows (one per method) for one recording; ``every`` > 1 keeps every n-th sample (for tests).
    Each row also holds the node orientations ``curve`` (N, 3, 3) and positions ``nodes`` (N, 3) [m].

    Parameters
    ----------
    path : Path
        A UR5e recording with quaternions.
    n_nodes : int
        Number of nodes N.
    length_scale : float
        Length scale of the orientation map [m/rad].
    max_angle : float
        Largest angle of the tool axis from straight down at the presses [deg].
    robot : bool
        Also run IK and TOPP-RA on the UR5e.
    every : int
        Keep every n-th sample.
    rotation_settings : dict, optional
        Orientation stiffness (default :data:`ROTATION_SETTINGS`).
    """
    demo = datasets.ur5e(path)[0]
    if every > 1:
        from ..core.demonstration import Demonstration

        demo = Demonstration(
            demo.positions[::every],
            demo.times[::every],
            demo.name,
            {k: np.asarray(v)[::every] for k, v in demo.extras.items()},
        )
    Q = demo.extras["quaternion_xyzw"]
    kw: dict[str, Any] = dict(SETTINGS, n_nodes=n_nodes)
    rkw: dict[str, Any] = dict(ROTATION_SETTINGS if rotation_settings is None else rotation_settings)
    pressing = Path(path).name.startswith("pressing")
    vias, cone = [], None
    if pressing:
        presses = press_points(demo)
        vias = via_points_at_samples(demo, [int(k) for k in presses], n_nodes)
        press_nodes = tuple(v.node_index(n_nodes) for v in vias[1:-1])
        cone = ToolAxisWithin(max_angle, DOWN, down_axis(Q), nodes=press_nodes)
    rows = []
    t0 = time.perf_counter()
    pos = fit(demo, constraints=vias, **kw)
    t_pos = time.perf_counter() - t0
    slerp = orientations_from_demonstration(pos.nodes, demo).quaternions_xyzw
    fits: list[tuple[str, Any, np.ndarray, float]] = [("slerp", pos, Rotation.from_quat(slerp).as_matrix(), t_pos)]
    t0 = time.perf_counter()
    omap = fit_orientation_map(demo, constraints=vias, length_scale=length_scale, **rkw, **kw)
    fits.append(("map", omap, omap.rotations, time.perf_counter() - t0))
    t0 = time.perf_counter()
    o6 = fit_orientation_map(demo, constraints=vias, length_scale=length_scale, **kw)
    fits.append(("map-6d", o6, o6.rotations, time.perf_counter() - t0))
    if cone is not None:
        R_proj = Rotation.from_quat(slerp).as_matrix()
        idx = list(cone.node_indices(n_nodes))
        R_proj[idx] = rotate_into_cone(R_proj[idx], cone)
        fits.append(("slerp+project", pos, R_proj, t_pos))
        t0 = time.perf_counter()
        ocone = fit_orientation_map(
            demo, constraints=vias, length_scale=length_scale, orientation_constraints=[cone], **rkw, **kw
        )
        fits.append(("map+cone", ocone, ocone.rotations, time.perf_counter() - t0))
    for method, rep, R, seconds in fits:
        mean, p95 = angular_error(demo, rep.nodes, R)
        row = {
            "recording": Path(path).name,
            "method": method,
            "fit_seconds": seconds,
            "iterations": rep.iterations,
            "curve": R,
            "nodes": rep.nodes,
            "angular_error_mean_deg": mean,
            "angular_error_p95_deg": p95,
            "angular_jerk_rad": angular_jerk(R),
        }
        if cone is not None:
            row["press_nodes"] = [int(k) for k in cone.node_indices(n_nodes)]
            row["press_angle_deg"] = np.degrees(cone.angles(R[row["press_nodes"]])).tolist()
        if robot:
            quats = Rotation.from_matrix(R).as_quat()
            info, plan = _execute(rep, demo, quats)
            row.update(info)
            if plan is not None and cone is not None:
                from ..robot.model import UR5e

                arm = UR5e()
                R_exec = np.array([arm.pose(plan.ik.q[k])[0] for k in cone.node_indices(n_nodes)])
                row["press_angle_executed_deg"] = np.degrees(cone.angles(R_exec)).tolist()
        rows.append(row)
    return rows


def orientation_comparison(
    data: Path = DEFAULT_DATA, recordings: Sequence[str] = RECORDINGS, progress=None, **options
) -> list[dict]:
    """:func:`compare_recording` over the recordings.

    Parameters
    ----------
    data : Path
        The folder of the recordings.
    recordings : sequence of str
        Their file names.
    progress : callable, optional
        A tqdm-like wrapper, or None.
    **options
        :func:`compare_recording` arguments.
    """
    items = list(recordings)
    it = progress(items) if progress is not None else items
    rows = []
    for name in it:
        rows.extend(compare_recording(Path(data) / name, **options))
    return rows
