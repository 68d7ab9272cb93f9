"""Kinematic arm models in Pinocchio: the built-in UR5e and any serial arm given as a URDF.

The UR5e is written here as a URDF string from Universal Robots' published kinematics (the joint
origins of their ROS 2 description, no meshes, no inertials):

* ``base_link``: the URDF root; ``base``: the DH base frame, ``base_link`` rotated by pi about z.
  Every pose this module returns or accepts is expressed in ``base`` (the frame the UR5e controller
  and the recordings in ``shared/data/ur5e`` use).
* ``tool0``: the flange frame, z out of the flange.
* Limits: position +-2 pi (elbow +-pi), velocity pi [rad/s], acceleration a parameter (5 [rad/s^2]
  by default: the value UR's motion-planning configuration uses; URDF has no acceleration limits).

A user URDF works the same way (:meth:`RobotModel.from_urdf`): position and velocity limits are read
from its ``<limit>`` tags, acceleration limits are a parameter, the base and tool frames are named.
All joints must be one-dimensional (``revolute`` or ``prismatic``): a ``continuous`` joint has a
2-dimensional configuration (cos, sin) in Pinocchio and is rejected.

A model holds one ``pinocchio.Data`` work buffer, so a model object is not safe to share between threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence, Union

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from .ik import solve_path
from .native_output import native_stderr

__all__ = ["JointLimits", "RobotModel", "UR5e", "ur5e_urdf", "UR5E_JOINT_NAMES", "UR5E_ACCELERATION_LIMIT"]

PathLike = Union[str, Path]

UR5E_JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
#: Default joint acceleration limit of the UR5e [rad/s^2] (UR's planning configuration; conservative).
UR5E_ACCELERATION_LIMIT = 5.0
_UR5E_VELOCITY_LIMIT = math.pi  # 180 deg/s [rad/s]
_UR5E_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)  # [N m]
_UR5E_POSITION_LIMIT = (2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi)


@dataclass(frozen=True)
class JointLimits:
    """Box limits of every joint of an arm of n joints (read-only copies).

    Parameters
    ----------
    lower, upper : (n,) array_like; position limits [rad], lower < upper
    velocity : (n,) array_like; limits on |velocity| [rad/s], > 0
    acceleration : (n,) array_like; limits on |acceleration| [rad/s^2], > 0

    Raises
    ------
    ValueError
        NaN or inf, lengths that differ, upper <= lower, or a velocity or acceleration limit <= 0.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("lower", "upper", "velocity", "acceleration"):
            arr = np.array(getattr(self, name), dtype=float, copy=True).reshape(-1)
            if not np.isfinite(arr).all():
                raise ValueError(f"joint limits: {name} contains NaN or inf: {arr}")
            arrays[name] = arr
        n = arrays["lower"].shape[0]
        for name, arr in arrays.items():
            if arr.shape != (n,):
                raise ValueError(f"joint limits: {name} has {arr.shape[0]} entries, expected {n}")
        if np.any(arrays["upper"] <= arrays["lower"]):
            j = int(np.flatnonzero(arrays["upper"] <= arrays["lower"])[0])
            raise ValueError(
                f"joint limits: joint {j} has upper position limit {arrays['upper'][j]} "
                f"<= lower limit {arrays['lower'][j]}"
            )
        for name in ("velocity", "acceleration"):
            if np.any(arrays[name] <= 0):
                j = int(np.flatnonzero(arrays[name] <= 0)[0])
                raise ValueError(f"joint limits: {name} limit of joint {j} is {arrays[name][j]}, must be positive")
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.lower.shape[0]

    def scaled(self, velocity_scale: float = 1.0, acceleration_scale: float = 1.0) -> "JointLimits":
        """Limits with velocity * velocity_scale and acceleration * acceleration_scale.

        Parameters
        ----------
        velocity_scale : float > 0 (usually in (0, 1])
        acceleration_scale : float > 0 (usually in (0, 1])

        Returns
        -------
        JointLimits
            A new object; the position limits are unchanged (ValueError for a scale that is not positive).
        """
        for name, s in (("velocity_scale", velocity_scale), ("acceleration_scale", acceleration_scale)):
            if not (isinstance(s, (int, float, np.floating, np.integer)) and math.isfinite(s) and s > 0):
                raise ValueError(
                    f"{name} must be a positive finite number, got {s!r} "
                    f"(a zero or negative limit makes every motion infeasible)"
                )
        return replace(
            self, velocity=self.velocity * velocity_scale, acceleration=self.acceleration * acceleration_scale
        )

    def violation(self, q: np.ndarray) -> np.ndarray:
        """How far each q (..., n) lies outside the interval (lower, upper) [rad], 0 inside."""
        q = np.asarray(q, dtype=float)
        return np.maximum(np.maximum(self.lower - q, q - self.upper), 0.0)


def _fmt(x: float) -> str:
    return repr(float(x))


def ur5e_urdf(acceleration_limit: float | None = None) -> str:
    """The UR5e as a URDF string (kinematics, position/velocity/effort limits; no meshes or inertials).

    Joint origins from UR's ROS 2 description; ``base`` = ``base_link`` rotated by pi about z (the DH
    base), ``tool0`` = the DH flange frame.

    Parameters
    ----------
    acceleration_limit : float, optional
        [rad/s^2]; URDF has no acceleration limits, so this only adds an XML comment for readers.

    Returns
    -------
    str
        The URDF text.
    """
    pi = math.pi
    d1, a2, a3, d4, d5, d6 = 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996
    # (name, parent, child, xyz, rpy) of the six revolute joints
    joints = [
        ("shoulder_pan_joint", "base_link_inertia", "shoulder_link", (0, 0, d1), (0, 0, 0)),
        ("shoulder_lift_joint", "shoulder_link", "upper_arm_link", (0, 0, 0), (pi / 2, 0, 0)),
        ("elbow_joint", "upper_arm_link", "forearm_link", (a2, 0, 0), (0, 0, 0)),
        ("wrist_1_joint", "forearm_link", "wrist_1_link", (a3, 0, d4), (0, 0, 0)),
        ("wrist_2_joint", "wrist_1_link", "wrist_2_link", (0, -d5, 0), (pi / 2, 0, 0)),
        ("wrist_3_joint", "wrist_2_link", "wrist_3_link", (0, d6, 0), (pi / 2, pi, pi)),
    ]
    fixed = [
        ("base_link-base_link_inertia", "base_link", "base_link_inertia", (0, 0, 0), (0, 0, pi)),
        ("base_link-base_fixed_joint", "base_link", "base", (0, 0, 0), (0, 0, pi)),
        ("wrist_3-flange", "wrist_3_link", "flange", (0, 0, 0), (0, -pi / 2, -pi / 2)),
        ("flange-tool0", "flange", "tool0", (0, 0, 0), (pi / 2, 0, pi / 2)),
    ]
    links = [
        "base_link",
        "base_link_inertia",
        "base",
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
        "flange",
        "tool0",
    ]

    def origin(xyz, rpy) -> str:
        return f'<origin xyz="{" ".join(_fmt(v) for v in xyz)}" rpy="{" ".join(_fmt(v) for v in rpy)}"/>'

    lines = ['<?xml version="1.0"?>', '<robot name="ur5e">']
    if acceleration_limit is not None:
        lines.append(f"  <!-- acceleration limit (not a URDF field): {_fmt(acceleration_limit)} rad/s^2 -->")
    lines += [f'  <link name="{name}"/>' for name in links]
    for (name, parent, child, xyz, rpy), lim, eff in zip(joints, _UR5E_POSITION_LIMIT, _UR5E_EFFORT):
        lines += [
            f'  <joint name="{name}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f"    {origin(xyz, rpy)}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_fmt(-lim)}" upper="{_fmt(lim)}" '
            f'velocity="{_fmt(_UR5E_VELOCITY_LIMIT)}" effort="{_fmt(eff)}"/>',
            "  </joint>",
        ]
    for name, parent, child, xyz, rpy in fixed:
        lines += [
            f'  <joint name="{name}" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f"    {origin(xyz, rpy)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _as_limit_vector(value: float | Sequence[float], n: int, what: str) -> np.ndarray:
    arr = np.array(value, dtype=float, copy=True).reshape(-1)
    if arr.shape == (1,):
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise ValueError(f"{what} must be a scalar or have one entry per joint ({n}), got shape {arr.shape}")
    if not np.isfinite(arr).all() or np.any(arr <= 0):
        raise ValueError(f"{what} must be positive and finite, got {arr}")
    return arr


class RobotModel:
    """A serial arm: Pinocchio model, joint limits, and the base and tool frames poses are given in.

    Poses are those of the tool frame expressed in the base frame. Position and velocity limits come
    from the URDF's ``<limit>`` tags.

    Parameters
    ----------
    urdf_xml : str; the URDF text
    base_frame : str; frame name (link or joint) of the base, fixed to the root
    tool_frame : str; frame name (link or joint) of the tool, moved by some joint
    acceleration_limits : float or sequence of float [rad/s^2]; a scalar or one per joint (URDFs carry none)
    source : str; where the URDF came from (for error messages)

    Attributes
    ----------
    model : pinocchio.Model
    data : pinocchio.Data; its workspace
    joint_names : tuple of str; the n joint names
    base_frame : str
    tool_frame : str
    limits : JointLimits; position [rad], velocity [rad/s] and acceleration [rad/s^2] limits

    Raises
    ------
    ValueError
        Empty or invalid URDF, no movable or a multi-dimensional joint, an unknown frame, a base frame that
        moves or a tool frame that does not, a missing or zero limit.
    """

    def __init__(
        self,
        urdf_xml: str,
        base_frame: str = "base",
        tool_frame: str = "tool0",
        acceleration_limits: float | Sequence[float] = UR5E_ACCELERATION_LIMIT,
        source: str = "<URDF string>",
    ) -> None:
        if not isinstance(urdf_xml, str) or not urdf_xml.strip():
            raise ValueError(f"{source}: URDF text is empty")
        try:
            with native_stderr() as parser_said:  # urdfdom prints its reason on stderr: into the one line
                model = pin.buildModelFromXML(urdf_xml)
        except (RuntimeError, ValueError) as exc:
            said = " ".join(" ".join(parser_said).split())
            raise ValueError(f"{source}: not a valid URDF ({exc}{'; the parser: ' + said if said else ''})") from None
        self._urdf = urdf_xml
        self._source = source
        self.model = model
        self.data = model.createData()
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        n = model.nv
        if n == 0:
            raise ValueError(f"{source}: the URDF has no movable joints")
        if model.nq != model.nv:
            odd = [name for name, j in zip(model.names[1:], model.joints[1:]) if j.nq != j.nv]
            raise ValueError(
                f"{source}: joints {odd} are not one-dimensional (a 'continuous' joint has a "
                f"2-D configuration in Pinocchio); declare them 'revolute' with limits"
            )
        self.base_frame = base_frame
        self.tool_frame = tool_frame
        self._base_id = self._frame_id(base_frame, "base_frame")
        self._tool_id = self._frame_id(tool_frame, "tool_frame")
        if model.frames[self._base_id].parentJoint != 0:
            raise ValueError(
                f"{source}: base frame {base_frame!r} moves with joint "
                f"{model.names[model.frames[self._base_id].parentJoint]!r}; it must be fixed "
                f"to the root link"
            )
        if model.frames[self._tool_id].parentJoint == 0:
            raise ValueError(f"{source}: tool frame {tool_frame!r} is fixed to the root (no joint moves it)")
        lower = np.array(model.lowerPositionLimit, dtype=float)
        upper = np.array(model.upperPositionLimit, dtype=float)
        velocity = np.array(model.velocityLimit, dtype=float)
        for name, arr in (("lower position", lower), ("upper position", upper), ("velocity", velocity)):
            if not np.isfinite(arr).all():
                j = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ValueError(
                    f"{source}: joint {self.joint_names[j]!r} has no finite {name} limit (add a <limit> tag)"
                )
        if np.any(velocity <= 0):
            j = int(np.flatnonzero(velocity <= 0)[0])
            raise ValueError(
                f"{source}: joint {self.joint_names[j]!r} has velocity limit {velocity[j]} "
                f"(missing or zero in the URDF's <limit> tag)"
            )
        if np.any(upper <= lower):
            j = int(np.flatnonzero(upper <= lower)[0])
            raise ValueError(
                f"{source}: joint {self.joint_names[j]!r} has no position range "
                f"(lower {lower[j]}, upper {upper[j]}); add lower/upper to its <limit> tag"
            )
        self.limits = JointLimits(
            lower, upper, velocity, _as_limit_vector(acceleration_limits, n, "acceleration_limits")
        )
        # base <- root; the base frame is fixed, so one FK at any configuration gives it
        pin.framesForwardKinematics(model, self.data, pin.neutral(model))
        oMb = self.data.oMf[self._base_id]
        self._R_bo = np.array(oMb.rotation).T.copy()
        self._p_bo = -self._R_bo @ np.array(oMb.translation)
        self._R6_bo = np.kron(np.eye(2), self._R_bo)
        self._parent_joint = model.frames[self._tool_id].parentJoint
        self._reach = self._reach_bound()
        self._centre = self._first_joint_position()

    # ------------------------------------------------------------------------------------------
    @classmethod
    def from_urdf(
        cls,
        path: PathLike,
        base_frame: str = "base",
        tool_frame: str = "tool0",
        acceleration_limits: float | Sequence[float] = UR5E_ACCELERATION_LIMIT,
    ) -> "RobotModel":
        """Model from a URDF file; limits from its ``<limit>`` tags, acceleration limits [rad/s^2] given.

        Parameters
        ----------
        path : str or os.PathLike
            A URDF file.
        base_frame : str
            Frame the task-space poses are given in.
        tool_frame : str
            Frame whose pose the IK tracks.
        acceleration_limits : float or sequence of float
            Joint acceleration limits [rad/s^2] (URDFs carry none).

        Returns
        -------
        RobotModel
            The model; a missing file is FileNotFoundError, a missing frame or limit a ValueError.
        """
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"no such URDF file: {p}")
        return RobotModel(p.read_text(), base_frame, tool_frame, acceleration_limits, source=str(p))

    def _frame_id(self, name: str, what: str) -> int:
        if not isinstance(name, str) or not self.model.existFrame(name):
            names = sorted({f.name for f in self.model.frames})
            raise ValueError(
                f"{self._source}: {what} {name!r} is not a frame of the model (frames: {', '.join(names)})"
            )
        return int(self.model.getFrameId(name))

    def _reach_bound(self) -> float:
        """Upper bound on |p_tool - p_first_joint| [m]: the sum of the link offsets after the first joint."""
        model = self.model
        chain = []
        j = self._parent_joint
        while j > 0:
            chain.append(j)
            j = model.parents[j]
        total = float(np.linalg.norm(model.frames[self._tool_id].placement.translation))
        for j in chain[:-1]:  # all but the first joint of the chain: offsets between moving joints
            total += float(np.linalg.norm(model.jointPlacements[j].translation))
        # prismatic joints add their travel
        for j in chain:
            if model.joints[j].shortname().startswith("JointModelP"):
                idx = model.joints[j].idx_q
                total += float(max(abs(self.limits.lower[idx]), abs(self.limits.upper[idx])))
        return total

    def _first_joint_position(self) -> np.ndarray:
        j = self._parent_joint
        while self.model.parents[j] > 0:
            j = self.model.parents[j]
        pin.forwardKinematics(self.model, self.data, pin.neutral(self.model))
        return self._R_bo @ np.array(self.data.oMi[j].translation) + self._p_bo

    def first_joint_position(self) -> np.ndarray:
        """Origin of the first joint of the tool's chain in the base frame [m] (the centre of the workspace)."""
        return self._centre.copy()

    # ------------------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """n, the number of joints (= configuration dimension)."""
        return self.model.nv

    @property
    def urdf(self) -> str:
        """The URDF text the model was built from."""
        return self._urdf

    @property
    def reach(self) -> float:
        """Upper bound on the distance from the first joint to the tool frame [m]."""
        return self._reach

    def check_q(self, q: np.ndarray, what: str = "q") -> np.ndarray:
        """q as a fresh float array (n,) or (T, n); a wrong shape or NaN is a ValueError.

        Parameters
        ----------
        q : (n,) or (T, n) array_like [rad]
        what : str; its name in the message
        """
        arr = np.array(q, dtype=float, copy=True)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.n_joints:
            raise ValueError(f"{what} must have shape ({self.n_joints},) or (T, {self.n_joints}), got {arr.shape}")
        if not np.isfinite(arr).all():
            idx = np.argwhere(~np.isfinite(arr))[0]
            raise ValueError(f"{what} contains NaN or inf (at index {tuple(int(i) for i in idx)})")
        return arr

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool pose in the base frame.

        Parameters
        ----------
        q : (n,) array_like; one configuration [rad] (ValueError otherwise: use fk_batch for many)

        Returns
        -------
        R : (3, 3) ndarray; tool rotation
        p : (3,) ndarray; tool position [m]
        """
        q = self.check_q(q)
        if q.ndim != 1:
            raise ValueError(f"pose takes one configuration ({self.n_joints},), got {q.shape}; use fk_batch")
        return self._pose(q)

    def _pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.forwardKinematics(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self._tool_id)
        return self._R_bo @ oMf.rotation, self._R_bo @ oMf.translation + self._p_bo

    def _pose_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """R (3, 3), p (3,) [m] and the Jacobian (6, n) [m/rad; rad/rad] of the tool in base axes.

        Rows 0-2: d p / d q, rows 3-5: the angular velocity omega (R_dot R^T = [omega]x) per joint rate,
        both in base-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED rotated from root to base axes).
        """
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        oMf = pin.updateFramePlacement(model, data, self._tool_id)
        J = pin.getFrameJacobian(model, data, self._tool_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        Rb = self._R_bo
        J_base = np.empty_like(J)
        J_base[:3] = Rb @ J[:3]
        J_base[3:] = Rb @ J[3:]
        return Rb @ oMf.rotation, Rb @ oMf.translation + self._p_bo, J_base

    def _jacobian_at_last_pose(self) -> np.ndarray:
        """Tool Jacobian (6, n) in base axes at the configuration of the last :meth:`_pose` call."""
        return self._R6_bo @ self._root_jacobian_at_last_pose()

    # The IK loop works in the URDF root frame: the base frame is fixed, so targets are moved to the
    # root once and every iteration skips the base rotation.
    def _root_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool rotation (3, 3) and position (3,) [m] in the URDF root frame."""
        pin.forwardKinematics(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self._tool_id)
        return oMf.rotation, oMf.translation

    def _root_jacobian_at_last_pose(self) -> np.ndarray:
        """Tool Jacobian (6, n) in root axes (LOCAL_WORLD_ALIGNED) at the last :meth:`_root_pose`."""
        pin.computeJointJacobians(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, self._tool_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def _base_to_root(self, R: np.ndarray | None, p: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
        """Poses R (..., 3, 3), p (..., 3) in the base frame -> the URDF root frame."""
        R_ob = self._R_bo.T
        return R_ob @ R if R is not None else None, (p - self._p_bo) @ self._R_bo

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tool Jacobian in base-frame axes: [v; omega] = J q_dot [m/s; rad/s].

        Parameters
        ----------
        q : (n,) array_like; one configuration [rad] (ValueError otherwise)

        Returns
        -------
        (6, n) ndarray; rows 0-2 [m/rad], rows 3-5 [rad/rad]
        """
        q = self.check_q(q)
        if q.ndim != 1:
            raise ValueError(f"jacobian takes one configuration ({self.n_joints},), got {q.shape}")
        return self._pose_jacobian(q)[2]

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of the tool in the base frame: position (3,) [m], quaternion (x, y, z, w) (4,).

        Parameters
        ----------
        q : (n,) array_like
            Joint angles [rad].

        Returns
        -------
        tuple of ndarray
            Tool position (3,) [m] and quaternion (x, y, z, w) (4,) in the base frame.
        """
        R, p = self.pose(q)
        return p, Rotation.from_matrix(R).as_quat()

    def fk_batch(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """FK of many configurations.

        Parameters
        ----------
        Q : (T, n) or (n,) array_like [rad]

        Returns
        -------
        positions : (T, 3) ndarray; tool positions in the base frame [m] ((3,) for one configuration)
        quaternions : (T, 4) ndarray; tool orientations xyzw ((4,) for one configuration)
        """
        Q = self.check_q(Q, "Q")
        Q2 = Q.reshape(-1, self.n_joints)
        P = np.empty((Q2.shape[0], 3))
        Rs = np.empty((Q2.shape[0], 3, 3))
        for k, q in enumerate(Q2):
            Rs[k], P[k] = self._pose(q)
        quats = Rotation.from_matrix(Rs).as_quat() if Q2.shape[0] else np.empty((0, 4))
        if Q.ndim == 1:
            return P[0], quats[0]
        return P, quats

    def rotations_batch(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """FK of Q (T, n) as rotation matrices (T, 3, 3) and positions (T, 3) [m]."""
        Q = self.check_q(Q, "Q").reshape(-1, self.n_joints)
        P = np.empty((Q.shape[0], 3))
        Rs = np.empty((Q.shape[0], 3, 3))
        for k, q in enumerate(Q):
            Rs[k], P[k] = self._pose(q)
        return Rs, P

    def ik(self, positions: np.ndarray, orientations, q_seed: np.ndarray, **options):
        """IK along a path of tool poses: :func:`elmap_cvx.robot.ik.solve_path` on this model.

        Parameters
        ----------
        positions : (N, 3) array_like; tool positions in the base frame [m]
        orientations : OrientationLike or None; as solve_path takes them, None: position only
        q_seed : (n,) array_like; joint angles to warm-start from [rad]
        **options
            Further keyword arguments of :func:`~elmap_cvx.robot.ik.solve_path`.

        Returns
        -------
        IKResult
        """
        return solve_path(self, positions, orientations, q_seed, **options)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(source={self._source!r}, joints={self.n_joints}, "
            f"base={self.base_frame!r}, tool={self.tool_frame!r})"
        )


class UR5e(RobotModel):
    """The UR5e from its published kinematics and limits (built-in URDF, see :func:`ur5e_urdf`).

    Frames: ``"base"`` (DH base, the frame of all poses) and ``"tool0"`` (flange).

    Parameters
    ----------
    acceleration_limit : float or sequence of float [rad/s^2]; a scalar or one per joint (default 5, UR's value)
    """

    def __init__(self, acceleration_limit: float | Sequence[float] = UR5E_ACCELERATION_LIMIT) -> None:
        super().__init__(ur5e_urdf(), "base", "tool0", acceleration_limit, source="built-in UR5e URDF")
