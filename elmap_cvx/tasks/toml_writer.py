"""Writing a task as TOML text (:func:`to_toml`), the inverse of the parser for the values a task holds."""

from __future__ import annotations

import json
import math
from typing import Any, Mapping


def _toml_value(v: Any, key: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(int(v))
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if hasattr(v, "tolist") and not isinstance(v, (list, tuple)):  # numpy scalars and arrays
        return _toml_value(v.tolist(), key)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, key) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x, key)}" for k, x in v.items()) + "}"
    raise TypeError(f"to_toml: {key}: cannot write {type(v).__name__} values")


def _toml_key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "-_" for c in k) else json.dumps(k)


def _is_table_array(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and bool(v) and all(isinstance(x, Mapping) for x in v)


def to_toml(data: Mapping[str, Any]) -> str:
    """TOML text of a task table (the inverse of reading one): scalars and arrays first, then
    ``[tables]`` and ``[[arrays of tables]]``; nested tables inside those are written inline.

    Parameters
    ----------
    data : Mapping
        The table; covers what task files use (strings, numbers incl. +-inf, booleans, arrays, tables).

    Returns
    -------
    str
        The TOML text.

    Raises
    ------
    TypeError
        For a value of another type (the message names its key).
    """
    lines: list = []
    scalars = {k: v for k, v in data.items() if not isinstance(v, Mapping) and not _is_table_array(v)}
    for k, v in scalars.items():
        lines.append(f"{_toml_key(k)} = {_toml_value(v, k)}")
    for k, v in data.items():
        if isinstance(v, Mapping):
            lines += ["", f"[{_toml_key(k)}]"]
            lines += [f"{_toml_key(kk)} = {_toml_value(vv, f'{k}.{kk}')}" for kk, vv in v.items()]
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{_toml_key(k)}]]"]
                lines += [f"{_toml_key(kk)} = {_toml_value(vv, f'{k}.{kk}')}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"
