"""What the loaders share: reading MATLAB structs and HDF5 arrays with errors that name the file,
and turning positions and times into a :class:`~elmap_cvx.core.demonstration.Demonstration`."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence, Union

import numpy as np

from ..core.demonstration import Demonstration
from ..numerics.validate import read_error_reason

PathLike = Union[str, Path]


def _loadmat(path: Path, variable_names: Sequence[str] | None = None) -> dict:
    """``scipy.io.loadmat`` with MATLAB structs as attribute objects; errors name the file."""
    import scipy.io

    try:
        return scipy.io.loadmat(str(path), squeeze_me=True, struct_as_record=False, variable_names=variable_names)
    except NotImplementedError as exc:  # MATLAB v7.3 files are HDF5
        raise ValueError(f"{path}: unsupported MATLAB file version ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - scipy raises MatReadError, IndexError, ... on bad files
        raise ValueError(f"{path}: not a readable MATLAB .mat file ({read_error_reason(exc)})") from None


def _struct_list(value: Any) -> list:
    """A MATLAB struct array loaded with ``squeeze_me=True`` as a list (a lone struct -> [struct])."""
    if isinstance(value, np.ndarray):
        return list(value.ravel())
    return [value]


def _field(struct: Any, name: str, path: Path, k: int) -> np.ndarray:
    """Field ``name`` of struct number ``k`` as a float array; a missing field is a ValueError."""
    if not hasattr(struct, name):
        fields = getattr(struct, "_fieldnames", None)
        raise ValueError(f"{path}: demonstration {k} has no field {name!r} (fields: {fields})")
    try:
        return np.asarray(getattr(struct, name), dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: field {name!r} of demonstration {k} is not numeric ({exc})") from None


def _demo(
    path: Path,
    positions: np.ndarray,
    times: np.ndarray | None,
    name: str,
    extras: Mapping[str, np.ndarray] | None = None,
) -> Demonstration:
    """Build a Demonstration; its validation errors are re-raised prefixed with the file path."""
    try:
        return Demonstration(positions, times, name, dict(extras or {}))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def _open_h5(p: Path):
    import h5py

    try:
        return h5py.File(p, "r")
    except Exception as exc:  # noqa: BLE001 - OSError, or worse from a damaged file
        raise ValueError(f"{p}: not a readable HDF5 file ({read_error_reason(exc)})") from None


def _h5_array(group, key: str, p: Path) -> np.ndarray:
    import h5py

    obj = group.get(key)
    if not isinstance(obj, h5py.Dataset):
        raise ValueError(f"{p}: missing dataset {group.name.rstrip('/')}/{key}")
    return np.asarray(obj[()], dtype=float)
