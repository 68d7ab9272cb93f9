"""Certified M-steps (issue 11): every backend returns a certified answer or a named error.

Each case that used to go wrong silently is here. References are independent of the code under test:
a dense primal active-set QP and a brute-force EM (tests/qp_reference.py), in data units.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elmap_cvx as em
from elmap_cvx import solvers
from elmap_cvx.constraints import InfeasibleConstraints, compile_constraints
from elmap_cvx.core.model import ElasticMap
from elmap_cvx.solvers.base import MStepProblem, SolverError, UnsupportedConstraint
from elmap_cvx.solvers.certificate import certify, objective
from elmap_cvx.solvers.certified import CertifiedMStep
from elmap_cvx.solvers.frame import Frame, frame_of, scaled_constraints

from qp_reference import reference_fit, reference_mstep

NAMED = (SolverError, InfeasibleConstraints)
INSTALLED = set(solvers.available())
QP_BACKENDS = sorted(
    n
    for n in INSTALLED
    if n in ("osqp", "piqp", "active-set")
    or n.startswith("qpsolvers:")
    or n in ("cvxpy:CLARABEL", "cvxpy:OSQP", "cvxpy:SCS", "cvxpy:PIQP", "cvxpy:PROXQP")
)


def need(name):
    if name not in INSTALLED:
        pytest.skip(f"{name} is not installed")


def sine(T=200, d=2, seed=0):
    """A noisy sine of T points in d dimensions (x along [0, 1], the sine in the second coordinate)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, T)
    X = np.zeros((T, d))
    X[:, 0] = s
    if d > 1:
        X[:, 1] = 0.3 * np.sin(2 * np.pi * s)
    for k in range(2, d):
        X[:, k] = 0.1 * np.cos((k + 1) * np.pi * s)
    return X + 1e-3 * rng.standard_normal(X.shape)


def reference(X, N, lam, mu, constraints):
    """The reference fit of X with uniform weights and the fit's own (feasible) start."""
    from elmap_cvx.core.initialisation import initial_nodes

    Y0 = initial_nodes("distance", X, N)
    Y0, ok = compile_constraints(constraints, N, X.shape[1]).make_feasible(Y0)
    assert ok
    return reference_fit(X, np.ones(len(X)), Y0, lam, mu, constraints)[0]


def scaled(constraints, s, t=0.0):
    """The constraints of data X mapped to s X + t."""
    out = []
    for c in constraints:
        if isinstance(c, em.ViaPoint):
            out.append(em.ViaPoint(s * c.position + t, node=c.node, phase=c.phase))
        elif isinstance(c, em.Box):
            out.append(em.Box(s * c.lower + t, s * c.upper + t, nodes=c.nodes))
        elif isinstance(c, em.HalfSpace):
            out.append(
                em.HalfSpace(c.normal, s * c.offset + float(np.dot(c.normal, np.broadcast_to(t, c.dim))), nodes=c.nodes)
            )
    return out


def extent(X):
    return float(np.max(X.max(0) - X.min(0)))


# --------------------------------------------------------------------------------------------------
# the cases of the issue


SINE = sine()
SINE_BOX = [em.Box([-np.inf, -0.2], [0.8, 0.2])]


@pytest.fixture(scope="module")
def sine_box_reference():
    return reference(SINE, 20, 0.01, 0.001, SINE_BOX)


@pytest.mark.parametrize(
    "name",
    ["piqp", "qpsolvers:piqp", "osqp", "qpsolvers:clarabel", "cvxpy:CLARABEL", "qpsolvers:quadprog", "active-set"],
)
@pytest.mark.parametrize("s", [1e-9, 1e-6, 1.0, 1e3, 1e9])
def test_fit_does_not_depend_on_the_data_scale(name, s, sine_box_reference):
    """piqp used to end 0.41 of the range away at s = 1e-6, outside the data at 1e-9, MAX_ITER at 1e3."""
    need(name)
    try:
        rep = em.fit(s * SINE, n_nodes=20, weights="uniform", constraints=scaled(SINE_BOX, s), solver=name)
    except NAMED:
        return
    assert rep.max_constraint_violation <= 1e-9 * s
    err = np.abs(rep.nodes / s - sine_box_reference).max()
    assert err <= 1e-6 * extent(SINE), err


@pytest.mark.parametrize(
    "name",
    [
        "piqp",
        "qpsolvers:piqp",
        "osqp",
        "qpsolvers:osqp",
        "qpsolvers:clarabel",
        "qpsolvers:quadprog",
        "cvxpy:CLARABEL",
        "cvxpy:SCS",
        "active-set",
    ],
)
def test_same_nodes_at_every_scale_and_translation(name):
    """Item 1 of the issue: one backend's fit at scales 1e-9 ... 1e9 and translated by 1e6 gives the same
    nodes as at scale 1, relative 1e-8 of the extent (measured: ~1e-16 scaled, ~2e-10 translated, where
    the data themselves keep only ~1e-10 of their extent)."""
    need(name)
    base = em.fit(SINE, n_nodes=20, weights="uniform", constraints=SINE_BOX, solver=name).nodes
    for s in (1e-9, 1e-3, 1e3, 1e9):
        rep = em.fit(s * SINE, n_nodes=20, weights="uniform", constraints=scaled(SINE_BOX, s), solver=name)
        assert np.abs(rep.nodes / s - base).max() <= 1e-8 * extent(SINE), s
    t = np.array([1e6, -1e6])
    rep = em.fit(SINE + t, n_nodes=20, weights="uniform", constraints=scaled(SINE_BOX, 1.0, t), solver=name)
    assert np.abs(rep.nodes - t - base).max() <= 1e-8 * extent(SINE)


@pytest.mark.parametrize("name", ["piqp", "osqp", "qpsolvers:clarabel", "active-set", "cvxpy:CLARABEL"])
def test_fit_does_not_depend_on_a_translation(name, sine_box_reference):
    need(name)
    t = np.array([1e6, -1e6])
    rep = em.fit(SINE + t, n_nodes=20, weights="uniform", constraints=scaled(SINE_BOX, 1.0, t), solver=name)
    err = np.abs(rep.nodes - t - sine_box_reference).max()
    assert err <= 1e-6 * extent(SINE), err


@pytest.mark.parametrize(
    "name",
    ["osqp", "qpsolvers:osqp", "qpsolvers:quadprog", "piqp", "qpsolvers:clarabel", "cvxpy:CLARABEL", "cvxpy:OSQP"],
)
def test_a_half_space_with_a_tiny_normal_holds(name):
    """HalfSpace([1e-9, 0], 5e-10) is x <= 0.5: OSQP used to violate it by 0.47, quadprog to fail."""
    need(name)
    cons = [em.HalfSpace([1e-9, 0.0], 5e-10)]
    ref = reference(SINE, 20, 0.01, 0.001, [em.HalfSpace([1.0, 0.0], 0.5)])
    try:
        rep = em.fit(SINE, n_nodes=20, weights="uniform", constraints=cons, solver=name)
    except NAMED:
        return
    assert rep.nodes[:, 0].max() <= 0.5 + 1e-9
    assert np.abs(rep.nodes - ref).max() <= 1e-6 * extent(SINE)


def _initial_mstep(X, N, lam, mu):
    """The first M-step of a fit of X (uniform weights, distance init): (v, c, band, Y0)."""
    from elmap_cvx.core.initialisation import initial_nodes

    T = len(X)
    Y0 = initial_nodes("distance", X, N)
    a = np.argmin(((X[:, None, :] - Y0[None]) ** 2).sum(-1), axis=1)
    v = np.bincount(a, minlength=N) / T
    c = np.stack([np.bincount(a, weights=X[:, k], minlength=N) for k in range(X.shape[1])], 1) / T
    return v, c, ElasticMap.create(N, lam, mu).stiffness_band(), Y0


@pytest.mark.parametrize("d", [1, 2])
def test_clarabel_with_one_axis_aligned_half_space_at_n100(d):
    """cvxpy:CLARABEL used to fail here at its default tolerances. Compared M-step by M-step: whole
    fits of 1000 points on 100 nodes follow different EM paths for answers that differ by 1e-12
    (near-ties in the E-step), which says nothing about the solver."""
    need("cvxpy:CLARABEL")
    X = sine(1000, d, seed=1)
    cons = [em.HalfSpace(np.eye(d)[0], 0.6)]
    v, c, band, Y0 = _initial_mstep(X, 100, 0.01, 0.001)
    problem = MStepProblem(band, d, compile_constraints(cons, 100, d))
    step = CertifiedMStep("cvxpy:CLARABEL", solvers.get("cvxpy:CLARABEL"), problem, frame_of(X))
    try:
        Y = step.solve(v, c, problem.constraints.make_feasible(Y0)[0])
    except NAMED:
        return
    assert problem.constraints.violation(Y) <= 1e-9
    ref = reference_mstep(v, c, 0.01, 0.001, cons, d)
    assert np.abs(Y - ref).max() <= 1e-6 * extent(X)
    rep = em.fit(X, n_nodes=100, weights="uniform", constraints=cons, solver="cvxpy:CLARABEL")
    assert rep.max_constraint_violation <= 1e-9


def _tube_mstep(d, N, T, seed=0):
    """One M-step with a tube around the demonstration: (v, c, band, constraints, Y0)."""
    X = sine(T, d, seed)
    Y0 = X[np.linspace(0, T - 1, N).round().astype(int)]
    a = np.argmin(((X[:, None, :] - Y0[None]) ** 2).sum(-1), axis=1)
    V = np.bincount(a, minlength=N) / T
    C = np.stack([np.bincount(a, weights=X[:, k], minlength=N) for k in range(d)], 1) / T
    band = ElasticMap.create(N, 0.5, 0.05).stiffness_band()  # stiff: the tube is active in places
    return V, C, band, [em.Tube(X, 0.01)], X


def _socp_reference(v, c, band_lam, band_mu, X, radius, N, d):
    """The tube M-step written directly in CVXPY and solved by SCS at 1e-12 (not the backend under test)."""
    cp = pytest.importorskip("cvxpy")
    Y = cp.Variable((N, d))
    D1 = np.diff(np.eye(N), axis=0)
    D2 = np.diff(np.eye(N), 2, axis=0)
    centres = em.Tube(X, radius).centres(N)
    f = (
        cp.sum(cp.multiply(v[:, None], cp.square(Y)))
        - 2 * cp.sum(cp.multiply(c, Y))
        + band_lam * cp.sum_squares(D1 @ Y)
        + band_mu * cp.sum_squares(D2 @ Y)
    )
    prob = cp.Problem(cp.Minimize(f), [cp.norm(Y - centres, 2, axis=1) <= radius])
    prob.solve(solver="SCS", eps_abs=1e-12, eps_rel=1e-12, max_iters=200_000)
    return Y.value


@pytest.mark.parametrize("d, N, T", [(6, 100, 600), (2, 1000, 3000)])
def test_clarabel_tubes_at_d6_and_n1000(d, N, T):
    """cvxpy:CLARABEL used to stop 'optimal_inaccurate' here."""
    need("cvxpy:CLARABEL")
    v, c, band, cons, X = _tube_mstep(d, N, T)
    problem = MStepProblem(band, d, compile_constraints(cons, N, d))
    step = CertifiedMStep("cvxpy:CLARABEL", solvers.get("cvxpy:CLARABEL"), problem, frame_of(X))
    try:
        Y = step.solve(v, c, X[np.linspace(0, T - 1, N).round().astype(int)])
    except NAMED:
        return
    assert problem.constraints.violation(Y) <= 1e-9 * extent(X)
    ref = _socp_reference(v, c, 0.5, 0.05, X, 0.01, N, d)
    assert np.abs(Y - ref).max() <= 1e-6 * extent(X)


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("name", ["qpsolvers:quadprog", "qpsolvers:clarabel", "piqp", "osqp", "active-set"])
def test_pins_on_the_faces_of_a_box(name, d):
    """quadprog used to fail ('status unknown') with pinned coordinates that keep their box bounds."""
    need(name)
    rng = np.random.default_rng(d)
    X = np.cumsum(rng.standard_normal((400, d)), axis=0)
    lo, hi = X.min(0), X.max(0)
    inset = 0.2 * (hi - lo)
    box = em.Box(lo + inset, hi - inset)
    cons = [
        box,
        em.ViaPoint(np.clip(X[0], box.lower, box.upper), node=0),
        em.ViaPoint(np.clip(X[-1], box.lower, box.upper), node=-1),
    ]
    ref = reference(X, 100, 0.01, 0.001, cons)
    try:
        rep = em.fit(X, n_nodes=100, weights="uniform", constraints=cons, solver=name)
    except NAMED:
        return
    assert rep.max_constraint_violation <= 1e-9 * extent(X)
    assert np.abs(rep.nodes - ref).max() <= 1e-6 * extent(X)


@pytest.mark.parametrize("name", ["qpsolvers:quadprog", "qpsolvers:clarabel", "osqp", "piqp", "cvxpy:CLARABEL"])
def test_duplicated_constraints(name):
    need(name)
    cons = [
        em.HalfSpace([1.0, 1.0], 1.0),
        em.HalfSpace([2.0, 2.0], 2.0),
        em.HalfSpace([1.0, 1.0], 1.0),
        em.ViaPoint(SINE[0], node=0),
        em.ViaPoint(SINE[0], node=0),
    ]
    ref = reference(SINE, 20, 0.01, 0.001, cons[:1] + cons[3:4])
    try:
        rep = em.fit(SINE, n_nodes=20, weights="uniform", constraints=cons, solver=name)
    except NAMED:
        return
    assert np.abs(rep.nodes - ref).max() <= 1e-6 * extent(SINE)


@pytest.mark.parametrize("name", ["closed-form", "kkt", "active-set"])
def test_singular_m_step_returns_a_true_minimiser(name):
    """lambda = 0 and every data point in one cluster: the minimum is -|g|^2 = -2 (it used to be -1.881)."""
    N, d = 10, 2
    band = ElasticMap.create(N, 0.0, 0.01).stiffness_band()
    v = np.zeros(N)
    v[4] = 1.0
    c = np.zeros((N, d))
    c[4] = [1.0, 1.0]
    rng = np.random.default_rng(0)
    y_prev = rng.standard_normal((N, d))
    cons = [] if name == "closed-form" else [em.ViaPoint([1.0, 1.0], node=4)]
    if name == "active-set":
        cons.append(em.Box([-10.0, -10.0], [10.0, 10.0]))
    problem = MStepProblem(band, d, compile_constraints(cons, N, d))
    Y = solvers.get(name)(problem).solve(v, c, y_prev)
    assert objective(band, v, c, Y) == pytest.approx(-2.0, abs=1e-12)
    cert = certify(problem.constraints, band, v, c, Y)
    assert cert.ok, cert.describe()


def test_a_wrong_answer_is_refused_not_returned():
    """A backend that returns a non-minimiser the polish cannot repair (custom constraints: nothing to
    polish with) is refused; one that the polish can repair is repaired."""

    class Wrong(solvers.MStepSolver):
        name = "test:wrong"
        supports = frozenset({"pins", "bounds", "halfspaces"})

        def solve(self, v, c, y_prev):
            return np.asarray(y_prev) + 0.01  # not the minimiser

    solvers.register("test:wrong", Wrong)
    try:
        rep = em.fit(SINE, n_nodes=20, weights="uniform", constraints=SINE_BOX, solver="test:wrong")
        assert all(m.polished for m in rep.m_steps)
        ref = reference(SINE, 20, 0.01, 0.001, SINE_BOX)
        assert np.abs(rep.nodes - ref).max() <= 1e-6 * extent(SINE)
    finally:
        solvers._REGISTRY.pop("test:wrong", None)


def test_an_answer_outside_the_constraints_raises_when_they_are_infeasible():
    class Nowhere(solvers.MStepSolver):
        name = "test:nowhere"
        supports = frozenset({"pins", "bounds", "halfspaces"})

        def solve(self, v, c, y_prev):
            return np.asarray(y_prev)

    solvers.register("test:nowhere", Nowhere)
    try:
        cons = [em.HalfSpace([1.0, 0.0], 0.2), em.HalfSpace([-1.0, 0.0], -0.5)]  # x <= 0.2 and x >= 0.5
        with pytest.raises(InfeasibleConstraints):
            em.fit(SINE, n_nodes=20, constraints=cons, solver="test:nowhere")
    finally:
        solvers._REGISTRY.pop("test:nowhere", None)


# --------------------------------------------------------------------------------------------------
# multipliers


def _final_mstep(rep):
    w, G = rep.weights, rep.data
    N = rep.n_nodes
    b = w.sum()
    V = np.bincount(rep.assignment, weights=w, minlength=N) / b
    C = np.stack([np.bincount(rep.assignment, weights=w * G[:, k], minlength=N) for k in range(G.shape[1])], 1) / b
    return V, C


def _energy(v, c, lam, mu, Y):
    N = len(v)
    D1 = np.diff(np.eye(N), axis=0)
    D2 = np.diff(np.eye(N), 2, axis=0)
    return float(
        np.sum(v[:, None] * Y * Y) - 2 * np.sum(c * Y) + lam * np.sum((D1 @ Y) ** 2) + mu * np.sum((D2 @ Y) ** 2)
    )


@pytest.mark.parametrize("name", ["active-set", "osqp", "piqp", "qpsolvers:quadprog"])
def test_multipliers_are_derivatives_of_the_energy(name):
    """Reproduction.multipliers against central finite differences of the re-solved final M-step."""
    need(name)
    X = 10.0 * SINE  # data units of 10: the multipliers must carry the units
    lam, mu = 0.01, 0.001
    vp = em.ViaPoint(X[100] + [0.0, 0.5], node=10)
    box = em.Box([-np.inf, -2.0], [8.0, 2.0])
    hs = em.HalfSpace([0.0, -1.0], 1.9)  # y >= -1.9 (axis-aligned: every backend here takes it)
    cons = [em.ViaPoint(X[0], node=0), vp, box, hs]
    rep = em.fit(X, n_nodes=20, weights="uniform", lam=lam, mu=mu, constraints=cons, solver=name)
    assert rep.stop_reason == "assignment"
    v, c = _final_mstep(rep)
    base = _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, cons, 2))
    h = 1e-4
    # via-point: dE/dp
    dp = np.zeros(2)
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        up = [cons[0], em.ViaPoint(vp.position + e, node=10), box, hs]
        dn = [cons[0], em.ViaPoint(vp.position - e, node=10), box, hs]
        dp[k] = (
            _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, up, 2))
            - _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, dn, 2))
        ) / (2 * h)
    np.testing.assert_allclose(rep.multipliers[1], dp, rtol=1e-4, atol=1e-7)
    # box: dE/dupper of the whole x face, and the half-space offset
    up = [cons[0], vp, em.Box([-np.inf, -2.0], [8.0 + h, 2.0]), hs]
    dn = [cons[0], vp, em.Box([-np.inf, -2.0], [8.0 - h, 2.0]), hs]
    d_upper = (
        _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, up, 2))
        - _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, dn, 2))
    ) / (2 * h)
    assert rep.multipliers[2]["upper"][:, 0].sum() == pytest.approx(d_upper, rel=1e-4, abs=1e-7)
    assert (rep.multipliers[2]["upper"] <= 0).all() and (rep.multipliers[2]["lower"] >= 0).all()
    up = cons[:3] + [em.HalfSpace([0.0, -1.0], 1.9 + h)]
    dn = cons[:3] + [em.HalfSpace([0.0, -1.0], 1.9 - h)]
    d_off = (
        _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, up, 2))
        - _energy(v, c, lam, mu, reference_mstep(v, c, lam, mu, dn, 2))
    ) / (2 * h)
    assert rep.multipliers[3].sum() == pytest.approx(d_off, rel=1e-4, abs=1e-7)
    assert base == pytest.approx(_energy(v, c, lam, mu, rep.nodes), rel=1e-9, abs=1e-12)


def test_multipliers_are_none_for_soft_via_points_and_the_m_steps_are_reported():
    rep = em.fit(
        SINE, n_nodes=20, constraints=[em.ViaPoint(SINE[0], node=0, soft=True), em.ViaPoint(SINE[-1], node=-1)]
    )
    assert rep.multipliers[0] is None and rep.multipliers[1].shape == (2,)
    assert len(rep.m_steps) == rep.iterations
    m = rep.m_steps[-1]
    assert m.primal <= 1e-12 and m.stationarity >= 0 and not m.polished
    assert rep.timings["solver_setup"] >= 0


# --------------------------------------------------------------------------------------------------
# the frame


def test_frame_maps_the_m_step_exactly():
    rng = np.random.default_rng(3)
    N, d = 15, 3
    Y = rng.standard_normal((N, d)) * 10.0 + 50.0  # moderate: f(Y) itself cancels badly far away
    frame = frame_of(Y)
    assert np.log2(frame.length) == round(np.log2(frame.length))
    band = ElasticMap.create(N, 0.1, 0.01).stiffness_band()
    v = rng.random(N)
    v /= v.sum()
    c = v[:, None] * (Y + rng.standard_normal((N, d)))
    Z = frame.to_unit(Y)
    # f(Y) = L^2 f'(Z) + const: differences of the objective agree
    Y2 = Y + rng.standard_normal((N, d))
    lhs = objective(band, v, c, Y2) - objective(band, v, c, Y)
    rhs = frame.length**2 * (
        objective(band, v, frame.centres(v, c), frame.to_unit(Y2)) - objective(band, v, frame.centres(v, c), Z)
    )
    assert lhs == pytest.approx(rhs, rel=1e-9)


def test_scaled_constraints_drop_redundant_rows_and_normalise():
    cs = compile_constraints(
        [
            em.ViaPoint([1.0, 2.0], node=0),
            em.Box([0.0, 0.0], [3.0, 3.0]),
            em.HalfSpace([0.0, 2.0], 5.0),
            em.HalfSpace([0.0, 4.0], 8.0),
        ],
        5,
        2,
    )
    out = scaled_constraints(cs, Frame(np.array([1.0, 1.0]), 2.0))
    assert np.isinf(out.lower[0]).all() and np.isinf(out.upper[0]).all()  # bounds on the pinned node
    assert np.isfinite(out.lower[1:]).all()
    assert len(out.halfspaces) == 1  # the same unit normal twice
    nodes, unit, h = out.halfspaces[0]
    assert 0 not in nodes and np.allclose(unit, [0.0, 1.0]) and h == pytest.approx((2.0 - 1.0) / 2.0)
    np.testing.assert_allclose(out.pins[0], [0.0, 0.5])


# --------------------------------------------------------------------------------------------------
# property: random scales, translations, dimensions and constraint mixes


@st.composite
def _cases(draw):
    d = draw(st.integers(1, 6))
    s = 10.0 ** draw(st.integers(-9, 9))
    t = draw(st.floats(-1e6, 1e6)) * s
    kinds = draw(st.sets(st.sampled_from(["pins", "box", "halfspace", "oblique"]), min_size=1))
    seed = draw(st.integers(0, 10_000))
    name = draw(st.sampled_from(QP_BACKENDS))
    return d, s, t, kinds, seed, name


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_cases())
def test_property_certified_or_named_error(case):
    d, s, t, kinds, seed, name = case
    X = sine(120, d, seed=seed)
    lo, hi = X.min(0), X.max(0)
    cons = []
    if "pins" in kinds:
        cons += [em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1)]
    if "box" in kinds:
        cons.append(em.Box(lo - 0.01, hi - 0.1 * (hi - lo) + 0.01 * (X[-1] >= hi - 0.1 * (hi - lo)) * 10))
    if "halfspace" in kinds:
        cons.append(em.HalfSpace(np.eye(d)[0], float(lo[0] + 0.9 * (hi[0] - lo[0])) + 1.0 * ("pins" in kinds)))
    if "oblique" in kinds and d > 1:
        n = np.ones(d) / np.sqrt(d)
        cons.append(em.HalfSpace(n, float(np.max(X @ n)) - 0.05 + 1.0 * ("pins" in kinds)))
    try:
        compile_constraints(cons, 12, d)
    except InfeasibleConstraints:
        return
    try:
        rep = em.fit(s * X + t, n_nodes=12, weights="uniform", constraints=scaled(cons, s, t), solver=name)
    except (SolverError, InfeasibleConstraints, UnsupportedConstraint):
        return
    ext = s * extent(X)
    assert rep.max_constraint_violation <= 1e-9 * max(ext, abs(t) * 1e-6)
    if rep.stop_reason == "assignment":
        # the nodes minimise the M-step of their own assignment: compared with the reference QP on the
        # same clusters, mapped back to the unit data (whole EM paths may part at E-step near-ties)
        v, c = _final_mstep(rep)
        c_unit = (c - v[:, None] * t) / s
        ref = reference_mstep(v, c_unit, 0.01, 0.001, cons, d)
        assert np.abs((rep.nodes - t) / s - ref).max() <= 1e-6 * extent(X)


def test_compiled_certificate_terms_equal_the_numpy_ones():
    """The one-pass kernels (numerics/residual.py) against the NumPy certificate on the same answers."""
    from elmap_cvx.numerics.residual import stationarity_terms, stationarity_terms_numpy
    from elmap_cvx.solvers.certificate import Prepared

    rng = np.random.default_rng(5)
    N, d = 30, 3
    band = ElasticMap.create(N, 0.05, 0.01).stiffness_band()
    v = rng.random(N)
    v /= v.sum()
    c = v[:, None] * rng.standard_normal((N, d))
    Y = rng.standard_normal((N, d))
    np.testing.assert_allclose(stationarity_terms(band, v, c, Y), stationarity_terms_numpy(band, v, c, Y), rtol=1e-12)
    Y[0] = 0.5 * (Y.min(0) + Y.max(0))  # the pinned node inside the box
    cs = compile_constraints([em.ViaPoint(Y[0], node=0), em.Box(Y.min(0) + 0.3, Y.max(0) - 0.3)], N, d)
    Z = np.clip(Y, cs.lower, cs.upper)
    Z[0] = Y[0]
    fast = certify(cs, band, v, c, Z, prepared=Prepared(cs))
    slow_prep = Prepared(cs)
    slow_prep.has_rows = True  # forces the general (row-by-row NumPy) path
    slow = certify(cs, band, v, c, Z, prepared=slow_prep)
    for field in ("primal", "stationarity", "complementarity", "gap", "scale", "energy_scale", "ok"):
        assert getattr(fast, field) == pytest.approx(getattr(slow, field), rel=1e-10, abs=1e-300), field
    np.testing.assert_allclose(fast.multipliers["bounds"], slow.multipliers["bounds"], rtol=1e-12, atol=0)
    np.testing.assert_allclose(fast.multipliers["pins"], slow.multipliers["pins"], rtol=1e-12, atol=0)


@pytest.mark.parametrize("name", ["cvxpy:HIGHS", "cvxpy:OSQP"])
def test_cvxpy_backends_are_quiet(name):
    """cvxpy:HIGHS used to print its banner (once per process: hence a fresh interpreter) and cvxpy:OSQP
    'Polishing not needed' on every M-step (an inactive box) although verbose=False."""
    import subprocess
    import sys

    need(name)
    code = (
        "import numpy as np, elmap_cvx as em\n"
        "X = np.column_stack([np.linspace(0, 1, 200), 0.3 * np.sin(np.linspace(0, 6.3, 200))])\n"
        f"em.fit(X, n_nodes=20, constraints=[em.Box([-5, -5], [5, 5])], solver={name!r})\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout == ""


def test_auto_falls_back_to_the_next_backend_when_one_fails(monkeypatch):
    """solver="auto": a backend that raises SolverError mid-fit hands over to the next candidate, and
    the switch is recorded (a real case: cvxpy:CLARABEL fails on Sshape with a half-space and a ball)."""
    calls = []

    class Flaky(solvers.MStepSolver):
        name = "test:flaky"
        supports = frozenset({"pins", "bounds", "halfspaces"})

        def solve(self, v, c, y_prev):
            calls.append(1)
            if len(calls) >= 3:
                raise SolverError("test:flaky gave up")
            return solvers.get("active-set")(self.problem).solve(v, c, y_prev)

    solvers.register("test:flaky", Flaky)
    monkeypatch.setattr(solvers, "candidates", lambda problem: ["test:flaky", "active-set"])
    try:
        rep = em.fit(SINE, n_nodes=20, weights="uniform", constraints=SINE_BOX)
        ref = em.fit(SINE, n_nodes=20, weights="uniform", constraints=SINE_BOX, solver="active-set")
    finally:
        solvers._REGISTRY.pop("test:flaky", None)
    assert rep.solver == "active-set"
    assert [s[:3] for s in rep.solver_switches] == [(3, "test:flaky", "active-set")]
    assert np.abs(rep.nodes - ref.nodes).max() <= 1e-6 * extent(SINE)
    with pytest.raises(SolverError):  # a named solver does not fall back
        solvers.register("test:flaky", Flaky)
        calls.clear()
        try:
            em.fit(SINE, n_nodes=20, weights="uniform", constraints=SINE_BOX, solver="test:flaky")
        finally:
            solvers._REGISTRY.pop("test:flaky", None)
