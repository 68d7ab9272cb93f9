"""Orientation elastic maps (elmap_cvx.core.orientation_map): exact reproductions of constant and
constant-rate orientations, invariance to a global rotation and to quaternion signs, exact orientation
via-points, the tool-axis cone on the result, monotone energy, and the position E-step = elmap_cvx.fit."""

from __future__ import annotations


import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import elmap_cvx as em
from elmap_cvx.core.orientation_map import (
    OrientationViaPoint,
    ToolAxisWithin,
    fit_orientation_map,
    geodesic_angles,
    rotation_energy,
)


def _curve(T: int = 240, seed: int = 0):
    """A 3-D wavy path [m] and orientations that turn with it (quaternions xyzw)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, T)
    X = np.column_stack([0.5 * s, 0.1 * np.sin(3 * s), 0.05 * np.cos(5 * s)]) + 1e-4 * rng.standard_normal((T, 3))
    rv = np.column_stack([0.8 * s, 0.3 * np.sin(4 * s), -0.5 * s**2]) + 0.01 * rng.standard_normal((T, 3))
    return X, Rotation.from_rotvec(rv).as_quat()


@pytest.fixture(scope="module")
def pressing_subset(shared_data):
    demo = em.datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    return demo.positions[::10].copy(), demo.extras["quaternion_xyzw"][::10].copy()


def test_constant_orientation_is_reproduced_exactly():
    X, _ = _curve()
    R0 = Rotation.from_rotvec([0.3, -1.1, 0.4])
    Q = np.repeat(R0.as_quat()[None], len(X), axis=0)
    rep = fit_orientation_map(X, Q, n_nodes=30)
    assert geodesic_angles(rep.rotations, np.repeat(R0.as_matrix()[None], 30, axis=0)).max() < 1e-12
    assert rep.energy["rotation_data"] < 1e-24 and rep.converged


def test_rotation_about_one_axis_at_constant_rate_is_reproduced_as_such():
    """Positions on a line at constant speed, orientation exp(c x axis) R0: the nodes sit on the 6-D line,
    so every node's rotation is about the axis by exactly c x_i (x_i its position along the line)."""
    T, c = 400, 3.0  # 3 rad per metre over 0.5 m: 1.5 rad in all
    x = np.linspace(0.0, 0.5, T)
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    X = np.column_stack([x, np.zeros(T), np.zeros(T)])
    R0 = Rotation.from_rotvec([0.2, 0.1, -0.7])
    Q = (Rotation.from_rotvec(np.outer(c * x, axis)) * R0).as_quat()
    rep = fit_orientation_map(X, Q, n_nodes=25, weights="uniform", length_scale=0.2)
    rel = Rotation.from_matrix(rep.rotations) * R0.inv()
    rv = rel.as_rotvec()
    np.testing.assert_allclose(rv, np.outer(c * rep.nodes[:, 0], axis), atol=1e-9)
    np.testing.assert_allclose(rep.nodes[:, 1:], 0.0, atol=1e-12)
    assert rep.nodes[0, 0] < 0.02 and rep.nodes[-1, 0] > 0.48  # spread over the line


def test_invariant_to_a_global_rotation_of_the_data(pressing_subset):
    X, Q = pressing_subset
    G = Rotation.from_rotvec([0.4, -0.9, 1.3])
    a = fit_orientation_map(X, Q, n_nodes=40)
    b = fit_orientation_map(G.apply(X), (G * Rotation.from_quat(Q)).as_quat(), n_nodes=40)
    np.testing.assert_array_equal(a.assignment, b.assignment)
    np.testing.assert_allclose(b.nodes, G.apply(a.nodes), atol=1e-9)
    rotated = (G * Rotation.from_matrix(a.rotations)).as_matrix()
    assert geodesic_angles(b.rotations, rotated).max() < 1e-8
    assert abs(a.energies[-1] - b.energies[-1]) <= 1e-9 * a.energies[-1]


def test_quaternion_sign_flips_change_nothing(pressing_subset):
    X, Q = pressing_subset
    flip = np.where(np.random.default_rng(3).random(len(Q)) < 0.5, -1.0, 1.0)
    a = fit_orientation_map(X, Q, n_nodes=40)
    b = fit_orientation_map(X, Q * flip[:, None], n_nodes=40)
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    np.testing.assert_array_equal(a.energies, b.energies)


def test_orientation_via_points_are_exact():
    X, Q = _curve()
    R5 = Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix()
    R20 = Rotation.from_rotvec([0.5, 0.5, 0.0]).as_quat()
    rep = fit_orientation_map(
        X, Q, n_nodes=30, orientation_constraints=[OrientationViaPoint(R5, node=5), OrientationViaPoint(-R20, node=20)]
    )
    np.testing.assert_array_equal(rep.rotations[5], R5)
    assert geodesic_angles(rep.rotations[20:21], Rotation.from_quat(R20).as_matrix()[None])[0] == 0.0
    free = fit_orientation_map(X, Q, n_nodes=30)
    assert geodesic_angles(free.rotations[5:6], R5[None])[0] > 0.3  # the via-point changed the fit


def test_tool_axis_cone_holds_on_the_result_and_is_active(pressing_subset):
    X, Q = pressing_subset
    nodes = (5, 12, 20, 30)
    cone = ToolAxisWithin(5.0, direction=(0.0, 0.0, -1.0), tool_axis=(0.0, 1.0, 0.0), nodes=nodes)
    free = fit_orientation_map(X, Q, n_nodes=40)
    assert np.degrees(cone.angles(free.rotations[list(nodes)])).max() > 10.0  # the cone binds
    rep = fit_orientation_map(X, Q, n_nodes=40, orientation_constraints=[cone])
    # an independent check of the angle: arccos of the axis' z-component
    axis = rep.rotations[list(nodes)] @ np.array([0.0, 1.0, 0.0])
    assert np.degrees(np.arccos(np.clip(-axis[:, 2], -1, 1))).max() <= 5.0 + 1e-9
    assert np.all(rep.cone_angles[0] <= 5.0 + 1e-9)
    assert np.all(np.diff(rep.energies) <= 1e-12 * rep.energies[0])
    assert rep.energies[-1] >= free.energies[-1] - 1e-12  # a constraint cannot lower the optimum much


def test_energy_is_monotone_and_recomputed_independently(pressing_subset):
    X, Q = pressing_subset
    rep = fit_orientation_map(X, Q, n_nodes=40, length_scale=0.05, lam_rot=0.05, mu_rot=0.02)
    assert np.all(np.diff(rep.energies) <= 1e-12 * rep.energies[0])
    # the final energy from scratch: squared distances and rotation angles by quaternion products
    s2 = rep.length_scale**2
    qn = Rotation.from_matrix(rep.rotations).as_quat()[rep.assignment]
    qd = Rotation.from_matrix(rep.data_rotations).as_quat()
    ang = 2 * np.arccos(np.clip(np.abs(np.sum(qn * qd, axis=1)), 0, 1))
    e, er = rep.elastic_map, rep.rotation_map
    Y = rep.nodes
    data = np.dot(rep.weights, np.sum((rep.data - Y[rep.assignment]) ** 2, 1) + s2 * ang**2) / rep.weights.sum()
    d = Rotation.from_matrix(rep.rotations[1:] @ np.transpose(rep.rotations[:-1], (0, 2, 1))).as_rotvec()
    internal = (
        e.stretching_energy(Y)
        + e.bending_energy(Y)
        + s2 * (np.dot(er.lam, np.sum(d**2, 1)) + np.dot(er.mu, np.sum(np.diff(d, axis=0) ** 2, 1)))
    )
    assert rep.energies[-1] == pytest.approx(data + internal, rel=1e-6)
    # the E-step: every point on the node of least combined distance (brute force)
    Rn = Rotation.from_matrix(rep.rotations)
    D = np.array(
        [
            np.sum((rep.data - y) ** 2, 1) + s2 * (Rotation.from_matrix(rep.data_rotations) * r.inv()).magnitude() ** 2
            for y, r in zip(Y, Rn)
        ]
    )
    best = D.min(axis=0)
    np.testing.assert_allclose(D[rep.assignment, np.arange(D.shape[1])], best, rtol=1e-12, atol=1e-18)


def test_position_estep_gives_the_positions_of_fit(pressing_subset):
    X, Q = pressing_subset
    rep = fit_orientation_map(X, Q, n_nodes=40, estep="position")
    ref = em.fit(X, n_nodes=40)
    np.testing.assert_array_equal(rep.nodes, ref.nodes)


def test_rotation_energy_terms_match_a_direct_sum():
    X, Q = _curve(60)
    rep = fit_orientation_map(X, Q, n_nodes=10)
    data, stretch, bend = rotation_energy(
        rep.rotation_map, rep.rotations, rep.data_rotations, rep.weights, rep.assignment
    )
    R = Rotation.from_matrix(rep.rotations)
    steps = [(R[i + 1] * R[i].inv()).as_rotvec() for i in range(9)]
    assert stretch == pytest.approx(0.01 * sum(np.dot(s, s) for s in steps), rel=1e-12)
    assert bend == pytest.approx(0.001 * sum(np.sum((steps[i + 1] - steps[i]) ** 2) for i in range(8)), rel=1e-12)


def test_bad_inputs_are_named():
    X, Q = _curve(50)
    with pytest.raises(ValueError, match="length_scale"):
        fit_orientation_map(X, Q, n_nodes=10, length_scale=0.0)
    with pytest.raises(ValueError, match="estep"):
        fit_orientation_map(X, Q, n_nodes=10, estep="nearest")
    with pytest.raises(ValueError, match="orientations for 50 positions"):
        fit_orientation_map(X, Q[:-1], n_nodes=10)
    with pytest.raises(ValueError, match="zero norm"):
        fit_orientation_map(X, np.vstack([Q[:-1], np.zeros(4)]), n_nodes=10)
    with pytest.raises(ValueError, match="3-D positions"):
        fit_orientation_map(X[:, :2], Q, n_nodes=10)
    with pytest.raises(ValueError, match="max_angle"):
        ToolAxisWithin(0.0)
    with pytest.raises(ValueError, match="outside ToolAxisWithin"):
        fit_orientation_map(
            X,
            Q,
            n_nodes=10,
            orientation_constraints=[
                OrientationViaPoint(np.eye(3), node=3),
                ToolAxisWithin(10.0, direction=(1, 0, 0), nodes=[3]),
            ],
        )
    Qc = Q.copy()
    fit_orientation_map(X, Qc, n_nodes=10)
    np.testing.assert_array_equal(Qc, Q)  # nothing the user gave is modified


def test_the_result_is_nearly_stationary_for_the_exact_energy(pressing_subset):
    """The fixed point of the chart iteration is a stationary point of the exact U_rot (the bending
    correction makes the chart exact to first order): a finite-difference gradient step lowers U_rot by
    < 1e-12 relative (without the correction: ~1e-6)."""
    X, Q = pressing_subset
    rep = fit_orientation_map(X, Q, n_nodes=30)
    R, N, h = rep.rotations, rep.n_nodes, 1e-6

    def U(Rs):
        return sum(rotation_energy(rep.rotation_map, Rs, rep.data_rotations, rep.weights, rep.assignment))

    g = np.zeros((N, 3))
    for i in range(N):
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            Rp, Rm = R.copy(), R.copy()
            Rp[i] = Rotation.from_rotvec(e).as_matrix() @ R[i]
            Rm[i] = Rotation.from_rotvec(-e).as_matrix() @ R[i]
            g[i, k] = (U(Rp) - U(Rm)) / (2 * h)
    u0 = U(R)
    best = min(
        U(np.einsum("nij,njk->nik", Rotation.from_rotvec(-t * g).as_matrix(), R)) for t in np.logspace(-3, 3, 25)
    )
    assert u0 - best < 1e-12 * u0


def test_quaternion_log_matches_scipy_also_near_identity():
    from elmap_cvx.core.orientation_map import _qlog, _qrel

    a, b = Rotation.random(200, random_state=1), Rotation.random(200, random_state=2)
    tiny = Rotation.from_rotvec(np.random.default_rng(0).standard_normal((200, 3)) * 1e-10) * b
    for x in (a, tiny):
        np.testing.assert_allclose(
            _qlog(_qrel(x.as_quat(), -b.as_quat())), (x * b.inv()).as_rotvec(), rtol=1e-9, atol=1e-15
        )


def test_demonstrations_of_different_lengths_have_their_orientations_resampled_in_phase():
    """Positions are resampled to the longest demonstration in phase; the orientations follow by Slerp
    (a constant-rate turn about one axis is Slerp-exact), also when taken from ``extras``."""
    axis, R0 = np.array([0.0, 0.6, 0.8]), Rotation.from_rotvec([0.3, 0.0, -0.2])

    def demo(T, shift):
        s = np.linspace(0.0, 1.0, T)
        X = np.column_stack([s, 0.1 * np.sin(3 * s) + shift, np.zeros(T)])
        Q = (Rotation.from_rotvec(np.outer(1.2 * s, axis)) * R0).as_quat()
        return em.Demonstration(X, s * 2.0, f"T{T}", {"quaternion_xyzw": Q})

    rep = fit_orientation_map([demo(300, 0.0), demo(200, 0.01)], n_nodes=20)
    s = np.linspace(0.0, 1.0, 300)
    expected = (Rotation.from_rotvec(np.outer(1.2 * s, axis)) * R0).as_matrix()
    assert geodesic_angles(rep.data_rotations[1::2], expected).max() < 1e-12
    assert geodesic_angles(rep.data_rotations[0::2], expected).max() < 1e-12
    assert np.all(np.diff(rep.energies) <= 1e-12 * rep.energies[0])


def test_cone_fit_is_invariant_to_a_global_rotation_and_soft_via_points_are_refused(pressing_subset):
    X, Q = pressing_subset
    G = Rotation.from_rotvec([-0.7, 0.2, 0.5])
    nodes = (8, 25)
    cone = ToolAxisWithin(5.0, direction=(0.0, 0.0, -1.0), tool_axis=(0.0, 1.0, 0.0), nodes=nodes)
    turned = ToolAxisWithin(5.0, direction=tuple(G.apply([0.0, 0.0, -1.0])), tool_axis=(0.0, 1.0, 0.0), nodes=nodes)
    a = fit_orientation_map(X, Q, n_nodes=30, orientation_constraints=[cone])
    b = fit_orientation_map(
        G.apply(X), (G * Rotation.from_quat(Q)).as_quat(), n_nodes=30, orientation_constraints=[turned]
    )
    np.testing.assert_allclose(b.nodes, G.apply(a.nodes), atol=1e-8)
    assert geodesic_angles(b.rotations, (G * Rotation.from_matrix(a.rotations)).as_matrix()).max() < 1e-7
    np.testing.assert_allclose(a.cone_angles[0], b.cone_angles[0], atol=1e-7)
    with pytest.raises(ValueError, match="hard position constraints only"):
        fit_orientation_map(X, Q, n_nodes=30, constraints=[em.ViaPoint(X[0], node=0, soft=True)])


def test_combined_estep_matches_brute_force_on_random_states():
    """Random nodes, points and rotations (few and many candidates per point, with and without a
    previous assignment): every point gets a node of least combined distance, by enumeration."""
    from elmap_cvx.core.orientation_map import _combined_estep
    from elmap_cvx.core.so3 import quat

    rng = np.random.default_rng(0)
    for trial in range(12):
        M, N = 300, int(rng.integers(3, 50))
        G, Y = 0.1 * rng.standard_normal((M, 3)), 0.1 * rng.standard_normal((N, 3))
        Q = Rotation.random(M, random_state=trial).as_matrix()
        R = Rotation.random(N, random_state=trial + 100).as_matrix()
        s2 = (1e-4, 1e-2, 1.0)[trial % 3]
        prev = None if trial % 2 else rng.integers(0, N, M)
        a, d = _combined_estep(G, quat(Q), Y, R, s2, prev)
        D = np.array(
            [np.sum((G - y) ** 2, 1) + s2 * geodesic_angles(Q, np.repeat(r[None], M, 0)) ** 2 for y, r in zip(Y, R)]
        )
        np.testing.assert_allclose(d, D.min(axis=0), rtol=1e-12, atol=0)
        np.testing.assert_allclose(D[a, np.arange(M)], d, rtol=1e-12, atol=0)
