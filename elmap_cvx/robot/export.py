"""Exports of a :class:`~elmap_cvx.robot.trajectory.JointTrajectory` a UR user or a ROS 2 stack can load.

* **URScript** (``.script``): ``set_tcp``/``set_payload`` when given, a ``movej`` to the first sample
  (slow: ``a`` = 0.5 rad/s^2, ``v`` = 0.25 rad/s; a no-op when the arm is already there), then one
  ``servoj(q, 0, 0, t, lookahead_time, gain)`` per sample: t = the sample period (0.002 s at 500 Hz),
  lookahead_time = 0.1 s and gain = 300 (UR's documented ranges: 0.03-0.2 s and 100-2000; a short
  lookahead and a low gain follow the stream closely without overshoot, the stream is already smooth),
  and ``stopj`` at the end. Joint values with 10 decimals (1e-10 rad). ``mode="movej"`` writes a coarse
  program instead: a ``movej`` through every ``stride``-th sample with a blend radius.
* **ROS 2** ``trajectory_msgs/msg/JointTrajectory`` as **YAML** (``.yaml``): header, joint_names and one
  point per sample with positions, velocities, accelerations and time_from_start {sec, nanosec},
  the layout ``ros2 topic pub`` and the message's YAML conversion use.
* **MCAP** (``.mcap``): the same message, CDR-serialised on topic ``/joint_trajectory`` in a ROS 2 bag
  file with MCAP storage, written by ``rosbags`` (pure Python, Apache-2.0); a single self-contained
  .mcap file (schema, channel, message), which ``ros2 bag play``, Foxglove and ``rosbags.highlevel.AnyReader``
  read.
* **NPZ** / **CSV**: :meth:`JointTrajectory.save` (the NPZ carries the velocity, acceleration and jerk
  limits it was made under).

:func:`save_trajectory` picks the format from the extension; :func:`read_urscript` and
:func:`read_joint_trajectory_yaml` parse the files back (for tests and for checking a file before a run).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Sequence, Union

import numpy as np

from .timing import JointTrajectory

__all__ = [
    "to_urscript",
    "read_urscript",
    "to_joint_trajectory_yaml",
    "read_joint_trajectory_yaml",
    "save_trajectory",
    "write_mcap",
    "read_mcap",
    "EXPORT_FORMATS",
    "SERVOJ_LOOKAHEAD",
    "SERVOJ_GAIN",
]

PathLike = Union[str, Path]
SERVOJ_LOOKAHEAD = 0.1  # [s]
SERVOJ_GAIN = 300
#: File extensions :func:`save_trajectory` writes.
EXPORT_FORMATS = (".csv", ".npz", ".script", ".yaml", ".mcap")
MCAP_TOPIC = "/joint_trajectory"
_FMT = "{:.10f}"


def _vec(values) -> str:
    return "[" + ", ".join(_FMT.format(float(v)) for v in values) + "]"


def _check_pose6(tcp, what: str) -> list[float] | None:
    if tcp is None:
        return None
    arr = np.asarray(tcp, dtype=float).reshape(-1)
    if arr.shape != (6,) or not np.isfinite(arr).all():
        raise ValueError(
            f"{what} must be 6 finite numbers x, y, z [m], rx, ry, rz [rad] (a UR pose), got {np.asarray(tcp).tolist()}"
        )
    return arr.tolist()


def to_urscript(
    traj: JointTrajectory,
    *,
    mode: str = "servoj",
    lookahead_time: float = SERVOJ_LOOKAHEAD,
    gain: float = SERVOJ_GAIN,
    tcp: Sequence[float] | None = None,
    payload: float | None = None,
    stride: int = 50,
    blend_radius: float = 0.01,
    name: str = "elmap_trajectory",
) -> str:
    """The trajectory as a URScript program (see the module docstring).

    Parameters
    ----------
    traj : JointTrajectory
        A 6-joint trajectory.
    mode : {"servoj", "movej"}
        One ``servoj`` per sample, or a coarse ``movej`` through every ``stride``-th sample.
    lookahead_time : float
        servoj lookahead [s], in URScript's range [0.03, 0.2].
    gain : float
        servoj gain, in URScript's range [100, 2000].
    tcp : sequence of 6 float, optional
        The tool centre point (x, y, z, rx, ry, rz) [m, rad] for ``set_tcp``.
    payload : float, optional
        Payload [kg] for ``set_payload``, in [0, 5] (the UR5e's rated payload).
    stride : int
        ``mode="movej"``: samples between targets, >= 1.
    blend_radius : float
        ``mode="movej"``: blend radius [m] between targets (0 at the last).
    name : str
        The program's name, a URScript identifier.

    Returns
    -------
    str
        The program text.

    Raises
    ------
    ValueError
        Not 6 joints, an unknown ``mode``, or a value outside its range.
    """
    if mode not in ("servoj", "movej"):
        raise ValueError(f"mode must be 'servoj' or 'movej', got {mode!r}")
    if traj.n_joints != 6:
        raise ValueError(f"URScript needs 6 joints, the trajectory has {traj.n_joints}")
    if not 0.03 <= lookahead_time <= 0.2:
        raise ValueError(f"lookahead_time must be in [0.03, 0.2] s (URScript's range), got {lookahead_time}")
    if not 100 <= gain <= 2000:
        raise ValueError(f"gain must be in [100, 2000] (URScript's range), got {gain}")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"name must be a URScript identifier, got {name!r}")
    tcp_v = _check_pose6(tcp, "tcp")
    dt = traj.sample_period if traj.n_samples > 1 else 0.002
    lines = [
        f"def {name}():",
        f"  # {traj.n_samples} samples at {1.0 / dt:.0f} Hz, {traj.duration:.3f} s; joints "
        f"{', '.join(traj.joint_names)} [rad]",
    ]
    if traj.velocity_limit is not None:
        lines.append(f"  # planned under velocity limit {_vec(traj.velocity_limit)} rad/s")
    if traj.acceleration_limit is not None:
        lines.append(f"  # planned under acceleration limit {_vec(traj.acceleration_limit)} rad/s^2")
    if traj.jerk_limit is not None:
        lines.append(f"  # planned under jerk limit {_vec(traj.jerk_limit)} rad/s^3")
    if tcp_v is not None:
        lines.append(f"  set_tcp(p{_vec(tcp_v)})")
    if payload is not None:
        if not (math.isfinite(payload) and 0 <= payload <= 5.0):
            raise ValueError(f"payload must be in [0, 5] kg (the UR5e's rated payload), got {payload}")
        lines.append(f"  set_payload({_FMT.format(payload)})")
    lines.append(f"  movej({_vec(traj.q[0])}, a=0.5, v=0.25)")
    if mode == "servoj":
        lines.append(f"  # servoj stream: t = {dt:g} s, lookahead_time = {lookahead_time:g} s, gain = {gain:g}")
        for q in traj.q[1:]:
            lines.append(f"  servoj({_vec(q)}, 0, 0, {dt:g}, {lookahead_time:g}, {gain:g})")
        lines.append("  stopj(2.0)")
    else:
        if stride < 1:
            raise ValueError(f"stride must be >= 1, got {stride}")
        idx = list(range(stride, traj.n_samples - 1, stride)) + [traj.n_samples - 1]
        vmax = float(np.min(traj.velocity_limit)) if traj.velocity_limit is not None else 1.0
        amax = float(np.min(traj.acceleration_limit)) if traj.acceleration_limit is not None else 1.0
        for k in idx:
            r = 0.0 if k == idx[-1] else blend_radius
            lines.append(f"  movej({_vec(traj.q[k])}, a={amax:g}, v={vmax:g}, r={r:g})")
    lines.append("end")
    lines.append(f"{name}()")
    return "\n".join(lines) + "\n"


_SERVOJ = re.compile(r"^\s*servoj\(\[([^\]]*)\],\s*0,\s*0,\s*([0-9.eE+-]+),\s*([0-9.eE+-]+),\s*([0-9.eE+-]+)\)\s*$")
_MOVEJ = re.compile(r"^\s*movej\(\[([^\]]*)\]")


def read_urscript(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Parse a servoj program written by :func:`to_urscript`.

    Parameters
    ----------
    text : str
        The program.

    Returns
    -------
    times : (K,) ndarray
        [s]: 0 for the movej target, then each servoj's t after the one before.
    q : (K, 6) ndarray
        Joint angles [rad]: the movej target, then one row per servoj.

    Raises
    ------
    ValueError
        No movej/servoj, or a servoj before the movej to the start.
    """
    qs: list[list[float]] = []
    ts: list[float] = []
    t = 0.0
    for line in text.splitlines():
        m = _SERVOJ.match(line)
        if m:
            if not qs:
                raise ValueError("URScript: a servoj before the movej to the start")
            t += float(m.group(2))
            qs.append([float(v) for v in m.group(1).split(",")])
            ts.append(t)
            continue
        m = _MOVEJ.match(line)
        if m and not qs:
            qs.append([float(v) for v in m.group(1).split(",")])
            ts.append(0.0)
    if not qs:
        raise ValueError("URScript: no movej/servoj found")
    return np.array(ts), np.array(qs)


def _duration(t: float) -> str:
    sec = int(math.floor(t + 1e-12))
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return f"{{sec: {sec}, nanosec: {nanosec}}}"


def to_joint_trajectory_yaml(traj: JointTrajectory, frame_id: str = "base") -> str:
    """A ROS 2 ``trajectory_msgs/msg/JointTrajectory`` as YAML (one point per sample, 17 digits).

    Parameters
    ----------
    traj : JointTrajectory
        The trajectory; ``time_from_start`` counts from its first sample.
    frame_id : str
        The header's frame.

    Returns
    -------
    str
        The YAML text.
    """

    def vec(a):
        return "[" + ", ".join(repr(float(x)) for x in a) + "]"

    out = [
        "header:",
        "  stamp: {sec: 0, nanosec: 0}",
        f"  frame_id: '{frame_id}'",
        "joint_names: [" + ", ".join(f"'{n}'" for n in traj.joint_names) + "]",
        "points:",
    ]
    t0 = float(traj.t[0])
    for k in range(traj.n_samples):
        out += [
            f"- positions: {vec(traj.q[k])}",
            f"  velocities: {vec(traj.qd[k])}",
            f"  accelerations: {vec(traj.qdd[k])}",
            "  effort: []",
            f"  time_from_start: {_duration(float(traj.t[k]) - t0)}",
        ]
    return "\n".join(out) + "\n"


def read_joint_trajectory_yaml(text: str) -> JointTrajectory:
    """Parse a JointTrajectory YAML (PyYAML) back into a :class:`JointTrajectory`.

    Parameters
    ----------
    text : str
        YAML as :func:`to_joint_trajectory_yaml` writes it.

    Returns
    -------
    JointTrajectory
        Missing velocities or accelerations read as 0.

    Raises
    ------
    ValueError
        Not a JointTrajectory message (no joint_names or points).
    """
    import yaml

    msg = yaml.safe_load(text)
    if not isinstance(msg, dict) or "points" not in msg or "joint_names" not in msg:
        raise ValueError("not a trajectory_msgs/JointTrajectory YAML (needs joint_names and points)")
    pts = msg["points"]
    t = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in pts])
    q = np.array([p["positions"] for p in pts], dtype=float)
    qd = np.array([p.get("velocities") or [0.0] * q.shape[1] for p in pts], dtype=float)
    qdd = np.array([p.get("accelerations") or [0.0] * q.shape[1] for p in pts], dtype=float)
    return JointTrajectory(t, q, qd, qdd, float(t[-1]), tuple(msg["joint_names"]))


def _typestore():
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ImportError("writing .mcap needs rosbags: pip install rosbags") from None
    return get_typestore(Stores.ROS2_HUMBLE)


def write_mcap(traj: JointTrajectory, path: PathLike, topic: str = MCAP_TOPIC, frame_id: str = "base") -> Path:
    """One ``trajectory_msgs/msg/JointTrajectory`` (all samples as points) in an MCAP file at ``path``.

    Parameters
    ----------
    traj : JointTrajectory
        The trajectory.
    path : str or os.PathLike
        The ``.mcap`` file to write (replaced if it exists).
    topic : str
        The message's topic.
    frame_id : str
        The header's frame.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ImportError
        ``rosbags`` is not installed.
    """
    import shutil
    import tempfile

    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = _typestore()
    T = ts.types
    Dur, P = T["builtin_interfaces/msg/Duration"], T["trajectory_msgs/msg/JointTrajectoryPoint"]
    JT = T["trajectory_msgs/msg/JointTrajectory"]
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    t0 = float(traj.t[0])
    points = []
    for k in range(traj.n_samples):
        dt = float(traj.t[k]) - t0
        sec = int(math.floor(dt + 1e-12))
        nsec = min(int(round((dt - sec) * 1e9)), 999_999_999)
        points.append(P(np.array(traj.q[k]), np.array(traj.qd[k]), np.array(traj.qdd[k]), np.zeros(0), Dur(sec, nsec)))
    msg = JT(Header(Time(0, 0), frame_id), list(traj.joint_names), points)
    p = Path(path)
    with tempfile.TemporaryDirectory(dir=p.parent if p.parent.exists() else None) as tmp:
        bag = Path(tmp) / "bag"
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            con = w.add_connection(topic, JT.__msgtype__, typestore=ts)
            w.write(con, 0, ts.serialize_cdr(msg, JT.__msgtype__))
        files = list(bag.glob("*.mcap"))
        if len(files) != 1:
            raise RuntimeError(f"rosbags wrote {len(files)} .mcap files, expected 1")
        shutil.move(str(files[0]), str(p))
    return p


def read_mcap(path: PathLike, topic: str = MCAP_TOPIC) -> JointTrajectory:
    """The JointTrajectory message on ``topic`` of an MCAP file, as a :class:`JointTrajectory`.

    Parameters
    ----------
    path : str or os.PathLike
        An MCAP file (e.g. from :func:`write_mcap`).
    topic : str
        The topic to read (its first message).

    Returns
    -------
    JointTrajectory

    Raises
    ------
    ValueError
        The file has no such topic.
    """
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)], default_typestore=_typestore()) as reader:
        cons = [c for c in reader.connections if c.topic == topic]
        if not cons:
            raise ValueError(f"{path}: no topic {topic!r}")
        _, _, raw = next(iter(reader.messages(cons)))
        msg: Any = reader.deserialize(raw, cons[0].msgtype)
    t = np.array([pt.time_from_start.sec + 1e-9 * pt.time_from_start.nanosec for pt in msg.points])
    q = np.array([pt.positions for pt in msg.points])
    qd = np.array([pt.velocities for pt in msg.points])
    qdd = np.array([pt.accelerations for pt in msg.points])
    return JointTrajectory(t, q, qd, qdd, float(t[-1]), tuple(msg.joint_names))


def save_trajectory(traj: JointTrajectory, path: PathLike, **options) -> Path:
    """Write by extension: .csv, .npz (:meth:`JointTrajectory.save`), .script (URScript, ``options`` go
    to :func:`to_urscript`), .yaml (ROS 2 JointTrajectory), .mcap (the same in an MCAP file). Returns the path.

    Parameters
    ----------
    traj : JointTrajectory
        The trajectory to write.
    path : str or os.PathLike
        Output file; its extension picks the format.
    **options
        URScript options (:func:`to_urscript`) for a ``.script`` file.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in (".csv", ".npz"):
        if options:
            raise ValueError(f"{p}: options {sorted(options)} apply to .script files only")
        return traj.save(p)
    if suffix == ".mcap":
        if options:
            raise ValueError(f"{p}: options {sorted(options)} apply to .script files only")
        return write_mcap(traj, p)
    if suffix == ".script":
        text = to_urscript(traj, **options)
    elif suffix in (".yaml", ".yml"):
        if options:
            raise ValueError(f"{p}: options {sorted(options)} apply to .script files only")
        text = to_joint_trajectory_yaml(traj)
    else:
        raise ValueError(f"{p}: unknown extension {p.suffix!r}; use one of {', '.join(EXPORT_FORMATS)}")
    p.write_text(text)
    return p
