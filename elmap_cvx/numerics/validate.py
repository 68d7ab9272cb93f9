"""Checking arrays of points given by the user, with errors that name the argument.

One function serves the demonstrations, the stacked data G, the weightings and the metrics, so that
every entry point rejects the same things with the same words: not numeric, complex, the wrong number
of dimensions, no coordinates, too few points, NaN or inf (with the index of the first bad row).
The file helpers at the end give the loaders the same: a missing file, or one a reading library chokes
on, is an error that names the file.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np


def as_points(x: object, name: str, *, min_rows: int = 1, row: str = "point", letter: str = "n",
              allow_1d: bool = False, copy: bool = False) -> np.ndarray:
    """``x`` as a finite float (n, d) array, d >= 1 and n >= ``min_rows``; ValueError naming ``name``.

    row: the word for a row in messages ("point", "sample", "row"); letter: the symbol of the row
    count ("T", "M", "n"). allow_1d: a 1-D (n,) array is read as (n, 1) (else refused, with the hint).
    copy: always return a new array (else only when a conversion was needed; never written to).
    """
    try:
        arr = np.array(x, copy=True) if copy else np.asarray(x)
    except (TypeError, ValueError) as exc:
        if "inhomogeneous" in str(exc) or "sequence" in str(exc):
            lengths = _row_lengths(x)
            raise ValueError(f"{name}: rows of different lengths {lengths} (a ragged nested list); need a "
                             f"rectangular numeric ({letter}, d) array") from None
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
        raise ValueError(f"{name}: must be a 2-D ({letter}, d) array, got ndim={arr.ndim} with shape {arr.shape} "
                         f"(use reshape(-1, 1) for 1-D data)")
    if arr.shape[1] < 1:
        raise ValueError(f"{name}: has no coordinates (shape {arr.shape}); need d >= 1")
    if arr.shape[0] < min_rows:
        raise ValueError(f"{name}: needs at least {min_rows} {row}s, got {letter}={arr.shape[0]}")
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
    """``path`` as a Path; FileNotFoundError if absent, ValueError if it is not a regular file."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no such file: {p}")
    if not p.is_file():
        raise ValueError(f"{p}: not a regular file")
    return p


def read_error_reason(exc: BaseException) -> str:
    """A short cause for a file a library could not read (numpy's pickle advice is misleading here)."""
    text = str(exc).strip() or type(exc).__name__
    if "pickled" in text or "allow_pickle" in text:
        return "no NumPy header: the file is not what its extension says"
    return f"{type(exc).__name__}: {text}" if type(exc).__name__ not in text else text


def named_read_errors(kind: str):
    """Loader decorator: any exception a reading library raises on a garbage, empty or truncated file
    (scipy's MatReadError, h5py's OSError/KeyError, zipfile's BadZipFile, IndexError, ...) becomes a
    ValueError that names the file; ValueError, TypeError and FileNotFoundError pass unchanged."""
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
