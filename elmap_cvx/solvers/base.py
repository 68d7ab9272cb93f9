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
    """What is fixed over a whole fit of the M-step of the module docstring.

    Parameters
    ----------
    stiffness_band : (3, N) ndarray
        E + S in LAPACK upper banded storage (:meth:`elmap_cvx.core.model.ElasticMap.stiffness_band`).
    dim : int
        The dimension d of the data.
    constraints : ConstraintSet
        The hard constraints compiled for N nodes (:func:`elmap_cvx.constraints.compile_constraints`).
    options : dict
        Solver options (names the backend's ``options`` accepts).
    """

    stiffness_band: np.ndarray
    dim: int
    constraints: ConstraintSet
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        """N, the number of nodes (columns of the stiffness band)."""
        return self.stiffness_band.shape[1]


class MStepSolver(ABC):
    """Base class of the M-step backends. Subclasses set ``name``, ``supports`` and ``options`` and implement
    :meth:`solve`; one instance serves a whole fit.

    Parameters
    ----------
    problem : MStepProblem
        The fit's problem; ``problem.options`` override the class's ``options``.

    Attributes
    ----------
    name : str
        The registry name.
    supports : frozenset of str
        The constraint kinds of :meth:`ConstraintSet.kinds` the backend enforces exactly.
    options : dict
        Accepted option names with their defaults.
    accept_inexact : bool
        Set by CertifiedMStep, which certifies every answer itself: an inexact answer may be returned.
    problem : MStepProblem
        As given.
    settings : dict
        ``options`` updated by ``problem.options``.

    Raises
    ------
    UnsupportedConstraint
        The problem has a constraint kind outside ``supports`` (the message names the constraint).
    ValueError
        An option the backend does not accept.
    """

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
        """New nodes: the minimiser of the M-step problem for one EM iteration.

        Parameters
        ----------
        v : (N,) ndarray
            Cluster shares V_ii / b (dimensionless).
        c : (N, d) ndarray
            Weighted cluster centres C_i / b [data units].
        y_prev : (N, d) ndarray
            The previous nodes, for warm starts and for nodes the energy leaves undetermined.

        Returns
        -------
        (N, d) ndarray
            The new nodes Y [data units].

        Raises
        ------
        SolverError
            The backend failed (its status is in the message).
        """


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
    """The box bounds of ``cs``; ConstraintSet fills both on construction.

    Parameters
    ----------
    cs : ConstraintSet

    Returns
    -------
    lower, upper : (N, d) ndarray
        +-inf where open [data units].
    """
    lower, upper = cs.lower, cs.upper
    assert lower is not None and upper is not None, "ConstraintSet.__post_init__ fills lower and upper"
    return lower, upper
