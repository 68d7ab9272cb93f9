"""Common interface of the baseline learning-from-demonstration methods.

Every baseline is a :class:`Baseline`: ``fit(demos)`` learns from one or several demonstrations and
returns ``self``; ``reproduce(n_samples, start, goal, via_points)`` returns a new ``(n, d)`` array of
positions [data units] at ``n`` phases equally spaced in normalised time s in [0, 1].

Demonstrations are normalised exactly as :func:`elmap_cvx.fit` does: any input accepted by
:func:`elmap_cvx.core.demonstration.as_demonstrations` (one Demonstration, one (T, d) array, a list of them,
or an (m, T, d) array), then :func:`elmap_cvx.core.demonstration.common_length` resamples all of them to the
length T of the longest by linear interpolation in normalised time s = (t - t_0) / (t_end - t_0).

Conditions: ``start`` (d,) and ``goal`` (d,) positions, and ``via_points``, a sequence of
``(s, position)`` pairs with s in [0, 1] (an :class:`elmap_cvx.constraints.ViaPoint` given by
``phase`` is accepted too). A baseline that cannot honour a condition raises ``NotImplementedError``
saying so; nothing is silently ignored. Class attributes ``supports_start``, ``supports_goal`` and
``supports_via_points`` state what each method can do.

Fitting never writes into the caller's arrays: demonstrations are copied into read-only
:class:`~elmap_cvx.core.demonstration.Demonstration` objects first, and every array handed to a library is a
fresh copy.
"""

from __future__ import annotations

import contextlib
import sys
from abc import ABC, abstractmethod
from numbers import Integral, Real
from typing import Any, ClassVar, Iterable, Sequence, Tuple, TypeVar

import numpy as np

from ..core.demonstration import DemoLike, Demonstration, as_demonstrations, common_length

__all__ = ["Baseline", "ViaPointLike", "DEFAULT_DURATION"]

#: Execution time [s] assumed for demonstrations without time stamps.
DEFAULT_DURATION = 1.0

#: a fitted model is the same object: ``fit`` returns self, typed as its own class
_B = TypeVar("_B", bound="Baseline")

#: a via-point: (phase s in [0, 1], position (d,)), or an elmap_cvx ViaPoint given by ``phase``
ViaPointLike = Tuple[float, Any]


# --------------------------------------------------------------------------------------------------
# validation helpers shared by the baselines
# --------------------------------------------------------------------------------------------------


def check_int(value: object, name: str, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (bools and floats rejected).

    Parameters
    ----------
    value : object
        The value.
    name : str
        Its name, for the message.
    minimum : int
        The least value accepted.

    Raises
    ------
    ValueError
        Naming ``name``, if ``value`` is not such an integer.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {int(value)}")
    return int(value)


def check_float(value: object, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` as a finite float (optionally > 0 or >= 0).

    Parameters
    ----------
    value : object
        The value (a real number; bools rejected).
    name : str
        Its name, for the message.
    positive : bool
        Require > 0.
    nonnegative : bool
        Require >= 0.

    Raises
    ------
    ValueError
        Naming ``name``, if ``value`` is not such a number.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if nonnegative and v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def check_vector(value: object, name: str, dim: int) -> np.ndarray:
    """A finite float copy of ``value`` with shape (dim,).

    Parameters
    ----------
    value : object
        The vector (a scalar is accepted for dim = 1).
    name : str
        Its name, for the message.
    dim : int
        The dimension d.

    Raises
    ------
    ValueError
        Naming ``name``, if ``value`` is not numeric, has another shape, or holds NaN or inf.
    """
    try:
        arr = np.array(value, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric vector of shape ({dim},) ({exc})") from None
    if arr.ndim == 0 and dim == 1:
        arr = arr.reshape(1)
    if arr.shape != (dim,):
        raise ValueError(f"{name} must have shape ({dim},) to match the demonstrations' d={dim}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def check_via_points(via_points: object, dim: int) -> list[tuple[float, np.ndarray]]:
    """Validate ``via_points`` into a list of (s, position (dim,)) with s in [0, 1].

    Parameters
    ----------
    via_points : object
        None, or a sequence of (s, position) pairs or ViaPoints given by ``phase``.
    dim : int
        The dimension d.

    Raises
    ------
    ValueError
        Naming the entry (``via_points[k]``) that is not a valid pair.
    """
    if via_points is None:
        return []
    if isinstance(via_points, np.ndarray) or not isinstance(via_points, Iterable):
        raise ValueError(f"via_points must be a sequence of (s, position) pairs, got {type(via_points).__name__}")
    out = []
    for k, item in enumerate(via_points):
        label = f"via_points[{k}]"
        if hasattr(item, "position") and hasattr(item, "phase"):  # an elmap_cvx ViaPoint
            if item.phase is None:
                raise ValueError(
                    f"{label}: a ViaPoint must be given by phase=s for a baseline (baselines have no nodes to index)"
                )
            s, pos = item.phase, item.position
        else:
            try:
                s, pos = item
            except (TypeError, ValueError):
                raise ValueError(f"{label} must be a pair (s, position), got {item!r}") from None
        s = check_float(s, f"{label}: phase s")
        if not 0.0 <= s <= 1.0:
            raise ValueError(f"{label}: phase s must lie in [0, 1], got {s}")
        out.append((s, check_vector(pos, f"{label}: position", dim)))
    return out


def prepare_demos(demos: DemoLike | Iterable[DemoLike]) -> list[Demonstration]:
    """Demonstrations as equal-length :class:`Demonstration` objects (see the module docstring).

    Parameters
    ----------
    demos : Demonstration, array_like or a sequence of them
        One or several demonstrations.

    Returns
    -------
    list of Demonstration
        Resampled to the length T of the longest.

    Raises
    ------
    ValueError
        With the message prefixed ``demos:``, for input that is not demonstrations.
    """
    try:
        demo_list = common_length(as_demonstrations(demos, name="demos"))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith("demos") else f"demos: {msg}") from None
    return demo_list


def demo_duration(demos: Sequence[Demonstration]) -> float:
    """Mean duration t_end - t_0 [s] of the demonstrations that have time stamps, else 1.0 s.

    Parameters
    ----------
    demos : sequence of Demonstration
        The demonstrations.
    """
    durations = [float(d.times[-1] - d.times[0]) for d in demos if d.times is not None]
    return float(np.mean(durations)) if durations else DEFAULT_DURATION


#: this process's threadpoolctl controller and len(sys.modules) when it was made (see single_threaded_blas)
_CONTROLLER: list = [None, -1]


def single_threaded_blas() -> contextlib.AbstractContextManager:
    """Context limiting BLAS/OpenMP to one thread (threadpoolctl), or a no-op without threadpoolctl.

    The baselines work with many tiny matrices (a few rows each), for which multi-threaded BLAS only
    adds synchronisation overhead; on a loaded machine it slowed the GMM fit down by 10-20x.
    ``threadpool_limits()`` inspects every loaded library on each call (~2 ms, reading
    /proc/self/maps: as long as a re-plan), so one ``ThreadpoolController`` per process is reused and
    rebuilt only after new modules (which may bring their own BLAS) were imported.

    Returns
    -------
    contextlib.AbstractContextManager
        Entered, BLAS and OpenMP run on one thread; on exit the previous limits are restored.
    """
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - optional dependency
        return contextlib.nullcontext()
    if _CONTROLLER[0] is None or _CONTROLLER[1] != len(sys.modules):
        _CONTROLLER[:] = [ThreadpoolController(), len(sys.modules)]
    return _CONTROLLER[0].limit(limits=1)


def extent(points: np.ndarray) -> float:
    """Diagonal of the axis-aligned bounding box of ``points`` [data units]; 1.0 if zero.

    Parameters
    ----------
    points : (n, d) ndarray
        The points [data units].
    """
    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    return diag if diag > 0.0 else 1.0


# --------------------------------------------------------------------------------------------------
# the interface
# --------------------------------------------------------------------------------------------------


class Baseline(ABC):
    """A learning-from-demonstration method with a common ``fit`` / ``reproduce`` interface.

    The attributes ending in ``_`` exist after :meth:`fit`.

    Attributes
    ----------
    name : str
        Registry name (class attribute), as given to :func:`elmap_cvx.baselines.make`.
    supports_start, supports_goal, supports_via_points : bool
        Whether :meth:`reproduce` can honour a start, a goal, via-points (class attributes).
    dim_ : int
        Dimension d of the demonstrations.
    n_samples_ : int
        The common length T of the resampled demonstrations.
    duration_ : float
        Mean demonstrated duration [s] (1.0 s without time stamps).
    demos_ : list of Demonstration
        The resampled demonstrations.
    mean_demo_ : (T, d) ndarray
        The sample-wise mean of the resampled demonstrations [data units].
    extent_ : float
        The bounding-box diagonal of all demonstrated points [data units].
    """

    #: registry name
    name: ClassVar[str] = "baseline"
    supports_start: ClassVar[bool] = False
    supports_goal: ClassVar[bool] = False
    #: the constructor parameters (set by each subclass's __init__; see get_params)
    _params: dict[str, Any]
    supports_via_points: ClassVar[bool] = False

    def fit(self: _B, demos: DemoLike | Iterable[DemoLike]) -> _B:
        """Learn from one or several demonstrations (see the module docstring); returns ``self``.

        Parameters
        ----------
        demos : Demonstration, array_like or a sequence of them
            One or several demonstrations (T, d) [data units]; several must have one length T.

        Returns
        -------
        Baseline
            ``self``, fitted (learned state in attributes ending in ``_``); on an error nothing is half-fitted.
        """
        demo_list = prepare_demos(demos)
        before = set(vars(self))
        try:
            self.demos_ = demo_list
            self.dim_ = demo_list[0].dim
            self.n_samples_ = demo_list[0].n_samples
            self.duration_ = demo_duration(demo_list)
            stacked = np.stack([d.positions for d in demo_list])  # (m, T, d), a fresh array
            self.mean_demo_ = stacked.mean(axis=0)
            self.extent_ = extent(stacked.reshape(-1, self.dim_))
            with single_threaded_blas():
                self._fit(demo_list)
        except BaseException:
            for attr in set(vars(self)) - before | {"dim_"}:  # never leave a half-fitted model
                vars(self).pop(attr, None)
            raise
        return self

    def reproduce(
        self,
        n_samples: int | None = None,
        start: object = None,
        goal: object = None,
        via_points: Sequence[ViaPointLike] = (),
    ) -> np.ndarray:
        """Reproduction: ``n_samples`` (default T) positions (n, d) [data units] at s = linspace(0, 1, n).

        ``start``/``goal``: positions (d,) the reproduction should begin/end at; ``via_points``:
        (s, position) pairs it should pass through at phase s. NotImplementedError if this method
        cannot honour a given condition.

        Parameters
        ----------
        n_samples : int, optional
            Number of positions n (default T, the demonstrations' length).
        start : (d,) array_like, optional
            Position the reproduction begins at [data units].
        goal : (d,) array_like, optional
            Position it should end at [data units]. How close it gets depends on the method (measured on
            the 26 LASA shapes, first demonstration, goal moved by 10 % of the extent, distance of the last
            sample to the goal over the extent, median / largest): elastic maps exactly (a hard
            constraint, 0); ProMP by conditioning, 1.4e-5 / 1.5e-5; the DMPs converge towards it without
            reaching it at s = 1: "dmp" 4.9e-3 / 1.3e-2, "pastor-dmp" 5.3e-3 / 2.8e-2.
        via_points : sequence of (float, (d,) array_like)
            (phase s in [0, 1], position) pairs to pass through.

        Returns
        -------
        (n, d) ndarray
            The reproduction at phases s = linspace(0, 1, n) [data units].
        """
        n, start_v, goal_v, vias = self._check_conditions(n_samples, start, goal, via_points)
        with single_threaded_blas():
            out = self._reproduce(n, start_v, goal_v, vias)
        return np.array(out, dtype=float, copy=True)

    def _check_conditions(self, n_samples: int | None, start: object, goal: object, via_points: object) -> tuple:
        """Validated (n, start, goal, via_points); NotImplementedError for unsupported conditions."""
        if not hasattr(self, "dim_"):
            raise RuntimeError(f"{type(self).__name__}: call fit(demos) before reproduce()")
        n = self.n_samples_ if n_samples is None else check_int(n_samples, "n_samples", 2)
        start_v = None if start is None else check_vector(start, "start", self.dim_)
        goal_v = None if goal is None else check_vector(goal, "goal", self.dim_)
        vias = check_via_points(via_points, self.dim_)
        for given, supported, what in (
            (start_v is not None, self.supports_start, "a start position"),
            (goal_v is not None, self.supports_goal, "a goal position"),
            (bool(vias), self.supports_via_points, "via-points"),
        ):
            if given and not supported:
                raise NotImplementedError(
                    f"{type(self).__name__} cannot condition its reproduction on "
                    f"{what}: {self._unsupported_reason(what)}"
                )
        return n, start_v, goal_v, vias

    def reproduction_times(self, n_samples: int | None = None) -> np.ndarray:
        """Time stamps matching :meth:`reproduce`: linspace(0, duration_, n).

        Parameters
        ----------
        n_samples : int, optional
            Number of samples n (default T, as :meth:`reproduce`).

        Returns
        -------
        (n,) ndarray
            Times [s] from 0 to the demonstrations' mean duration.
        """
        if not hasattr(self, "dim_"):
            raise RuntimeError(f"{type(self).__name__}: call fit(demos) first")
        n = self.n_samples_ if n_samples is None else check_int(n_samples, "n_samples", 2)
        return np.linspace(0.0, self.duration_, n)

    # -- to implement ------------------------------------------------------------------------------

    @abstractmethod
    def _fit(self, demos: list[Demonstration]) -> None:
        """Learn from validated, equal-length demonstrations."""

    @abstractmethod
    def _reproduce(
        self,
        n_samples: int,
        start: np.ndarray | None,
        goal: np.ndarray | None,
        via_points: list[tuple[float, np.ndarray]],
    ) -> np.ndarray:
        """Reproduction (n_samples, d) under validated, supported conditions."""

    def _unsupported_reason(self, what: str) -> str:
        return "the method has no mechanism for it"

    def get_params(self) -> dict:
        """The constructor parameters of this baseline."""
        return dict(self._params)

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in getattr(self, "_params", {}).items())
        return f"{type(self).__name__}({params})"
