"""The M-step solver of a task: ``solver.name = "auto"`` tries the installed solvers in
:data:`SOLVER_PREFERENCE` order and takes the cheapest that enforces every hard constraint; a named
solver is checked to support them and to accept its options.
"""

from __future__ import annotations

from typing import (
    TYPE_CHECKING,
)

import numpy as np

from .. import solvers as solver_registry
from ..constraints import (
    ConstraintSet,
    InfeasibleConstraints,
    ViaPoint,
    compile_constraints,
)
from ..solvers.base import MStepProblem, SolverNotFound, UnsupportedConstraint
from .conflicts import _conflict_error, _first_failing
from .errors import FitError, SolverUnavailable, SolverUnsupported, TaskError

if TYPE_CHECKING:
    from .task import Task


#: Order in which ``solver.name = "auto"`` tries the installed M-step solvers: the one ``fit(solver="auto")``
#: uses (:data:`elmap_cvx.solvers.PREFERENCE`), then any other installed solver.
SOLVER_PREFERENCE = solver_registry.PREFERENCE


def _solver_order() -> list:
    installed = solver_registry.available()
    first = [n for n in SOLVER_PREFERENCE if n in installed]
    return first + [n for n in installed if n not in first]


def _choose_solver(task: Task, objs, keys, hard: ConstraintSet, band: np.ndarray, dim: int) -> tuple:
    spec = task.solver
    N = hard.n_nodes

    def problem(cs, options):
        return MStepProblem(band, dim, cs, dict(options))

    def instantiate_fails(cls, options):
        def fails(sub):
            try:
                cls(problem(compile_constraints(sub, N, dim), options))
            except (InfeasibleConstraints, UnsupportedConstraint) as e:
                return e
            except Exception:  # noqa: BLE001 - only the two kinds above matter for the culprit search
                return None
            return None

        return fails

    if spec.name == "auto":
        if spec.options:
            raise TaskError(
                "solver.options",
                'need an explicit solver.name: with name = "auto" the solver is only known after the check',
            )
        tried = []
        for name in _solver_order():
            cls = solver_registry.get(name)
            if not hard.kinds() <= set(cls.supports):
                continue
            try:
                cls(problem(hard, {}))
            except InfeasibleConstraints as exc:
                raise _conflict_error(objs, keys, exc, instantiate_fails(cls, {})) from None
            except UnsupportedConstraint as exc:
                tried.append(f"{name}: {exc}")
                continue
            except Exception as exc:  # noqa: BLE001 - a backend that cannot set up is skipped
                tried.append(f"{name}: {exc}")
                continue
            return name, True
        # no installed solver takes these constraints: name the first constraint none of them supports
        supported = set()
        for name in solver_registry.available():
            supported |= set(solver_registry.get(name).supports)
        culprit = None
        for obj, key in zip(objs, keys):
            if isinstance(obj, ViaPoint) and obj.soft:
                continue
            kinds = compile_constraints([obj], N, dim).kinds()
            if not kinds <= supported:
                culprit = (obj, key)
                break
        if culprit is not None:
            obj, key = culprit
            hint = "; use soft = true to insert it as a heavy data point" if isinstance(obj, ViaPoint) else ""
            raise SolverUnsupported(
                key,
                f"no installed M-step solver can enforce {obj!r} as a hard constraint "
                f"(installed: {', '.join(solver_registry.available())}){hint}",
            )
        raise SolverUnsupported(
            "solver.name", "no installed M-step solver can enforce these constraints together: " + "; ".join(tried)
        )
    try:
        cls = solver_registry.get(spec.name)
    except SolverNotFound as exc:
        raise SolverUnavailable("solver.name", str(exc)) from None
    unknown = sorted(set(spec.options) - set(cls.options))
    if unknown:
        raise TaskError(
            f"solver.options.{unknown[0]}",
            f"not accepted by solver {spec.name!r} (accepted: {', '.join(sorted(cls.options)) or 'none'})",
        )
    try:
        cls(problem(hard, spec.options))
    except InfeasibleConstraints as exc:
        raise _conflict_error(objs, keys, exc, instantiate_fails(cls, spec.options)) from None
    except UnsupportedConstraint as exc:
        j, _ = _first_failing(objs, instantiate_fails(cls, spec.options))
        able = [n for n in _solver_order() if hard.kinds() <= set(solver_registry.get(n).supports)]
        where = f" [{keys[j]}]" if j is not None else ""
        alt = f"; installed solvers that support these constraint kinds: {', '.join(able)}" if able else ""
        raise SolverUnsupported("solver.name", f"{exc}{where}{alt}") from None
    except ValueError as exc:
        raise TaskError("solver.options", str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - a backend that fails to set up
        raise FitError("solver.name", f"solver {spec.name!r} failed to set up: {exc}") from None
    return spec.name, False
