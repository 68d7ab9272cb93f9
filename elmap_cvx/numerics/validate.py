"""Checking arrays of points given by the user, with errors that name the argument.

One function serves the demonstrations, the stacked data G, the weightings and the metrics, so that
every entry point rejects the same things with the same words: not numeric, complex, the wrong number
of dimensions, no coordinates, too few points, NaN or inf (with the index of the first bad row).
The file helpers give the loaders the same: a missing file, or one a reading library chokes
on, is an error that names the file. The last helpers check the numbers and node selections of the
constraints (:mod:`elmap_cvx.constraints`).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Sequence, Union

import numpy as np

#: which nodes of an elastic map a constraint acts on: None (all), a slice, or indices (negative from the end)
NodeSelection = Union[None, slice, Sequence[int], np.ndarray]


def as_points(
    x: object,
    name: str,
    *,
    min_rows: int = 1,
    row: str = "point",
    letter: str = "n",
    allow_1d: bool = False,
    copy: bool = False,
) -> np.ndarray:
    """``x`` as a finite float (n, d) array, d >= 1 and n >= ``min_rows``.

    Parameters
    ----------
    x : array_like
        The points.
    name : str
        Its name in messages.
    min_rows : int
        The least n.
    row : str
        The word for a row in messages ("point", "sample", "row").
    letter : str
        The symbol of the row count ("T", "M", "n").
    allow_1d : bool
        Read a 1-D (n,) array as (n, 1) (else refused, with the hint).
    copy : bool
        Always return a new array (else only when a conversion was needed; never written to).

    Returns
    -------
    (n, d) ndarray of float

    Raises
    ------
    ValueError
        Naming ``name``: not numeric, ragged, the wrong number of dimensions, too few rows, NaN or inf.
    """
    try:
        arr = np.array(x, copy=True) if copy else np.asarray(x)
    except (TypeError, ValueError) as exc:
        if "inhomogeneous" in str(exc) or "sequence" in str(exc):
            lengths = _row_lengths(x)
            raise ValueError(
                f"{name}: rows of different lengths {lengths} (a ragged nested list); need a "
                f"rectangular numeric ({letter}, d) array"
            ) from None
        raise ValueError(f"{name}: must be a numeric ({letter}, d) array ({exc})") from None
    if arr.dtype.kind == "c":
        raise ValueError(f"{name}: must be real-valued, got complex dtype {arr.dtype}")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name}: must be a numeric ({letter}, d) array, got dtype {arr.dtype}")
    arr = arr.astype(float, copy=False)
    if allow_1d and arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        if allow_1d:
            raise ValueError(f"{name}: must be a 1-D ({letter},) or 2-D ({letter}, d) array, got shape {arr.shape}")
        raise ValueError(
            f"{name}: must be a 2-D ({letter}, d) array, got ndim={arr.ndim} with shape {arr.shape} "
            f"(use reshape(-1, 1) for 1-D data)"
        )
    if arr.shape[1] < 1:
        raise ValueError(f"{name}: has no coordinates (shape {arr.shape}); need d >= 1")
    if arr.shape[0] < min_rows:
        hint = ""
        if arr.shape[1] > max(arr.shape[0], min_rows):  # more columns than rows: most likely transposed
            hint = f" (shape {arr.shape}: one {row} a row; transposed? pass X.T)"
        raise ValueError(f"{name}: needs at least {min_rows} {row}s, got {letter}={arr.shape[0]}{hint}")
    finite = np.isfinite(arr)
    if not finite.all():
        bad = int(np.argwhere(~finite)[0, 0])
        raise ValueError(f"{name}: contains NaN or inf (first at {row} {bad})")
    return arr


def _row_lengths(x: object) -> str:
    """The distinct row lengths of a ragged nested sequence, for the message (at most five)."""
    try:
        lengths = sorted({len(r) if hasattr(r, "__len__") else 1 for r in x})  # type: ignore[attr-defined]
    except TypeError:
        return "(unknown)"
    return ", ".join(map(str, lengths[:5])) + (", ..." if len(lengths) > 5 else "")


# --- files: errors that name the file (the loaders of elmap_cvx.datasets) ---------------------------


def existing_file(path: str | Path) -> Path:
    """``path`` as a Path.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a regular file.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no such file: {p}")
    if not p.is_file():
        raise ValueError(f"{p}: not a regular file")
    return p


def read_error_reason(exc: BaseException) -> str:
    """A short cause for a file a library could not read (numpy's pickle advice is misleading here).

    Parameters
    ----------
    exc : BaseException
        What the library raised.

    Returns
    -------
    str
    """
    text = str(exc).strip() or type(exc).__name__
    if "pickled" in text or "allow_pickle" in text:
        return "no NumPy header: the file is not what its extension says"
    return f"{type(exc).__name__}: {text}" if type(exc).__name__ not in text else text


def named_read_errors(kind: str):
    """Loader decorator: any exception a reading library raises on a garbage, empty or truncated file
    (scipy's MatReadError, h5py's OSError/KeyError, zipfile's BadZipFile, IndexError, ...) becomes a
    ValueError that names the file; ValueError, TypeError, FileNotFoundError and ImportError pass unchanged.

    Parameters
    ----------
    kind : str
        What the file should be, for the message.

    Returns
    -------
    callable
        The decorator, for loaders ``fn(path, *args, **kwargs)``.
    """

    def wrap(fn):
        @functools.wraps(fn)
        def inner(path, *args, **kwargs):
            try:
                return fn(path, *args, **kwargs)
            except (ValueError, TypeError, FileNotFoundError, ImportError):
                raise
            except Exception as exc:  # noqa: BLE001 - translated, named
                raise ValueError(f"{path}: not a readable {kind} file ({read_error_reason(exc)})") from None

        return inner

    return wrap


# ------------------------------------------------------------------------------------------------
# vectors, numbers and node selections of the constraints


def constraint_tuple(constraints: object) -> tuple:
    """``fit``'s ``constraints`` argument as a tuple, refusing a single constraint, a string or a number.

    Parameters
    ----------
    constraints : iterable
        The constraints the user passed (a list, tuple or other iterable of constraint objects).

    Returns
    -------
    tuple
        The constraints in order (their kinds are checked by :func:`elmap_cvx.constraints.compile_constraints`).

    Raises
    ------
    ValueError
        ``constraints`` is not an iterable, or is a string or bytes; the message names the argument.
    """
    if isinstance(constraints, (str, bytes)) or not hasattr(constraints, "__iter__"):
        raise ValueError(
            f"constraints: expected a list of constraints, got {type(constraints).__name__} "
            f"(a single constraint goes in a list: constraints=[...])"
        )
    return tuple(constraints)


def finite_vector(value: object, name: str, allow_inf: bool = False) -> np.ndarray:
    """A read-only float copy of a numeric vector named ``name``: non-empty, finite (or only non-NaN
    with ``allow_inf``, for open box sides).

    Parameters
    ----------
    value : array_like
        The vector (any shape, flattened).
    name : str
        Its name in messages.
    allow_inf : bool
        Accept +-inf.

    Returns
    -------
    (k,) ndarray, read-only

    Raises
    ------
    ValueError
        A string, not numeric, empty, NaN (or inf without ``allow_inf``).
    """
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be a numeric vector, got the string {value!r}")
    try:
        arr = np.array(value, dtype=float, copy=True).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric vector, got {value!r}") from None
    ok = ~np.isnan(arr) if allow_inf else np.isfinite(arr)
    if arr.size == 0 or not ok.all():
        raise ValueError(f"{name} must be a non-empty {'non-NaN' if allow_inf else 'finite'} vector, got {value!r}")
    arr.setflags(write=False)
    return arr


def checked_number(value: object, name: str, minimum: float = 0.0, strict: bool = False) -> float:
    """``value`` as a float: a finite real number >= ``minimum`` (> with ``strict``); bools and strings refused.

    Parameters
    ----------
    value : object
        The number.
    name : str
        Its name in messages.
    minimum : float
        The least value allowed.
    strict : bool
        Refuse ``minimum`` itself.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        Not a real number, not finite, or below the minimum.
    """
    if isinstance(value, (str, bytes, bool)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    x = float(value)
    if not np.isfinite(x) or x < minimum or (strict and x == minimum):
        raise ValueError(f"{name} must be a finite number {'>' if strict else '>='} {minimum}, got {value!r}")
    return x


def check_node_selection(nodes: NodeSelection, name: str) -> NodeSelection:
    """A node selection as given (None or a slice) or as a read-only integer array.

    Parameters
    ----------
    nodes : None, slice or sequence of int
        The selection.
    name : str
        Labels errors.

    Returns
    -------
    None, slice or ndarray of int

    Raises
    ------
    ValueError
        Not None, a slice or a non-empty list of integers.
    """
    if nodes is None or isinstance(nodes, slice):
        return nodes
    try:
        arr = np.array(nodes).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: nodes must be None, a slice or integer indices, got {nodes!r}") from None
    if arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name}: nodes must be None, a slice or a non-empty list of integers, got {nodes!r}")
    arr = arr.astype(int)
    arr.setflags(write=False)
    return arr


def select_nodes(nodes: NodeSelection, n_nodes: int, label: str) -> np.ndarray:
    """Node indices (sorted, unique) of a selection for a map of n_nodes nodes.

    Parameters
    ----------
    nodes : None, slice or ndarray of int
        A selection checked by :func:`check_node_selection` (None: all; negative: from the end).
    n_nodes : int
        N.
    label : str
        Labels errors.

    Returns
    -------
    ndarray of int

    Raises
    ------
    ValueError
        A slice that selects nothing, or an index out of range.
    """
    if nodes is None:
        return np.arange(n_nodes)
    if isinstance(nodes, slice):
        idx = np.arange(n_nodes)[nodes]
        if idx.size == 0:
            raise ValueError(f"{label}: the slice {nodes} selects no node of a map of {n_nodes} nodes")
        return idx
    bad = [int(k) for k in nodes if not -n_nodes <= k < n_nodes]
    if bad:
        raise ValueError(
            f"{label}: node {bad[0]} is out of range for a map of {n_nodes} nodes "
            f"(valid: 0..{n_nodes - 1}, or negative from the end)"
        )
    return np.unique(np.asarray(nodes) % n_nodes)


def nodes_repr(nodes: NodeSelection) -> str:
    """The ``, nodes=...`` part of a constraint's repr (empty for all nodes).

    Parameters
    ----------
    nodes : None, slice or ndarray of int

    Returns
    -------
    str
    """
    if nodes is None:
        return ""
    if isinstance(nodes, slice):
        return f", nodes=slice({nodes.start}, {nodes.stop}, {nodes.step})"
    return f", nodes={np.asarray(nodes).tolist()}"
