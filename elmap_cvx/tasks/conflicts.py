"""Naming the cause of infeasible hard constraints: compile them, and when that fails find the first
constraint (by task key) that fails, alone or with one earlier constraint.
"""

from __future__ import annotations

from typing import Callable, Optional, Sequence

from ..constraints import ConstraintSet, InfeasibleConstraints, compile_constraints
from .errors import ConstraintConflict, TaskError


def _first_failing(objs: Sequence, fails: Callable[[list], Optional[Exception]]) -> tuple:
    """(j, i): j the first index whose prefix objs[:j+1] fails, i < j an earlier index that fails
    together with j alone (None if j fails alone or only with several of the earlier ones)."""
    j = next((j for j in range(len(objs)) if fails(list(objs[: j + 1])) is not None), None)
    if j is None:
        return None, None
    if fails([objs[j]]) is not None:
        return j, None
    i = next((i for i in range(j) if fails([objs[i], objs[j]]) is not None), None)
    return j, i


def _conflict_error(objs, keys, exc: Exception, fails) -> ConstraintConflict:
    j, i = _first_failing(objs, fails)
    if j is None:
        return ConstraintConflict("constraints", str(exc))
    if i is None:
        others = "" if fails([objs[j]]) is not None else "conflicts with the constraints before it: "
        return ConstraintConflict(keys[j], f"{others}{exc}")
    return ConstraintConflict(keys[j], f"conflicts with {keys[i]}: {exc}")


def _compile(objs, keys, N: int, dim: int) -> ConstraintSet:
    def fails(sub):
        try:
            compile_constraints(sub, N, dim)
        except InfeasibleConstraints as e:
            return e
        return None

    try:
        return compile_constraints(objs, N, dim)
    except InfeasibleConstraints as exc:
        raise _conflict_error(objs, keys, exc, fails) from None
    except ValueError as exc:
        raise TaskError("constraints", str(exc)) from None
