"""A labelled sensitivity study of Table III: elastic-map lambda, mu and the baselines' main settings.

The paper states neither lambda, mu nor the baselines' hyper-parameters for Table III. This module
computes the raw metrics (Fréchet, angular, jerk of each reproduction against each demonstration) once
per setting of each method -- elastic map (lambda, mu), GMM/GMR (components), CorrDMP (states), ProMP
(basis functions) -- and then normalises any combination of one setting per method with the Table III
rule (:func:`~elmap_cvx.paper.comparisons.normalise_table3`), so every combination of the grid is
evaluated without refitting. :meth:`Sensitivity.closest` finds the combination nearest the published
table: that is **tuning to the paper**, reported as such, never used as the default.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from .. import baselines
from .comparisons import (
    PUBLISHED_TABLE3,
    TABLE3_METHODS,
    baseline_curve,
    load_pushing,
    make_map,
    map_curve,
    normalise_table3,
    score,
)

__all__ = ["EM_GRID", "BASELINE_GRID", "Sensitivity", "table3_sensitivity"]

#: elastic-map (lambda, mu) settings
EM_GRID = ((0.01, 0.1), (0.01, 0.01), (0.01, 0.001), (0.1, 0.01), (0.001, 0.1), (0.1, 1.0), (0.001, 0.001))
#: baseline settings: method -> (parameter name, values); the first value listed is the default
BASELINE_GRID = {
    "gmr": ("n_components", (10, 5, 20)),
    "corrdmp": ("n_states", (15, 8, 25)),
    "promp": ("n_weights_per_dim", (20, 10, 30)),
}


@dataclass
class Sensitivity:
    """Raw metrics per method setting, the result of :func:`table3_sensitivity`.

    Attributes
    ----------
    settings : dict
        The arguments of :func:`table3_sensitivity`.
    raw : dict
        ``raw[method][setting]``: (3 metrics, m demos) ndarray [data units].
    """

    settings: dict
    raw: dict

    def cells(self, choice: dict) -> np.ndarray:
        """Table III cells (3 x 4) for one setting per method.

        Parameters
        ----------
        choice : dict
            ``{method: setting}``.
        """
        stack = np.stack([self.raw[m][choice[m]] for m in TABLE3_METHODS], axis=1)  # (3, 4, m)
        return normalise_table3(stack, self.settings["normalisation"])

    def default(self) -> dict:
        """The default parameter of each Table III method (the first value of its grid)."""
        return {m: self.settings["grids"][m][0] for m in TABLE3_METHODS}

    def combinations(self):
        """Every combination of the methods' grid values, as {method: value} dicts."""
        grids = self.settings["grids"]
        for combo in itertools.product(*(grids[m] for m in TABLE3_METHODS)):
            yield dict(zip(TABLE3_METHODS, combo))

    def closest(self) -> tuple[dict, np.ndarray, float]:
        """The combination whose cells are nearest the published ones (largest absolute difference)."""
        best = min(self.combinations(), key=lambda c: float(np.abs(self.cells(c) - PUBLISHED_TABLE3).max()))
        cells = self.cells(best)
        return best, cells, float(np.abs(cells - PUBLISHED_TABLE3).max())

    def one_at_a_time(self) -> list[tuple[str, object, np.ndarray]]:
        """(method, setting, cells) varying one method's setting from the default at a time."""
        out = []
        base = self.default()
        for m in TABLE3_METHODS:
            for v in self.settings["grids"][m][1:]:
                out.append((m, v, self.cells({**base, m: v})))
        return out


def table3_sensitivity(
    paths: Sequence[str | Path],
    n_samples: int = 1000,
    n_nodes: int = 100,
    em_grid: Sequence[tuple] = EM_GRID,
    baseline_grid: dict | None = None,
    normalisation: str = "per-demo",
    sampling: str = "time",
    init: str = "distance",
    weights: str = "curvature",
    progress: bool = False,
) -> Sensitivity:
    """Raw metrics of every method setting on the pushing demonstrations (see the module docstring).

    Parameters
    ----------
    paths : sequence of str or Path
        UR5e recordings (the first demonstration of each).
    n_samples : int
        Length each demonstration is resampled to.
    n_nodes : int
        Number of nodes N of the maps; the baselines are taken as N points.
    em_grid : sequence of tuple
        Elastic-map (lambda, mu) settings.
    baseline_grid : dict, optional
        Method -> (parameter name, values), over :data:`BASELINE_GRID`.
    normalisation : str
        As :func:`~elmap_cvx.paper.comparisons.normalise_table3`.
    sampling : str
        As :func:`~elmap_cvx.paper.comparisons.baseline_curve`.
    init : str
        Initialisation of the maps.
    weights : str
        Data weights of the maps.
    progress : bool
        Show a progress bar.
    """
    demos = load_pushing(paths, n_samples)
    grid = {**BASELINE_GRID, **(baseline_grid or {})}
    jobs = [("elastic map", tuple(float(x) for x in lm)) for lm in em_grid]
    jobs += [(m, v) for m in ("gmr", "corrdmp", "promp") for v in grid[m][1]]
    raw: dict = {m: {} for m in TABLE3_METHODS}
    for method, setting in tqdm(jobs, desc="Table III sensitivity", unit="setting", disable=not progress):
        if method == "elastic map":
            lam, mu = setting
            curve = map_curve(make_map(n_nodes=n_nodes, lam=lam, mu=mu, init=init, weights=weights).fit(demos))
        else:
            model = baselines.make(method, **{grid[method][0]: setting}).fit(demos)
            curve = baseline_curve(model, n_nodes, sampling)
        raw[method][setting] = np.column_stack([score(d.positions, curve) for d in demos])
    grids = {
        "elastic map": tuple(tuple(float(x) for x in lm) for lm in em_grid),
        **{m: tuple(grid[m][1]) for m in ("gmr", "corrdmp", "promp")},
    }
    settings = dict(
        paths=[str(p) for p in paths],
        n_samples=n_samples,
        n_nodes=n_nodes,
        normalisation=normalisation,
        sampling=sampling,
        grids=grids,
        parameter_names={m: grid[m][0] for m in grid},
    )
    return Sensitivity(settings, raw)
