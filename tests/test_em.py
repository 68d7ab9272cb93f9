"""The EM fit against a literal Algorithm 1, its optimality conditions, invariances and bad input."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.core.model import energy_gradient
from elmap_cvx.core.reference import algorithm1

from conftest import wavy_curve


def _scale(X):
    return float(np.ptp(X, axis=0).max())


@pytest.mark.parametrize(
    "d, N, weights, init",
    [
        (2, 30, "curvature", "distance"),
        (3, 25, "uniform", "naive"),
        (1, 10, "uniform", "distance"),
        (2, 60, "jerk-published", "douglas-peucker"),
    ],
)
def test_matches_literal_algorithm1(d, N, weights, init):
    X = wavy_curve(400, d, seed=d)
    rep = em.fit(X, n_nodes=N, lam=0.01, mu=0.001, init=init, weights=weights)
    Y, a, iters = algorithm1(rep.data, rep.weights, rep.initial_nodes, 0.01, 0.001)
    assert rep.converged and rep.stop_reason == "assignment"
    assert rep.iterations == iters
    np.testing.assert_array_equal(rep.assignment, a)
    assert np.abs(rep.nodes - Y).max() <= 1e-9 * _scale(X)


def test_matches_literal_algorithm1_with_several_demos_and_soft_constraints():
    demos = [wavy_curve(200, 2, seed=s) for s in range(3)]
    cons = [
        em.ViaPoint(demos[0][0], node=0, soft=True),
        em.ViaPoint([5.0, 1.0], phase=0.5, soft=True),
        em.ViaPoint(demos[0][-1], node=-1, soft=True),
    ]
    rep = em.fit(demos, n_nodes=40, lam=0.05, mu=0.01, constraints=cons)
    Y, a, iters = algorithm1(rep.data, rep.weights, rep.initial_nodes, 0.05, 0.01)
    assert rep.iterations == iters
    assert np.abs(rep.nodes - Y).max() <= 1e-9 * _scale(rep.data)


def test_energy_never_increases_and_gradient_vanishes(curve2d):
    rep = em.fit(curve2d, n_nodes=50, lam=0.01, mu=0.001, init="naive")
    assert rep.iterations > 2
    steps = np.diff(rep.energies)
    assert np.all(steps <= 1e-12 * rep.energies[0]), steps.max()
    assert rep.energies[-1] == pytest.approx(rep.energy.total, rel=1e-12)
    g = energy_gradient(rep.elastic_map, rep.nodes, rep.data, rep.weights, rep.assignment)
    assert np.abs(g).max() < 1e-12 * _scale(curve2d)


def test_translation_and_scaling_move_the_result(curve2d):
    base = em.fit(curve2d, n_nodes=40)
    shift = np.array([123.0, -45.5])
    moved = em.fit(curve2d + shift, n_nodes=40)
    np.testing.assert_allclose(moved.nodes, base.nodes + shift, atol=1e-9 * 150)
    scaled = em.fit(3.5 * curve2d, n_nodes=40)
    np.testing.assert_allclose(scaled.nodes, 3.5 * base.nodes, atol=1e-9 * 40)
    assert scaled.iterations == base.iterations == moved.iterations


def test_one_demo_equals_that_demo_twice_with_half_weights(curve2d):
    from elmap_cvx.core.weights import curvature

    w = curvature(curve2d)
    once = em.fit(curve2d, n_nodes=40, weights=w)
    twice = em.fit([curve2d, curve2d], n_nodes=40, weights=np.repeat(w / 2, 2), init=once.initial_nodes)
    np.testing.assert_array_equal(twice.data[::2], curve2d)
    np.testing.assert_allclose(twice.nodes, once.nodes, atol=1e-10)
    assert twice.iterations == once.iterations


def test_empty_clusters_do_not_break_the_solve(curve2d):
    Y0 = np.vstack([curve2d[::10][:20], np.full((20, 2), 1e3)])  # half the nodes far from all data
    rep = em.fit(curve2d, n_nodes=40, init=Y0, lam=0.01, mu=0.001)
    assert np.isfinite(rep.nodes).all()
    assert np.all(np.diff(rep.energies) <= 1e-12 * rep.energies[0])
    # lambda = mu = 0: nodes of empty clusters stay where they are, the others go to their centres
    rep0 = em.fit(curve2d, n_nodes=40, init=Y0, lam=0.0, mu=0.0, max_iter=1)
    np.testing.assert_array_equal(rep0.nodes[20:], Y0[20:])


def test_movement_rule_and_max_iter(curve2d):
    exact = em.fit(curve2d, n_nodes=40, init="douglas-peucker")
    first_step = np.sqrt(
        np.sum(
            (exact.initial_nodes - em.fit(curve2d, n_nodes=40, init="douglas-peucker", max_iter=1).nodes) ** 2, axis=1
        )
    ).max()
    loose = em.fit(curve2d, n_nodes=40, init="douglas-peucker", stop="movement", tol=1.01 * first_step)
    assert loose.converged and loose.stop_reason == "movement" and loose.iterations == 1
    strict = em.fit(curve2d, n_nodes=40, init="douglas-peucker", stop="movement", tol=0.0)
    assert strict.iterations == exact.iterations
    np.testing.assert_array_equal(strict.nodes, exact.nodes)
    short = em.fit(curve2d, n_nodes=40, init="naive", max_iter=1)
    assert short.iterations == 1 and not short.converged and short.stop_reason == "max_iter"
    assert set(short.timings) >= {"setup", "e_step", "m_step", "total"}


def test_soft_constraints_follow_the_published_rule(curve2d):
    cons = [em.ViaPoint([0.0, 0.0], node=0, soft=True), em.ViaPoint([10.0, 0.5], node=-1, soft=True)]
    rep = em.fit(curve2d, n_nodes=50, lam=1e-5, mu=1e-5, constraints=cons)
    M, d = curve2d.shape
    np.testing.assert_array_equal(rep.weights[-2:], [(M + 1) * d, (M + 2) * d])
    np.testing.assert_array_equal(rep.data[-2:], [[0, 0], [10, 0.5]])
    assert rep.constraint_residuals.shape == (2,)
    assert rep.max_constraint_error < 1e-2
    user = em.fit(curve2d, n_nodes=50, constraints=[em.ViaPoint([0.0, 0.0], node=0, soft=True, weight=7.0)])
    assert user.weights[-1] == 7.0


def test_hard_constraints_need_a_constrained_solver(curve2d):
    with pytest.raises(ValueError, match="cannot enforce"):
        em.fit(curve2d, n_nodes=20, constraints=[em.ViaPoint([0.0, 0.0], node=0)], solver="closed-form")


def test_the_default_solver_picks_one_that_enforces_the_constraints(curve2d):
    """solver="auto" (the default): closed-form without hard constraints, kkt for pins, active-set for
    boxes and axis-aligned half-spaces, a general QP for oblique half-spaces, a conic one for balls."""
    lo, hi = curve2d.min(0), curve2d.max(0)
    pin = em.ViaPoint(curve2d[0], node=0)
    cases = [
        ((), "closed-form"),
        ((pin,), "kkt"),
        ((pin, em.Box(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))), "active-set"),
        ((em.HalfSpace([0.0, 1.0], hi[1] - 0.5),), "active-set"),
        ((em.HalfSpace([1.0, 1.0], hi.sum() - 1.0),), "osqp"),
        ((em.ViaPoint(curve2d[0], node=0, radius=0.1),), "cvxpy:CLARABEL"),
    ]
    for cons, name in cases:
        rep = em.fit(curve2d, n_nodes=20, constraints=list(cons))
        assert rep.solver == name, cons
        assert rep.max_constraint_violation <= 1e-9 * np.abs(curve2d).max()


def test_inputs_are_not_modified(curve2d):
    X = curve2d.copy()
    Y0 = X[::15][:20].copy()
    w = np.ones(len(X))
    em.fit(X, n_nodes=20, init=Y0, weights=w)
    np.testing.assert_array_equal(X, curve2d)
    np.testing.assert_array_equal(Y0, curve2d[::15][:20])
    np.testing.assert_array_equal(w, np.ones(len(X)))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_nodes": 1}, "n_nodes"),
        ({"n_nodes": 10_000}, "n_nodes"),
        ({"n_nodes": "ten"}, "n_nodes"),
        ({"lam": -0.1}, "lam"),
        ({"mu": -1.0}, "mu"),
        ({"lam": "0.1"}, "lam"),
        ({"init": "random"}, "init|random"),
        ({"weights": "speed"}, "weights|speed"),
        ({"weights": -np.ones(300)}, "negative"),
        ({"weights": np.ones(7)}, "weights|length|shape"),
        ({"stop": "never"}, "stop"),
        ({"max_iter": 0}, "max_iter"),
        ({"tol": -1.0}, "tol"),
        ({"solver": "magic"}, "magic"),
        ({"init": np.zeros((20, 3))}, "init|shape|dimension"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_them(curve2d, kwargs, match):
    args = {"n_nodes": 20, **kwargs}
    with pytest.raises(ValueError, match=match):
        em.fit(curve2d, **args)


def test_bad_demonstrations():
    X = wavy_curve(100)
    bad = X.copy()
    bad[40, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        em.fit(bad, n_nodes=10)
    with pytest.raises(ValueError, match="dimension"):
        em.fit([X, wavy_curve(100, 3)], n_nodes=10)
    with pytest.raises(ValueError, match="at least 3"):
        em.fit(X[:2], n_nodes=2)
    with pytest.raises(ValueError, match="shape"):
        em.fit(np.zeros((4, 5, 6, 7)), n_nodes=2)
    with pytest.raises(ValueError, match="dimension"):
        em.fit(X, n_nodes=10, constraints=[em.ViaPoint([1.0, 2.0, 3.0], node=0, soft=True)])
    with pytest.raises(ValueError, match="out of range"):
        em.fit(X, n_nodes=10, constraints=[em.ViaPoint([1.0, 2.0], node=10, soft=True)])


def test_all_26_lasa_shapes_converge_with_the_paper_settings():
    for shape in em.datasets.lasa_shapes():
        X = em.datasets.lasa(shape)[0]
        for lam, mu in [(0.01, 0.001), (0.1, 0.01)]:
            rep = em.fit(X, n_nodes=100, lam=lam, mu=mu, init="distance", weights="curvature")
            assert rep.converged and rep.stop_reason == "assignment", (shape, lam, rep.stop_reason)
            assert np.all(np.diff(rep.energies) <= 1e-12 * rep.energies[0]), shape


def test_repr_is_one_short_line(curve2d):
    rep = em.fit(curve2d, n_nodes=20)
    text = repr(rep)
    assert text.startswith("Reproduction(n_nodes=20, dim=2") and "\n" not in text and len(text) < 200
    assert f"iterations={rep.iterations}" in text and "stop_reason='assignment'" in text
