"""The question every M-step solver answers, and the errors they raise.

For a fixed assignment of data points to nodes the M-step minimises the energy of eqs. (1)-(3),

    min_Y  tr(Y^T (diag(v) + E + S) Y) - 2 tr(c^T Y)   subject to the hard constraints,

with v_i = V_ii / b (cluster weight over total weight, dimensionless) and c_i = C_i / b (weighted
cluster centre times cluster share, data units). Without constraints the minimiser solves
(diag(v) + E + S) Y = c. A solver is built once per fit (so it may factorise, compile or warm-start)
and then called once per EM iteration.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..constraints import ConstraintSet


class SolverError(RuntimeError):
    """An M-step solver failed (its status is in the message)."""


class SolverNotFound(ValueError):
    """The requested M-step solver is unknown or its package is not installed."""


class UnsupportedConstraint(ValueError):
    """The chosen M-step solver cannot enforce one of the given constraints."""


@dataclass(frozen=True)
class MStepProblem:
    """What is fixed over a whole fit: the stiffness band E + S (3, N), the dimension d, the hard
    constraints compiled for N nodes (:class:`elmap_cvx.constraints.ConstraintSet`) and solver options."""

    stiffness_band: np.ndarray
    dim: int
    constraints: ConstraintSet
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        """N, the number of nodes (columns of the stiffness band)."""
        return self.stiffness_band.shape[1]


class MStepSolver(ABC):
    """Base class of the M-step backends. Subclasses set ``name``, ``supports`` (the constraint kinds
    of :meth:`ConstraintSet.kinds` they enforce exactly) and ``options`` (accepted option names with
    their defaults), and implement :meth:`solve`."""

    name: str = ""
    supports: frozenset[str] = frozenset()
    options: dict[str, Any] = {}
    #: set by CertifiedMStep, which certifies every answer itself: an inexact answer may be returned
    accept_inexact: bool = False

    def __init__(self, problem: MStepProblem) -> None:
        missing = problem.constraints.kinds() - set(self.supports)
        if missing:
            culprit = _first_of_kind(problem.constraints, sorted(missing)[0])
            raise UnsupportedConstraint(
                f"solver {self.name!r} cannot enforce {culprit} as a hard constraint "
                f"(it supports: {', '.join(sorted(self.supports)) or 'no constraints'}); "
                "use soft=True for via-points to insert them as heavy data points as the paper does, "
                "or choose another solver (elmap_cvx.solvers.available())"
            )
        unknown = set(problem.options) - set(self.options)
        if unknown:
            raise ValueError(
                f"solver_options: {sorted(unknown)} not accepted by solver {self.name!r} "
                f"(accepted: {', '.join(sorted(self.options)) or 'none'})"
            )
        self.problem = problem
        self.settings = {**self.options, **problem.options}

    @abstractmethod
    def solve(self, v: np.ndarray, c: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        """New nodes (N, d) from cluster shares v (N,), weighted centres c (N, d) and the previous
        nodes y_prev (N, d, used for warm starts and for nodes the energy leaves undetermined)."""


def _first_of_kind(cs: ConstraintSet, kind: str) -> str:
    from ..constraints import Box, CvxpyConstraint, HalfSpace, Tube, ViaPoint

    match = {
        "pins": lambda c: isinstance(c, ViaPoint) and not c.soft and c.radius == 0,
        "balls": lambda c: isinstance(c, ViaPoint) and not c.soft and c.radius > 0,
        "bounds": lambda c: isinstance(c, Box),
        "halfspaces": lambda c: isinstance(c, HalfSpace),
        "tubes": lambda c: isinstance(c, Tube),
        "custom": lambda c: isinstance(c, CvxpyConstraint),
    }[kind]
    return next((repr(c) for c in cs.objects if match(c)), kind)


def box_bounds(cs: ConstraintSet) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) (N, d) of ``cs``, +-inf where open; ConstraintSet fills both on construction."""
    lower, upper = cs.lower, cs.upper
    assert lower is not None and upper is not None, "ConstraintSet.__post_init__ fills lower and upper"
    return lower, upper
