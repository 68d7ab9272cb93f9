"""elmap_cvx.robot.orientation: node-to-time matching, Slerp of recorded quaternions, fixed orientations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from elmap_cvx import datasets
from elmap_cvx.core.demonstration import Demonstration
from elmap_cvx.robot import fixed_orientation, match_times, orientations_from_demonstration, slerp_quaternions
from elmap_cvx.robot.orientation import _monotone_assignment, as_rotation_matrices, continuous_quaternions


def _retracing_demo() -> Demonstration:
    """Down to a button and back up, then sideways: the pressing pattern in miniature.

    Times 0..1 s down the line x = 0 (z 0.3 -> 0.1), 1..2 s up the line x = 2 mm (z 0.1 -> 0.3),
    2..3 s along x. The tool turns about z as time passes, so the recorded orientation tells the way
    down from the way up.
    """
    t = np.linspace(0.0, 3.0, 301)
    z = np.where(t < 1, 0.3 - 0.2 * t, np.where(t < 2, 0.1 + 0.2 * (t - 1), 0.3))
    x = np.where(t < 1, 0.0, np.where(t < 2, 0.002, 0.002 + 0.2 * (t - 2)))
    pos = np.column_stack([x, np.zeros_like(t), z])
    quats = Rotation.from_euler("z", 0.5 * t[:, None]).as_quat()
    return Demonstration(pos, t, "retrace", {"quaternion_xyzw": quats})


def test_monotone_assignment_is_the_optimal_ordered_match():
    rng = np.random.default_rng(0)
    for _ in range(20):
        X = rng.normal(size=(7, 2))
        Y = rng.normal(size=(4, 2))
        best = min(
            (np.linalg.norm(Y - X[list(k)], axis=1).sum(), k)
            for k in itertools.combinations_with_replacement(range(7), 4)
        )
        k = _monotone_assignment(Y, X)
        assert np.all(np.diff(k) >= 0)
        assert np.linalg.norm(Y - X[k], axis=1).sum() == pytest.approx(best[0], abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 40), st.integers(3, 60), st.integers(0, 10_000))
def test_matched_times_are_monotone_and_inside_the_demo(n_nodes, n_samples, seed):
    rng = np.random.default_rng(seed)
    demo = Demonstration(
        np.cumsum(rng.normal(size=(n_samples, 3)), axis=0), np.cumsum(rng.uniform(0.001, 0.1, n_samples))
    )
    nodes = rng.normal(size=(n_nodes, 3)) * 3
    for method in ("monotone", "nearest", "phase"):
        t, k = match_times(nodes, demo, method)
        assert t.shape == (n_nodes,) and k.shape == (n_nodes,)
        assert np.all(np.diff(t) >= 0)
        assert t[0] >= demo.times[0] and t[-1] <= demo.times[-1]
        assert np.all((k >= 0) & (k < n_samples))


def test_retraced_path_keeps_its_order_with_the_monotone_match():
    demo = _retracing_demo()
    # a smoothed reproduction: its way down (x = 1.2 mm) lies nearer the recorded way up (x = 2 mm)
    down = [[0.0012, 0, z] for z in (0.25, 0.2, 0.15)]
    up = [[0.0018, 0, z] for z in (0.12, 0.2, 0.28)]
    nodes = np.array(down + up + [[0.102, 0, 0.3]])
    expected = np.array([0.25, 0.5, 0.75, 1.1, 1.5, 1.9, 2.5])
    t, _ = match_times(nodes, demo, "monotone")
    np.testing.assert_allclose(t, expected, atol=1e-9)
    ori = orientations_from_demonstration(nodes, demo, "monotone")
    want = Rotation.from_euler("z", 0.5 * expected[:, None])
    assert (Rotation.from_quat(ori.quaternions_xyzw).inv() * want).magnitude().max() < 1e-9
    # the plain nearest sample sends the first node to the way up (t = 1.75) and the running maximum
    # keeps every later node there or later: the rule documented as weaker really is weaker here
    t_nearest, _ = match_times(nodes, demo, "nearest")
    assert t_nearest[0] == pytest.approx(1.75, abs=1e-9)
    assert np.abs(t_nearest - expected).max() > 1.0


def test_phase_match_is_i_over_n_minus_1():
    demo = _retracing_demo()
    nodes = np.zeros((5, 3))
    t, k = match_times(nodes, demo, "phase")
    np.testing.assert_allclose(t, [0, 0.75, 1.5, 2.25, 3.0])
    np.testing.assert_allclose(demo.times[k], t, atol=0.0051)


def test_fractional_times_interpolate_between_samples():
    """A node half way between two samples gets the time half way between them, and the Slerp there."""
    demo = _retracing_demo()
    node = np.array([[0.103, 0.0, 0.3]])  # x = 0.103: between samples at t = 2.50 and 2.51
    t, _ = match_times(np.vstack([[0, 0, 0.3], node]), demo, "monotone")
    assert t[1] == pytest.approx(2.505, abs=1e-9)


def test_slerp_at_sample_times_returns_the_samples_and_is_continuous():
    t = np.array([0.0, 1.0, 2.0, 2.0, 3.0])
    rots = Rotation.from_euler("xyz", [[0, 0, 0], [0.3, 0, 0], [0.3, 0.2, 0], [9, 9, 9], [0.3, 0.2, 0.5]])
    q = rots.as_quat()
    q[1] *= -1  # same rotation, other sign: the output must still be sign-continuous
    out = slerp_quaternions(t, q, np.array([0.0, 1.0, 2.0, 3.0, 0.5]))
    ang = (Rotation.from_quat(out[:4]).inv() * rots[[0, 1, 2, 4]]).magnitude()
    assert ang.max() < 1e-12  # the repeated stamp at t = 2 keeps its first sample
    mid = Rotation.from_euler("x", 0.15)
    assert (Rotation.from_quat(out[4]).inv() * mid).magnitude() < 1e-12
    assert np.all(np.einsum("ij,ij->i", out[1:], out[:-1]) >= 0) and out[0, 3] >= 0


def test_pressing_orientations_at_recorded_positions(shared_data):
    demo = datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    idx = np.linspace(0, demo.n_samples - 1, 100).round().astype(int)
    nodes = demo.positions[idx]
    ori = orientations_from_demonstration(nodes, demo)
    assert np.all(np.diff(ori.times) >= 0)
    recorded = Rotation.from_quat(demo.extras["quaternion_xyzw"][idx])
    err = np.degrees((Rotation.from_quat(ori.quaternions_xyzw).inv() * recorded).magnitude())
    # nodes on recorded samples get (nearly) those samples' orientations; the tool dwells at the
    # buttons, where positions repeat but the orientation barely moves
    assert err.max() < 0.5
    assert np.all(np.einsum("ij,ij->i", ori.quaternions_xyzw[1:], ori.quaternions_xyzw[:-1]) >= 0)


def test_fixed_orientation_and_conversions():
    q = Rotation.from_euler("xyz", [3.1, 0.1, -0.4]).as_quat()
    fo = fixed_orientation(q, 5)
    assert fo.quaternions_xyzw.shape == (5, 4) and fo.method == "fixed"
    R = as_rotation_matrices(fo, 5)
    np.testing.assert_allclose(R, np.repeat(Rotation.from_quat(q).as_matrix()[None], 5, axis=0), atol=1e-12)
    np.testing.assert_allclose(as_rotation_matrices(Rotation.from_quat(q).as_matrix(), 3)[2], R[0], atol=1e-12)
    np.testing.assert_allclose(as_rotation_matrices(Rotation.from_quat(q), 2)[0], R[0], atol=1e-12)
    flipped = continuous_quaternions(np.array([q, -q, q]))
    assert np.all(np.einsum("ij,ij->i", flipped[1:], flipped[:-1]) > 0)


def test_orientation_input_errors():
    with pytest.raises(ValueError, match="3 orientations given for 4 nodes"):
        as_rotation_matrices(np.tile([0, 0, 0, 1.0], (3, 1)), 4)
    with pytest.raises(ValueError, match="zero norm"):
        as_rotation_matrices(np.zeros(4), 1)
    with pytest.raises(ValueError, match="not a rotation"):
        as_rotation_matrices(np.diag([1.0, 1.0, -1.0]), 1)
    with pytest.raises(ValueError, match="NaN"):
        as_rotation_matrices([0, np.nan, 0, 1], 1)
    with pytest.raises(ValueError, match="must be a quaternion"):
        as_rotation_matrices(np.zeros(3), 1)
    demo = _retracing_demo()
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        match_times(np.zeros((4, 2)), demo)
    with pytest.raises(ValueError, match="unknown matching method"):
        match_times(np.zeros((4, 3)), demo, "closest")
    bare = Demonstration(demo.positions, demo.times, "bare")
    with pytest.raises(ValueError, match="no 'quaternion_xyzw'"):
        orientations_from_demonstration(np.zeros((4, 3)), bare)


def test_inputs_are_not_modified():
    demo = _retracing_demo()
    nodes = np.array([[0, 0, 0.25], [0, 0, 0.15], [0.1, 0, 0.3]])
    nodes.setflags(write=False)
    q = np.array([[0, 0, 0, 1.0], [0, 0, 0, -1.0]])
    q.setflags(write=False)
    orientations_from_demonstration(nodes, demo)
    as_rotation_matrices(q, 2)
    continuous_quaternions(q)
    slerp_quaternions(np.array([0.0, 1.0]), q, np.array([0.5]))
