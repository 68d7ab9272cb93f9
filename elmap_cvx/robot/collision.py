"""Collision checking of a joint trajectory with Pinocchio's geometry model and coal (hpp-fcl).

The arm: for the built-in UR5e, simple solids along its published kinematics (``reference/ur5e.md``),
sized from its outer dimensions (base 149 mm across, shoulder and elbow housings ~120 mm, wrists 90 mm):

| body | attached to | solid | from -> to (in the joint frame) [m] | radius [m] |
|---|---|---|---|---|
| base | root | capsule | (0, 0, 0.075) -> (0, 0, 0.1625) | 0.075 |
| shoulder | shoulder_pan | capsule, along the lift axis | (0, -0.07, 0) -> (0, 0.07, 0) | 0.06 |
| upper_arm | shoulder_lift | capsule | (0, 0, 0) -> (-0.425, 0, 0) (a2) | 0.055 |
| forearm | elbow | capsule | (0, 0, 0) -> (-0.3922, 0, 0) (a3) | 0.045 |
| wrist_1 | elbow | capsule | (-0.3922, 0, 0) -> (-0.3922, 0, 0.1333) (d4) | 0.045 |
| wrist_2 | wrist_1 | capsule | (0, 0, 0) -> (0, -0.0997, 0) (d5) | 0.045 |
| wrist_3 | wrist_2 | cylinder (flat at the flange) | (0, 0, 0) -> (0, 0.0996, 0) (d6) | 0.045 |
| tool | tool0 | cylinder along tool0 z (optional) | 0 -> tool_length | tool_radius |

These follow the DH chain, so they ignore the real arm's 138 mm shoulder offset along the lift axis
(which the DH parameters fold into d4); they are a coarse envelope, not the arm's meshes. A user
URDF's own ``<collision>`` geometry is used when it has any (``RobotModel.from_urdf``).

Self-collision: every pair of bodies at least two links apart in the chain (base, shoulder,
upper_arm, forearm + wrist_1 (one link), wrist_2, wrist_3, tool); adjacent links touch at their
joint by construction (and base - upper_arm, which meet at the shoulder in this envelope, and
wrist_1 - wrist_3, 9.7 mm apart in every configuration: wrist_2 turns the one about a line through the other). The
environment (in the DH base frame, like all poses): a table plane z = table_z (default
:data:`DEFAULT_TABLE_Z` = -0.05 m: the pushing recordings put the wrist housing 32 mm below the base
plane, so the arm stands on a mounting plate above the work surface; the solid is z <= table_z; the base
and the shoulder, which stand on it, are not checked against it), axis-aligned boxes (obstacles, checked
against every body but the base) and the keep-out regions of a fit (``Environment(regions=...)``:
spheres, capsules, boxes; the same objects as :class:`~elmap_cvx.constraints.KeepOut`).

A collision is a :class:`CollisionError` naming the time, the node (whose waypoint time is nearest),
the via-point that caused it if any, and the two bodies.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pinocchio as pin

__all__ = ["DEFAULT_TABLE_Z", "CollisionError", "CollisionChecker", "Environment", "ObstacleBox", "CollisionReport"]

# bodies two links apart that meet at a joint in this envelope (the DH chain puts the upper arm on the
# shoulder's centre line, where the real arm has it 138 mm out along the lift axis)
_TOUCHING = {frozenset(("base", "upper_arm")), frozenset(("wrist_1", "wrist_3"))}  # the latter: 9.7 mm whatever q
#: Default table height [m] in the base frame: 50 mm below the base plane. The pushing recordings put the
#: wrist housing (radius 45 mm) 32 mm below the base plane with the tool horizontal, so the real arm stands
#: on a mounting plate above the work surface.
DEFAULT_TABLE_Z = -0.05


class CollisionError(ValueError):
    """A sample of the trajectory is in collision; time [s], node, via_point, bodies (a, b)."""

    def __init__(self, message: str, time: float, node: int | None, via_point, bodies: tuple) -> None:
        super().__init__(message)
        self.time, self.node, self.via_point, self.bodies = time, node, via_point, bodies


@dataclass(frozen=True)
class ObstacleBox:
    """An axis-aligned box obstacle, lower (3,) and upper (3,) corners [m] in the base frame."""

    lower: tuple
    upper: tuple
    name: str = "box"

    def __post_init__(self) -> None:
        lo = np.asarray(self.lower, dtype=float).reshape(-1)
        hi = np.asarray(self.upper, dtype=float).reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ValueError(f"obstacle {self.name!r}: lower and upper must be 3 finite coordinates [m]")
        if np.any(hi <= lo):
            raise ValueError(f"obstacle {self.name!r}: upper {hi.tolist()} must exceed lower {lo.tolist()}")
        object.__setattr__(self, "lower", tuple(lo.tolist()))
        object.__setattr__(self, "upper", tuple(hi.tolist()))


@dataclass(frozen=True)
class Environment:
    """The robot's surroundings: table_z [m] (None: no table), obstacle boxes, and ``regions``: the
    3-D keep-out regions of a fit (:class:`~elmap_cvx.constraints.KeepOut` of a Sphere, Capsule or Box,
    or the bare region), checked as solids against the arm's links (the region itself: the KeepOut
    margin is the tool path's; the checker's ``margin`` is the arm's); base-frame coordinates."""

    table_z: float | None = DEFAULT_TABLE_Z
    boxes: tuple = ()
    regions: tuple = ()

    def __post_init__(self) -> None:
        if self.table_z is not None and not np.isfinite(float(self.table_z)):
            raise ValueError(f"table_z must be finite or None, got {self.table_z!r}")
        from ..constraints import Box, Capsule, KeepOut, Sphere

        regions = tuple(r.region if isinstance(r, KeepOut) else r for r in self.regions)
        for r in regions:
            if not isinstance(r, (Sphere, Capsule, Box)) or r.dim != 3:
                raise ValueError(f"regions: expected 3-D KeepOut, Sphere, Capsule or Box objects [m], got {r!r}")
        object.__setattr__(self, "regions", regions)
        boxes = tuple(b if isinstance(b, ObstacleBox) else ObstacleBox(*b) for b in self.boxes)
        names = [b.name for b in boxes]
        if len(set(names)) != len(names):
            boxes = tuple(ObstacleBox(b.lower, b.upper, f"{b.name}[{i}]") for i, b in enumerate(boxes))
        object.__setattr__(self, "boxes", boxes)


@dataclass(frozen=True)
class CollisionReport:
    """checked samples, the closest pair of bodies on the checked samples and their distance [m]."""

    samples: int
    closest_pair: tuple
    min_distance: float
    distances: dict = field(default_factory=dict)

    def summary(self) -> str:
        """One line: samples checked and the closest pair of bodies [mm]."""
        return (
            f"none in {self.samples} samples; closest: {self.closest_pair[0]} - {self.closest_pair[1]} "
            f"{self.min_distance * 1e3:.1f} mm"
        )


# (name, link index in the chain, parent joint, kind, a, b, radius)
_UR5E_BODIES = (
    ("base", 0, 0, "capsule", (0, 0, 0.075), (0, 0, 0.1625), 0.075),
    ("shoulder", 1, 1, "capsule", (0, -0.07, 0), (0, 0.07, 0), 0.06),
    ("upper_arm", 2, 2, "capsule", (0, 0, 0), (-0.425, 0, 0), 0.055),
    ("forearm", 3, 3, "capsule", (0, 0, 0), (-0.3922, 0, 0), 0.045),
    ("wrist_1", 3, 3, "capsule", (-0.3922, 0, 0), (-0.3922, 0, 0.1333), 0.045),
    ("wrist_2", 4, 4, "capsule", (0, 0, 0), (0, -0.0997, 0), 0.045),
    ("wrist_3", 5, 5, "cylinder", (0, 0, 0), (0, 0.0996, 0), 0.045),
)
_NOT_ON_TABLE = {"base", "shoulder"}


def _segment_placement(a, b) -> pin.SE3:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = b - a
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), 0.5 * (a + b))


def _region_solids(regions, R_ob, p_bo) -> list:
    """(name, coal shape, placement in the URDF root) of each keep-out region (base frame [m])."""
    import coal

    from ..constraints import Capsule, Sphere

    out = []
    for i, r in enumerate(regions):
        name = f"keep-out[{i}]"
        if isinstance(r, Sphere):
            out.append((name, coal.Sphere(r.radius), pin.SE3(np.eye(3), R_ob @ (r.centre - p_bo))))
        elif isinstance(r, Capsule):
            a, b = R_ob @ (r.a - p_bo), R_ob @ (r.b - p_bo)
            length = float(np.linalg.norm(b - a))
            placement = _segment_placement(a, b) if length > 0 else pin.SE3(np.eye(3), a)
            out.append((name, coal.Capsule(r.radius, length), placement))
        else:
            lo, hi = np.asarray(r.lower), np.asarray(r.upper)
            out.append((name, coal.Box(*(hi - lo)), pin.SE3(R_ob, R_ob @ (0.5 * (lo + hi) - p_bo))))
    return out


class CollisionChecker:
    """Collision checks of configurations against themselves and an :class:`Environment`.

    model: the :class:`~elmap_cvx.robot.model.RobotModel` (built-in UR5e: the solids of the module
    docstring; another model: its URDF collision geometry). environment: an :class:`Environment`
    (default: the table plane z = :data:`DEFAULT_TABLE_Z`). tool_length / tool_radius [m]: a cylinder along
    the tool frame's z (a gripper; 0: none). margin [m]: bodies closer than this count as colliding.
    """

    def __init__(
        self,
        model,
        environment: Environment | None = None,
        *,
        tool_length: float = 0.0,
        tool_radius: float = 0.04,
        margin: float = 0.0,
    ) -> None:
        import coal

        self.model = model
        self.environment = Environment() if environment is None else environment
        if not isinstance(self.environment, Environment):
            raise TypeError(f"environment must be an Environment, got {type(environment).__name__}")
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be >= 0 [m], got {margin!r}")
        self.margin = float(margin)
        pm = model.model
        gm = pin.GeometryModel()
        links: dict[str, int] = {}
        from .model import UR5e

        if isinstance(model, UR5e):
            for name, link, joint, kind, a, b, r in _UR5E_BODIES:
                length = float(np.linalg.norm(np.subtract(b, a)))
                # (radius, full length)
                shape = coal.Capsule(r, length) if kind == "capsule" else coal.Cylinder(r, length)
                gm.addGeometryObject(pin.GeometryObject(name, joint, _segment_placement(a, b), shape))
                links[name] = link
            last_link = 5
        else:
            gm = pin.buildGeomFromUrdfString(pm, model.urdf, pin.GeometryType.COLLISION)
            if gm.ngeoms == 0:
                raise ValueError(f"{model!r}: the URDF has no <collision> geometry to check")
            depth = {0: 0}
            for j in range(1, pm.njoints):
                depth[j] = depth[pm.parents[j]] + 1
            for g in gm.geometryObjects:
                links[g.name] = depth[g.parentJoint]
            last_link = max(links.values())
        if tool_length < 0 or tool_radius <= 0:
            raise ValueError(f"tool_length must be >= 0 and tool_radius > 0 [m], got {tool_length}, {tool_radius}")
        if tool_length > 0:
            fid = model._tool_id
            frame = pm.frames[fid]
            z = frame.placement.rotation[:, 2]
            a = frame.placement.translation
            shape = coal.Cylinder(float(tool_radius), float(tool_length))
            gm.addGeometryObject(
                pin.GeometryObject("tool", frame.parentJoint, _segment_placement(a, a + tool_length * z), shape)
            )
            links["tool"] = last_link + 1
        robot_bodies = [g.name for g in gm.geometryObjects]
        # the environment, moved from the base frame to the URDF root
        R_ob, p_bo = model._R_bo.T, model._p_bo
        env_bodies = []
        env = self.environment
        if env.table_z is not None:
            n_b = np.array([0.0, 0.0, 1.0])
            n_o = R_ob @ n_b
            d_o = float(env.table_z) - float(n_b @ p_bo)
            gm.addGeometryObject(pin.GeometryObject("table", 0, pin.SE3.Identity(), coal.Halfspace(n_o, d_o)))
            env_bodies.append("table")
        for box in env.boxes:
            lo, hi = np.asarray(box.lower), np.asarray(box.upper)
            centre_o = R_ob @ (0.5 * (lo + hi) - p_bo)
            gm.addGeometryObject(pin.GeometryObject(box.name, 0, pin.SE3(R_ob, centre_o), coal.Box(*(hi - lo))))
            env_bodies.append(box.name)
        for i, (name, shape, placement) in enumerate(_region_solids(env.regions, R_ob, p_bo)):
            gm.addGeometryObject(pin.GeometryObject(name, 0, placement, shape))
            env_bodies.append(name)
        ids = {g.name: k for k, g in enumerate(gm.geometryObjects)}
        pairs = []
        for i, a in enumerate(robot_bodies):
            for b in robot_bodies[i + 1 :]:
                if abs(links[a] - links[b]) >= 2 and frozenset((a, b)) not in _TOUCHING:
                    pairs.append((a, b))
        for e in env_bodies:
            for a in robot_bodies:
                if links[a] == 0 or (e == "table" and a in _NOT_ON_TABLE):
                    continue
                pairs.append((a, e))
        for a, b in pairs:
            gm.addCollisionPair(pin.CollisionPair(ids[a], ids[b]))
        self.geometry = gm
        self.pairs = tuple(pairs)
        self.bodies = tuple(robot_bodies)
        self.obstacles = tuple(env_bodies)
        self._data = pm.createData()
        self._gdata = pin.GeometryData(gm)
        for req in self._gdata.collisionRequests:
            req.security_margin = self.margin

    # ------------------------------------------------------------------------------------------
    def colliding_pair(self, q: np.ndarray) -> tuple | None:
        """The first colliding pair of body names at configuration q (n,), or None."""
        pm, gm, gd = self.model.model, self.geometry, self._gdata
        if not pin.computeCollisions(pm, self._data, gm, gd, np.asarray(q, dtype=float), True):
            return None
        for k, res in enumerate(gd.collisionResults):
            if res.isCollision():
                return self.pairs[k]
        return None

    def inside_obstacle(self, point) -> str | None:
        """The obstacle (``"table"`` or a box name) a base-frame point (3,) [m] lies in, or None."""
        p = np.asarray(point, dtype=float).reshape(3)
        env = self.environment
        if env.table_z is not None and p[2] < env.table_z:
            return "table"
        for b in env.boxes:
            if np.all(p >= np.asarray(b.lower)) and np.all(p <= np.asarray(b.upper)):
                return b.name
        from ..constraints import KeepOut

        for i, r in enumerate(env.regions):
            if KeepOut(r).clearance(p)[0] < 0:
                return f"keep-out[{i}]"
        return None

    def distances(self, q: np.ndarray) -> dict:
        """Distance [m] of every checked pair at q (negative: penetration)."""
        pin.computeDistances(self.model.model, self._data, self.geometry, self._gdata, np.asarray(q, dtype=float))
        return {pair: float(r.min_distance) for pair, r in zip(self.pairs, self._gdata.distanceResults)}

    def check_configurations(self, Q: np.ndarray) -> int | None:
        """Index of the first configuration of Q (K, n) in collision, or None."""
        Q = self.model.check_q(Q, "Q").reshape(-1, self.model.n_joints)
        for k, q in enumerate(Q):
            if self.colliding_pair(q) is not None:
                return k
        return None

    def check_trajectory(
        self,
        traj,
        *,
        waypoint_times=None,
        via_points: Sequence = (),
        stride: int = 1,
        distance_stride: int = 25,
        raise_on_collision: bool = True,
        path_window: tuple | None = None,
    ) -> CollisionReport:
        """Check every ``stride``-th sample (and the last); a collision raises :class:`CollisionError`
        naming the time, the nearest node (by waypoint time), the via-point on or near that node and the
        bodies. The report holds the closest pair over every ``distance_stride``-th sample."""
        from .guards import name_via_point

        Q = traj.q
        idx = np.unique(np.concatenate([np.arange(0, traj.n_samples, max(1, int(stride))), [traj.n_samples - 1]]))
        for k in idx:
            pair = self.colliding_pair(Q[k])
            if pair is None:
                continue
            t = float(traj.t[k])
            wt = traj.waypoint_times if waypoint_times is None else np.asarray(waypoint_times)
            node = None
            where = ""
            if wt is not None and len(wt):
                if t < wt[0] - 1e-9:
                    where = " during the approach move"
                elif t > wt[-1] + 1e-9:
                    where = " during the retreat move"
                else:
                    node = int(np.argmin(np.abs(wt - t)))
                    where = f" near node {node}"
            ref = None
            if node is not None:
                inside = [r for r in via_points if self.inside_obstacle(r.position)]
                if inside:  # a via-point inside an obstacle pulled the path there
                    ref = min(inside, key=lambda r: abs(r.node - node))
                else:
                    ref = name_via_point(via_points, node)
            via = f", caused by {ref.describe()}" if ref is not None else ""
            p = self.model.fk(Q[k])[0]
            msg = (
                f"collision at t = {t:.3f} s{where}{via}: {pair[0]} hits {pair[1]} "
                f"(tool at {np.round(p, 4).tolist()} m, joints {np.round(Q[k], 4).tolist()} rad)"
            )
            if raise_on_collision:
                raise CollisionError(msg, t, node, ref, pair)
            return CollisionReport(int(idx.size), pair, -1.0, {"collision": msg})
        best = (("", ""), np.inf)
        for k in np.arange(0, traj.n_samples, max(1, int(distance_stride))):
            for pair, d in self.distances(Q[k]).items():
                if d < best[1]:
                    best = (pair, d)
        return CollisionReport(int(idx.size), best[0], float(best[1]))
