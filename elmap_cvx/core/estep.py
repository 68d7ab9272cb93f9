"""The E-step of Algorithm 1 (lines 4-6): the exact nearest node of every data point.

Two implementations give the same exact assignment: the NumPy reference
(:class:`~elmap_cvx.core._estep_numpy.NearestNodes`, its docstring explains the bounds that make it
cheap across EM iterations) and its Numba-compiled twin
(:class:`~elmap_cvx.core.compiled.CompiledNearestNodes`). :func:`nearest_nodes` picks one.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ._estep_numpy import _WINDOW, NearestNodes, representatives

__all__ = ["EStep", "NearestNodes", "nearest_nodes", "representatives"]


class EStep(Protocol):
    """What :func:`nearest_nodes` returns (and :class:`~elmap_cvx.core.monotone.MonotoneAssignment` is):
    called once per EM iteration with the nodes Y (N, d), it returns the assignment (M,) of every data
    row to a node and the distance (M,) [data units] to it."""

    def __call__(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def nearest_nodes(G: np.ndarray, window: int = _WINDOW, backend: str = "auto") -> EStep:
    """The E-step object for the data G (M, d): ``backend`` "compiled" (:mod:`elmap_cvx.core.compiled`,
    needs Numba), "numpy" (:class:`NearestNodes`) or "auto" (compiled where Numba is installed and
    the data lie within its range, |g| < 1e100, and ``compiled.ENABLED``). Both give the same exact
    assignment."""
    if backend not in ("auto", "compiled", "numpy"):
        raise ValueError(f"backend must be 'auto', 'compiled' or 'numpy', got {backend!r}")
    if backend != "numpy":
        from . import compiled  # imported on first use: Numba takes ~0.3 s to import

        if backend == "compiled" and not compiled.AVAILABLE:
            raise ImportError("the compiled E-step needs numba: pip install numba")
        G_arr = np.asarray(G, dtype=float)
        if backend == "compiled" or (compiled.ENABLED and compiled._safe(G_arr)):
            return compiled.CompiledNearestNodes(G_arr, window)
    return NearestNodes(G, window)
