"""The elmap_cvx.constraints package: what the split of the one-file module (33b3911) promises (the names, the
module the public objects report, their pickles and traceback lines), and the value semantics of the constraint
objects (``==`` and ``hash`` by type and fields; the dataclass-generated ones raised on the array fields)."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import pickle
import traceback
from typing import Any, Callable

import numpy as np
import pytest

import elmap_cvx.constraints as C

# --- the package keeps the one-file module's face ----------------------------------------------------------------

# what elmap_cvx/constraints.py exported before 33b3911: its __all__ and the two private helpers other modules use
OLD_NAMES = {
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
}
OLD_PRIVATE = {"_conflict", "_check_cheap_infeasibility"}
# the classes and functions among them (Constraint is a Union, CONSTRAINT_TYPES a tuple)
OLD_CLASSES_AND_FUNCTIONS = OLD_NAMES - {"Constraint", "CONSTRAINT_TYPES"}


def test_the_names_of_the_one_file_module_are_still_attributes():
    assert set(C.__all__) == OLD_NAMES
    missing = sorted(n for n in OLD_NAMES | OLD_PRIVATE if not hasattr(C, n))
    assert missing == []


def test_public_classes_and_functions_report_the_package_as_their_module():
    found = {n for n in C.__all__ if inspect.isclass(getattr(C, n)) or inspect.isfunction(getattr(C, n))}
    assert found == OLD_CLASSES_AND_FUNCTIONS
    wrong = {n: getattr(C, n).__module__ for n in found if getattr(C, n).__module__ != "elmap_cvx.constraints"}
    assert wrong == {}


# Pickles written by the one-file module (tree 8673d58, the parent of 33b3911; protocol 4). Objects without numpy
# arrays only: an array's pickle names numpy's own module, which moved between numpy 1 and 2.
OLD_PICKLES: list[tuple[Callable[[], Any], bytes]] = [
    (
        lambda: C.CvxpyConstraint(len, "n"),
        b"\x80\x04\x95^\x00\x00\x00\x00\x00\x00\x00\x8c\x15elmap_cvx.constraints\x94\x8c\x0fCvxpyConstraint\x94\x93"
        b"\x94)\x81\x94}\x94(\x8c\x08function\x94\x8c\x08builtins\x94\x8c\x03len\x94\x93\x94\x8c\x04name\x94\x8c\x01n"
        b"\x94ub.",
    ),
    (
        lambda: C.InfeasibleConstraints("x"),
        b"\x80\x04\x95;\x00\x00\x00\x00\x00\x00\x00\x8c\x15elmap_cvx.constraints\x94\x8c\x15InfeasibleConstraints\x94"
        b"\x93\x94\x8c\x01x\x94\x85\x94R\x94.",
    ),
    (
        lambda: C.compile_constraints,
        b"\x80\x04\x951\x00\x00\x00\x00\x00\x00\x00\x8c\x15elmap_cvx.constraints\x94\x8c\x13compile_constraints\x94"
        b"\x93\x94.",
    ),
]


@pytest.mark.parametrize("make, old", OLD_PICKLES, ids=["CvxpyConstraint", "InfeasibleConstraints", "function"])
def test_pickles_are_those_of_the_one_file_module(make, old):
    assert pickle.dumps(make(), protocol=4) == old
    back = pickle.loads(old)
    if isinstance(back, Exception):
        assert type(back) is C.InfeasibleConstraints and back.args == ("x",)
    else:
        assert back == make()


def every_kind() -> list[Any]:
    """One object of every public class that has instances."""
    return [
        C.ViaPoint([1.0, 2.0], node=3),
        C.ViaPoint([1.0, 2.0], phase=0.5, radius=0.1),
        C.ViaPoint([1.0, 2.0], node=-1, soft=True, weight=5.0),
        C.Box([0.0, 0.0], [1.0, 2.0], nodes=[1, 2]),
        C.HalfSpace([0.0, 1.0], 0.5, nodes=slice(0, 3)),
        C.Tube(np.array([[0.0, 0.0], [1.0, 1.0]]), 0.2),
        C.Sphere([0.0, 0.0], 1.0),
        C.Capsule([0.0, 0.0], [1.0, 0.0], 0.3),
        C.KeepOut(C.Box([0.0, 0.0], [1.0, 1.0]), margin=0.1),
        C.CvxpyConstraint(len, "n"),
        C.SoftInsertion(np.arange(2), np.zeros((2, 2)), np.ones(2)),
        C.InfeasibleConstraints("x"),
        C.compile_constraints([C.ViaPoint([1.0, 2.0], node=3)], 10, 2),
    ]


@pytest.mark.parametrize("obj", every_kind(), ids=lambda o: type(o).__name__)
def test_pickles_name_the_package_not_a_submodule(obj):
    """A class pickles as module + qualname: elmap_cvx.constraints.ViaPoint, never .via_point.ViaPoint."""
    data = pickle.dumps(obj)
    assert b"elmap_cvx.constraints" in data
    assert b"elmap_cvx.constraints." not in data  # no submodule: elmap_cvx.constraints.via_point, ...
    assert type(pickle.loads(data)) is type(obj)
    if isinstance(obj, C.ViaPoint):
        assert b"via_point" not in data


def test_the_traceback_line_names_the_package():
    with pytest.raises(C.InfeasibleConstraints) as info:  # node 3 pinned 1.14 away from the 0.2 tube's centre
        C.compile_constraints([C.ViaPoint([1.0, 2.0], node=3), C.Tube(np.array([[0.0, 0.0], [1.0, 1.0]]), 0.2)], 10, 2)
    line = traceback.format_exception_only(type(info.value), info.value)[-1]
    assert line.startswith("elmap_cvx.constraints.InfeasibleConstraints: ")


# --- value semantics ---------------------------------------------------------------------------------------------


def f_one(Y):
    return []


def f_two(Y):
    return []


# For every constraint class: the keyword arguments of a base object, and for every field one or more objects that
# differ from the base in that field alone (the other fields as in the base).
BASES: dict[type, dict[str, Any]] = {
    C.ViaPoint: dict(position=[1.0, 2.0], node=3),
    C.Box: dict(lower=[0.0, -np.inf], upper=[1.0, 2.0], nodes=[1, 2]),
    C.HalfSpace: dict(normal=[0.0, 1.0], offset=0.5, nodes=slice(0, 3)),
    C.Tube: dict(reference=[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]], radius=0.2),
    C.Sphere: dict(centre=[0.0, 1.0], radius=1.0),
    C.Capsule: dict(a=[0.0, 0.0], b=[1.0, 0.0], radius=0.3),
    C.KeepOut: dict(region=C.Sphere([0.0, 1.0], 1.0), margin=0.1),
    C.CvxpyConstraint: dict(function=f_one, name="n"),
}
# (class, field changed, keyword arguments); phase and weight need a base of their own (node=None; soft=True)
VARIANTS: list[tuple[type, str, dict[str, Any], dict[str, Any]]] = [
    (C.ViaPoint, "position", BASES[C.ViaPoint], dict(position=[1.0, 2.5])),
    (C.ViaPoint, "position", BASES[C.ViaPoint], dict(position=[1.0, 2.0, 0.0])),
    (C.ViaPoint, "node", BASES[C.ViaPoint], dict(node=4)),
    (C.ViaPoint, "node", BASES[C.ViaPoint], dict(node=-1)),
    (C.ViaPoint, "phase", dict(position=[1.0, 2.0], phase=0.5), dict(phase=0.25)),
    (C.ViaPoint, "radius", BASES[C.ViaPoint], dict(radius=0.1)),
    (C.ViaPoint, "soft", BASES[C.ViaPoint], dict(soft=True)),
    (C.ViaPoint, "weight", dict(position=[1.0, 2.0], node=3, soft=True), dict(weight=5.0)),
    (C.ViaPoint, "weight", dict(position=[1.0, 2.0], node=3, soft=True, weight=5.0), dict(weight=6.0)),
    (C.Box, "lower", BASES[C.Box], dict(lower=[0.0, -1.0])),
    (C.Box, "upper", BASES[C.Box], dict(upper=[1.0, np.inf])),
    (C.Box, "nodes", BASES[C.Box], dict(nodes=[1, 3])),
    (C.Box, "nodes", BASES[C.Box], dict(nodes=[1, 2, 3])),
    (C.Box, "nodes", BASES[C.Box], dict(nodes=None)),
    (C.Box, "nodes", BASES[C.Box], dict(nodes=slice(1, 3))),
    (C.HalfSpace, "normal", BASES[C.HalfSpace], dict(normal=[1.0, 1.0])),
    (C.HalfSpace, "offset", BASES[C.HalfSpace], dict(offset=-0.5)),
    (C.HalfSpace, "nodes", BASES[C.HalfSpace], dict(nodes=slice(0, 4))),
    (C.HalfSpace, "nodes", BASES[C.HalfSpace], dict(nodes=slice(0, 3, 2))),
    (C.HalfSpace, "nodes", BASES[C.HalfSpace], dict(nodes=[0, 1, 2])),
    (C.Tube, "reference", BASES[C.Tube], dict(reference=[[0.0, 0.0], [1.0, 1.0], [2.0, 0.5]])),
    (C.Tube, "reference", BASES[C.Tube], dict(reference=[[0.0, 0.0], [1.0, 1.0]])),
    (C.Tube, "reference", BASES[C.Tube], dict(reference=[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])),
    (C.Tube, "radius", BASES[C.Tube], dict(radius=0.3)),
    (C.Tube, "nodes", BASES[C.Tube], dict(nodes=[0])),
    (C.Sphere, "centre", BASES[C.Sphere], dict(centre=[0.0, -1.0])),
    (C.Sphere, "radius", BASES[C.Sphere], dict(radius=2.0)),
    (C.Capsule, "a", BASES[C.Capsule], dict(a=[0.0, 0.1])),
    (C.Capsule, "b", BASES[C.Capsule], dict(b=[1.0, 1.0])),
    (C.Capsule, "radius", BASES[C.Capsule], dict(radius=0.4)),
    (C.KeepOut, "region", BASES[C.KeepOut], dict(region=C.Sphere([0.0, 1.0], 1.5))),
    (C.KeepOut, "region", BASES[C.KeepOut], dict(region=C.Capsule([0.0, 1.0], [0.0, 1.0], 1.0))),
    (C.KeepOut, "region", BASES[C.KeepOut], dict(region=C.Box([-1.0, 0.0], [1.0, 2.0]))),
    (C.KeepOut, "margin", BASES[C.KeepOut], dict(margin=0.0)),
    (C.CvxpyConstraint, "function", BASES[C.CvxpyConstraint], dict(function=f_two)),  # the same code, another function
    (C.CvxpyConstraint, "function", BASES[C.CvxpyConstraint], dict(function=lambda Y: [])),
    (C.CvxpyConstraint, "name", BASES[C.CvxpyConstraint], dict(name="m")),
]


def test_every_field_of_every_constraint_class_is_varied():
    """A field added to a class later must be added to VARIANTS, or its effect on == goes untested."""
    for cls in BASES:
        varied = {field for c, field, _, _ in VARIANTS if c is cls}
        assert varied == {f.name for f in dataclasses.fields(cls)}, cls.__name__
    assert set(BASES) == set(C.CONSTRAINT_TYPES) | {C.Sphere, C.Capsule}


@pytest.mark.parametrize("cls, field, base, change", VARIANTS, ids=[f"{v[0].__name__}.{v[1]}" for v in VARIANTS])
def test_one_field_changed_gives_unequal(cls, field, base, change):
    a, b = cls(**base), cls(**{**base, **change})
    assert not (a == b) and not (b == a)
    assert a != b and b != a
    assert len({a, b}) == 2
    assert a not in [b] and b in [a, b]


@pytest.mark.parametrize("cls, field, base, change", VARIANTS, ids=[f"{v[0].__name__}.{v[1]}" for v in VARIANTS])
def test_one_field_changed_gives_another_hash(cls, field, base, change):
    # not required by the hash contract, but a hash that ignores a field (or every field) puts all the
    # variants of a constraint in one bucket of a set or dict; over Python's tuple hash a collision here is
    # a 2^-64 event
    assert hash(cls(**base)) != hash(cls(**{**base, **change}))


@pytest.mark.parametrize("cls", list(BASES), ids=lambda c: c.__name__)
def test_equal_arguments_give_equal_objects_with_equal_hashes(cls):
    a, b = cls(**BASES[cls]), cls(**copy.deepcopy(BASES[cls]))
    assert a is not b
    assert a == b and b == a and not (a != b)
    assert hash(a) == hash(b)
    assert a in [b] and [C.Sphere([5.0, 5.0], 1.0), b].index(a) == 1
    assert len({a, b}) == 1 and {a: "value"}[b] == "value"
    assert pickle.loads(pickle.dumps(a)) == a and copy.deepcopy(a) == a and dataclasses.replace(a) == a
    assert hash(pickle.loads(pickle.dumps(a))) == hash(a)


# pairs that are equal although built from different inputs: numpy's == and Python's == say so, so must we
EQUAL_PAIRS: list[tuple[Any, Any]] = [
    (C.ViaPoint([-0.0, 2.0], node=3), C.ViaPoint([0.0, 2.0], node=3)),
    (C.ViaPoint([1, 2], node=3), C.ViaPoint(np.array([1.0, 2.0], dtype=np.float32), node=np.int64(3))),
    (C.ViaPoint([1.0, 2.0], phase=0.5), C.ViaPoint([1.0, 2.0], phase=np.float64(0.5))),
    (C.ViaPoint([1.0, 2.0], phase=1), C.ViaPoint([1.0, 2.0], phase=1.0)),
    (C.ViaPoint([[1.0], [2.0]], node=0), C.ViaPoint((1.0, 2.0), node=0)),  # flattened on construction
    (C.Box([0, -np.inf], [1, 2], nodes=(1, 2)), C.Box([0.0, -np.inf], [1.0, 2.0], nodes=np.array([1, 2]))),
    (C.HalfSpace([0, 1], -0.0, nodes=slice(0, 3)), C.HalfSpace([0.0, 1.0], 0.0, nodes=slice(np.int64(0), 3))),
    (C.Sphere([0.0, -0.0], 1), C.Sphere([0.0, 0.0], 1.0)),
    (C.KeepOut(C.Sphere([-0.0, 1.0], 1.0), margin=0), C.KeepOut(C.Sphere([0.0, 1.0], 1.0), margin=0.0)),
]


@pytest.mark.parametrize("a, b", EQUAL_PAIRS, ids=lambda o: repr(o))
def test_equal_values_from_different_inputs_hash_alike(a, b):
    assert a == b and b == a and hash(a) == hash(b) and len({a, b}) == 1


def test_a_constraint_compared_with_something_else_is_unequal_and_does_not_raise():
    via = C.ViaPoint([1.0, 2.0], node=3)
    others = [None, "ViaPoint", 3, (1.0, 2.0), [1.0, 2.0], {"position": [1.0, 2.0]}, object(), C.ViaPoint]
    others += [C.Sphere([1.0, 2.0], 1.0), C.KeepOut(C.Sphere([1.0, 2.0], 1.0)), C.Box([1.0, 2.0], [1.0, 2.0])]
    for other in others:
        assert (via == other) is False and (other == via) is False and via != other
    assert via not in others
    # same fields, another class: a Sphere and a KeepOut's Sphere are equal, a Box and a KeepOut are not
    box = C.Box([0.0, 0.0], [1.0, 1.0])
    assert C.KeepOut(box).region == box and C.KeepOut(box) != box
    # a subclass is another type
    sub = type("SubSphere", (C.Sphere,), {})
    assert sub([0.0, 0.0], 1.0) != C.Sphere([0.0, 0.0], 1.0)


def test_a_list_of_mixed_constraints_supports_in_index_remove_and_sets():
    """What a user who keeps constraints in a list does; every one of these raised before."""
    cons = [
        C.ViaPoint([0.0, 0.0], node=0),
        C.Box([-1.0, -1.0], [1.0, 1.0]),
        C.HalfSpace([0.0, -1.0], 0.0, nodes=[1, 2]),
        C.Tube([[0.0, 0.0], [1.0, 1.0]], 0.2),
        C.KeepOut(C.Capsule([0.5, 0.5], [0.5, 0.7], 0.1), margin=0.05),
        C.ViaPoint([1.0, 1.0], node=-1),
    ]
    again = [C.ViaPoint([1.0, 1.0], node=-1), C.HalfSpace([0.0, -1.0], 0.0, nodes=[1, 2])]
    assert [cons.index(c) for c in again] == [5, 2]
    assert C.ViaPoint([1.0, 1.0], node=0) not in cons
    assert len(set(cons + again)) == len(cons)
    assert dict.fromkeys(cons + again).keys() == dict.fromkeys(cons).keys()
    cons.remove(again[1])
    assert len(cons) == 5 and again[1] not in cons


def test_cvxpy_constraint_equality_is_that_of_its_callable():
    """The code of a function is not compared: equal only with the same function object (or a bound method of the
    same object and function, which Python calls equal)."""

    class Limits:
        def rows(self, Y):
            return []

    lim = Limits()
    assert C.CvxpyConstraint(f_one) == C.CvxpyConstraint(f_one)
    assert C.CvxpyConstraint(lim.rows) == C.CvxpyConstraint(lim.rows)  # two bound-method objects
    assert hash(C.CvxpyConstraint(lim.rows)) == hash(C.CvxpyConstraint(lim.rows))
    assert C.CvxpyConstraint(lim.rows) != C.CvxpyConstraint(Limits().rows)
    assert C.CvxpyConstraint(f_one) != C.CvxpyConstraint(f_two)


def test_objects_stay_frozen_with_the_same_repr():
    via = C.ViaPoint([1.0, 2.0], node=3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        via.node = 4  # type: ignore[misc]
    with pytest.raises(ValueError):
        via.position[0] = 5.0  # read-only: a hash cannot change under a dict
    assert repr(via) == "ViaPoint([1.0, 2.0], node=3)"
    assert repr(C.KeepOut(C.Sphere([0.0, 1.0], 1.0), margin=0.1)) == "KeepOut(Sphere([0.0, 1.0], 1), margin=0.1)"


# value equality relies on there being no NaN (NaN != NaN would make an object unequal to itself)
NAN_INPUTS: list[Callable[[], Any]] = [
    lambda: C.ViaPoint([np.nan, 0.0], node=0),
    lambda: C.ViaPoint([0.0, 0.0], phase=np.nan),
    lambda: C.ViaPoint([0.0, 0.0], node=0, radius=np.nan),
    lambda: C.ViaPoint([0.0, 0.0], node=0, soft=True, weight=np.nan),
    lambda: C.Box([np.nan, 0.0], [1.0, 1.0]),
    lambda: C.Box([0.0, 0.0], [1.0, np.nan]),
    lambda: C.HalfSpace([np.nan, 1.0], 0.0),
    lambda: C.HalfSpace([0.0, 1.0], np.nan),
    lambda: C.Tube([[0.0, 0.0], [np.nan, 1.0]], 0.2),
    lambda: C.Tube([[0.0, 0.0], [1.0, 1.0]], np.nan),
    lambda: C.Sphere([np.nan, 0.0], 1.0),
    lambda: C.Sphere([0.0, 0.0], np.nan),
    lambda: C.Capsule([np.nan, 0.0], [1.0, 0.0], 0.3),
    lambda: C.Capsule([0.0, 0.0], [1.0, np.nan], 0.3),
    lambda: C.Capsule([0.0, 0.0], [1.0, 0.0], np.nan),
    lambda: C.KeepOut(C.Sphere([0.0, 0.0], 1.0), margin=np.nan),
]


@pytest.mark.parametrize("make", NAN_INPUTS)
def test_no_field_can_hold_nan(make):
    with pytest.raises(ValueError):
        make()


def _array_fields(obj: Any) -> list[np.ndarray]:
    return [v for v in vars(obj).values() if isinstance(v, np.ndarray)]


@pytest.mark.parametrize("cls", list(BASES), ids=lambda c: c.__name__)
def test_unpickled_and_copied_constraints_keep_their_arrays_read_only(cls):
    # pickle and deepcopy skip __post_init__; a writeable array would let the hash change under a set or dict
    obj = cls(**BASES[cls])
    for back in (pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj), copy.copy(obj)):
        arrays = _array_fields(back) + [
            a for v in vars(back).values() if hasattr(v, "__dataclass_fields__") for a in _array_fields(v)
        ]
        assert all(not a.flags.writeable for a in arrays), cls.__name__
        assert back == obj and hash(back) == hash(obj)
        for a in arrays:
            with pytest.raises(ValueError):
                a[...] = 0.0


def test_every_constraint_class_has_array_fields_to_check():
    # the test above checks something for every class that holds arrays (CvxpyConstraint holds none)
    holders = {cls for cls in BASES if _array_fields(cls(**BASES[cls]))}
    assert holders >= set(BASES) - {C.CvxpyConstraint, C.KeepOut}


def test_type_hints_of_every_class_resolve():
    # typing.get_type_hints evaluates string annotations in the module a class reports (elmap_cvx.constraints)
    import typing

    classes = [o for o in vars(C).values() if inspect.isclass(o) and o.__module__ == C.__name__]
    assert {c.__name__ for c in classes} >= {"ViaPoint", "Box", "KeepOut", "CvxpyConstraint", "ConstraintSet"}
    for cls in classes:
        typing.get_type_hints(cls)
