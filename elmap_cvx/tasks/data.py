"""Loading a task's demonstrations: each ``demonstrations.files`` entry (or ``lasa:<shape>``) read with the
loader its format names, the selection applied, every failure a :class:`~elmap_cvx.tasks.errors.DataError`
or :class:`~elmap_cvx.tasks.errors.MissingFileError` naming the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import (
    TYPE_CHECKING,
)

import numpy as np

from .. import datasets
from .errors import DataError, MissingFileError, TaskError
from .values import show

if TYPE_CHECKING:
    from .task import Task


_LOAD_ERRORS = (ValueError, OSError, KeyError, IndexError, TypeError, EOFError, UnicodeError, AttributeError)
_SUFFIXES = {
    "ur5e": (".h5", ".hdf5"),
    "writing": (".h5", ".hdf5"),
    "rail": (".mat",),
    "lasa": (".mat",),
    "csv": (".csv",),
    "npy": (".npy",),
    "npz": (".npz",),
}


# ----------------------------------------------------------------------------------------------
# the task
# ----------------------------------------------------------------------------------------------


def _load_source(task: Task, i: int) -> list:
    spec = task.demonstrations
    key = f"demonstrations.files[{i}]"
    src, fmt, kind = spec.sources[i], spec.format, spec.writing_kind
    if src.startswith("lasa:"):
        if fmt not in ("auto", "lasa"):
            raise TaskError("demonstrations.format", f'"{fmt}" cannot read the LASA name {show(src)}')
        if kind is not None:
            raise TaskError("demonstrations.writing_kind", f"applies to writing files, not to {show(src)}")
        try:
            return datasets.load(src)
        except (ImportError, FileNotFoundError) + _LOAD_ERRORS as exc:
            raise DataError(key, str(exc)) from None
    p = Path(src)
    if not p.exists():
        where = task.source.name if task.source is not None else "the task"
        raise MissingFileError(
            key,
            f"no such file: {p} (written as {show(spec.files[i])}; relative paths are "
            f"relative to the folder of {where}, {task.base_dir})",
        )
    if p.is_dir():
        raise DataError(key, f"{p} is a folder, not a data file")
    if fmt != "auto" and p.suffix.lower() not in _SUFFIXES[fmt]:
        raise DataError(
            key, f'{p}: format "{fmt}" needs a {" or ".join(_SUFFIXES[fmt])} file, got {p.suffix or "no extension"!r}'
        )
    try:
        if fmt == "ur5e":
            demos = datasets.ur5e(p)
        elif fmt == "writing":
            demos = datasets.writing(p, kind or "normalized")
        elif fmt == "rail":
            demos = datasets.rail(p)
        elif kind is not None:
            demos = datasets.load(p, kind=kind)
        else:
            demos = datasets.load(p)
    except FileNotFoundError as exc:
        raise MissingFileError(key, str(exc)) from None
    except TypeError as exc:
        if kind is not None:
            raise TaskError(
                "demonstrations.writing_kind", f"applies to writing .h5 files only, and {p} is not one"
            ) from None
        raise DataError(key, str(exc)) from None
    except _LOAD_ERRORS as exc:
        raise DataError(key, str(exc)) from None
    if fmt == "lasa" and not all(d.name.startswith("lasa:") for d in demos):
        raise DataError(key, f"{p}: not a LASA-format .mat file (no variable 'demos')")
    if not demos:
        raise DataError(key, f"{p}: holds no demonstrations")
    return demos


def _load_demos(task: Task) -> tuple[list, list]:
    """(selected demonstrations, the files index each came from)."""
    spec = task.demonstrations
    loaded, origin = [], []
    for i in range(len(spec.sources)):
        demos = _load_source(task, i)
        for d in demos:
            if not np.ptp(d.positions, axis=0).max() > 0:
                raise DataError(
                    f"demonstrations.files[{i}]",
                    f"demonstration {d.name!r} does not move (all {d.n_samples} samples coincide): nothing to fit",
                )
        loaded += demos
        origin += [i] * len(demos)
    if spec.demos is not None:
        for j, k in enumerate(spec.demos):
            if k >= len(loaded):
                raise TaskError(
                    f"demonstrations.demos[{j}]",
                    f"index {k} is out of range: the files hold {len(loaded)} demonstration(s) (0..{len(loaded) - 1})",
                )
        loaded = [loaded[k] for k in spec.demos]
        origin = [origin[k] for k in spec.demos]
    dims = {d.dim for d in loaded}
    if len(dims) != 1:
        by_file: dict[int, int] = {}
        for d, i in zip(loaded, origin):
            by_file.setdefault(d.dim, i)
        detail = ", ".join(f"files[{i}] has d = {dim}" for dim, i in sorted(by_file.items()))
        raise DataError("demonstrations", f"the demonstrations have different dimensions ({detail})")
    if spec.reference >= len(loaded):
        raise TaskError(
            "demonstrations.reference",
            f"index {spec.reference} is out of range: {len(loaded)} demonstration(s) are selected",
        )
    return loaded, origin
