"""Reading TOML values with key-path errors: each reader raises ``TaskError(key, problem)``, and
:func:`show` writes values in messages the way they are written in TOML.
"""

from __future__ import annotations

import difflib
import json
import math
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import numpy as np

from ..constraints import Box, HalfSpace, Tube, ViaPoint
from .errors import TaskError


def show(value: Any, limit: int = 60) -> str:
    """A value as TOML would write it (strings in double quotes, true/false, [..], {..}), shortened.

    Parameters
    ----------
    value : Any
        The value.
    limit : int
        Longest text returned (longer ends in ``...``).
    """
    text = _show(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if value is None:
        return "nothing"
    return f"{value!s} ({type(value).__name__})"


def _kind(value: Any) -> str:
    """What a TOML value is, for messages: 'a string', 'a table', ..."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "an array"
    return f"a {type(value).__name__}"


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def _item(key: str, index: int) -> str:
    return f"{key}[{index}]"


def _table(value: Any, key: str) -> dict:
    if not isinstance(value, Mapping):
        raise TaskError(key, f"must be a table, got {_kind(value)} {show(value)}")
    bad = [k for k in value if not isinstance(k, str)]
    if bad:
        raise TaskError(key, f"keys must be strings, got {show(bad[0])}")
    return dict(value)


def _check_keys(table: Mapping, key: str, allowed: tuple, required: tuple = ()) -> None:
    for name in table:
        if name not in allowed:
            close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
            hint = f'; did you mean "{close[0]}"?' if close else ""
            where = key or "the top level"
            raise TaskError(_join(key, name), f"unknown key{hint} (keys of {where}: {', '.join(allowed)})")
    for name in required:
        if name not in table:
            raise TaskError(_join(key, name), "required key is missing")


def _number(
    value: Any,
    key: str,
    *,
    minimum: Optional[float] = None,
    maximum: Optional[float] = None,
    open_min: bool = False,
    open_max: bool = False,
    allow_inf: bool = False,
) -> float:
    if minimum == 0 and maximum is None:
        what = "a positive number" if open_min else "a non-negative number"
    elif minimum is not None and maximum is not None:
        what = f"a number in {'(' if open_min else '['}{minimum:g}, {maximum:g}{')' if open_max else ']'}"
    elif minimum is not None:
        what = f"a number {'>' if open_min else '>='} {minimum:g}"
    else:
        what = "a number" if allow_inf else "a finite number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskError(key, f"must be {what}, got {show(value)}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise TaskError(key, f"must be {what}, got {show(value)}")
    if minimum is not None and (x < minimum or (open_min and x == minimum)):
        raise TaskError(key, f"must be {what}, got {show(value)}")
    if maximum is not None and (x > maximum or (open_max and x == maximum)):
        raise TaskError(key, f"must be {what}, got {show(value)}")
    return x


def _integer(value: Any, key: str, *, minimum: Optional[int] = None, maximum: Optional[int] = None) -> int:
    if minimum is not None and maximum is not None:
        what = f"an integer in [{minimum}, {maximum}]"
    elif minimum is not None:
        what = "a non-negative integer" if minimum == 0 else f"an integer >= {minimum}"
    else:
        what = "an integer"
    if isinstance(value, bool) or not isinstance(value, int):
        raise TaskError(key, f"must be {what}, got {show(value)}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise TaskError(key, f"must be {what}, got {show(value)}")
    return int(value)


def _boolean(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise TaskError(key, f"must be true or false, got {show(value)}")
    return value


def _string(value: Any, key: str, choices: Optional[tuple] = None, what: str = "a string") -> str:
    if not isinstance(value, str):
        if choices:
            raise TaskError(key, f"must be one of {', '.join(json.dumps(c) for c in choices)}, got {show(value)}")
        raise TaskError(key, f"must be {what}, got {show(value)}")
    if choices is not None and value not in choices:
        close = difflib.get_close_matches(value, choices, n=1, cutoff=0.6)
        hint = f' (did you mean "{close[0]}"?)' if close else ""
        raise TaskError(key, f"must be one of {', '.join(json.dumps(c) for c in choices)}, got {show(value)}{hint}")
    if not value.strip() and choices is None:
        raise TaskError(key, f"must be a non-empty string, got {show(value)}")
    return value


def _vector(value: Any, key: str, *, allow_inf: bool = False, length: Optional[int] = None) -> tuple:
    if not isinstance(value, (list, tuple)) or not value:
        raise TaskError(key, f"must be a non-empty array of numbers, got {show(value)}")
    out = []
    for i, v in enumerate(value):
        out.append(_number(v, _item(key, i), allow_inf=allow_inf))
    if length is not None and len(out) != length:
        raise TaskError(key, f"must have {length} entries, got {len(out)}")
    return tuple(out)


def _number_or_vector(value: Any, key: str, **limits) -> Union[float, tuple]:
    if isinstance(value, (list, tuple)):
        if not value:
            raise TaskError(key, f"must be a number or a non-empty array of numbers, got {show(value)}")
        return tuple(_number(v, _item(key, i), **limits) for i, v in enumerate(value))
    return _number(value, key, **limits)


def _nodes(value: Any, key: str) -> Union[None, tuple, str]:
    """``"all"`` -> None, ``"a:b[:c]"`` -> the slice text, ``[i, j, ...]`` -> a tuple of ints."""
    if isinstance(value, str):
        if value == "all":
            return None
        parts = value.split(":")
        if 2 <= len(parts) <= 3:
            try:
                nums = [int(p) if p.strip() else None for p in parts]
            except ValueError:
                nums = None
            if nums is not None:
                if len(nums) == 3 and nums[2] == 0:
                    raise TaskError(key, f"slice step must not be 0, got {show(value)}")
                return value
        raise TaskError(
            key, f'must be "all", a slice "start:stop[:step]" or an array of node indices, got {show(value)}'
        )
    if isinstance(value, (list, tuple)):
        if not value:
            raise TaskError(key, "must select at least one node, got an empty array")
        return tuple(_integer(v, _item(key, i)) for i, v in enumerate(value))
    raise TaskError(key, f'must be "all", a slice "start:stop[:step]" or an array of node indices, got {show(value)}')


def node_slice(text: str) -> slice:
    """The slice of a validated ``"start:stop[:step]"`` text.

    Parameters
    ----------
    text : str
        The selection, e.g. ``"10:-10"``.
    """
    parts = [int(p) if p.strip() else None for p in text.split(":")]
    return slice(*parts)


def _relative_path(value: Any, key: str, base_dir: Path) -> Path:
    text = _string(value, key, what="a path (relative to the task file's folder)")
    p = Path(text).expanduser()
    return p if p.is_absolute() else base_dir / p


def _coeff(v):
    """A map coefficient as fit() takes it: a float, or an array for per-edge / per-rib values."""
    return np.array(v, dtype=float) if isinstance(v, tuple) else float(v)


def _fmt_coeff(v) -> str:
    return f"{v:g}" if isinstance(v, float) else f"[{len(v)} values]"


def _describe(c) -> str:
    if isinstance(c, ViaPoint):
        return ("soft " if c.soft else "hard ") + ("via-point (ball)" if c.radius > 0 else "via-point")
    return {Box: "box", HalfSpace: "half-space", Tube: "tube"}.get(type(c), type(c).__name__)
