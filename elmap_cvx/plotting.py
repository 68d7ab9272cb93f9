"""Matplotlib drawings of demonstrations and reproductions (paper style: demos grey, map red)."""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from .constraints import ViaPoint
from .core.demonstration import Demonstration, rows_look_unordered


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_reproduction(
    ax, demos: Sequence[Demonstration], nodes: np.ndarray, constraints: Sequence[ViaPoint] = (), title: str = ""
) -> None:
    """Demonstrations (grey), the map's nodes (red polyline) and via-points (black dots), 2-D or 3-D.

    ``ax`` must be a 3-D axis for 3-D data. For d > 3 only the first three coordinates are drawn (two on a
    2-D axis), and the title says which; 1-D data is drawn against normalised time (the nodes and
    via-points at their node index / (N - 1)).

    Parameters
    ----------
    ax : matplotlib Axes
        The axis to draw on (a 3-D axis for 3-D data).
    demos : sequence of Demonstration
        Drawn grey.
    nodes : (N, d) array_like
        The map's nodes, drawn as a red polyline [data units].
    constraints : sequence of ViaPoint
        Via-points, drawn as black dots.
    title : str
        Axis title.
    """
    dims = 3 if getattr(ax, "name", "") == "3d" else 2
    one_d = nodes.shape[1] == 1

    def coords(points: np.ndarray, phase: np.ndarray) -> np.ndarray:
        return np.column_stack([phase, points[:, 0]]) if one_d else points[:, :dims]

    n = nodes.shape[0]
    for d in demos:
        if rows_look_unordered(np.asarray(d.positions)):  # a point cloud: points, not a polyline of chords
            ax.scatter(*coords(d.positions, d.phase()).T, color="0.6", s=2, lw=0)
        else:
            ax.plot(*coords(d.positions, d.phase()).T, color="0.6", lw=1.0)
    ax.plot(*coords(nodes, np.linspace(0, 1, n)).T, color="tab:red", lw=1.6)
    vias = [c for c in constraints if isinstance(c, ViaPoint)]
    if vias:
        pts = np.array([c.position for c in vias])
        phase = np.array([c.node_index(n) / max(n - 1, 1) for c in vias])
        ax.scatter(*coords(pts, phase).T, color="black", s=14, zorder=5)
    if nodes.shape[1] > dims:  # the coordinates left out are not silently dropped
        title = f"{title} (coordinates 1-{dims} of {nodes.shape[1]})".strip()
    if title:
        ax.set_title(title, fontsize=8)
    if dims == 2 and not one_d:
        ax.set_aspect("equal", adjustable="datalim")
    ax.tick_params(labelsize=6)


def save_reproduction(
    path: str | os.PathLike[str],
    demos: Sequence[Demonstration],
    nodes: np.ndarray,
    constraints: Sequence[ViaPoint] = (),
    title: str = "",
) -> None:
    """One figure with :func:`draw_reproduction`, written to ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; the extension (.png, .pdf, .svg) picks the format.
    demos : sequence of Demonstration
        Drawn grey.
    nodes : (N, d) array_like
        The map's nodes [data units].
    constraints : sequence of ViaPoint
        Via-points, black dots.
    title : str
        Figure title.
    """
    plt = _pyplot()
    three_d = demos[0].dim >= 3
    fig = plt.figure(figsize=(5, 4.5))
    ax = fig.add_subplot(projection="3d" if three_d else None)
    draw_reproduction(ax, demos, nodes, constraints, title)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
