"""Plain files through :func:`~elmap_cvx.datasets.load`: ``.csv``, ``.npy``, ``.npz`` in whatever unit they
were written, times in seconds."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..core.demonstration import Demonstration
from ..numerics.validate import named_read_errors, read_error_reason
from .readers import _demo


def _natural_key(key: str) -> list:
    """Sort key that orders ``arr_2`` before ``arr_10``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", key)]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _split(line: str, delimiter: str | None) -> list[str]:
    return [f.strip() for f in (line.split(delimiter) if delimiter else line.split())]


#: a time-like name: t or time (any case), optionally with a unit in brackets, "t [s]", "Time (ms)", "T [K]"
_TIME_NAME = re.compile(r"(?:t|time)\s*(?:\[([^\]]*)\]|\(([^)]*)\))?", re.IGNORECASE)
#: the units read as seconds (any case); "" is no unit or empty brackets
_SECONDS = frozenset({"", "s", "sec", "second", "seconds"})


def _time_column(p: Path, header: list[str]) -> bool:
    """Whether the first column gives the times; a time-like name that cannot be read as seconds is refused.

    Only seconds are read (no unit, ``s``, ``sec``, ``second``, ``seconds``): a column ``time (ms)`` taken
    as seconds would make every duration 1000 times too long, and ``T [K]`` (a temperature) would lose a
    coordinate without a word. Neither is converted or guessed: the message says what to change. A time-like
    name in a later column is refused too (read as a coordinate, the fit would silently gain a dimension).
    """
    names = [name.strip("\"'").strip() for name in header]
    for j, name in enumerate(names[1:], start=2):
        if _TIME_NAME.fullmatch(name):
            raise ValueError(
                f"{p}: column {j} {name!r} is named like a time column, but only the first column can give "
                "the times: put it first, or rename it if it is not a time"
            )
    match = _TIME_NAME.fullmatch(names[0])
    if match is None:
        return False
    unit = (match.group(1) or match.group(2) or "").strip().lower()
    if unit not in _SECONDS:
        raise ValueError(
            f"{p}: time column {names[0]!r}: give the times in seconds (a header t, t [s] or time (s)); "
            f"unit {unit!r} is not read, and a column that is not a time needs another name"
        )
    return True


@named_read_errors("CSV")
def _load_csv(p: Path) -> list[Demonstration]:
    """One demonstration from a text table (:func:`read_table`): one sample a row, one coordinate a
    column; if the header's first name is ``t`` or ``time`` (any case, quoted or not, optionally with the
    unit seconds in brackets: ``t [s]``, ``Time (sec)``) that column gives the times [s]. Another unit
    (``time (ms)``, ``T [K]``) or a time-like name in a later column is a ValueError (:func:`_time_column`)."""
    header, data = read_table(p)
    times = None
    if header is not None and _time_column(p, header):
        times, data = data[:, 0], data[:, 1:]
        if data.shape[1] == 0:
            raise ValueError(f"{p}: only a time column, no coordinates")
    return [_demo(p, data, times, f"csv:{p.stem}")]


def read_table(p: Path) -> tuple[list[str] | None, np.ndarray]:
    """A numeric text table, every problem named by file, line and column.

    Blank lines and lines starting with ``#`` are ignored. The delimiter is a comma, else a semicolon,
    else a tab, else white space (decided from the first row). A first row with any non-numeric field
    is a header of names.

    Parameters
    ----------
    p : pathlib.Path
        The file.

    Returns
    -------
    header : list of str or None
        The header's names, None without a header.
    data : (rows, columns) ndarray
        The finite numbers.

    Raises
    ------
    ValueError
        Not text, empty, ragged rows, a field that is not a number, NaN or inf.
    """
    try:
        text = p.read_text(encoding="utf-8-sig")  # utf-8, less the byte-order mark of Excel's "CSV UTF-8"
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not a text file ({exc})") from None
    rows = [
        (n, line.strip())
        for n, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not rows:
        raise ValueError(f"{p}: empty file (no samples)")
    first = rows[0][1]
    delimiter = next((d for d in (",", ";", "\t") if d in first), None)
    header = None
    fields = _split(first, delimiter)
    if not all(_is_number(f) for f in fields):
        header = fields
        rows = rows[1:]
    if not rows:
        raise ValueError(f"{p}: has a header but no samples")
    n_cols = len(header) if header is not None else len(fields)
    data = np.empty((len(rows), n_cols))
    for i, (line_no, line) in enumerate(rows):
        values = _split(line, delimiter)
        if len(values) != n_cols:
            raise ValueError(f"{p}: line {line_no} (sample {i}) has {len(values)} columns, expected {n_cols}")
        for j, v in enumerate(values):
            try:
                data[i, j] = float(v)
            except ValueError:
                raise ValueError(f"{p}: line {line_no} (sample {i}), column {j + 1}: {v!r} is not a number") from None
            if not math.isfinite(data[i, j]):
                raise ValueError(f"{p}: line {line_no} (sample {i}), column {j + 1}: non-finite value {v!r}")
    return header, data


def _npy_array(p: Path, arr: np.ndarray, what: str) -> np.ndarray:
    """Check that an array read from ``p`` is numeric and non-empty; return it as float."""
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{p}: {what} has non-numeric dtype {arr.dtype}")
    if arr.size == 0:
        raise ValueError(f"{p}: {what} is empty (shape {arr.shape})")
    return arr.astype(float)


@named_read_errors(".npy")
def _load_npy(p: Path) -> list[Demonstration]:
    """A (T, d) array is one demonstration, an (m, T, d) array is m of them."""
    try:
        arr = np.load(p, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ValueError(f"{p}: not a readable .npy array ({read_error_reason(exc)})") from None
    if not isinstance(arr, np.ndarray):
        arr.close()
        raise ValueError(f"{p}: holds an .npz archive, not a single .npy array")
    arr = _npy_array(p, arr, "the array")
    if arr.ndim == 2:
        return [_demo(p, arr, None, f"npy:{p.stem}")]
    if arr.ndim == 3:
        return [_demo(p, x, None, f"npy:{p.stem}#{k}") for k, x in enumerate(arr)]
    raise ValueError(f"{p}: expected an array of shape (T, d) or (m, T, d), got shape {arr.shape}")


@named_read_errors(".npz")
def _load_npz(p: Path) -> list[Demonstration]:
    """Each (T, d) array is one demonstration (keys in natural order); ``t``/``times`` are times."""
    try:
        archive = np.load(p, allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 - BadZipFile, EOFError, ...
        raise ValueError(f"{p}: not a readable .npz archive ({read_error_reason(exc)})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise ValueError(f"{p}: not an .npz archive (holds a single array)")
    with archive:
        try:
            arrays = {k: archive[k] for k in archive.files}
        except Exception as exc:  # noqa: BLE001 - a truncated member: BadZipFile, zlib.error, EOFError
            raise ValueError(f"{p}: cannot read an array of the archive ({read_error_reason(exc)})") from None
    time_keys = [k for k in arrays if k in ("t", "times")]
    if len(time_keys) > 1:
        raise ValueError(f"{p}: has both 't' and 'times'; keep only one")
    times = None
    if time_keys:
        times = _npy_array(p, arrays.pop(time_keys[0]), f"array {time_keys[0]!r}")
        if times.ndim != 1:
            raise ValueError(f"{p}: times {time_keys[0]!r} must be 1-D, got shape {times.shape}")
    if not arrays:
        raise ValueError(f"{p}: no position arrays")
    if times is not None and len(arrays) != 1:
        raise ValueError(
            f"{p}: times {time_keys[0]!r} are only allowed with a single position array, "
            f"found {len(arrays)} ({', '.join(sorted(arrays))})"
        )
    out = []
    for key in sorted(arrays, key=_natural_key):
        arr = _npy_array(p, arrays[key], f"array {key!r}")
        if arr.ndim != 2:
            raise ValueError(f"{p}: array {key!r} must have shape (T, d), got {arr.shape}")
        out.append(_demo(p, arr, times, f"npz:{p.stem}/{key}"))
    return out
