"""Constraints on the nodes of an elastic map, and their compiled form for the M-step solvers.

Every constraint works in any dimension d and names the nodes it acts on (each class below gives its equation).
Soft constraints (``ViaPoint(..., soft=True)``) are what the paper does (Sec. IV-B and its published code): node k of
the initial map is moved onto the point, and the point is inserted into the data G with a heavy weight, by default the
published rule ``w_c = (M + n) d`` (M demonstration points, n the number of constraint points inserted so far, this one
included, d the dimension: 2002 for one 1000 x 2 demo). The point then pulls on whichever node is nearest, so it is met
only approximately. Hard constraints (the default) are enforced exactly by the M-step solver at every EM iteration.

The constraint objects are frozen and compare and hash by value: equal when of the same type with equal fields
(arrays element by element), so ``c in constraints``, sets and dict keys work."""

from __future__ import annotations

# one module per kind of constraint, then the compiled form; the import paths stay those of the one-file module.
# The imports follow that module's order, which the API page (members_order: source) keeps.
from .infeasible import InfeasibleConstraints
from .via_point import ViaPoint
from .box import Box
from .half_space import HalfSpace
from .tube import Tube
from .custom import CvxpyConstraint
from .keep_out import Sphere, Capsule, KeepOut
from .constraint_set import Constraint, CONSTRAINT_TYPES, ConstraintSet, compile_constraints
from .soft import published_soft_weight, SoftInsertion, insert_soft, via_point_residuals
from .infeasible import _conflict as _conflict
from .precheck import _check_cheap_infeasibility as _check_cheap_infeasibility

# The names the classes' string annotations use (they were attributes of the one-file module too):
# typing.get_type_hints evaluates them in the module a class names as its own, which is this one (the
# __module__ loop below), not the module that defines the class.
from typing import Callable, Union  # noqa: E402, F401
import numpy as np  # noqa: E402, F401
from ..numerics.validate import NodeSelection  # noqa: E402, F401

__all__ = [
    "InfeasibleConstraints",
    "ViaPoint",
    "Box",
    "HalfSpace",
    "Tube",
    "CvxpyConstraint",
    "Sphere",
    "Capsule",
    "KeepOut",
    "Constraint",
    "CONSTRAINT_TYPES",
    "ConstraintSet",
    "compile_constraints",
    "published_soft_weight",
    "SoftInsertion",
    "insert_soft",
    "via_point_residuals",
]

# The public classes and functions keep the module they had when this package was one file, so pickles,
# tracebacks and reprs of the classes name them as before (elmap_cvx.constraints.ViaPoint, not
# elmap_cvx.constraints.via_point.ViaPoint); inspect.getsource of a class then looks in this file and fails.
for _public in (
    InfeasibleConstraints,
    ViaPoint,
    Box,
    HalfSpace,
    Tube,
    CvxpyConstraint,
    Sphere,
    Capsule,
    KeepOut,
    ConstraintSet,
    compile_constraints,
    published_soft_weight,
    SoftInsertion,
    insert_soft,
    via_point_residuals,
):
    _public.__module__ = __name__
del _public
