"""Registry of M-step solvers.

Every backend answers the same question (:class:`~.base.MStepProblem`: given the clusters, return the
nodes); :func:`elmap_cvx.fit` runs the chosen one through :class:`~.certified.CertifiedMStep`, which
poses the problem in a unit-free frame and certifies every answer. Each backend is a module of this
package that defines ``SOLVERS = {name: class}``; modules are discovered at import. A backend whose
package is missing defines ``MISSING = {name: install hint}`` instead, so that asking for it raises
:class:`SolverNotFound` with that hint.
"""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np

from .base import MStepProblem, MStepSolver, SolverError, SolverNotFound, UnsupportedConstraint

_REGISTRY: dict[str, type[MStepSolver]] = {}
_MISSING: dict[str, str] = {}


def _discover() -> None:
    for info in pkgutil.iter_modules(__path__):
        if info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        _REGISTRY.update(getattr(module, "SOLVERS", {}))
        _MISSING.update(getattr(module, "MISSING", {}))


def register(name: str, cls: type[MStepSolver]) -> None:
    """Add a user-defined M-step backend under ``name`` (replacing one of that name).

    Parameters
    ----------
    name : str
        The name ``fit(..., solver=name)`` asks for.
    cls : type
        A subclass of :class:`MStepSolver`.

    Raises
    ------
    ValueError
        ``cls`` is not an MStepSolver subclass.
    """
    if not (isinstance(cls, type) and issubclass(cls, MStepSolver)):
        raise ValueError(f"register: {cls!r} is not an MStepSolver subclass")
    _REGISTRY[name] = cls


def available() -> list[str]:
    """Names of the M-step solvers that work on this machine.

    Returns
    -------
    list of str
        The registered names, sorted (a new list each call).
    """
    return sorted(_REGISTRY)


#: Order in which ``solver="auto"`` tries the installed backends: the cheapest exact one that enforces
#: every hard constraint (closed-form without constraints, kkt for pins, active-set for pins, boxes and
#: axis-aligned half-spaces), then general QP backends (oblique half-spaces), then conic ones (balls,
#: tubes, custom CVXPY constraints).
PREFERENCE = (
    "closed-form",
    "kkt",
    "active-set",
    "osqp",
    "piqp",
    "qpsolvers:clarabel",
    "qpsolvers:quadprog",
    "qpsolvers:proxqp",
    "qpsolvers:daqp",
    "qpsolvers:highs",
    "qpsolvers:piqp",
    "qpsolvers:osqp",
    "qpsolvers:scs",
    "cvxpy:CLARABEL",
    "cvxpy:SCS",
    "cvxpy:ECOS",
    "cvxpy:MOSEK",
)


def candidates(problem: MStepProblem) -> list[str]:
    """Every installed backend that enforces all hard constraints of ``problem``.

    Parameters
    ----------
    problem : MStepProblem
        The fit's M-step problem (its compiled constraints decide).

    Returns
    -------
    list of str
        Names in the order of :data:`PREFERENCE`, then any other installed one (active-set only with
        axis-aligned half-spaces).

    Raises
    ------
    UnsupportedConstraint
        No installed backend enforces these constraint kinds together (the message names them).
    """
    kinds = frozenset(problem.constraints.kinds())
    oblique = any(np.count_nonzero(normal) != 1 for _, normal, _ in problem.constraints.halfspaces)
    # the answer depends on nothing else: cached on these and the registry's names, classes and supports
    key: tuple | None = (kinds, oblique, tuple([(name, cls, cls.supports) for name, cls in _REGISTRY.items()]))
    try:
        out = _CANDIDATES.get(key)  # type: ignore[arg-type]
    except TypeError:  # a backend's ``supports`` is a plain (unhashable) set: no caching
        key, out = None, None
    if out is None:
        out = _candidates(kinds, oblique)
        if key is not None:
            if len(_CANDIDATES) >= 64:
                _CANDIDATES.clear()
            _CANDIDATES[key] = out
    if not out:
        raise UnsupportedConstraint(
            f"no installed M-step solver enforces these constraint kinds together: "
            f"{', '.join(sorted(kinds))}; installed: {', '.join(available())}"
        )
    return list(out)


#: :func:`candidates` by (constraint kinds, oblique half-spaces present, registry entries)
_CANDIDATES: dict[tuple, tuple[str, ...]] = {}


def _candidates(kinds: frozenset[str], oblique: bool) -> tuple[str, ...]:
    """The registered backends, in :data:`PREFERENCE` order, that enforce ``kinds`` (active-set not with
    ``oblique`` half-spaces)."""
    names = [n for n in PREFERENCE if n in _REGISTRY] + sorted(set(_REGISTRY) - set(PREFERENCE))
    out = []
    for name in names:
        if not kinds <= set(_REGISTRY[name].supports):
            continue
        if name == "active-set" and oblique:
            continue  # active-set takes axis-aligned half-spaces only
        out.append(name)
    return tuple(out)


def choose(problem: MStepProblem) -> str:
    """The first of :func:`candidates`: what ``solver="auto"`` starts with.

    Parameters
    ----------
    problem : MStepProblem
        The fit's M-step problem.

    Returns
    -------
    str
        A solver name.

    Raises
    ------
    UnsupportedConstraint
        No installed backend enforces the problem's constraints.
    """
    return candidates(problem)[0]


def get(name: str) -> type[MStepSolver]:
    """The solver class registered as ``name``.

    Parameters
    ----------
    name : str
        A name of :func:`available`, e.g. ``"closed-form"``, ``"osqp"``, ``"cvxpy:CLARABEL"``.

    Returns
    -------
    type
        The MStepSolver subclass.

    Raises
    ------
    SolverNotFound
        Unknown ``name``, or its package is not installed (the message gives the install hint).
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in _MISSING:
        raise SolverNotFound(f"solver {name!r} is not installed: {_MISSING[name]}")
    raise SolverNotFound(f"unknown solver {name!r}; available: {', '.join(available())}")


_discover()

__all__ = [
    "MStepProblem",
    "MStepSolver",
    "SolverError",
    "SolverNotFound",
    "UnsupportedConstraint",
    "PREFERENCE",
    "available",
    "candidates",
    "choose",
    "get",
    "register",
]
