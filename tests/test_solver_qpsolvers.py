"""The M-step as a QP (qp_form) and the qpsolvers / direct OSQP / direct PIQP backends."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import elmap_cvx as em
from elmap_cvx import solvers
from elmap_cvx.constraints import Box, HalfSpace, InfeasibleConstraints, Tube, ViaPoint, compile_constraints
from elmap_cvx.core.model import ElasticMap, band_matvec, band_to_dense, cluster_sums
from elmap_cvx.solvers import native_qp
from elmap_cvx.solvers import qpsolvers_backend as qpb
from elmap_cvx.solvers.base import MStepProblem, SolverError, UnsupportedConstraint
from elmap_cvx.solvers.closed_form import ClosedForm
from elmap_cvx.solvers.qp_form import QPForm

from conftest import wavy_curve

# every registered backend of the two modules, and the direct ones even when missing (then skipped with
# their install hint); qpsolvers solvers that are not installed are not registered
REGISTERED = {**qpb.SOLVERS, **native_qp.SOLVERS}
MISSING = {**qpb.MISSING, **native_qp.MISSING}
BACKENDS = sorted(set(REGISTERED) | {"osqp", "piqp"})
N_NODES = 40


def _get(name):
    if name not in REGISTERED:
        pytest.skip(f"{name} not installed ({MISSING.get(name)})")
    return solvers.get(name)


def _mstep_data(N=N_NODES, T=300, seed=0):
    """Shares v (sum 1), centres c = v * cluster mean, nodes Y0 of a noisy sine in 2-D, and K."""
    G = wavy_curve(T, 2, seed=seed)
    Y0 = G[np.linspace(0, T - 1, N).round().astype(int)]
    a = np.argmin(((G[:, None, :] - Y0[None]) ** 2).sum(-1), axis=1)
    V, C = cluster_sums(G, np.ones(T), a, N)
    band = ElasticMap.create(N, lam=0.01, mu=0.001).stiffness_band()
    return V / T, C / T, Y0, band


def _problem(band, constraints, d=2, options=None):
    N = band.shape[1]
    return MStepProblem(band, d, compile_constraints(constraints, N, d), dict(options or {}))


def _unconstrained(band, v, c):
    return ClosedForm(_problem(band, [])).solve(v, c, np.zeros_like(c))


def _gradient(band, v, c, Y):
    """d/dY of tr(Y^T (diag(v) + K) Y) - 2 tr(c^T Y)."""
    return 2.0 * (band_matvec(band, Y) + v[:, None] * Y - c)


def _energy(band, v, c, Y):
    return float(np.sum(Y * (band_matvec(band, Y) + v[:, None] * Y)) - 2.0 * np.sum(c * Y))


# ------------------------------------------------------------------------------------------------
# qp_form


@pytest.mark.parametrize("scale", [1.0, 37.5])
def test_qp_form_reproduces_the_m_step_objective(scale):
    v, c, _, band = _mstep_data()
    form = QPForm(_problem(band, []), scale)
    rng = np.random.default_rng(1)
    for _ in range(5):
        Y = rng.normal(scale=5.0, size=c.shape)
        x = Y.reshape(-1)
        want = scale * _energy(band, v, c, Y)
        P, q = form.cost(v, c)
        Pd, qd = form.cost_dense(v, c)
        Pu, qu = form.cost(v, c, upper=True)
        assert 0.5 * x @ (P @ x) + q @ x == pytest.approx(want, rel=1e-12)
        assert 0.5 * x @ (Pd @ x) + qd @ x == pytest.approx(want, rel=1e-12)
        # the upper triangle is what OSQP and PIQP read: it must be exactly triu of the full P
        np.testing.assert_array_equal(Pu.toarray(), np.triu(P.toarray()))
        assert form.objective(x, v, c) == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(
        P.toarray(), 2 * scale * np.kron(band_to_dense(band) + np.diag(v), np.eye(2)), rtol=0, atol=1e-15 * scale
    )


def test_qp_form_only_the_diagonal_changes_between_iterations():
    v, c, _, band = _mstep_data()
    form = QPForm(_problem(band, []))
    P1, _ = form.cost(v, c)
    P2, _ = form.cost(2 * v + 0.01, c)
    assert isinstance(P1, sp.csc_matrix) and P1.has_sorted_indices
    np.testing.assert_array_equal(P1.indices, P2.indices)
    np.testing.assert_array_equal(P1.indptr, P2.indptr)
    changed = np.flatnonzero(P1.data != P2.data)
    np.testing.assert_array_equal(changed, np.sort(form.diag_positions()))
    # the template is not modified by cost()
    np.testing.assert_array_equal(form.P_template().toarray(), 2 * np.kron(band_to_dense(band), np.eye(2)))
    np.testing.assert_array_equal(form.P_values(v, upper=True), form.cost(v, c, upper=True)[0].data)


@given(
    N=st.integers(2, 12),
    d=st.integers(1, 3),
    lam=st.floats(0, 1),
    mu=st.floats(0, 1),
    scale=st.floats(0.01, 100),
    seed=st.integers(0, 10**6),
)
@settings(max_examples=40, deadline=None)
def test_qp_form_objective_property(N, d, lam, mu, scale, seed):
    rng = np.random.default_rng(seed)
    band = ElasticMap.create(N, lam=lam, mu=mu).stiffness_band()
    v = rng.dirichlet(np.ones(N))
    c = v[:, None] * rng.normal(size=(N, d))
    Y = rng.normal(size=(N, d))
    form = QPForm(MStepProblem(band, d, compile_constraints([], N, d)), scale)
    want = scale * _energy(band, v, c, Y)
    assert form.objective(Y.reshape(-1), v, c) == pytest.approx(want, rel=1e-10, abs=1e-12 * scale)


def test_qp_form_constraint_rows_express_the_constraints():
    N, d = 12, 3
    band = ElasticMap.create(N).stiffness_band()
    cons = [
        ViaPoint([1.0, 2.0, 3.0], node=0),
        ViaPoint([4.0, 5.0, 6.0], phase=1.0),
        Box([-10, -10, 0.0], [10, 10, np.inf], nodes=slice(2, 8)),
        HalfSpace([1.0, 1.0, 0.0], 4.0, nodes=[5, 6]),
    ]
    form = QPForm(_problem(band, cons, d=3))
    assert form.A.shape == (6, N * d) and form.G.shape == (2, N * d)
    Y = np.zeros((N, d))
    Y[0], Y[-1] = [1, 2, 3], [4, 5, 6]
    Y[5] = [1.0, 2.0, 1.0]

    def holds(Y, tol=1e-12):
        x = Y.reshape(-1)
        return (
            np.abs(form.A @ x - form.b).max() <= tol
            and (form.G @ x - form.h).max() <= tol
            and np.all(x >= form.lb - tol)
            and np.all(x <= form.ub + tol)
        )

    assert holds(Y)
    for node, k, value in [(0, 1, 2.5), (N - 1, 2, 0.0), (3, 2, -0.1), (4, 0, 10.5), (6, 0, 4.5), (5, 1, 3.5)]:
        bad = Y.copy()
        bad[node, k] = value
        assert not holds(bad), (node, k, value)
    # coordinates of nodes outside the box are free, and the free sides are infinite
    assert np.isinf(form.lb.reshape(N, d)[[0, 1, 8, 11]]).all()
    assert np.isinf(form.ub.reshape(N, d)[2:8, 2]).all()


def test_qp_form_absent_constraints_are_none_and_non_qp_kinds_are_refused():
    _, _, _, band = _mstep_data()
    form = QPForm(_problem(band, []))
    assert form.A is form.b is form.G is form.h is form.lb is form.ub is None
    assert not form.has_constraints and form.is_feasible()
    with pytest.raises(ValueError, match="balls"):
        QPForm(_problem(band, [ViaPoint([0.0, 0.0], node=3, radius=0.5)]))
    with pytest.raises(ValueError, match="scale"):
        QPForm(_problem(band, []), scale=0.0)


def test_qp_form_feasibility_check():
    _, _, _, band = _mstep_data()
    ok = QPForm(_problem(band, [HalfSpace([0.0, 1.0], 1.0), Box([-np.inf, 0.0], [np.inf, np.inf])]))
    bad = QPForm(_problem(band, [HalfSpace([0.0, 1.0], -1.0), Box([-np.inf, 0.0], [np.inf, np.inf])]))
    assert ok.is_feasible() is True and bad.is_feasible() is False


# ------------------------------------------------------------------------------------------------
# registry


def test_every_available_qpsolvers_solver_is_registered():
    qpsolvers = pytest.importorskip("qpsolvers")
    for s in qpsolvers.available_solvers:
        cls = solvers.get(f"qpsolvers:{s}")
        assert cls.name == f"qpsolvers:{s}" and cls.qp_solver == s
        assert cls.sparse == (s in qpsolvers.sparse_solvers)
        assert cls.supports == frozenset({"pins", "bounds", "halfspaces"})
    for name, hint in MISSING.items():
        with pytest.raises(solvers.SolverNotFound, match="pip install"):
            solvers.get(name)
        assert "pip install" in hint


def test_module_imports_without_qpsolvers(monkeypatch):
    path = Path(qpb.__file__)
    spec = importlib.util.spec_from_file_location("elmap_cvx.solvers._qpsolvers_backend_copy", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "qpsolvers", None)  # import qpsolvers -> ImportError
    spec.loader.exec_module(module)
    assert not [n for n in module.SOLVERS if n.startswith("qpsolvers:")]
    assert module.MISSING["qpsolvers:piqp"].startswith("pip install qpsolvers")
    assert module.MISSING["qpsolvers:osqp"].startswith("pip install qpsolvers")


# ------------------------------------------------------------------------------------------------
# every backend on the M-step


@pytest.mark.parametrize("name", BACKENDS)
def test_unconstrained_equals_closed_form(name):
    v, c, Y0, band = _mstep_data()
    Y = _get(name)(_problem(band, [])).solve(v, c, Y0)
    ref = _unconstrained(band, v, c)
    assert np.abs(Y - ref).max() <= 1e-6 * np.abs(ref).max()


@pytest.mark.parametrize("name", BACKENDS)
def test_pins_match_a_dense_kkt_solve(name):
    v, c, Y0, band = _mstep_data()
    N = band.shape[1]
    pins = {0: np.array([0.3, 1.0]), N // 2: np.array([5.0, -2.5]), N - 1: np.array([10.2, 2.0])}
    cons = [ViaPoint(p, node=k) for k, p in pins.items()]
    Y = _get(name)(_problem(band, cons)).solve(v, c, Y0)
    # reference: (diag(v) + K) restricted to the free nodes, pinned ones moved to the right-hand side
    H = band_to_dense(band) + np.diag(v)
    fixed = np.array(sorted(pins))
    free = np.setdiff1d(np.arange(N), fixed)
    Yp = np.array([pins[k] for k in fixed])
    ref = np.zeros_like(c)
    ref[fixed] = Yp
    ref[free] = np.linalg.solve(H[np.ix_(free, free)], c[free] - H[np.ix_(free, fixed)] @ Yp)
    assert np.abs(Y - ref).max() <= 1e-6 * np.abs(ref).max()
    assert np.abs(Y[fixed] - Yp).max() <= 1e-7


@pytest.mark.parametrize("name", BACKENDS)
def test_box_through_the_unconstrained_solution_is_met_and_optimal(name):
    v, c, Y0, band = _mstep_data()
    free_sol = _unconstrained(band, v, c)
    top = np.sort(free_sol[:, 1])[::-1]
    ub_y, lb_x = 0.5 * (top[7] + top[8]), 1.0  # cuts the 8 highest nodes and the first few
    mid = band.shape[1] // 2
    cons = [Box([lb_x, -np.inf], [np.inf, ub_y]), ViaPoint([5.0, 0.0], node=mid)]
    pr = _problem(band, cons)
    Y = _get(name)(pr).solve(v, c, Y0)
    tol = 1e-7
    assert Y[:, 1].max() <= ub_y + tol and Y[:, 0].min() >= lb_x - tol
    assert pr.constraints.violation(Y) <= tol
    # KKT: the gradient vanishes on free coordinates; at an active upper bound it is <= 0 (the
    # objective would like to go up), at an active lower bound >= 0
    g = _gradient(band, v, c, Y)
    gtol = 1e-6 * np.abs(2 * c).max()
    pinned = np.zeros_like(Y, dtype=bool)
    pinned[mid] = True
    at_upper = np.zeros_like(pinned)
    at_upper[:, 1] = Y[:, 1] >= ub_y - 1e-6
    at_lower = np.zeros_like(pinned)
    at_lower[:, 0] = Y[:, 0] <= lb_x + 1e-6
    assert at_upper.sum() >= 4 and at_lower.sum() >= 1  # the box really cuts
    free = ~(pinned | at_upper | at_lower)
    assert np.abs(g[free]).max() <= gtol
    assert g[at_upper].max() <= gtol
    assert g[at_lower].min() >= -gtol


@pytest.mark.parametrize("name", BACKENDS)
def test_halfspace_holds_and_is_optimal(name):
    v, c, Y0, band = _mstep_data()
    normal, offset = np.array([1.0, 2.0]), 2.0  # cuts through the wave
    free_sol = _unconstrained(band, v, c)
    assert (free_sol @ normal > offset).sum() >= 5
    Y = _get(name)(_problem(band, [HalfSpace(normal, offset)])).solve(v, c, Y0)
    slack = offset - Y @ normal
    assert slack.min() >= -1e-7
    # KKT per node: g_i + mu_i normal = 0 with mu_i >= 0, and mu_i = 0 where the constraint is slack
    g = _gradient(band, v, c, Y)
    mu = -(g @ normal) / (normal @ normal)
    gtol = 1e-6 * np.abs(2 * c).max()
    assert np.abs(g + mu[:, None] * normal).max() <= gtol
    assert mu.min() >= -gtol
    assert np.abs(mu[slack > 1e-6]).max() <= gtol
    assert (slack <= 1e-6).sum() >= 3


@pytest.mark.parametrize("name", BACKENDS)
def test_infeasible_constraints_raise_naming_the_solver(name):
    v, c, Y0, band = _mstep_data()
    # the cheap pre-checks in compile_constraints only compare via-points with the others
    cons = [HalfSpace([0.0, 1.0], -10.0), Box([-np.inf, 0.0], [np.inf, np.inf])]
    solver = _get(name)(_problem(band, cons))
    with pytest.raises(InfeasibleConstraints) as info:
        solver.solve(v, c, Y0)
    assert repr(name) in str(info.value)
    assert "HalfSpace" in str(info.value) and "Box" in str(info.value)


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize(
    "constraint", [ViaPoint([1.0, 1.0], node=3, radius=0.2), Tube(np.array([[0.0, 0.0], [10.0, 0.0]]), 4.0)]
)
def test_balls_and_tubes_are_unsupported(name, constraint):
    _, _, _, band = _mstep_data()
    cls = _get(name)
    with pytest.raises(UnsupportedConstraint, match=name):
        cls(_problem(band, [constraint]))


@pytest.mark.parametrize("name", BACKENDS)
def test_solve_leaves_inputs_alone_and_returns_its_own_array(name):
    v, c, Y0, band = _mstep_data()
    solver = _get(name)(_problem(band, [ViaPoint([0.0, 0.0], node=0), Box([-20, -2.0], [20, 2.0])]))
    args = [v.copy(), c.copy(), Y0.copy()]
    Y1 = solver.solve(*args)
    for a, b in zip(args, (v, c, Y0)):
        np.testing.assert_array_equal(a, b)
    first = Y1.copy()
    solver.solve(0.5 * v, 0.25 * c, Y1)  # a second solve must not overwrite the first result
    np.testing.assert_array_equal(Y1, first)


@pytest.mark.parametrize("name", BACKENDS)
def test_successive_solves_match_fresh_solvers(name):
    """The solvers that keep state between iterations (updates, warm starts) give what a fresh
    solver gives on each new (v, c)."""
    _, _, _, band = _mstep_data()
    cons = [ViaPoint([0.0, 1.0], node=0), Box([-np.inf, -2.0], [np.inf, 2.0]), HalfSpace([1.0, 1.0], 11.0)]
    pr = _problem(band, cons)
    cls = _get(name)
    kept = cls(pr)
    Y = None
    for seed in range(4):
        v, c, Y0, _ = _mstep_data(seed=seed)
        v = v * np.linspace(0.5, 1.5, v.size)  # the shares and centres really change
        c = c * np.linspace(0.5, 1.5, v.size)[:, None]
        Y = kept.solve(v, c, Y0 if Y is None else Y)
        fresh = cls(pr).solve(v, c, Y0)
        assert np.abs(Y - fresh).max() <= 1e-6 * np.abs(fresh).max()


@pytest.mark.parametrize("name", ["qpsolvers:piqp", "qpsolvers:quadprog", "piqp", "osqp"])
def test_objective_scale_does_not_change_the_minimiser(name):
    v, c, Y0, band = _mstep_data()
    cons = [ViaPoint([0.0, 1.0], node=0), Box([-np.inf, -2.0], [np.inf, 2.0])]
    cls = _get(name)
    Ys = [cls(_problem(band, cons, options={"objective_scale": s})).solve(v, c, Y0) for s in (1.0, "auto", 1e3)]
    assert np.abs(Ys[0] - Ys[1]).max() <= 1e-6 * np.abs(Ys[1]).max()
    assert np.abs(Ys[2] - Ys[1]).max() <= 1e-6 * np.abs(Ys[1]).max()
    with pytest.raises(ValueError, match="objective_scale"):
        cls(_problem(band, cons, options={"objective_scale": -1.0}))
    with pytest.raises(ValueError, match="not accepted"):
        cls(_problem(band, cons, options={"tolerance": 1e-3}))


@pytest.mark.parametrize("name", ["qpsolvers:osqp", "osqp"])
def test_osqp_settings_are_forwarded_and_failures_raise_solver_error(name):
    v, c, Y0, band = _mstep_data()
    cons = [ViaPoint([0.0, 1.0], node=0), Box([-np.inf, -2.0], [np.inf, 2.0])]
    solver = _get(name)(
        _problem(band, cons, options={"settings": {"max_iter": 1, "polishing": False}, "warm_start": False})
    )
    with pytest.raises(SolverError, match=name) as info:
        solver.solve(v, c, Y0)
    assert "maximum iterations" in str(info.value) or "MAX_ITER" in str(info.value)
    with pytest.raises(ValueError, match="settings"):
        _get(name)(_problem(band, cons, options={"settings": 3}))


def test_piqp_settings_are_checked_and_forwarded():
    v, c, Y0, band = _mstep_data()
    cls = _get("piqp")
    with pytest.raises(ValueError, match="eps_absolute"):
        cls(_problem(band, [], options={"settings": {"eps_absolute": 1e-3}}))
    with pytest.raises(SolverError, match="MAX_ITER"):
        cls(_problem(band, [Box([-1, -1], [1, 1])], options={"settings": {"max_iter": 1}})).solve(v, c, Y0)


# ------------------------------------------------------------------------------------------------
# whole fits


def _fit_constraints(X):
    # the wave has amplitude 3 and starts and ends at about +-2.5: the box cuts its four crests
    return [ViaPoint(X[0], node=0), ViaPoint(X[-1], node=-1), Box([-np.inf, -2.6], [np.inf, 2.6])]


@pytest.mark.parametrize("name", ["qpsolvers:osqp", "osqp", "piqp", "qpsolvers:clarabel"])
def test_constrained_fit_converges_and_meets_the_constraints(name):
    _get(name)
    X = wavy_curve(300, 2)
    cons = _fit_constraints(X)
    rep = em.fit(X, n_nodes=30, constraints=cons, solver=name)
    ref = (
        em.fit(X, n_nodes=30, constraints=cons, solver="qpsolvers:quadprog")
        if "qpsolvers:quadprog" in qpb.SOLVERS
        else rep
    )
    assert rep.converged
    assert rep.max_constraint_error <= 1e-6
    assert rep.max_constraint_violation <= 1e-7
    assert np.abs(rep.nodes[:, 1]).max() <= 2.6 + 1e-7
    assert (np.abs(rep.nodes[:, 1]) >= 2.6 - 1e-6).sum() >= 4  # the box acts
    # the initial map need not meet the box; after the first M-step EM never increases the energy
    assert np.all(np.diff(rep.energies[1:]) <= 1e-9 * rep.energies[1])
    assert np.abs(rep.nodes - ref.nodes).max() <= 1e-6 * np.ptp(X)


@pytest.mark.parametrize("name", ["qpsolvers:osqp", "osqp", "piqp"])
def test_unconstrained_fit_equals_closed_form(name):
    _get(name)
    X = wavy_curve(300, 2)
    rep = em.fit(X, n_nodes=30, solver=name)
    ref = em.fit(X, n_nodes=30, solver="closed-form")
    assert rep.converged and rep.iterations == ref.iterations
    np.testing.assert_array_equal(rep.assignment, ref.assignment)
    assert np.abs(rep.nodes - ref.nodes).max() <= 1e-6 * np.ptp(X)


# ------------------------------------------------------------------------------------------------
# three dimensions, options, output hygiene


@pytest.mark.parametrize("name", BACKENDS)
def test_table_in_3d_matches_an_independent_slsqp_solve(name):
    from scipy.optimize import minimize

    cls = _get(name)
    N, d = 12, 3
    rng = np.random.default_rng(3)
    band = ElasticMap.create(N, lam=0.05, mu=0.01).stiffness_band()
    v = rng.dirichlet(np.ones(N))
    s = np.linspace(0, 1, N)
    centres = np.column_stack([s, np.sin(2 * np.pi * s), 0.5 * np.cos(2 * np.pi * s)])
    c = v[:, None] * centres
    # a table at z = 0.2 the path must stay above, a wall x <= 0.8, the start pinned
    cons = [
        HalfSpace([0.0, 0.0, -1.0], -0.2),
        Box([-np.inf, -np.inf, -np.inf], [0.8, np.inf, np.inf]),
        ViaPoint([0.0, 0.0, 0.5], node=0),
    ]
    pr = _problem(band, cons, d=3)
    Y = cls(pr).solve(v, c, centres)
    form = QPForm(pr)
    P, q = form.cost(v, c)
    P, G, A = P.toarray(), form.G.toarray(), form.A.toarray()
    res = minimize(
        lambda x: 0.5 * x @ P @ x + q @ x,
        centres.reshape(-1),
        jac=lambda x: P @ x + q,
        method="SLSQP",
        bounds=list(zip(form.lb, form.ub)),
        constraints=[
            {"type": "ineq", "fun": lambda x: form.h - G @ x, "jac": lambda x: -G},
            {"type": "eq", "fun": lambda x: A @ x - form.b, "jac": lambda x: A},
        ],
        options={"ftol": 1e-15, "maxiter": 1000},
    )
    assert res.success
    ref = res.x.reshape(N, d)
    assert pr.constraints.violation(ref) <= 1e-9 and (ref[:, 2] <= 0.2 + 1e-9).sum() >= 2
    assert np.abs(Y - ref).max() <= 1e-6
    assert pr.constraints.violation(Y) <= 1e-7


@pytest.mark.parametrize("name", ["qpsolvers:clarabel", "piqp", "osqp", "qpsolvers:osqp"])
def test_recentring_is_a_change_of_variables(name):
    v, c, Y0, band = _mstep_data()
    cons = [ViaPoint([0.0, 1.0], node=0), Box([-np.inf, -2.0], [np.inf, 2.0]), HalfSpace([1.0, 1.0], 11.0)]
    cls = _get(name)
    on = cls(_problem(band, cons, options={"recentre": True}))
    off = cls(_problem(band, cons, options={"recentre": False}))
    assert on.recentre and not off.recentre
    Y_on, Y_off = on.solve(v, c, Y0), off.solve(v, c, Y0)
    assert np.abs(Y_on - Y_off).max() <= 1e-6 * np.abs(Y_off).max()
    with pytest.raises(ValueError, match="recentre"):
        cls(_problem(band, cons, options={"recentre": "yes"}))


@pytest.mark.parametrize("name", ["osqp", "qpsolvers:osqp", "qpsolvers:highs"])
def test_c_level_chatter_does_not_reach_stdout(name, capfd):
    v, c, Y0, band = _mstep_data()
    cls = _get(name)
    # a slack box: OSQP's polishing finds no active constraint, which it announces on stdout
    solver = cls(_problem(band, [Box([-100.0, -100.0], [100.0, 100.0])]))
    Y = solver.solve(v, c, Y0)
    assert np.abs(Y - _unconstrained(band, v, c)).max() <= 1e-6 * np.abs(Y).max()
    out, _ = capfd.readouterr()
    assert out == ""
