"""Beyond the paper: keep-out regions (elmap_cvx.core.keepout) on the 26 LASA shapes and a UR5e recording.

LASA: for each shape its first demonstration (1000 points, 2-D, mm), N = 100, the paper's stated
lambda = 0.1, mu = 0.01, curvature weights, distance initialisation, hard via-points on the first and
last sample (nodes 0 and N-1), and a disc ``Sphere(x_mid, 0.1 extent)`` centred on the sample at half
the demonstration's arc length (extent: the largest coordinate range of the demo), margin 0.01 extent. The demo passes
through the disc's centre, so the map must go round.

UR5e: ``pushing_1.h5`` (metres), N = 100, lambda = mu = 0.01, hard start and end, a sphere of radius
3 cm centred on the recorded tool path at half its arc length, margin 5 mm.

Per case the core records what the issue asks to see: the least clearance of every node and of every
segment (dist - margin, >= 0 required), the via-point errors, the largest energy increase between
accepted iterates (relative to the initial energy; <= 0 is monotone), iterations, SCP counts and the
time per fit beside the same fit without the keep-out. It returns data and writes nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from .. import datasets
from ..constraints import KeepOut, Sphere, ViaPoint
from ..core.em import Reproduction, fit
from ..core.keepout import clearances

LASA_SETTINGS = dict(n_nodes=100, lam=0.1, mu=0.01, weights="curvature", init="distance")
UR5E_SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.01, weights="curvature", init="distance")
RADIUS_FRACTION = 0.1
MARGIN_FRACTION = 0.01
UR5E_RADIUS = 0.03  # m
UR5E_MARGIN = 0.005  # m


@dataclass
class KeepOutCase:
    """One fit with a keep-out region and the same fit without it.

    Attributes
    ----------
    name : str
        The case (a LASA shape).
    demo : (T, d) ndarray
        The demonstration [data units].
    keep_out : KeepOut
        The keep-out region.
    fit, free : Reproduction
        The fits with and without it (both with hard start and end via-points).
    seconds, free_seconds : float
        Their wall times [s].
    row : dict
        The measures of the guarantee (clearances, via error, energy rise, iterations, ...).
    """

    name: str
    demo: np.ndarray
    keep_out: KeepOut
    fit: Reproduction
    free: Reproduction
    seconds: float
    free_seconds: float
    row: dict = field(default_factory=dict)


def path_middle(X: np.ndarray) -> np.ndarray:
    """The sample of X nearest half of its arc length (the middle of the path, not of the time).

    Parameters
    ----------
    X : (T, d) ndarray
        The path [data units].
    """
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    return np.array(X[int(np.argmin(np.abs(s - 0.5 * s[-1])))])


def disc_on_demo(
    X: np.ndarray, radius_fraction: float = RADIUS_FRACTION, margin_fraction: float = MARGIN_FRACTION
) -> KeepOut:
    """A sphere (a disc in 2-D) on the middle of the path X (T, d), radius a fraction of X's extent.

    Parameters
    ----------
    X : (T, d) ndarray
        The path [data units].
    radius_fraction : float
        Radius over the extent (largest side of X's bounding box).
    margin_fraction : float
        Margin of the keep-out over the extent.
    """
    extent = float(np.max(X.max(axis=0) - X.min(axis=0)))
    return KeepOut(Sphere(path_middle(X), radius_fraction * extent), margin=margin_fraction * extent)


def run_case(name: str, X: np.ndarray, keep: KeepOut, settings: dict) -> KeepOutCase:
    """Fit X with hard start and end via-points, with and without ``keep``; measure the guarantee.

    Parameters
    ----------
    name : str
        The case's name.
    X : (T, d) ndarray
        The demonstration [data units].
    keep : KeepOut
        The keep-out region.
    settings : dict
        :func:`elmap_cvx.fit` settings.
    """
    vias = [ViaPoint(X[0], node=0), ViaPoint(X[-1], node=-1)]
    t0 = time.perf_counter()
    rep = fit(X, constraints=vias + [keep], **settings)
    t1 = time.perf_counter()
    free = fit(X, constraints=vias, **settings)
    t2 = time.perf_counter()
    node, seg = clearances(rep.nodes, [keep])
    free_node, free_seg = clearances(free.nodes, [keep])
    e = rep.energies
    row = {
        "case": name,
        "radius": getattr(keep.region, "radius", np.nan),
        "margin": keep.margin,
        "node_clearance": float(node.min()),
        "segment_clearance": float(seg.min()),
        "via_error": float(rep.max_constraint_error),
        "energy_rise": float(np.max(np.diff(e), initial=-np.inf) / e[0]),
        "iterations": rep.iterations,
        "re_solves": rep.keep_out["re_solves"],
        "segment_planes": rep.keep_out["segment_planes"],
        "stop": rep.stop_reason,
        "free_segment_clearance": float(min(free_node.min(), free_seg.min())),
        "seconds": t1 - t0,
        "free_seconds": t2 - t1,
        "energy": float(e[-1]),
        "free_energy": float(free.energies[-1]),
    }
    return KeepOutCase(name, X, keep, rep, free, t1 - t0, t2 - t1, row)


def lasa_cases(shapes: Sequence[str] | None = None, progress: bool = True) -> list[KeepOutCase]:
    """The disc-on-the-middle case for each LASA shape.

    Parameters
    ----------
    shapes : sequence of str, optional
        LASA shapes (default: the 26 of the paper).
    progress : bool
        Show a progress bar.
    """
    shapes = list(shapes) if shapes else datasets.lasa_shapes()
    out = []
    for s in tqdm(shapes, desc="keep-out LASA", unit="shape", disable=not progress):
        X = datasets.lasa(s)[0].positions
        out.append(run_case(s, X, disc_on_demo(X), LASA_SETTINGS))
    return out


def ur5e_case(path: str | Path) -> KeepOutCase:
    """The sphere-on-the-path case on a UR5e recording.

    Parameters
    ----------
    path : str or Path
        A UR5e ``.h5`` recording (its first demo group is used).
    """
    X = datasets.ur5e(path)[0].positions
    keep = KeepOut(Sphere(path_middle(X), UR5E_RADIUS), margin=UR5E_MARGIN)
    return run_case(f"ur5e:{Path(path).stem}", X, keep, UR5E_SETTINGS)


def holds(row: dict, tol: float = 1e-9) -> bool:
    """The issue's check for one case: nodes and segments outside by the margin, via-points exact,
    energy monotone (to ``tol`` relative).

    Parameters
    ----------
    row : dict
        A :attr:`KeepOutCase.row`.
    tol : float
        Relative energy rise tolerated.
    """
    return (
        row["node_clearance"] >= 0
        and row["segment_clearance"] >= 0
        and row["via_error"] == 0.0
        and row["energy_rise"] <= tol
    )


def markdown_table(rows: Sequence[dict]) -> list[str]:
    """One line per case: clearances [data units], via error, energy rise, iterations, times [ms].

    Parameters
    ----------
    rows : sequence of dict
        The cases' :attr:`KeepOutCase.row`.

    Returns
    -------
    list of str
        The Markdown table's lines, header first.
    """
    lines = [
        "| case | radius | margin | least node clearance | least segment clearance | via error | "
        "largest energy rise (rel.) | iterations | re-solves | ms with / without | holds | "
        "map without it cuts the region |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['radius']:.4g} | {r['margin']:.3g} | {r['node_clearance']:.3g} | "
            f"{r['segment_clearance']:.3g} | {r['via_error']:.1g} | {r['energy_rise']:.2g} | "
            f"{r['iterations']} | {r['re_solves']} | {1e3 * r['seconds']:.0f} / "
            f"{1e3 * r['free_seconds']:.0f} | {'yes' if holds(r) else 'NO'} | "
            f"{'yes' if r['free_segment_clearance'] < 0 else 'no'} |"
        )
    return lines
