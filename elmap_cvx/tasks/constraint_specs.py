"""The ``[[constraints]]`` tables of a task file: the position constraints' specifications (via-points,
presses, boxes, half-spaces, tubes, keep-out regions) and their parser. The orientation constraints'
specs live in :mod:`~elmap_cvx.tasks.robot_setup`; :mod:`~elmap_cvx.tasks.schema` re-exports all of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from .errors import ConstraintConflict, TaskError
from .robot_setup import (
    ORIENTATION_CONSTRAINT_KEYS,
    ORIENTATION_TYPES,
    _parse_orientation_constraint,
)
from .values import (
    _boolean,
    _check_keys,
    _integer,
    _item,
    _join,
    _nodes,
    _number,
    _relative_path,
    _string,
    _table,
    _vector,
    show,
)


POSITION_TYPES = ("via-point", "presses", "box", "half-space", "tube", "keep-out")
CONSTRAINT_TYPES = POSITION_TYPES + ORIENTATION_TYPES  # the orientation types need map.orientations = true
KEEP_OUT_SHAPES = {"sphere": ("centre", "radius"), "capsule": ("a", "b", "radius"), "box": ("lower", "upper")}
AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class ViaPointSpec:
    """``type = "via-point"`` (keys: examples/README.md).

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    position : tuple of float or str
        The point [data units], or "start"/"end" of the reference demonstration.
    node : int or None
        The node (negative from the end).
    phase : float or None
        Phase in [0, 1]: node round(phase (N - 1)); neither given: the nearest free node of the initial map.
    radius : float
        > 0: within a ball of that radius (hard only) [data units].
    soft : bool
        Soft via-point (a heavy data point, as in the paper).
    weight : float or None
        Weight of a soft via-point (None: the paper's (M + n) d).
    type : str
        ``"via-point"``.
    """

    key: str
    position: Union[tuple, str]
    node: Optional[int] = None
    phase: Optional[float] = None
    radius: float = 0.0
    soft: bool = False
    weight: Optional[float] = None
    type: str = "via-point"


@dataclass(frozen=True)
class PressesSpec:
    """``type = "presses"``: one via-point per press of the reference demonstration, each on the
    nearest free node.

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    axis : int
        The coordinate whose local minima are presses.
    prominence : float
        How far a minimum must stand out [data units].
    expect : int or None
        Fail unless exactly this many presses are found.
    radius : float
        As :class:`ViaPointSpec`.
    soft : bool
        As :class:`ViaPointSpec`.
    weight : float or None
        As :class:`ViaPointSpec`.
    type : str
        ``"presses"``.
    """

    key: str
    axis: int = 2
    prominence: float = 0.02
    expect: Optional[int] = None
    radius: float = 0.0
    soft: bool = False
    weight: Optional[float] = None
    type: str = "presses"


@dataclass(frozen=True)
class BoxSpec:
    """``type = "box"``: lower <= y_i <= upper coordinate-wise on the selected nodes.

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    lower, upper : tuple of float
        The bounds [data units] (infinite allowed).
    nodes : tuple of int, str or None
        The node selection: indices, a slice ``"start:stop[:step]"`` or None (all).
    type : str
        ``"box"``.
    """

    key: str
    lower: tuple
    upper: tuple
    nodes: Union[None, tuple, str] = None
    type: str = "box"


@dataclass(frozen=True)
class HalfSpaceSpec:
    """``type = "half-space"``: normal . y_i <= offset on the selected nodes, e.g. a table plane.

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    normal : tuple of float
        The normal (not all 0).
    offset : float
        The offset [data units].
    nodes : tuple of int, str or None
        The node selection: indices, a slice ``"start:stop[:step]"`` or None (all).
    type : str
        ``"half-space"``.
    """

    key: str
    normal: tuple
    offset: float
    nodes: Union[None, tuple, str] = None
    type: str = "half-space"


@dataclass(frozen=True)
class TubeSpec:
    """``type = "tube"``: each selected node y_i within ``radius`` of p_i, the reference resampled to N
    points by arc length.

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    reference : str
        ``"demonstration"`` (the reference demonstration) or a data file.
    radius : float
        The tube's radius [data units].
    reference_demo : int
        Which demonstration of the reference file.
    nodes : tuple of int, str or None
        The node selection: indices, a slice ``"start:stop[:step]"`` or None (all).
    type : str
        ``"tube"``.
    """

    key: str
    reference: str
    radius: float
    reference_demo: int = 0
    nodes: Union[None, tuple, str] = None
    type: str = "tube"


@dataclass(frozen=True)
class KeepOutSpec:
    """``type = "keep-out"``: nodes and segments stay ``margin`` outside a region [data units].

    Attributes
    ----------
    key : str
        The entry's key path, ``constraints[i]``.
    shape : str
        ``"sphere"`` (centre, radius), ``"capsule"`` (a, b, radius) or ``"box"`` (lower, upper, finite).
    centre, a, b, lower, upper : tuple of float or None
        The points of the shape [data units] (None where the shape has none).
    radius : float or None
        The sphere's or capsule's radius [data units].
    margin : float
        The least distance kept from the region [data units].
    type : str
        ``"keep-out"``.
    """

    key: str
    shape: str
    centre: Optional[tuple] = None
    radius: Optional[float] = None
    a: Optional[tuple] = None
    b: Optional[tuple] = None
    lower: Optional[tuple] = None
    upper: Optional[tuple] = None
    margin: float = 0.0
    type: str = "keep-out"


_CONSTRAINT_KEYS = {
    "via-point": ("type", "position", "node", "phase", "radius", "soft", "weight"),
    "presses": ("type", "axis", "prominence", "expect", "radius", "soft", "weight"),
    "box": ("type", "lower", "upper", "nodes"),
    "half-space": ("type", "normal", "offset", "nodes"),
    "tube": ("type", "reference", "reference_demo", "radius", "nodes"),
    "keep-out": ("type", "shape", "centre", "radius", "a", "b", "lower", "upper", "margin"),
    **ORIENTATION_CONSTRAINT_KEYS,
}


def _parse_constraints(value: Any, base_dir: Path) -> tuple:
    key = "constraints"
    if isinstance(value, Mapping):
        raise TaskError(key, "must be an array of tables: write [[constraints]] (double brackets) for each constraint")
    if not isinstance(value, (list, tuple)):
        raise TaskError(key, f"must be an array of tables ([[constraints]]), got {show(value)}")
    return tuple(_parse_constraint(c, _item(key, i), base_dir) for i, c in enumerate(value))


def _soft_options(t: dict, key: str) -> tuple:
    radius = _number(t.get("radius", 0.0), _join(key, "radius"), minimum=0)
    soft = _boolean(t.get("soft", False), _join(key, "soft"))
    weight = None
    if "weight" in t:
        if not soft:
            raise TaskError(_join(key, "weight"), "applies to soft constraints only (set soft = true)")
        weight = _number(t["weight"], _join(key, "weight"), minimum=0, open_min=True)
    if soft and radius > 0:
        raise TaskError(
            _join(key, "radius"),
            "a soft via-point has no radius (it is a weighted data point); use radius with a hard via-point",
        )
    return radius, soft, weight


def _constraint_type(value: Any, key: str) -> str:
    try:
        return _string(value, key, POSITION_TYPES)
    except TaskError as exc:
        raise TaskError(
            key, f'{exc.problem}; with map.orientations = true also "tool-axis-within" or "orientation-via-point"'
        ) from None


def _parse_constraint(value: Any, key: str, base_dir: Path):
    t = _table(value, key)
    if "type" not in t:
        raise TaskError(_join(key, "type"), f"required key is missing (one of {', '.join(CONSTRAINT_TYPES)})")
    ctype = t["type"] if t["type"] in ORIENTATION_TYPES else _constraint_type(t["type"], _join(key, "type"))
    allowed = _CONSTRAINT_KEYS[ctype]
    for name in t:
        if name not in allowed and name in ("soft", "weight"):
            raise TaskError(
                _join(key, name), f"a {ctype} is always a hard constraint (only via-points and presses can be soft)"
            )
    _check_keys(t, key, allowed)
    if ctype in ORIENTATION_TYPES:
        return _parse_orientation_constraint(t, key, ctype, _CONSTRAINT_KEYS[ctype])
    if ctype == "via-point":
        if "position" not in t:
            raise TaskError(_join(key, "position"), 'required key is missing (coordinates, "start" or "end")')
        pos = t["position"]
        position: str | tuple
        if isinstance(pos, str):
            position = _string(pos, _join(key, "position"), ("start", "end"))
        else:
            position = _vector(pos, _join(key, "position"))
        if "node" in t and "phase" in t:
            raise TaskError(
                _join(key, "phase"), "give node or phase, not both (neither: the nearest node of the initial map)"
            )
        node = _integer(t["node"], _join(key, "node")) if "node" in t else None
        phase = _number(t["phase"], _join(key, "phase"), minimum=0, maximum=1) if "phase" in t else None
        if isinstance(position, str) and node is None and phase is None:
            node = 0 if position == "start" else -1
        radius, soft, weight = _soft_options(t, key)
        return ViaPointSpec(key, position, node, phase, radius, soft, weight)
    if ctype == "presses":
        axis_v = t.get("axis", "z")
        if isinstance(axis_v, str):
            axis = AXES[_string(axis_v, _join(key, "axis"), tuple(AXES))]
        else:
            axis = _integer(axis_v, _join(key, "axis"), minimum=0)
        prominence = _number(t.get("prominence", 0.02), _join(key, "prominence"), minimum=0, open_min=True)
        expect = _integer(t["expect"], _join(key, "expect"), minimum=1) if "expect" in t else None
        radius, soft, weight = _soft_options(t, key)
        return PressesSpec(key, axis, prominence, expect, radius, soft, weight)
    if ctype == "box":
        _check_keys(t, key, allowed, required=("lower", "upper"))
        lower = _vector(t["lower"], _join(key, "lower"), allow_inf=True)
        upper = _vector(t["upper"], _join(key, "upper"), allow_inf=True)
        if len(lower) != len(upper):
            raise TaskError(_join(key, "upper"), f"has {len(upper)} entries but lower has {len(lower)}")
        for j, (lo, hi) in enumerate(zip(lower, upper)):
            if lo > hi:
                raise ConstraintConflict(key, f"lower > upper in coordinate {j} ({lo:g} > {hi:g}): the box is empty")
        nodes = _nodes(t["nodes"], _join(key, "nodes")) if "nodes" in t else None
        return BoxSpec(key, lower, upper, nodes)
    if ctype == "half-space":
        _check_keys(t, key, allowed, required=("normal", "offset"))
        normal = _vector(t["normal"], _join(key, "normal"))
        if not any(normal):
            raise TaskError(_join(key, "normal"), "must not be the zero vector")
        offset = _number(t["offset"], _join(key, "offset"))
        nodes = _nodes(t["nodes"], _join(key, "nodes")) if "nodes" in t else None
        return HalfSpaceSpec(key, normal, offset, nodes)
    if ctype == "keep-out":
        if "shape" not in t:
            raise TaskError(_join(key, "shape"), f"required key is missing (one of {', '.join(KEEP_OUT_SHAPES)})")
        shape = _string(t["shape"], _join(key, "shape"), tuple(KEEP_OUT_SHAPES))
        needed = KEEP_OUT_SHAPES[shape]
        _check_keys(t, key, ("type", "shape", "margin") + needed, required=needed)
        vec = {n: _vector(t[n], _join(key, n)) for n in needed if n != "radius"}
        if len(set(len(v) for v in vec.values())) > 1:
            raise TaskError(
                _join(key, needed[1]), f"has {len(vec[needed[1]])} entries but {needed[0]} has {len(vec[needed[0]])}"
            )
        if shape == "box" and any(lo >= hi for lo, hi in zip(vec["lower"], vec["upper"])):
            raise TaskError(_join(key, "upper"), "must exceed lower in every coordinate (a keep-out box has volume)")
        radius = _number(t["radius"], _join(key, "radius"), minimum=0, open_min=True) if "radius" in needed else None
        margin = _number(t.get("margin", 0.0), _join(key, "margin"), minimum=0)
        return KeepOutSpec(
            key,
            shape,
            centre=vec.get("centre"),
            radius=radius,
            a=vec.get("a"),
            b=vec.get("b"),
            lower=vec.get("lower"),
            upper=vec.get("upper"),
            margin=margin,
        )
    # tube
    _check_keys(t, key, allowed, required=("reference", "radius"))
    ref_v = t["reference"]
    ref_text = _string(ref_v, _join(key, "reference"), what='"demonstration" or a path')
    reference = (
        ref_text if ref_text == "demonstration" else str(_relative_path(ref_text, _join(key, "reference"), base_dir))
    )
    ref_demo = _integer(t.get("reference_demo", 0), _join(key, "reference_demo"), minimum=0)
    if "reference_demo" in t and ref_text == "demonstration":
        raise TaskError(
            _join(key, "reference_demo"),
            'applies to a reference file; with reference = "demonstration" the tube follows demonstrations.reference',
        )
    radius = _number(t["radius"], _join(key, "radius"), minimum=0, open_min=True)
    nodes = _nodes(t["nodes"], _join(key, "nodes")) if "nodes" in t else None
    return TubeSpec(key, reference, radius, ref_demo, nodes)
