"""The exact banded backends (kkt, active-set) against dense references and their KKT conditions."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints
from elmap_cvx.core.model import ElasticMap, band_to_dense
from elmap_cvx.solvers import MStepProblem, UnsupportedConstraint, get

from conftest import wavy_curve

N, D = 60, 2


@pytest.fixture
def qp():
    """Shares v, centres c and the M-step matrix A of a realistic M-step (a sine of ~40 mm)."""
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, N)
    centre = np.column_stack([40 * t - 40, 30 * np.sin(np.pi * t)]) + rng.normal(0, 0.5, (N, D))
    v = rng.uniform(0.5, 1.5, N)
    v /= v.sum()
    emap = ElasticMap.create(N, 0.01, 0.001)
    return v, v[:, None] * centre, emap, centre


def _solver(name, emap, cons, **options):
    return get(name)(MStepProblem(emap.stiffness_band(), D, compile_constraints(cons, N, D), options))


def _dense(emap, v):
    return band_to_dense(emap.stiffness_band()) + np.diag(v)


def _dense_kkt(A, c, pins):
    """min tr(Y^T A Y) - 2 tr(c^T Y) s.t. Y[k] = p, by the full (dense) KKT system."""
    nodes = sorted(pins)
    E = np.zeros((len(nodes), N))
    E[np.arange(len(nodes)), nodes] = 1.0
    K = np.block([[2 * A, E.T], [E, np.zeros((len(nodes), len(nodes)))]])
    rhs = np.vstack([2 * c, np.array([pins[k] for k in nodes])])
    return np.linalg.solve(K, rhs)[:N]


def test_without_constraints_both_equal_the_closed_form(qp):
    v, c, emap, centre = qp
    ref = _solver("closed-form", emap, []).solve(v, c, centre)
    for name in ("kkt", "active-set"):
        np.testing.assert_allclose(_solver(name, emap, []).solve(v, c, centre), ref, atol=1e-12)


def test_pins_match_the_dense_kkt_system(qp):
    v, c, emap, centre = qp
    pins = {0: centre[0] + 1.0, 25: centre[25] - 2.0, N - 1: centre[-1]}
    cons = [em.ViaPoint(p, node=k) for k, p in pins.items()]
    ref = _dense_kkt(_dense(emap, v), c, pins)
    for name in ("kkt", "active-set"):
        Y = _solver(name, emap, cons).solve(v, c, centre)
        np.testing.assert_allclose(Y, ref, atol=1e-9)
        for k, p in pins.items():
            np.testing.assert_array_equal(Y[k], p)


def test_active_set_box_is_optimal_by_kkt_and_matches_bvls(qp):
    v, c, emap, centre = qp
    lower, upper = np.array([-35.0, -5.0]), np.array([0.0, 22.0])
    s = _solver("active-set", emap, [em.Box(lower, upper)])
    Y = s.solve(v, c, centre)
    A = _dense(emap, v)
    lam = s.multipliers
    scale = np.abs(c).max()
    assert np.all(Y >= lower - 1e-12 * scale) and np.all(Y <= upper + 1e-12 * scale)
    np.testing.assert_allclose(A @ Y - c + lam, 0.0, atol=1e-13)  # stationarity
    at_lower, at_upper = np.isclose(Y, lower, atol=1e-12), np.isclose(Y, upper, atol=1e-12)
    assert at_upper.sum() > 5 and at_lower.sum() > 0  # the box really cuts in
    assert np.all(lam[at_upper] >= -1e-15) and np.all(lam[at_lower] <= 1e-15)  # dual signs
    assert np.all(lam[~(at_lower | at_upper)] == 0.0)  # complementary slackness
    R = np.linalg.cholesky(A).T
    for k in range(D):
        ref = lsq_linear(R, np.linalg.solve(R.T, c[:, k]), bounds=(lower[k], upper[k]), method="bvls", tol=1e-15)
        np.testing.assert_allclose(Y[:, k], ref.x, atol=1e-9)


def test_active_set_fallback_gives_the_same_answer(qp):
    v, c, emap, centre = qp
    cons = [em.Box([-35.0, -5.0], [0.0, 22.0]), em.ViaPoint([-20.0, 10.0], node=30)]
    exact = _solver("active-set", emap, cons).solve(v, c, centre)
    fallback = _solver("active-set", emap, cons, max_active_set_iter=1).solve(v, c, centre)
    np.testing.assert_allclose(fallback, exact, atol=1e-8)


def test_axis_aligned_halfspace_is_a_bound(qp):
    v, c, emap, centre = qp
    a = _solver("active-set", emap, [em.HalfSpace([0.0, -2.0], -30.0)]).solve(v, c, centre)  # y >= 15
    b = _solver("active-set", emap, [em.Box([-np.inf, 15.0], [np.inf, np.inf])]).solve(v, c, centre)
    np.testing.assert_allclose(a, b, atol=1e-13)
    assert a[:, 1].min() >= 15.0 - 1e-12
    with pytest.raises(UnsupportedConstraint, match="axis-aligned"):
        _solver("active-set", emap, [em.HalfSpace([1.0, 1.0], 0.0)])


def test_infeasible_bounds_and_unsupported_kinds(qp):
    v, c, emap, centre = qp
    with pytest.raises(em.InfeasibleConstraints, match="HalfSpace"):
        _solver("active-set", emap, [em.Box([-50, -50], [50, 10]), em.HalfSpace([0.0, -1.0], -20.0)])
    with pytest.raises(UnsupportedConstraint, match="kkt"):
        _solver("kkt", emap, [em.Box([-50, -50], [50, 10])])
    with pytest.raises(UnsupportedConstraint, match="radius"):
        _solver("kkt", emap, [em.ViaPoint([0.0, 0.0], node=3, radius=1.0)])


def test_inputs_untouched(qp):
    v, c, emap, centre = qp
    v0, c0, y0 = v.copy(), c.copy(), centre.copy()
    _solver("active-set", emap, [em.Box([-35.0, -5.0], [0.0, 22.0])]).solve(v, c, centre)
    for a, b in ((v, v0), (c, c0), (centre, y0)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("solver", ["kkt", "active-set"])
def test_hard_fit_meets_pins_exactly_and_energy_decreases(solver):
    X = wavy_curve(400, 2, seed=5)
    cons = [em.ViaPoint([0.0, 2.0], node=0), em.ViaPoint([5.0, 2.5], phase=0.5), em.ViaPoint([10.0, 0.0], node=-1)]
    if solver == "active-set":
        cons.append(em.Box([-1.0, -2.0], [11.0, 3.0]))
    rep = em.fit(X, n_nodes=50, constraints=cons, solver=solver)
    assert rep.converged
    assert rep.max_constraint_error == 0.0
    assert rep.max_constraint_violation <= 1e-12 * 10
    assert np.all(np.diff(rep.energies) <= 1e-12 * rep.energies[0])
    # the final nodes solve the M-step of their own assignment: compare with a fresh exact M-step
    from elmap_cvx.core.model import cluster_sums

    b = rep.weights.sum()
    V, C = cluster_sums(rep.data, rep.weights, rep.assignment, rep.n_nodes)
    again = get(solver)(MStepProblem(rep.elastic_map.stiffness_band(), 2, rep.hard_constraints)).solve(
        V / b, C / b, rep.nodes
    )
    np.testing.assert_allclose(again, rep.nodes, atol=1e-10)


def test_kkt_and_active_set_agree_on_equality_only_fits():
    X = wavy_curve(300, 3, seed=2)
    cons = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[150] + 0.5, node=20), em.ViaPoint(X[-1], node=-1)]
    a = em.fit(X, n_nodes=40, constraints=cons, solver="kkt")
    b = em.fit(X, n_nodes=40, constraints=cons, solver="active-set")
    np.testing.assert_allclose(a.nodes, b.nodes, atol=1e-10)
    assert a.iterations == b.iterations
