"""The paper's Fig. 6 on the 26 LASA shapes: one demo, all 7 demos, 7 demos with constraints.

Settings as stated in Sec. V-A: N = 100, lambda = 0.1, mu = 0.01, curvature weights, distance-based
initialisation. The constrained column uses the authors' constraints (paper_facts.md, "What the
authors' scripts did"): with G the interleaved data (G[i m + k] = X^k[i], M = m T points), the first
point G[0] times 1.3 on node 0, the middle point G[M/2] times 1.3 on node N/2, and the last point
G[M-1] as is on node N-1. LASA shapes end at the origin, so "times 1.3" moves the first two points 30 %
outward, off the demonstrations: the map must deform to reach them. They are soft via-points, inserted
the way the paper inserts them; the residuals are listed in the Markdown table written beside the figure.

With soft via-points the total weight b is dominated by the inserted points (each weighs (M + n) d), so
the demonstrations' share of U_Y collapses and lambda = 0.1, mu = 0.01 pull the map into straight lines
between the via-points. The authors' published constraint runs used lambda = mu = 1e-5 for this figure
(paper_facts.md); the constrained column uses those values and says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from .. import datasets
from ..constraints import ViaPoint
from ..core.em import Reproduction, fit
from ..plotting import _pyplot, draw_reproduction
from .figures import save_figure

PAPER_SETTINGS = dict(n_nodes=100, lam=0.1, mu=0.01, weights="curvature", init="distance")
SOFT_CONSTRAINT_SETTINGS = dict(lam=1e-5, mu=1e-5)
COLUMNS = ("1 demonstration", "7 demonstrations", "7 demos + soft via-points\n(authors', λ = μ = 1e-5)")


@dataclass
class ShapeFits:
    """One LASA shape of Fig. 6.

    Attributes
    ----------
    shape : str
        The LASA shape.
    demos : list of Demonstration
        Its demonstrations.
    constraints : list of ViaPoint
        The soft constraints.
    fits : tuple of Reproduction
        The three fits: 1 demo, 7, 7 constrained.
    """

    shape: str
    demos: list
    constraints: list
    fits: tuple[Reproduction, Reproduction, Reproduction]


#: the authors' outward scaling of the first and middle constraint points (about the origin)
AUTHORS_SCALE = 1.3


def authors_constraints(
    demos: Sequence, n_nodes: int = 100, scale: float = AUTHORS_SCALE, soft: bool = True
) -> list[ViaPoint]:
    """The authors' Fig. 6 via-points: G[0] x scale on node 0, G[M/2] x scale on node N/2, G[M-1] on node N-1.

    G interleaves the (equal-length) demonstrations: G[i m + k] = X^k[i]; scaling is about the origin.

    Parameters
    ----------
    demos : sequence of Demonstration
        The demonstrations.
    n_nodes : int
        Number of nodes N.
    scale : float
        The scale factor.
    soft : bool
        Soft via-points (the paper's) instead of hard ones.
    """
    X = np.stack([d.positions for d in demos])  # (m, T, d)
    m, T = X.shape[:2]
    mid = (m * T) // 2
    g_mid = X[mid % m, mid // m]
    return [
        ViaPoint(scale * X[0, 0], node=0, soft=soft),
        ViaPoint(scale * g_mid, node=n_nodes // 2, soft=soft),
        ViaPoint(np.array(X[m - 1, T - 1]), node=n_nodes - 1, soft=soft),
    ]


def lasa_constraints(demos: Sequence, soft: bool = True) -> list[ViaPoint]:
    """Via-points on the demonstrations (start of demo 1, its mid-point at phase 0.5, the mean end point):
    the earlier, non-deforming variant, kept for comparison.

    Parameters
    ----------
    demos : sequence of Demonstration
        The demonstrations.
    soft : bool
        Soft via-points instead of hard ones.
    """
    first = demos[0].positions
    end = np.mean([d.positions[-1] for d in demos], axis=0)
    return [
        ViaPoint(first[0], node=0, soft=soft),
        ViaPoint(first[len(first) // 2], phase=0.5, soft=soft),
        ViaPoint(end, node=-1, soft=soft),
    ]


def fit_shape(shape: str, **settings) -> ShapeFits:
    """The three fits of Fig. 6 for one LASA shape.

    Parameters
    ----------
    shape : str
        The LASA shape.
    **settings
        :func:`elmap_cvx.fit` settings over :data:`PAPER_SETTINGS`.
    """
    opts = {**PAPER_SETTINGS, **settings}
    demos = datasets.lasa(shape)
    cons = authors_constraints(demos, opts["n_nodes"])
    constrained = {**opts, **SOFT_CONSTRAINT_SETTINGS, **settings}
    fits = (fit(demos[0], **opts), fit(demos, **opts), fit(demos, constraints=cons, **constrained))
    return ShapeFits(shape, demos, cons, fits)


def make_figure(
    out_dir: str | Path = "paper_figures",
    shapes: Sequence[str] | None = None,
    progress: bool = True,
    command: str = "elmap-cvx demo",
) -> Path:
    """Fit the shapes, write ``lasa_fig6.png`` and ``lasa_fig6.md`` to ``out_dir``.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Output folder (created when missing).
    shapes : sequence of str, optional
        LASA shapes (default: all 26).
    progress : bool
        Show a progress bar.
    command : str
        The command named in the Markdown as the one that made the files.

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shapes = list(shapes) if shapes else datasets.lasa_shapes()
    results = [fit_shape(s) for s in tqdm(shapes, desc="LASA Fig. 6", unit="shape", disable=not progress)]

    plt = _pyplot()
    per_row = 2 if len(results) > 4 else 1
    rows = int(np.ceil(len(results) / per_row))
    fig, axes = plt.subplots(rows, 3 * per_row, figsize=(2.1 * 3 * per_row, 2.0 * rows), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for k, r in enumerate(results):
        row, col0 = divmod(k, per_row)
        for j, rep in enumerate(r.fits):
            ax = axes[row, 3 * col0 + j]
            ax.set_axis_on()
            demos = r.demos[:1] if j == 0 else r.demos
            draw_reproduction(ax, demos, rep.nodes, r.constraints if j == 2 else (), COLUMNS[j] if row == 0 else "")
            if j == 0:
                ax.set_ylabel(r.shape, fontsize=9)
    fig.suptitle(
        "Elastic maps on LASA (N=100, λ=0.1, μ=0.01 unless stated, curvature weights, distance init)", fontsize=10
    )
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.6 / rows / 2.0))
    png = out / "lasa_fig6.png"
    save_figure(fig, png, ("png",), command=command, title="Fig. 6: elastic maps on LASA")
    plt.close(fig)

    lines = [
        "# LASA reproductions (paper Fig. 6)",
        "",
        f"Made by `{command}`. Constrained column: the authors' via-points (G[0] and G[M/2] "
        f"x {AUTHORS_SCALE:g}, G[M-1]) as soft points at lambda = mu = 1e-5; `experiments/lasa_reproductions.py` "
        "adds the same points as hard constraints.",
        "",
        "| shape | EM iterations (1 / 7 / 7+c) | converged | max soft via-point residual [mm] |",
        "|---|---|---|---|",
    ]
    for r in results:
        its = " / ".join(str(f.iterations) for f in r.fits)
        conv = "yes" if all(f.converged for f in r.fits) else "no"
        lines.append(f"| {r.shape} | {its} | {conv} | {r.fits[2].max_constraint_error:.3g} |")
    (out / "lasa_fig6.md").write_text("\n".join(lines) + "\n")
    return png
