"""Value semantics (``==`` and ``hash`` by type and fields) for the frozen constraint dataclasses, whose fields
hold numpy arrays: the dataclass-generated ``__eq__`` compared those with ``==`` and raised numpy's "truth value of
an array is ambiguous", and the generated ``__hash__`` raised "unhashable type: 'numpy.ndarray'"."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T", bound=type)


def same_value(a: Any, b: Any) -> bool:
    """Whether two field values are equal: arrays of the same shape and dtype kind with equal elements
    (``np.array_equal``: -0.0 equals 0.0, NaN never occurs, the constructors refuse it), slices by their start,
    stop and step, anything else (numbers, None, a nested constraint, a function) by its own ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.shape == b.shape
            and a.dtype.kind == b.dtype.kind
            and bool(np.array_equal(a, b))
        )
    return a is b or bool(a == b)


def value_key(v: Any) -> Any:
    """A hashable stand-in for a field value, equal for values :func:`same_value` calls equal: an array's shape,
    dtype kind and elements as Python numbers (whose hash maps -0.0 and 0.0, 1.0 and 1 alike); a slice (not
    hashable before Python 3.12) as its three parts."""
    if isinstance(v, np.ndarray):
        return ("ndarray", v.shape, v.dtype.kind, tuple(v.ravel().tolist()))
    if isinstance(v, slice):
        return ("slice", v.start, v.stop, v.step)
    return v


def value_semantics(cls: T) -> T:
    """Give a frozen dataclass (declared with ``eq=False``) ``__eq__`` and ``__hash__`` over its type and fields.

    ``a == b`` holds when ``type(a) is type(b)`` and every field is equal by :func:`same_value`; another type gives
    ``NotImplemented`` (so ``==`` is False). Equal objects hash alike. Equality is of the fields as stored, not of
    what they select: ``nodes=slice(0, 3)`` and ``nodes=[0, 1, 2]`` differ, as do ``node=-1`` and ``node=N-1``.
    Also ``__setstate__``, so that unpickled and deep-copied objects keep their arrays read-only."""
    names = tuple(f.name for f in fields(cls))

    def __eq__(self: Any, other: object) -> Any:
        if type(other) is not type(self):
            return NotImplemented
        return all(same_value(getattr(self, n), getattr(other, n)) for n in names)

    def __hash__(self: Any) -> int:
        return hash((type(self), *(value_key(getattr(self, n)) for n in names)))

    def __setstate__(self: Any, state: Any) -> None:
        # pickle and copy.deepcopy rebuild the fields without __post_init__, which made the arrays read-only:
        # without this, an unpickled or copied constraint's arrays could be written and its hash change
        # under a set or dict. Loading only: the pickled bytes stay those of the plain dataclass.
        attrs, slots = state if isinstance(state, tuple) else (state, None)
        for key, value in {**(attrs or {}), **(slots or {})}.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, key, value)

    __eq__.__qualname__ = f"{cls.__qualname__}.__eq__"
    __hash__.__qualname__ = f"{cls.__qualname__}.__hash__"
    __setstate__.__qualname__ = f"{cls.__qualname__}.__setstate__"
    setattr(cls, "__eq__", __eq__)
    setattr(cls, "__hash__", __hash__)
    setattr(cls, "__setstate__", __setstate__)
    return cls
