"""Table I of the paper: 3 initialisations x 3 weightings on the 26 LASA shapes (first demonstration).

Settings of Sec. V-C: N = 100, lambda = 0.01, mu = 0.001. For every shape and combination the fit is
scored against the demonstration by the discrete Fréchet distance, the angular dissimilarity and the
total jerk of the reproduction (published-code stencil), see :mod:`elmap_cvx.metrics`. Normalisation as
the published numbers were produced: each metric is divided by its largest value over all 26 x 9 fits,
then averaged over the 26 shapes. Times are raw seconds per fit (averaged over shapes).

``conventions="published"`` uses the stencil of the authors' 2022 code for the "Jerk" weighting (the one
that produced the table); ``conventions="printed"`` uses the jerk stencil as printed in the paper.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from tqdm import tqdm

from ..core import compiled
from .. import datasets, metrics
from ..core.em import fit

INITIALISATIONS = ("naive", "distance", "douglas-peucker")
WEIGHTINGS = ("uniform", "curvature", "jerk")
METRICS = ("time", "frechet", "angular", "jerk")
JERK_WEIGHTING = {"published": "jerk-published", "printed": "jerk"}

#: Table I as printed: rows uniform / curvature / jerk weighting, columns naive / distance / DP.
PUBLISHED_TABLE1 = {
    "time": np.array([[0.26, 0.06, 2.13], [0.31, 0.06, 2.10], [0.32, 0.10, 2.12]]),
    "frechet": np.array([[0.28, 0.26, 0.32], [0.23, 0.21, 0.26], [0.42, 0.45, 0.57]]),
    "angular": np.array([[0.22, 0.21, 0.27], [0.21, 0.20, 0.27], [0.40, 0.42, 0.56]]),
    "jerk": np.array([[0.66, 0.65, 0.65], [0.66, 0.66, 0.66], [0.65, 0.64, 0.64]]),
}


@dataclass
class Table1:
    """Table I.

    Attributes
    ----------
    cells : dict
        Metric -> normalised (3, 3) cells (rows weightings, columns initialisations).
    raw : dict
        Metric -> raw values (shapes, 3, 3).
    iterations : (shapes, 3, 3) ndarray
        EM iterations.
    shapes : list of str
        The LASA shapes.
    """

    cells: dict
    raw: dict
    iterations: np.ndarray
    shapes: list

    def difference(self) -> dict:
        """Ours minus published, per metric (3 x 3)."""
        return {m: self.cells[m] - PUBLISHED_TABLE1[m] for m in METRICS}

    def markdown(self, with_published: bool = True, metrics: Sequence[str] = METRICS) -> str:
        """The cells of ``metrics`` as a Markdown table, ours (published).

        Parameters
        ----------
        with_published : bool
            Put the paper's value beside each cell.
        metrics : sequence of str
            Which metrics.
        """
        head = "| metric | weighting | " + " | ".join(INITIALISATIONS) + " |"
        lines = [head, "|---|---|" + "---|" * len(INITIALISATIONS)]
        for m in metrics:
            for i, wname in enumerate(WEIGHTINGS):
                cells = []
                for j in range(len(INITIALISATIONS)):
                    ours = self.cells[m][i, j]
                    fmt = f"{ours:.3f}" if m == "time" else f"{ours:.2f}"
                    if with_published:
                        fmt += f" ({PUBLISHED_TABLE1[m][i, j]:.2f})"
                    cells.append(fmt)
                lines.append(f"| {m} | {wname} | " + " | ".join(cells) + " |")
        return "\n".join(lines)


def table1(
    shapes: Sequence[str] | None = None,
    conventions: str = "published",
    n_nodes: int = 100,
    lam: float = 0.01,
    mu: float = 0.001,
    progress: bool = True,
) -> Table1:
    """Compute Table I (see the module docstring).

    Parameters
    ----------
    shapes : sequence of str, optional
        LASA shapes (default: all 26); the first demonstration of each.
    conventions : {'published', 'printed'}
        The "Jerk" weighting: the 2022 code's stencil (behind the printed table) or the paper's formula.
    n_nodes : int
        Nodes N.
    lam, mu : float
        Stretching and bending stiffness.
    progress : bool
        Show a progress bar.

    Returns
    -------
    Table1
        Normalised cells (3 x 3 per metric), raw values per shape and the EM iterations.
    """
    if conventions not in JERK_WEIGHTING:
        raise ValueError(f"conventions must be one of {sorted(JERK_WEIGHTING)}, got {conventions!r}")
    shapes = list(shapes) if shapes else datasets.lasa_shapes()
    raw = {m: np.zeros((len(shapes), 3, 3)) for m in METRICS}
    iterations = np.zeros((len(shapes), 3, 3), dtype=int)
    compiled.warm_up()  # the first timed fit must not load the compiled kernels
    for s, shape in enumerate(tqdm(shapes, desc="Table I", unit="shape", disable=not progress)):
        X = datasets.lasa(shape)[0].positions
        for i, wname in enumerate(WEIGHTINGS):
            weighting = JERK_WEIGHTING[conventions] if wname == "jerk" else wname
            for j, init in enumerate(INITIALISATIONS):
                t0 = time.perf_counter()
                rep = fit(X, n_nodes=n_nodes, lam=lam, mu=mu, init=init, weights=weighting)
                raw["time"][s, i, j] = time.perf_counter() - t0
                raw["frechet"][s, i, j] = metrics.frechet(X, rep.nodes)
                raw["angular"][s, i, j] = metrics.angular_dissimilarity(X, rep.nodes)
                raw["jerk"][s, i, j] = metrics.total_jerk(rep.nodes, stencil="published")
                iterations[s, i, j] = rep.iterations
    cells = {"time": raw["time"].mean(axis=0)}
    for m in METRICS[1:]:
        cells[m] = (raw[m] / raw[m].max()).mean(axis=0)
    return Table1(cells, raw, iterations, shapes)
