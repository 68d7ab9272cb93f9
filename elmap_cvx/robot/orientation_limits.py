"""Orientation constraints the user can state: "the tool points down within N degrees" (a cone on the
tool axis) and a fixed orientation (:func:`~elmap_cvx.robot.orientation.fixed_orientation`, or
``orientations=`` one quaternion in :func:`~elmap_cvx.robot.pipeline.plan`).

:class:`ToolAxisCone` holds the tool axis a = R t (t: the tool frame's axis, default its z, the flange
normal of ``tool0``) within ``max_angle`` degrees of a base-frame direction d (default straight down,
(0, 0, -1)). :meth:`ToolAxisCone.project` moves each node orientation into the cone by the smallest
rotation: about the axis a x d, by the excess angle, so an orientation already inside is unchanged and
the rotation about the tool axis (the yaw the recording had) is kept. IK then solves the projected poses,
and :meth:`ToolAxisCone.check` measures the angle on every sample of the trajectory (between nodes the
joint-space spline can leave the cone slightly; ``tolerance`` degrees are allowed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["ToolAxisCone", "OrientationLimitError"]


class OrientationLimitError(ValueError):
    """The trajectory leaves the orientation cone (names the time and the angle)."""


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all() or np.linalg.norm(a) < 1e-12:
        raise ValueError(f"{what} must be a non-zero 3-vector, got {np.asarray(v).tolist()}")
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class ToolAxisCone:
    """The tool axis a = R t within ``max_angle`` of ``direction``: angle(a, d) <= max_angle (module docstring).

    Parameters
    ----------
    max_angle : float
        The cone's half-angle [deg], in [0, 180).
    direction : (3,) tuple of float
        d in the base frame (normalised on construction); default straight down.
    tool_axis : (3,) tuple of float
        t in the tool frame (normalised on construction); default z, the flange normal of ``tool0``.
    tolerance : float
        How far [deg] the sampled trajectory may leave the cone between nodes, >= 0.

    Raises
    ------
    ValueError
        ``max_angle`` outside [0, 180), a negative ``tolerance``, or a zero or non-finite vector.
    """

    max_angle: float
    direction: tuple = (0.0, 0.0, -1.0)
    tool_axis: tuple = (0.0, 0.0, 1.0)
    tolerance: float = 0.5

    def __post_init__(self) -> None:
        if (
            isinstance(self.max_angle, bool)
            or not isinstance(self.max_angle, (int, float, np.floating))
            or not 0.0 <= float(self.max_angle) < 180.0
        ):
            raise ValueError(f"max_angle must be in [0, 180) degrees, got {self.max_angle!r}")
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0):
            raise ValueError(f"tolerance must be >= 0 degrees, got {self.tolerance!r}")
        object.__setattr__(self, "max_angle", float(self.max_angle))
        object.__setattr__(self, "direction", tuple(_unit(self.direction, "direction").tolist()))
        object.__setattr__(self, "tool_axis", tuple(_unit(self.tool_axis, "tool_axis").tolist()))

    def angles(self, R: np.ndarray) -> np.ndarray:
        """Angle between the tool axis and the direction.

        Parameters
        ----------
        R : (N, 3, 3) or (3, 3) array_like
            Tool rotations in the base frame.

        Returns
        -------
        (N,) ndarray
            [deg].
        """
        R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
        a = R @ np.asarray(self.tool_axis)
        c = np.clip(a @ np.asarray(self.direction), -1.0, 1.0)
        return np.degrees(np.arccos(c))

    def project(self, R: np.ndarray) -> np.ndarray:
        """Each rotation moved into the cone by the smallest rotation (module docstring).

        Parameters
        ----------
        R : (N, 3, 3) or (3, 3) array_like
            Tool rotations in the base frame.

        Returns
        -------
        (N, 3, 3) ndarray
            A new array; rotations already inside are unchanged.
        """
        R = np.array(R, dtype=float, copy=True).reshape(-1, 3, 3)
        d = np.asarray(self.direction)
        a = R @ np.asarray(self.tool_axis)
        ang = self.angles(R)
        out = R.copy()
        for i in np.flatnonzero(ang > self.max_angle):
            k = np.cross(a[i], d)
            if np.linalg.norm(k) < 1e-12:  # pointing exactly away: any axis perpendicular to d
                k = np.cross(d, [1.0, 0, 0] if abs(d[0]) < 0.9 else [0, 1.0, 0])
            k /= np.linalg.norm(k)
            out[i] = Rotation.from_rotvec(k * math.radians(ang[i] - self.max_angle)).as_matrix() @ R[i]
        return out

    def check(self, traj, model, raise_on_failure: bool = True, window: tuple | None = None) -> float:
        """The largest angle between the tool axis and the direction over the trajectory's samples.

        Parameters
        ----------
        traj : JointTrajectory
            The sampled trajectory (``t`` [s], ``q`` [rad]).
        model : RobotModel
            The arm, for the forward kinematics.
        raise_on_failure : bool
            Raise above max_angle + tolerance (else only return the angle).
        window : (t0, t1) tuple of float, optional
            Only the samples with t0 <= t <= t1 [s] count (None: all).

        Returns
        -------
        float
            The largest angle [deg].

        Raises
        ------
        OrientationLimitError
            The angle exceeds max_angle + tolerance (the message names the time).
        """
        Rs, _ = model.rotations_batch(traj.q)
        ang = self.angles(Rs)
        if window is not None:
            ang = np.where((traj.t >= window[0] - 1e-12) & (traj.t <= window[1] + 1e-12), ang, 0.0)
        k = int(np.argmax(ang))
        if raise_on_failure and ang[k] > self.max_angle + self.tolerance:
            raise OrientationLimitError(
                f"the tool axis is {ang[k]:.2f} deg from {list(self.direction)} at t = {traj.t[k]:.3f} s, "
                f"more than the {self.max_angle:g} deg allowed (+{self.tolerance:g} deg between nodes)"
            )
        return float(ang[k])
