"""A time-parameterised joint trajectory (t, q, qd, qdd sampled at a fixed rate) and its CSV / NPZ
files; :func:`~elmap_cvx.robot.timing.time_parameterize` makes one with TOPP-RA."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence, Union

import numpy as np

PathLike = Union[str, Path]


def _readonly(arr: np.ndarray | Sequence[Any], dtype: Any = float) -> np.ndarray:
    """A read-only copy of ``arr`` as ``dtype``."""
    out = np.array(arr, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class JointTrajectory:
    """A time-parameterised joint trajectory sampled at a fixed rate. Arrays are read-only copies.

    Attributes
    ----------
    t : (K,) ndarray
        Sample times [s], increasing.
    q : (K, n) ndarray
        Joint positions [rad] (a 1-D input is one joint).
    qd : (K, n) ndarray
        Joint velocities [rad/s].
    qdd : (K, n) ndarray
        Joint accelerations [rad/s^2].
    duration : float
        T [s], the end of the parameterisation (t[-1] is the first sample time >= T).
    joint_names : tuple of str
        n names (default ``joint_1`` ... ``joint_n``).
    waypoint_times : (N,) ndarray or None
        When it passes each input waypoint [s] (None if unknown, e.g. from a CSV).
    velocity_limit : (n,) ndarray or None
        The (scaled) velocity limits it was planned with [rad/s].
    acceleration_limit : (n,) ndarray or None
        The (scaled) acceleration limits it was planned with [rad/s^2].
    info : dict
        How it was made (TOPP-RA grid, refinements, ``path_velocity`` ...; not saved).
    jerk_limit : (n,) ndarray or None
        The jerk limits of a jerk-limited trajectory [rad/s^3].
    qddd : (K, n) ndarray or None
        Joint jerks [rad/s^3] (jerk-limited trajectories).

    Raises
    ------
    ValueError
        No samples, shapes that do not match, NaN or inf, times not increasing, or the wrong number of names.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    duration: float
    joint_names: tuple = ()
    waypoint_times: np.ndarray | None = None
    velocity_limit: np.ndarray | None = None
    acceleration_limit: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    jerk_limit: np.ndarray | None = None
    qddd: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = _readonly(self.t).reshape(-1)
        K = t.shape[0]
        if K == 0:
            raise ValueError("JointTrajectory: no samples")
        arrays = {}
        for name in ("q", "qd", "qdd"):
            a = _readonly(getattr(self, name))
            if a.ndim == 1:
                a = _readonly(a.reshape(-1, 1))
            if a.ndim != 2 or a.shape[0] != K:
                raise ValueError(f"JointTrajectory: {name} must have shape (K={K}, n), got {a.shape}")
            arrays[name] = a
        n = arrays["q"].shape[1]
        if arrays["qd"].shape[1] != n or arrays["qdd"].shape[1] != n:
            raise ValueError("JointTrajectory: q, qd and qdd must have the same number of joints")
        for name, a in (("t", t), *arrays.items()):
            if not np.isfinite(a).all():
                raise ValueError(f"JointTrajectory: {name} contains NaN or inf")
        if K > 1 and np.any(np.diff(t) <= 0):
            raise ValueError("JointTrajectory: sample times must be increasing")
        names = (
            tuple(str(x) for x in self.joint_names) if self.joint_names else tuple(f"joint_{j + 1}" for j in range(n))
        )
        if len(names) != n:
            raise ValueError(f"JointTrajectory: {len(names)} joint names for {n} joints")
        object.__setattr__(self, "t", t)
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "duration", float(self.duration))
        for name in ("waypoint_times", "velocity_limit", "acceleration_limit", "jerk_limit"):
            v = getattr(self, name)
            object.__setattr__(self, name, None if v is None else _readonly(v).reshape(-1))
        if self.qddd is not None:
            j = _readonly(self.qddd)
            if j.shape != arrays["q"].shape or not np.isfinite(j).all():
                raise ValueError(f"JointTrajectory: qddd must be finite with shape {arrays['q'].shape}, got {j.shape}")
            object.__setattr__(self, "qddd", j)
        object.__setattr__(self, "info", dict(self.info))

    @property
    def n_samples(self) -> int:
        """Number of samples K."""
        return self.t.shape[0]

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.q.shape[1]

    @property
    def sample_period(self) -> float:
        """Time between samples [s] (the median step)."""
        return float(np.median(np.diff(self.t))) if self.n_samples > 1 else 0.0

    def __repr__(self) -> str:
        """One line: samples, joints, duration and rate (the arrays are attributes, not shown)."""
        rate = f", {1.0 / self.sample_period:.0f} Hz" if self.sample_period > 0 else ""
        return (
            f"JointTrajectory(samples={self.n_samples}, joints={self.n_joints}, duration={self.duration:.4g} s{rate})"
        )

    def state_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at arbitrary times by a second-order Taylor step from the sample before each:
        q(t) ~ q_k + qd_k tau + qdd_k tau^2 / 2, tau = t - t_k (exact for piecewise-constant acceleration).

        Parameters
        ----------
        times : (M,) array_like
            Times [s], clipped to [t[0], t[-1]].

        Returns
        -------
        q, qd, qdd : (M, n) ndarray
            [rad], [rad/s], [rad/s^2].
        """
        tt = np.clip(np.asarray(times, dtype=float).reshape(-1), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, self.n_samples - 1)
        tau = (tt - self.t[k])[:, None]
        q = self.q[k] + self.qd[k] * tau + 0.5 * self.qdd[k] * tau**2
        qd = self.qd[k] + self.qdd[k] * tau
        return q, qd, self.qdd[k].copy()

    def save(self, path: PathLike) -> Path:
        """Write to ``.csv`` (:meth:`save_csv`) or ``.npz`` (:meth:`save_npz`) by extension. URScript, ROS 2
        YAML and MCAP: :func:`elmap_cvx.robot.export.save_trajectory`, which takes every extension.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.

        Returns
        -------
        pathlib.Path
            The path written.

        Raises
        ------
        ValueError
            Another extension.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix == ".csv":
            return self.save_csv(p)
        if suffix == ".npz":
            return self.save_npz(p)
        raise ValueError(
            f"{p}: unknown extension {p.suffix!r}; use .csv or .npz (or "
            f"elmap_cvx.robot.export.save_trajectory for .script, .yaml, .mcap)"
        )

    def save_csv(self, path: PathLike) -> Path:
        """CSV, one sample a row: t, q_<joint>..., qd_<joint>..., qdd_<joint>... (full double precision;
        only the samples: NPZ keeps the waypoint times and limits too).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.

        Returns
        -------
        pathlib.Path
        """
        p = Path(path)
        header = (
            ["t"]
            + [f"q_{n}" for n in self.joint_names]
            + [f"qd_{n}" for n in self.joint_names]
            + [f"qdd_{n}" for n in self.joint_names]
        )
        data = np.column_stack([self.t, self.q, self.qd, self.qdd])
        buf = io.StringIO()
        buf.write(",".join(header) + "\n")
        np.savetxt(buf, data, delimiter=",", fmt="%.17g")
        p.write_text(buf.getvalue())
        return p

    def save_npz(self, path: PathLike) -> Path:
        """NPZ with t, q, qd, qdd, duration, joint_names and (when known) waypoint_times, the limits it was
        planned under (velocity_limit, acceleration_limit, jerk_limit, per joint) and qddd.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.

        Returns
        -------
        pathlib.Path
        """
        p = Path(path)
        arrays: dict[str, Any] = dict(
            t=self.t,
            q=self.q,
            qd=self.qd,
            qdd=self.qdd,
            duration=np.array(self.duration),
            joint_names=np.array(self.joint_names),
        )
        for name in ("waypoint_times", "velocity_limit", "acceleration_limit", "jerk_limit", "qddd"):
            v = getattr(self, name)
            if v is not None:
                arrays[name] = v
        with open(p, "wb") as fh:
            np.savez(fh, **arrays)
        return p

    @classmethod
    def load(cls, path: PathLike) -> "JointTrajectory":
        """Read a trajectory written by :meth:`save`.

        Parameters
        ----------
        path : str or os.PathLike
            A ``.csv`` or ``.npz`` file.

        Returns
        -------
        JointTrajectory
            From a CSV only the samples (duration t[-1] - t[0]); from an NPZ also the waypoint times and limits.

        Raises
        ------
        FileNotFoundError
            No such file.
        ValueError
            Another extension, or a file that is not a joint trajectory.
        """
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"no such file: {p}")
        suffix = p.suffix.lower()
        if suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                missing = [k for k in ("t", "q", "qd", "qdd") if k not in z.files]
                if missing:
                    raise ValueError(f"{p}: not a joint trajectory (missing {', '.join(missing)})")
                opt = {
                    k: z[k]
                    for k in ("waypoint_times", "velocity_limit", "acceleration_limit", "jerk_limit", "qddd")
                    if k in z.files
                }
                names = tuple(z["joint_names"].tolist()) if "joint_names" in z.files else ()
                duration = float(z["duration"]) if "duration" in z.files else float(z["t"][-1] - z["t"][0])
                return cls(z["t"], z["q"], z["qd"], z["qdd"], duration, names, **opt)
        if suffix == ".csv":
            with open(p, newline="") as fh:
                header = next(csv.reader(fh), None)
            if not header or header[0] != "t" or (len(header) - 1) % 3:
                raise ValueError(f"{p}: not a joint trajectory CSV (header must be t, q_*, qd_*, qdd_*)")
            n = (len(header) - 1) // 3
            names = tuple(h[2:] for h in header[1 : 1 + n])
            data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
            if data.shape[1] != 1 + 3 * n:
                raise ValueError(f"{p}: rows have {data.shape[1]} columns, header has {1 + 3 * n}")
            t = data[:, 0]
            return cls(
                t, data[:, 1 : 1 + n], data[:, 1 + n : 1 + 2 * n], data[:, 1 + 2 * n :], float(t[-1] - t[0]), names
            )
        raise ValueError(f"{p}: unknown extension {p.suffix!r}; use .csv or .npz")
