"""Checking arrays of points given by the user, with errors that name the argument.

One function serves the demonstrations, the stacked data G, the weightings and the metrics, so that
every entry point rejects the same things with the same words: not numeric, complex, the wrong number
of dimensions, no coordinates, too few points, NaN or inf (with the index of the first bad row).
"""

from __future__ import annotations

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
