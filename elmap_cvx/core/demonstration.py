"""Demonstrations and the stacked, time-ordered data matrix G of the paper (Sec. IV).

A demonstration is ``X = [x_1, ..., x_T]^T`` in R^{T x d}: T positions in d-dimensional task space
(any unit: LASA is in millimetres, the robot recordings in metres), optionally with time stamps
(seconds). Several demonstrations are stacked into

    G = [x^1_1, x^2_1, ..., x^m_1, x^1_2, ..., x^m_T]^T  in R^{M x d},  M = m T,

that is ``G[i*m + k] = X^k[i]`` (interleaved, time-ordered). Demonstrations of different lengths
are first resampled to a common length T (the longest one) by linear interpolation in normalised time
s = (t - t_0) / (t_end - t_0), using each demonstration's own time stamps when it has them and the
sample index otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence, Union

import numpy as np

from ..numerics.onepass import unordered_statistics
from ..numerics.validate import as_points

MIN_SAMPLES = 3


@dataclass(frozen=True)
class Demonstration:
    """One demonstrated trajectory: T positions in d dimensions, optionally time-stamped.

    The arrays are copied on construction and made read-only, so a demonstration never shares memory
    with the caller and cannot be changed behind the caller's back.

    Parameters
    ----------
    positions : (T, d) array_like
        The samples x_1 ... x_T [data units: LASA millimetres, the robot recordings metres], T >= 3. A 1-D
        array is refused (one coordinate of a 2-D demonstration is not a demonstration of its own by
        accident): ``X[:, None]`` gives a (T, 1) demonstration.
    times : (T,) array_like, optional
        Time stamps [s], finite, non-decreasing, spanning a positive duration; None: untimed.
    name : str
        Free text, e.g. ``"lasa:Angle#0"``.
    extras : dict of str to array_like
        Optional per-sample data a loader found (joint angles, quaternions ...), each an array with T rows.

    Raises
    ------
    ValueError
        A 1-D array, too few samples, NaN or inf, or ``times`` / ``extras`` that do not match T or are
        not ordered.
    """

    positions: np.ndarray
    times: np.ndarray | None = None
    name: str = ""
    extras: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        label = f"demonstration {self.name!r}" if self.name else "demonstration"
        _refuse_1d(self.positions, f"{label} positions")
        pos = as_points(self.positions, f"{label} positions", min_rows=MIN_SAMPLES, row="sample", letter="T", copy=True)
        T = pos.shape[0]
        pos.setflags(write=False)
        object.__setattr__(self, "positions", pos)
        if self.times is not None:
            t = np.array(self.times, dtype=float, copy=True).reshape(-1)
            if t.shape[0] != T:
                raise ValueError(f"{label}: times has {t.shape[0]} entries but positions has T={T} rows")
            if not np.isfinite(t).all():
                raise ValueError(f"{label}: times contain NaN or inf")
            if np.any(np.diff(t) < 0):
                raise ValueError(f"{label}: times must be non-decreasing")
            if t[-1] <= t[0]:
                raise ValueError(f"{label}: times must span a positive duration")
            t.setflags(write=False)
            object.__setattr__(self, "times", t)
        extras = {}
        for key, value in dict(self.extras).items():
            arr = np.array(value, copy=True)
            if arr.shape[:1] != (T,):
                raise ValueError(f"{label}: extras[{key!r}] must have T={T} rows, got shape {arr.shape}")
            arr.setflags(write=False)
            extras[key] = arr
        object.__setattr__(self, "extras", extras)

    @property
    def n_samples(self) -> int:
        """T, the number of samples."""
        return self.positions.shape[0]

    @property
    def dim(self) -> int:
        """d, the task-space dimension."""
        return self.positions.shape[1]

    def __repr__(self) -> str:
        """One line: name, T, d, duration and the extras' names (the arrays are attributes, not shown)."""
        timed = f"duration={float(self.times[-1] - self.times[0]):.6g} s" if self.times is not None else "untimed"
        extras = f", extras={sorted(self.extras)}" if self.extras else ""
        return f"Demonstration({self.name!r}, T={self.n_samples}, d={self.dim}, {timed}{extras})"

    def phase(self) -> np.ndarray:
        """Normalised time s in [0, 1] of each sample (from ``times``, else from the sample index)."""
        if self.times is None:
            return np.linspace(0.0, 1.0, self.n_samples)
        return (self.times - self.times[0]) / (self.times[-1] - self.times[0])

    def resampled(self, n_samples: int) -> "Demonstration":
        """This demonstration linearly interpolated at ``n_samples`` equally spaced phases.

        Parameters
        ----------
        n_samples : int
            The new T.

        Returns
        -------
        Demonstration
            ``self`` when T is unchanged; else a new one (times spread over the same span, no ``extras``).
        """
        if n_samples == self.n_samples:
            return self
        s_new = np.linspace(0.0, 1.0, n_samples)
        s_old = self.phase()
        pos = np.column_stack([np.interp(s_new, s_old, self.positions[:, j]) for j in range(self.dim)])
        times = None
        if self.times is not None:
            times = self.times[0] + s_new * (self.times[-1] - self.times[0])
        return Demonstration(pos, times, self.name)


DemoLike = Union[Demonstration, np.ndarray, Sequence[Sequence[float]]]


def _refuse_1d(x: object, name: str) -> None:
    """ValueError for a 1-D array (or flat list of numbers) given as a demonstration, naming its shape
    and how to pass one coordinate ((T, 1)); anything else is left to :func:`as_points`."""
    try:
        shape = np.shape(x)  # type: ignore[call-overload]
    except ValueError:  # ragged: as_points says so
        return
    if len(shape) == 1:
        raise ValueError(
            f"{name}: got a 1-D array of shape {shape}, need a (T, d) array (T samples of d coordinates); "
            "for 1-D data pass X[:, None], a (T, 1) demonstration"
        )


def as_demonstrations(data: DemoLike | Iterable[DemoLike], name: str = "demos") -> list[Demonstration]:
    """Normalise the inputs ``fit`` accepts to a non-empty list of Demonstration.

    Parameters
    ----------
    data : Demonstration, (T, d) array_like, (m, T, d) ndarray, or a list/tuple of them
        One Demonstration, one (T, d) array (or nested list of numbers), a 3-D array of m demonstrations,
        or a list/tuple of Demonstrations and arrays.
    name : str
        Prefix of the names given to arrays (``name[k]``) and of messages.

    Returns
    -------
    list of Demonstration
        Demonstrations are passed through, arrays wrapped (copied).

    Raises
    ------
    ValueError
        An empty list, another type, or arrays a Demonstration rejects.
    """
    if isinstance(data, Demonstration):
        return [data]
    if isinstance(data, np.ndarray):
        if data.ndim == 3:
            return [Demonstration(x, name=f"{name}[{k}]") for k, x in enumerate(data)]
        return [Demonstration(data)]
    if isinstance(data, (list, tuple)):
        if len(data) == 0:
            raise ValueError(f"{name}: no demonstrations given (empty list)")
        if all(isinstance(x, Demonstration) for x in data):
            return list(data)
        if all(isinstance(x, (Demonstration, np.ndarray)) for x in data):
            return [
                x if isinstance(x, Demonstration) else Demonstration(x, name=f"{name}[{k}]") for k, x in enumerate(data)
            ]
        # a nested list of numbers is one demonstration
        _refuse_1d(data, name)
        return [Demonstration(as_points(data, name, min_rows=0, row="sample", letter="T"))]
    raise ValueError(f"{name}: expected a Demonstration, a (T, d) array or a list of them, got {type(data).__name__}")


def common_length(demos: Sequence[Demonstration]) -> list[Demonstration]:
    """Resample all demonstrations to the length of the longest one (see module docstring).

    Parameters
    ----------
    demos : sequence of Demonstration

    Returns
    -------
    list of Demonstration
        All with T = the longest length.

    Raises
    ------
    ValueError
        The demonstrations have different dimensions.
    """
    dims = {d.dim for d in demos}
    if len(dims) != 1:
        raise ValueError(f"demos: demonstrations have mismatched dimensions {sorted(dims)}")
    T = max(d.n_samples for d in demos)
    return [d.resampled(T) for d in demos]


def interleave(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Stack m equal-length arrays with T rows into one with m T rows: ``out[i*m + k] = arrays[k][i]``.

    Parameters
    ----------
    arrays : sequence of array_like
        m arrays of shape (T, ...).

    Returns
    -------
    (m T, ...) ndarray
    """
    if len(arrays) == 1:  # m = 1: G is the demonstration itself (a C-ordered copy, as np.stack makes)
        return np.array(arrays[0], order="C")
    stacked = np.stack([np.asarray(a) for a in arrays], axis=1)  # (T, m, ...)
    return stacked.reshape((stacked.shape[0] * stacked.shape[1],) + stacked.shape[2:])


def stack(demos: Sequence[Demonstration]) -> np.ndarray:
    """The time-ordered data matrix G (M x d) of the paper: ``G[i*m + k] = X^k[i]`` (module docstring).

    Parameters
    ----------
    demos : sequence of Demonstration
        m demonstrations of one dimension d; different lengths are first resampled to the longest, T.

    Returns
    -------
    G : (M, d) ndarray
        M = m T rows [data units], interleaved in time.

    Raises
    ------
    ValueError
        The demonstrations have different dimensions.
    """
    demos = common_length(demos)
    return interleave([d.positions for d in demos])


def rows_look_unordered(X: np.ndarray) -> bool:
    """Whether the rows of X look like an unordered cloud rather than a time series: T >= 100 and
    consecutive rows on average more than 0.1 x the data's extent apart (a demonstration's mean step is
    at most its path length / 99). Estimated from about 64 steps and rows spread over X, in one
    compiled pass (:func:`elmap_cvx.numerics.onepass.unordered_statistics`: ~1 us, cheap enough
    for every fit).

    Parameters
    ----------
    X : (T, d) ndarray
        The rows [data units].

    Returns
    -------
    bool
    """
    T = X.shape[0]
    if T < 100:
        return False
    extent, step = unordered_statistics(X, T // 64)
    return extent > 0 and step > 0.1 * extent
