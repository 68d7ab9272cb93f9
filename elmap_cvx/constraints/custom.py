"""Custom constraints written in CVXPY, the hook that only the ``cvxpy:*`` solvers take."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ._value import value_semantics


@value_semantics
@dataclass(frozen=True, repr=False, eq=False)
class CvxpyConstraint:
    """Extra constraints written in CVXPY, DPP-compliant and convex; only ``cvxpy:*`` solvers take them.

    Two are equal when they hold the same callable (by its own ``==``: identity for a function, the same object
    and function for a bound method; the code is not compared) and the same name.

    Parameters
    ----------
    function : callable
        ``function(Y)`` gets the (N, d) node expression (affine in the backend's unit-free Variable, used like
        a Variable) and returns a list of CVXPY constraints.
    name : str, a label for messages
    """

    function: Callable
    name: str = ""

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise ValueError(f"CvxpyConstraint: function must be callable, got {self.function!r}")

    dim = None  # any dimension

    def __repr__(self) -> str:
        return f"CvxpyConstraint({self.name or getattr(self.function, '__name__', 'function')})"
