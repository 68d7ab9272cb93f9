"""Tests written for the mutants of elmap_cvx/solvers/active_set.py that survived the mutmut run
(issue 18, tests/MUTANTS.md): the bounded-least-squares fallback against a brute-force enumeration of
active sets, the multipliers it reports, the guess counter, and the minimiser nearest to the previous
nodes when the energy does not see some nodes (lambda = mu = 0, empty clusters)."""

import itertools

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints
from elmap_cvx.core.model import ElasticMap, band_to_dense
from elmap_cvx.solvers import MStepProblem, SolverError, active_set, get


def _box_qp_by_enumeration(A: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """argmin y^T A y - 2 f^T y on lo <= y <= hi (A positive definite): try every assignment of each
    coordinate to {free, lower, upper} and keep the feasible one with the lowest objective."""
    n = len(f)
    best, best_val = None, np.inf
    for pattern in itertools.product((0, 1, 2), repeat=n):
        pattern = np.array(pattern)
        y = np.where(pattern == 1, lo, np.where(pattern == 2, hi, 0.0))
        free = pattern == 0
        if free.any():
            rhs = f[free] - A[np.ix_(free, ~free)] @ y[~free]
            y[free] = np.linalg.solve(A[np.ix_(free, free)], rhs)
        if np.all(y >= lo - 1e-12) and np.all(y <= hi + 1e-12):
            val = y @ A @ y - 2 * f @ y
            if val < best_val - 1e-15:
                best, best_val = y, val
    return best


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_bounded_least_squares_by_enumeration(n):
    rng = np.random.default_rng(n)
    emap = ElasticMap.create(n + 1, lam=0.5, mu=0.2)  # one more node, held, so the free block is n
    ab = emap.stiffness_band()
    ab[2] += rng.uniform(0.5, 1.5, n + 1)
    f = rng.normal(0.0, 2.0, n + 1)
    f[: (n + 1) // 2] *= 0.05  # some coordinates free, some at a bound
    lo, hi = np.full(n + 1, -0.5), np.full(n + 1, 0.7)
    held = np.zeros(n + 1, dtype=bool)
    held[-1] = True
    lo[-1] = hi[-1] = 0.1
    y = active_set.ActiveSet._bounded_least_squares(ab, f, lo, hi, held)
    A = band_to_dense(ab)
    free = ~held
    expected = _box_qp_by_enumeration(A[np.ix_(free, free)], f[free] - A[free, -1] * 0.1, lo[free], hi[free])
    np.testing.assert_allclose(y[free], expected, atol=1e-12)
    assert y[-1] == 0.1
    assert np.any((expected > -0.5 + 1e-9) & (expected < 0.7 - 1e-9))


def test_bounded_least_squares_of_a_singular_matrix_says_so():
    ab = np.zeros((3, 3))
    with pytest.raises(SolverError, match="solver 'active-set': singular M-step matrix"):
        active_set.ActiveSet._bounded_least_squares(
            ab, np.ones(3), np.full(3, -1.0), np.ones(3), np.zeros(3, dtype=bool)
        )


def _box_problem(N=12, d=2, seed=0, settings=None, bound=1.0):
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.5, 1.5, N) / N
    centres = np.column_stack([np.linspace(-2.0, 2.0, N), 2.0 * np.sin(np.linspace(0.0, 3.0, N))])[:, :d]
    c = v[:, None] * centres
    emap = ElasticMap.create(N, 0.01, 0.001)
    cons = [em.Box(np.full(d, -bound), np.full(d, bound))]
    problem = MStepProblem(emap.stiffness_band(), d, compile_constraints(cons, N, d), settings or {})
    return problem, v, c, emap, centres


@pytest.mark.parametrize("compiled", [False, True])
def test_fallback_after_max_guesses_is_exact_and_reports_its_multipliers(compiled, monkeypatch):
    if compiled and active_set.numba is None:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(active_set, "COMPILED", compiled)
    problem, v, c, emap, centres = _box_problem(settings={"max_active_set_iter": 1}, bound=1.5)
    solver = get("active-set")(problem)
    Y = solver.solve(v, c, centres)
    A = band_to_dense(emap.stiffness_band()) + np.diag(v)
    # KKT: lambda = c - A Y is 0 on free nodes, >= 0 at the upper and <= 0 at the lower bound
    lam = c - A @ Y
    at_lo, at_hi = np.isclose(Y, -1.5, atol=1e-10), np.isclose(Y, 1.5, atol=1e-10)
    assert at_lo.any() and at_hi.any()
    free = ~(at_lo | at_hi)
    np.testing.assert_allclose(lam[free], 0.0, atol=1e-12)
    assert np.all(lam[at_hi] >= -1e-12) and np.all(lam[at_lo] <= 1e-12)
    np.testing.assert_allclose(solver.multipliers[~free], lam[~free], atol=1e-12)
    np.testing.assert_array_equal(solver.multipliers[free], 0.0)


def test_fallback_solution_small_enough_for_enumeration(monkeypatch):
    monkeypatch.setattr(active_set, "COMPILED", False)
    problem, v, c, emap, centres = _box_problem(N=7, d=2, seed=3, settings={"max_active_set_iter": 1})
    Y = get("active-set")(problem).solve(v, c, centres)
    A = band_to_dense(emap.stiffness_band()) + np.diag(v)
    for k in range(2):
        np.testing.assert_allclose(
            Y[:, k], _box_qp_by_enumeration(A, c[:, k], np.full(7, -1.0), np.ones(7)), atol=1e-12
        )


def test_guesses_are_counted_alike_by_both_loops_and_add_up(monkeypatch):
    counts = {}
    for compiled in [False, True] if active_set.numba is not None else [False]:
        monkeypatch.setattr(active_set, "COMPILED", compiled)
        problem, v, c, emap, centres = _box_problem()
        solver = get("active-set")(problem)
        Y = solver.solve(v, c, centres)
        first = solver.guesses
        solver.solve(v, c, Y)
        counts[compiled] = (first, solver.guesses)
        assert first >= Y.shape[1] and solver.guesses > first  # a guess per coordinate at least; cumulative
    assert len(set(counts.values())) == 1, counts


def test_nodes_the_energy_does_not_see_stay_where_they_were(monkeypatch):
    # lambda = mu = 0: A = diag(v), singular where a cluster is empty; those nodes keep the previous
    # position (the minimiser nearest to it), the others go to their cluster means (inside the box)
    monkeypatch.setattr(active_set, "COMPILED", False)
    N, d = 6, 2
    v = np.array([0.2, 0.0, 0.3, 0.0, 0.0, 0.5])
    means = np.array([[0.1, 0.2], [0, 0], [0.3, -0.1], [0, 0], [0, 0], [-0.4, 0.5]])
    c = v[:, None] * means
    previous = np.array([[9.0, 9.0], [0.5, -0.5], [9.0, 9.0], [-0.25, 0.75], [0.125, 0.0], [9.0, 9.0]])
    cons = [em.Box([-1.0, -1.0], [1.0, 1.0]), em.ViaPoint([0.1, 0.2], node=0)]
    problem = MStepProblem(ElasticMap.create(N, 0.0, 0.0).stiffness_band(), d, compile_constraints(cons, N, d), {})
    Y = get("active-set")(problem).solve(v, c, previous)
    empty = v == 0
    np.testing.assert_allclose(Y[empty], previous[empty], atol=1e-12)
    np.testing.assert_allclose(Y[~empty], means[~empty], atol=1e-12)


def _unchecked(N=5, d=2, pins=None, lower=None, upper=None, halfspaces=None):
    """A ConstraintSet built by hand, without compile_constraints' cheap checks: the solver must still
    refuse an infeasible one."""
    from elmap_cvx.constraints import ConstraintSet

    return ConstraintSet(N, d, pins=pins or {}, lower=lower, upper=upper, halfspaces=halfspaces or [])


def _active_set_of(cs, N=5):
    return get("active-set")(MStepProblem(ElasticMap.create(N).stiffness_band(), cs.dim, cs, {}))


def test_the_solver_refuses_pins_outside_its_bounds():
    lower, upper = np.full((5, 2), -1.0), np.full((5, 2), 1.0)
    on_faces = {1: np.array([-1.0, 1.0]), 3: np.array([1.0, -1.0])}
    solver = _active_set_of(_unchecked(pins=on_faces, lower=lower, upper=upper))  # pins on the faces: fine
    assert solver.guesses == 0
    np.testing.assert_array_equal(solver.multipliers, np.zeros((5, 2)))
    for pos in ([0.0, 1.0 + 1e-6], [-1.0 - 1e-6, 0.0], [0.0, 1.5]):
        pins = {1: np.array([0.0, 0.0]), 3: np.array(pos)}
        cs = _unchecked(pins=pins, lower=lower, upper=upper)
        cs.objects = ("box", "pins")
        with pytest.raises(em.InfeasibleConstraints) as info:
            _active_set_of(cs)
        assert str(info.value) == "via-point on node 3 violates a bound or half-space: 'box', 'pins'"


def test_the_solver_refuses_a_half_space_that_misses_the_box():
    pin = em.ViaPoint([0.5, 0.5], node=1)  # a flat coordinate before node 3
    box = em.Box([-1.0, 0.0], [1.0, 1.0], nodes=[3])
    half = em.HalfSpace([0.0, 2.0], -1.0, nodes=[3])  # y <= -0.5 on node 3, box y >= 0
    cs = compile_constraints([pin, box, half], 5, 2)  # the cheap check does not see it
    with pytest.raises(em.InfeasibleConstraints) as info:
        _active_set_of(cs)
    assert str(info.value) == f"the bounds and half-spaces on node 3 do not intersect: {pin!r}, {box!r}, {half!r}"
    flat = compile_constraints([em.Box([-1.0, 0.25], [1.0, 0.25]), em.ViaPoint([0.0, 0.25], node=2)], 5, 2)
    solver = _active_set_of(flat)  # a flat box is not empty
    rng = np.random.default_rng(0)
    v = rng.uniform(0.5, 1.0, 5)
    Y = solver.solve(v, v[:, None] * rng.normal(size=(5, 2)), np.zeros((5, 2)))
    np.testing.assert_array_equal(Y[:, 1], 0.25)


@pytest.mark.skipif(active_set.numba is None, reason="numba is not installed")
def test_both_loops_agree_with_held_nodes_between_free_ones(monkeypatch):
    # pins on nodes 3, 6 and 7: free nodes 2 and 4 (one held node between) and 5 and 8 (two between),
    # the gaps where the compiled banded Cholesky must drop the couplings A[i, i-3]
    N, d = 12, 2
    rng = np.random.default_rng(7)
    v = rng.uniform(0.5, 1.5, N) / N
    centres = np.column_stack([np.linspace(-2.0, 2.0, N), np.sin(np.linspace(0.0, 3.0, N))])
    cons = [em.Box([-1.5, -0.8], [1.5, 0.8])] + [em.ViaPoint(centres[k] * [0.5, 0.5], node=k) for k in (3, 6, 7)]
    emap = ElasticMap.create(N, 0.05, 0.02)
    out = {}
    for compiled in (False, True):
        monkeypatch.setattr(active_set, "COMPILED", compiled)
        solver = get("active-set")(MStepProblem(emap.stiffness_band(), d, compile_constraints(cons, N, d), {}))
        Y = solver.solve(v, v[:, None] * centres, centres)
        Y2 = solver.solve(v, v[:, None] * centres, Y)
        out[compiled] = (Y, Y2, solver.guesses, solver.multipliers)
    np.testing.assert_allclose(out[True][0], out[False][0], atol=1e-12)
    np.testing.assert_allclose(out[True][1], out[False][1], atol=1e-12)
    assert out[True][2] == out[False][2]
    np.testing.assert_allclose(out[True][3], out[False][3], atol=1e-12)
    A = band_to_dense(emap.stiffness_band()) + np.diag(v)
    lam = v[:, None] * centres - A @ out[False][0]
    free = (np.abs(out[False][0]) < np.array([1.5, 0.8]) - 1e-9).all(axis=1) & ~np.isin(np.arange(N), [3, 6, 7])
    np.testing.assert_allclose(lam[free], 0.0, atol=1e-12)
