"""elmap_cvx.robot.pipeline: elastic map -> IK -> TOPP-RA -> checks in one call, as a CLI would use it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import elmap_cvx as em
from elmap_cvx import robot


@pytest.fixture(scope="module")
def arm() -> robot.UR5e:
    return robot.UR5e()


@pytest.fixture(scope="module")
def pressing(shared_data):
    demo = em.datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    rep = em.fit(demo, n_nodes=100, lam=0.01, mu=0.001)
    return demo, rep


def _angle_to_nearby_samples(nodes, quats, demo, radius=0.005) -> np.ndarray:
    """For each node, the smallest angle [deg] between its orientation and the orientation recorded
    at any demonstration sample within ``radius`` [m] of it (inf if none is that close)."""
    out = np.full(len(nodes), np.inf)
    R_demo = Rotation.from_quat(demo.extras["quaternion_xyzw"])
    for i, (y, q) in enumerate(zip(nodes, quats)):
        near = np.flatnonzero(np.linalg.norm(demo.positions - y, axis=1) <= radius)
        if near.size:
            out[i] = np.degrees((R_demo[near].inv() * Rotation.from_quat(q)).magnitude().min())
    return out


def test_elastic_map_reproduction_to_robot_trajectory(pressing, arm, tmp_path):
    demo, rep = pressing
    result = robot.plan_demonstration(rep, demo, arm)
    print(result.summary())
    assert result.report.ok
    assert result.ik.max_joint_step < 0.15
    assert result.trajectory.duration < demo.times[-1]  # time optimal: faster than the demonstrator
    path = result.trajectory.save(tmp_path / "pressing.csv")
    assert robot.JointTrajectory.load(path).n_samples == result.trajectory.n_samples


def test_monotone_matching_gives_the_orientation_recorded_where_the_node_is(pressing, arm):
    """The documented choice: monotone spatial matching, not phase. With phase s_i = i / (N - 1) the
    elastic-map nodes (spread by arc length) drift from the demonstration's timing where it dwells,
    and get orientations recorded elsewhere on the path."""
    demo, rep = pressing
    nodes = rep.nodes
    mono = robot.orientations_from_demonstration(nodes, demo, "monotone")
    phase = robot.orientations_from_demonstration(nodes, demo, "phase")
    a_mono = _angle_to_nearby_samples(nodes, mono.quaternions_xyzw, demo)
    a_phase = _angle_to_nearby_samples(nodes, phase.quaternions_xyzw, demo)
    finite = np.isfinite(a_mono)
    print(
        f"nodes with a sample within 5 mm: {finite.sum()}; orientation mismatch there: monotone max "
        f"{a_mono[finite].max():.2f} deg, phase max {a_phase[finite].max():.2f} deg"
    )
    assert finite.sum() >= 80
    assert a_mono[finite].max() < 2.0
    assert a_phase[finite].max() > 10.0
    # and the phase-matched orientations make the arm work harder for the same positions
    r_mono = robot.plan(nodes, mono, demo.extras["joint_positions"][0], arm)
    r_phase = robot.plan(nodes, phase, demo.extras["joint_positions"][0], arm)
    assert r_mono.duration < r_phase.duration


def test_plan_with_fixed_orientation_and_position_only(arm):
    """A 10 cm circle in a horizontal plane, tool pointing down, seeded from a typical UR5e pose."""
    q_seed = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    centre, quat = arm.fk(q_seed)
    phi = np.linspace(0, 2 * np.pi, 60)
    nodes = centre + 0.1 * np.column_stack([np.cos(phi) - 1, np.sin(phi), np.zeros_like(phi)])
    fixed = robot.plan(nodes, quat, q_seed, arm, velocity_scale=0.5)
    assert fixed.report.ok and fixed.report.node_orientation_error < 1e-4
    np.testing.assert_allclose(fixed.trajectory.velocity_limit, 0.5 * np.pi)
    free = robot.plan(nodes, None, q_seed, arm)
    assert free.report.ok and free.orientations is None and free.ik.position_only


def test_plan_demonstration_options_and_errors(pressing, arm):
    demo, rep = pressing
    down = Rotation.from_euler("x", np.pi).as_quat()
    fixed = robot.plan_demonstration(rep.nodes[:30], demo, arm, orientation=down, check=False)
    assert fixed.report is None
    ang = (Rotation.from_quat(fixed.orientations.quaternions_xyzw).inv() * Rotation.from_quat(down)).magnitude()
    assert ang.max() < 1e-12
    with pytest.raises(ValueError, match="orientation 'sideways'"):
        robot.plan_demonstration(rep.nodes, demo, arm, orientation="sideways")
    bare = em.Demonstration(demo.positions, demo.times, "bare", {"quaternion_xyzw": demo.extras["quaternion_xyzw"]})
    with pytest.raises(ValueError, match="no recorded joint_positions; give q_seed"):
        robot.plan_demonstration(rep.nodes, bare, arm)
    with pytest.raises(ValueError, match=r"shape \(N >= 2, 3\)"):
        robot.plan(rep.nodes[:, :2], None, demo.extras["joint_positions"][0], arm)


def test_failed_checks_stop_the_plan(pressing, arm):
    demo, rep = pressing
    with pytest.raises(robot.TrajectoryCheckError, match="joint acceleration"):
        # no grid refinement, and the uniform slowdown disabled by a refine_tol of 1000 %:
        # the raw TOPP-RA output overshoots between grid points and the checks refuse it
        idx = np.linspace(0, demo.n_samples - 1, 100).round().astype(int)
        robot.plan_demonstration(
            demo.positions[idx], demo, arm, timing_options=dict(grid_points=20, max_refinements=0, refine_tol=10.0)
        )


def test_plan_demonstration_uses_the_orientation_map(pressing, arm):
    """orientation="map": the orientation elastic map's node orientations go to IK as they are (the
    executed tool orientation at each node equals the map's), Slerp stays the default."""
    from elmap_cvx.core.orientation_map import fit_orientation_map

    demo, rep = pressing
    omap = fit_orientation_map(demo, n_nodes=60)
    result = robot.plan_demonstration(omap, demo, arm, orientation="map")
    assert result.report.ok and result.orientations.method == "map"
    R_exec = np.array([arm.pose(q)[0] for q in result.ik.q])
    err = (Rotation.from_matrix(R_exec).inv() * Rotation.from_matrix(omap.rotations)).magnitude()
    assert np.degrees(err).max() < 0.1
    assert robot.plan_demonstration(rep, demo, arm, check=False).orientations.method == "monotone"
    with pytest.raises(ValueError, match='orientation="map" needs nodes from fit_orientation_map'):
        robot.plan_demonstration(rep, demo, arm, orientation="map")


def test_plan_trajectory_and_demonstration_reprs_are_one_short_line(arm):
    """repr of the results a user prints: one line that says what it is, not the arrays."""
    q_seed = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    centre, quat = arm.fk(q_seed)
    phi = np.linspace(0, np.pi, 20)
    nodes = centre + 0.05 * np.column_stack([np.cos(phi) - 1, np.sin(phi), np.zeros_like(phi)])
    p = robot.plan(nodes, quat, q_seed, arm)
    tr = p.trajectory
    demo = em.Demonstration(nodes, times=np.linspace(0.0, 2.0, 20), name="arc", extras={"q": np.zeros((20, 6))})
    for text in (repr(p), repr(tr), repr(demo)):
        assert "\n" not in text and len(text) < 200, text
    assert repr(p).startswith("Plan(timing='toppra'") and f"nodes={len(nodes)}" in repr(p) and "checks ok" in repr(p)
    assert f"samples={tr.n_samples}" in repr(tr) and "joints=6" in repr(tr) and "500 Hz" in repr(tr)
    assert repr(demo) == "Demonstration('arc', T=20, d=3, duration=2 s, extras=['q'])"
    assert repr(em.Demonstration(nodes)) == "Demonstration('', T=20, d=3, untimed)"
