"""The paper's sweep over the number of nodes N (Sec. V-B, Fig. 7).

For each LASA shape (first demonstration, M = 1000) and each N, fit with lambda = 0.01, mu = 0.001,
distance-based initialisation and curvature weights, and record the fit time [s], the discrete Fréchet
distance to the demonstration [mm] and the EM iterations. The paper sweeps N = 1..300; a map of one
node has no edges or ribs and its fit is the weighted mean of the data, so N = 1 is reported as that
point (time of computing the mean) and the EM sweep starts at N = 2.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core import compiled
from .. import datasets, metrics
from ..core.em import fit
from .parallel import parallel_map
from ..core.reference import algorithm1
from ..core.weights import curvature

SETTINGS: dict[str, Any] = dict(lam=0.01, mu=0.001, init="distance", weights="curvature")


@dataclass
class SweepResult:
    """The result of :func:`n_sweep`.

    Attributes
    ----------
    shapes : list of str
        The LASA shapes.
    n_nodes : ndarray
        The N swept.
    time, frechet, iterations : ndarray
        (shapes, Ns) arrays: fit time [s], Fréchet distance [mm], EM iterations.
    """

    shapes: list
    n_nodes: np.ndarray
    time: np.ndarray
    frechet: np.ndarray
    iterations: np.ndarray


def sweep_point(item: tuple[str, int, dict]) -> tuple[float, float, int]:
    """One cell of the sweep.

    Parameters
    ----------
    item : tuple
        (shape, N, settings).

    Returns
    -------
    tuple
        (seconds per fit [s], Fréchet distance [mm], EM iterations).
    """
    shape, n, settings = item
    compiled.warm_up()  # once per process: no timed fit loads the compiled kernels
    X = datasets.lasa(shape)[0].positions
    t0 = time.perf_counter()
    if n == 1:
        w = curvature(X) if settings.get("weights", "curvature") == "curvature" else np.ones(len(X))
        nodes = (w @ X / w.sum())[None, :]
        iterations = 0
    else:
        rep = fit(X, n_nodes=n, **{**SETTINGS, **settings})
        nodes, iterations = rep.nodes, rep.iterations
    seconds = time.perf_counter() - t0
    return seconds, metrics.frechet(X, nodes), iterations


def n_sweep(
    shapes: Sequence[str] | None = None,
    n_nodes: Sequence[int] = range(1, 301),
    jobs: int = 1,
    scheduler: Any = None,
    progress: bool = True,
    **settings,
) -> SweepResult:
    """Run the sweep (see module docstring); parallel over cells with ``jobs`` or a Dask ``scheduler``.

    Parameters
    ----------
    shapes : sequence of str, optional
        LASA shapes (default: all).
    n_nodes : sequence of int
        The N to sweep.
    jobs : int
        Worker processes.
    scheduler : Any
        A Dask scheduler, or None.
    progress : bool
        Show a progress bar.
    **settings
        :func:`elmap_cvx.fit` settings.
    """
    shapes = list(shapes) if shapes else datasets.lasa_shapes()
    Ns = np.array(list(n_nodes), dtype=int)
    if Ns.size == 0 or Ns.min() < 1:
        raise ValueError(f"n_nodes must be positive integers, got {list(Ns)}")
    items = [(s, int(n), dict(settings)) for s in shapes for n in Ns]
    out = np.array(
        parallel_map(sweep_point, items, jobs=jobs, scheduler=scheduler, desc="N sweep", progress=progress), dtype=float
    ).reshape(len(shapes), len(Ns), 3)
    return SweepResult(shapes, Ns, out[..., 0], out[..., 1], out[..., 2].astype(int))


def literal_sweep_seconds(shape: str, n: int) -> float:
    """Time of the literal Algorithm 1 (dense solve, full distance matrix) for one cell [s], the
    stand-in for the published code (which runs about 2x faster than this literal version).

    Parameters
    ----------
    shape : str
        A LASA shape.
    n : int
        Number of nodes N.
    """
    X = datasets.lasa(shape)[0].positions
    rep = fit(X, n_nodes=max(n, 2), max_iter=1, **SETTINGS)  # only for the stacked data, weights, init
    t0 = time.perf_counter()
    algorithm1(rep.data, rep.weights, rep.initial_nodes, SETTINGS["lam"], SETTINGS["mu"])
    return time.perf_counter() - t0
