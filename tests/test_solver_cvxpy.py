"""The ``cvxpy:*`` M-step backends against closed forms, dense KKT solves, bounded least squares and
the KKT conditions; status handling, DPP re-solves, options, registration and whole fits."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import lsq_linear

import elmap_cvx as em
from elmap_cvx import solvers
from elmap_cvx.constraints import (
    Box,
    CvxpyConstraint,
    HalfSpace,
    InfeasibleConstraints,
    Tube,
    ViaPoint,
    compile_constraints,
)
from elmap_cvx.core.model import ElasticMap, band_to_dense
from elmap_cvx.solvers import cvxpy_backend as cb
from elmap_cvx.solvers.closed_form import ClosedForm

cp = pytest.importorskip("cvxpy")

ALL = [f"cvxpy:{s}" for s in cb.KNOWN_SOLVERS]
REGISTERED = [n for n in solvers.available() if n.startswith("cvxpy:")]
CONIC = [n for n in REGISTERED if "balls" in solvers.get(n).supports]
ACCURACY = 1e-6  # agreement with references, relative to the data scale
FEASIBILITY = 1e-8  # constraint violation, relative to the data scale


def installed(name: str) -> type:
    """The solver class, or skip when that solver is not installed."""
    if name not in REGISTERED:
        pytest.skip(f"{name} is not installed")
    return solvers.get(name)


def instance(N: int = 40, d: int = 2, seed: int = 0, units: float = 1.0):
    """Stiffness band, cluster shares v (sum 1), weighted centres c = v * centre, centres."""
    rng = np.random.default_rng(seed)
    band = ElasticMap.create(N, lam=0.01, mu=0.001).stiffness_band()
    v = rng.dirichlet(np.full(N, 2.0))
    t = np.linspace(0.0, 1.0, N)
    cols = [10.0 * t] + [np.sin(2 * np.pi * (1.5 + k) * t + k) for k in range(d - 1)]
    centres = units * (np.column_stack(cols) + 0.05 * rng.standard_normal((N, d)))
    return band, v, v[:, None] * centres, centres


def make(name, band, d, constraints=(), **options):
    cs = compile_constraints(list(constraints), band.shape[1], d)
    return installed(name)(solvers.MStepProblem(band, d, cs, options))


def scale_of(Y) -> float:
    return float(np.abs(Y).max())


def grad(band, v, c, Y):
    """Gradient 2 (A Y - c) of the M-step energy, A = diag(v) + K."""
    return 2.0 * ((band_to_dense(band) + np.diag(v)) @ Y - c)


def box_reference(band, v, c, lower, upper, pins=None):
    """The pins + box M-step column by column by bounded least squares (BVLS, an exact active set):
    with A_FF = R^T R the energy of the free coordinates is ||R y - R^-T b||^2 + const."""
    A = band_to_dense(band) + np.diag(v)
    N, d = c.shape
    Y = np.zeros((N, d))
    pins = pins or {}
    fixed = np.zeros(N, bool)
    fixed[list(pins)] = True
    for k in range(d):
        yP = np.array([pins[i][k] for i in sorted(pins)])
        F = ~fixed
        b = c[F, k] - A[np.ix_(F, fixed)] @ yP
        R = np.linalg.cholesky(A[np.ix_(F, F)]).T
        res = lsq_linear(R, np.linalg.solve(R.T, b), bounds=(lower[F, k], upper[F, k]), method="bvls", tol=1e-15)
        Y[F, k], Y[fixed, k] = res.x, yP
    return Y


def check_box_kkt(band, v, c, Y, lower, upper, pinned=()):
    """KKT of min f s.t. lower <= Y <= upper: grad f = 0 off the bounds, >= 0 at a lower and <= 0 at an
    upper bound (pinned nodes free of conditions); also feasibility."""
    scale = scale_of(Y)
    g = grad(band, v, c, Y)
    gtol = ACCURACY * np.abs(2 * c).max() * 10
    assert np.all(Y >= lower - FEASIBILITY * scale) and np.all(Y <= upper + FEASIBILITY * scale)
    at_lo = Y <= lower + 1e-7 * scale
    at_hi = Y >= upper - 1e-7 * scale
    free = ~(at_lo | at_hi)
    free[list(pinned)] = False
    at_lo[list(pinned)] = at_hi[list(pinned)] = False
    assert np.abs(g[free]).max(initial=0) <= gtol
    assert g[at_lo].min(initial=0) >= -gtol and g[at_hi].max(initial=0) <= gtol
    assert (at_lo | at_hi).any()  # the test cuts through the unconstrained solution


# -- registration ------------------------------------------------------------------------------------


def test_registered_names_follow_what_cvxpy_reports():
    from cvxpy.reductions.solvers import defines

    found = set(cp.installed_solvers())
    for solver in found:
        conic = defines.SOLVER_MAP_CONIC.get(solver)
        soc = conic is not None and cp.constraints.SOC in conic.SUPPORTED_CONSTRAINTS
        can_qp = solver in defines.SOLVER_MAP_QP or soc
        name = f"cvxpy:{solver}"
        if solver in cb.KNOWN_SOLVERS:
            assert (name in REGISTERED) == can_qp, name
            if can_qp:
                assert ("balls" in solvers.get(name).supports) == soc, name
        else:
            assert not can_qp, f"{solver} can solve QPs but is not in KNOWN_SOLVERS"
    for name in REGISTERED:
        assert name.removeprefix("cvxpy:") in found
    for name in set(ALL) - set(REGISTERED):
        with pytest.raises(solvers.SolverNotFound, match="pip install"):
            solvers.get(name)
    assert "cvxpy:SCIPY" not in REGISTERED  # linear programs only


def test_without_cvxpy_every_name_asks_for_it(monkeypatch):
    monkeypatch.setattr(cb, "_installed", lambda module: module != "cvxpy")
    registered, missing = cb._registry()
    assert registered == {} and set(missing) == set(ALL)
    assert all(hint.startswith("pip install cvxpy") for hint in missing.values())


def test_module_imports_without_cvxpy():
    code = (
        "import sys; sys.modules['cvxpy'] = None\n"
        "from elmap_cvx import solvers\n"
        "from elmap_cvx.solvers import cvxpy_backend as cb\n"
        "assert cb.SOLVERS == {} and 'cvxpy:CLARABEL' in cb.MISSING\n"
        "try:\n    solvers.get('cvxpy:OSQP')\nexcept solvers.SolverNotFound as e:\n    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=str(__import__("pathlib").Path(__file__).resolve().parents[1]),
    )
    assert out.returncode == 0, out.stderr
    assert "pip install cvxpy" in out.stdout


# -- the M-step against references ------------------------------------------------------------------


@pytest.mark.parametrize("name", ALL)
def test_no_constraints_reproduce_the_closed_form(name):
    band, v, c, centres = instance()
    ref = ClosedForm(solvers.MStepProblem(band, 2, compile_constraints([], 40, 2))).solve(v, c, centres)
    Y = make(name, band, 2).solve(v, c, centres)
    assert Y.shape == (40, 2) and Y.dtype == float
    assert np.abs(Y - ref).max() <= ACCURACY * scale_of(ref)


@pytest.mark.parametrize("name", ALL)
def test_pins_match_a_dense_kkt_solve(name):
    band, v, c, centres = instance(d=3, seed=1)
    N = 40
    pins = {0: centres[0] + 0.3, 17: np.array([4.0, 1.5, -1.0]), N - 1: centres[-1]}
    Y = make(name, band, 3, [ViaPoint(p, node=k) for k, p in pins.items()]).solve(v, c, centres)
    A = band_to_dense(band) + np.diag(v)
    E = np.zeros((len(pins), N))
    E[np.arange(len(pins)), sorted(pins)] = 1.0
    kkt = np.block([[2 * A, E.T], [E, np.zeros((len(pins), len(pins)))]])
    P = np.array([pins[k] for k in sorted(pins)])
    ref = np.linalg.solve(kkt, np.vstack([2 * c, P]))[:N]
    s = scale_of(ref)
    assert np.abs(Y[sorted(pins)] - P).max() <= FEASIBILITY * s
    assert np.abs(Y - ref).max() <= ACCURACY * s


@pytest.mark.parametrize("name", ALL)
def test_box_cutting_the_solution_matches_bvls_and_the_kkt_conditions(name):
    band, v, c, centres = instance(seed=2)
    N = 40
    pins = {0: np.array([0.0, 0.0]), N - 1: np.array([9.0, 0.2])}
    box = Box([-np.inf, -0.7], [9.0, 0.6])
    cons = [ViaPoint(p, node=k) for k, p in pins.items()] + [box]
    s = make(name, band, 2, cons)
    Y = s.solve(v, c, centres)
    cs = s.problem.constraints
    ref = box_reference(band, v, c, cs.lower, cs.upper, pins)
    assert np.abs(Y - ref).max() <= ACCURACY * scale_of(ref)
    check_box_kkt(band, v, c, Y, cs.lower, cs.upper, pinned=list(pins))
    assert cs.violation(Y) <= FEASIBILITY * scale_of(ref)


@pytest.mark.parametrize("name", ALL)
def test_half_spaces_hold_and_an_axis_aligned_one_acts_as_a_box(name):
    band, v, c, centres = instance(seed=3)
    tilted = HalfSpace([1.0, 2.0], 3.0, nodes=slice(5, 35))
    Y = make(name, band, 2, [tilted]).solve(v, c, centres)
    assert np.max(Y[5:35] @ tilted.normal - 3.0) <= FEASIBILITY * scale_of(Y) * 3
    assert np.max(Y[5:35] @ tilted.normal - 3.0) >= -1e-6  # it is active somewhere
    wall = HalfSpace([0.0, -2.0], 1.2)  # y >= -0.6
    Y = make(name, band, 2, [wall]).solve(v, c, centres)
    lower = np.tile([-np.inf, -0.6], (40, 1))
    ref = box_reference(band, v, c, lower, np.full((40, 2), np.inf))
    assert np.abs(Y - ref).max() <= ACCURACY * scale_of(ref)


def _check_cone_kkt(band, v, c, Y, centres, radius, nodes):
    """For ||y_i - p_i|| <= r on ``nodes``: feasible; grad = 0 inside, grad = -eta (y_i - p_i) with
    eta >= 0 on the boundary; grad = 0 at the other nodes."""
    g = grad(band, v, c, Y)
    gtol = 10 * ACCURACY * np.abs(2 * c).max()
    u = Y[nodes] - centres
    dist = np.linalg.norm(u, axis=1)
    assert np.all(dist <= radius * (1 + FEASIBILITY) + FEASIBILITY * scale_of(Y))
    on = dist >= radius - 1e-6 * scale_of(Y)
    assert on.any()
    eta = -np.einsum("ij,ij->i", g[nodes], u) / np.maximum(dist, 1e-300) ** 2
    assert np.all(eta[on] >= -gtol)
    residual = g[nodes] + eta[:, None] * u
    assert np.abs(residual[on]).max() <= gtol
    assert np.abs(g[nodes][~on]).max(initial=0) <= gtol
    others = np.setdiff1d(np.arange(Y.shape[0]), nodes)
    assert np.abs(g[others]).max(initial=0) <= gtol


@pytest.mark.parametrize("name", [n for n in ALL if n not in REGISTERED or n in CONIC])
def test_balls_and_tubes_hold_and_are_optimal(name):
    band, v, c, centres = instance(seed=4)
    cls = installed(name)
    assert "balls" in cls.supports and "tubes" in cls.supports
    free = ClosedForm(solvers.MStepProblem(band, 2, compile_constraints([], 40, 2))).solve(v, c, centres)
    target = free[20] + np.array([0.0, 1.0])
    ball = ViaPoint(target, node=20, radius=0.4)
    Y = make(name, band, 2, [ball]).solve(v, c, centres)
    _check_cone_kkt(band, v, c, Y, target[None, :], 0.4, np.array([20]))

    ref_line = np.column_stack([np.linspace(0, 10, 50), np.zeros(50)])
    tube = Tube(ref_line, radius=0.5)
    s = make(name, band, 2, [tube])
    Y = s.solve(v, c, centres)
    _check_cone_kkt(band, v, c, Y, tube.centres(40), 0.5, np.arange(40))
    assert s.problem.constraints.violation(Y) <= FEASIBILITY * scale_of(Y)


@pytest.mark.parametrize("name", ALL)
def test_custom_cvxpy_constraint_works_like_the_box_it_describes(name):
    band, v, c, centres = instance(seed=5)
    hook = CvxpyConstraint(lambda Y: [Y[:, 1] >= -0.5, Y[:, 1] <= 0.55], name="band")
    s = make(name, band, 2, [hook])
    Y = s.solve(v, c, centres)
    lower, upper = np.tile([-np.inf, -0.5], (40, 1)), np.tile([np.inf, 0.55], (40, 1))
    ref = box_reference(band, v, c, lower, upper)
    assert np.abs(Y - ref).max() <= ACCURACY * scale_of(ref)
    check_box_kkt(band, v, c, Y, lower, upper)


def test_custom_cone_constraint_equals_the_via_point_ball():
    name = CONIC[0] if CONIC else pytest.skip("no conic solver installed")
    band, v, c, centres = instance(seed=6)
    p = np.array([5.0, 1.5])
    hook = CvxpyConstraint(lambda Y: [cp.norm(Y[20] - p) <= 0.3])
    Y1 = make(name, band, 2, [hook]).solve(v, c, centres)
    Y2 = make(name, band, 2, [ViaPoint(p, node=20, radius=0.3)]).solve(v, c, centres)
    assert np.abs(Y1 - Y2).max() <= ACCURACY * scale_of(Y2)


def test_nonlinear_custom_constraints_are_refused_by_qp_solvers():
    qp_only = [n for n in REGISTERED if n not in CONIC]
    if not qp_only:
        pytest.skip("no QP-only solver installed")
    band, _, _, _ = instance()
    hook = CvxpyConstraint(lambda Y: [cp.norm(Y[3]) <= 1.0], name="disc")
    with pytest.raises(solvers.UnsupportedConstraint, match=r"disc.*cvxpy:CLARABEL"):
        make(qp_only[0], band, 2, [hook])
    with pytest.raises(ValueError, match="not convex"):
        make(REGISTERED[0], band, 2, [CvxpyConstraint(lambda Y: [cp.norm(Y[3]) >= 1.0])])
    with pytest.raises(ValueError, match="list of CVXPY constraints"):
        make(REGISTERED[0], band, 2, [CvxpyConstraint(lambda Y: [True])])
    with pytest.raises(solvers.UnsupportedConstraint):
        make(qp_only[0], band, 2, [ViaPoint([1.0, 1.0], node=3, radius=0.5)])


@pytest.mark.parametrize("name", ALL)
def test_infeasibility_the_cheap_checks_miss_raises_naming_the_solver(name):
    band, v, c, centres = instance(seed=7)
    cons = [HalfSpace([0.0, 1.0], 0.0), Box([-np.inf, 1.0], [np.inf, np.inf]), ViaPoint([0.0, 5.0], node=3, soft=True)]
    s = make(name, band, 2, cons)  # compile_constraints accepts these: no pin is involved
    with pytest.raises(InfeasibleConstraints) as info:
        s.solve(v, c, centres)
    msg = str(info.value)
    assert name in msg and "infeasible" in msg
    assert repr(cons[0]) in msg and repr(cons[1]) in msg and "soft" not in msg


# -- re-solves, options, inputs ------------------------------------------------------------------


@pytest.mark.parametrize("name", ALL)
def test_dpp_resolves_and_rebuilding_agree(name):
    band, _, _, centres = instance(seed=8)
    cons = [ViaPoint([0.0, 0.0], node=0), Box([-np.inf, -0.7], [np.inf, 0.7])]
    dpp, fresh = make(name, band, 2, cons), make(name, band, 2, cons, rebuild=True)
    rng = np.random.default_rng(8)
    for _ in range(3):
        v = rng.dirichlet(np.full(40, 2.0))
        c = v[:, None] * centres
        Y1, Y2 = dpp.solve(v, c, centres), fresh.solve(v, c, centres)
        assert np.abs(Y1 - Y2).max() <= ACCURACY * scale_of(Y1)
        ref = box_reference(band, v, c, dpp.problem.constraints.lower, dpp.problem.constraints.upper, {0: np.zeros(2)})
        assert np.abs(Y1 - ref).max() <= ACCURACY * scale_of(ref)
    assert dpp.n_builds == 1 and fresh.n_builds == 3
    assert dpp.cvx_problem.is_dcp(dpp=True)
    assert {p.name() for p in dpp.cvx_problem.parameters()} == {"v", "g"}


@pytest.mark.parametrize("name", ALL)
def test_inputs_are_not_modified(name):
    band, v, c, centres = instance(seed=9)
    s = make(name, band, 2, [ViaPoint([0.0, 0.0], node=0)])
    arrays = [v, c, centres, band]
    copies = [a.copy() for a in arrays]
    for a in arrays:
        a.setflags(write=False)
    s.solve(v, c, centres)
    s.solve(v, c, centres)
    for a, b in zip(arrays, copies):
        np.testing.assert_array_equal(a, b)


def test_result_does_not_depend_on_units_scale_or_frame():
    name = installed("cvxpy:CLARABEL").name
    base = None
    for units, options in [
        (1.0, {}),
        (1e-3, {}),
        (1e3, {}),
        (1.0, {"scale": 1.0}),
        (1.0, {"frame": "data"}),
        (1.0, {"frame": "scaled"}),
        (1.0, {"stiffness": "differences"}),
    ]:
        band, v, c, centres = instance(seed=10, units=units)
        cons = [
            ViaPoint(units * np.array([0.0, 0.0]), node=0),
            Box(units * np.array([-np.inf, -0.7]), units * np.array([np.inf, 0.6])),
        ]
        Y = make(name, band, 2, cons, **options).solve(v, c, centres) / units
        base = Y if base is None else base
        assert np.abs(Y - base).max() <= ACCURACY * scale_of(base), (units, options)


def test_a_band_not_made_of_differences_uses_its_matrix():
    band, v, c, centres = instance(seed=11)
    band = band.copy()
    band[2] += 0.003  # a diagonal term: constants are no longer in the null space of K
    assert cb.difference_weights(band) is None
    ref = ClosedForm(solvers.MStepProblem(band, 2, compile_constraints([], 40, 2))).solve(v, c, centres)
    for name in REGISTERED:
        s = make(name, band, 2)
        assert s.stiffness == "quad_form"
        assert np.abs(s.solve(v, c, centres) - ref).max() <= ACCURACY * scale_of(ref), name
    with pytest.raises(ValueError, match="positive semi-definite"):
        make(REGISTERED[0], band - np.array([[0], [0], [0.1]]), 2)


def test_difference_weights_are_recovered_exactly():
    rng = np.random.default_rng(12)
    lam, mu = rng.random(29), rng.random(28) * 0.1
    m = ElasticMap.create(30, lam, mu)
    got = cb.difference_weights(m.stiffness_band())
    np.testing.assert_allclose(got[0], lam, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got[1], mu, rtol=1e-12, atol=1e-15)


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
def test_options_settings_and_statuses():
    name = installed("cvxpy:CLARABEL").name
    band, v, c, centres = instance(seed=13)
    with pytest.raises(ValueError, match="not accepted"):
        make(name, band, 2, tolerance=1e-3)
    for bad in ({"scale": 0.0}, {"scale": "big"}, {"frame": "polar"}, {"settings": 3}, {"stiffness": "dense"}):
        with pytest.raises(ValueError):
            make(name, band, 2, **bad)
    s = make(name, band, 2, [Box([-np.inf, -0.5], [np.inf, 0.5])], settings={"max_iter": 1})
    assert s.solver_settings["max_iter"] == 1 and s.solver_settings["tol_feas"] == 1e-12
    with pytest.raises(solvers.SolverError, match=r"cvxpy:CLARABEL.*status"):
        s.solve(v, c, centres)
    assert s.last_status not in (cp.OPTIMAL, None)
    with pytest.raises(TypeError, match="unrecognized"):
        make(name, band, 2, settings={"no_such_setting": 1}).solve(v, c, centres)
    with pytest.raises(ValueError, match=r">= 0"):
        make(name, band, 2).solve(-v, c, centres)


def test_solver_exceptions_become_solver_errors(monkeypatch):
    name = installed("cvxpy:CLARABEL").name
    band, v, c, centres = instance(seed=14)
    s = make(name, band, 2)
    s.solve(v, c, centres)

    def broken(*args, **kwargs):
        raise cp.error.SolverError("boom")

    monkeypatch.setattr(s.cvx_problem, "solve", broken)
    with pytest.raises(solvers.SolverError, match=r"cvxpy:CLARABEL.*boom"):
        s.solve(v, c, centres)


def test_duals_over_objective_scale_are_multipliers_in_data_units():
    name = installed("cvxpy:CLARABEL").name
    band, v, c, centres = instance(seed=15)
    s = make(name, band, 2, [ViaPoint([5.0, 2.0], node=20)])
    Y = s.solve(v, c, centres)
    nu = s.cvx_problem.constraints[0].dual_value / s.objective_scale / s.length
    g = grad(band, v, c, Y)
    # stationarity at the pinned node: grad f + nu = 0 (pin rows ordered coordinate-major)
    np.testing.assert_allclose(g[20], -nu.reshape(2, 1)[:, 0], atol=1e-6 * np.abs(g[20]).max())


# -- whole fits ------------------------------------------------------------------------------------


def _sine(T: int = 300) -> np.ndarray:
    s = np.linspace(0.0, 2 * np.pi, T)
    return np.column_stack([s, np.sin(s)])


def test_fit_with_pins_and_a_box_converges_and_meets_them():
    installed("cvxpy:CLARABEL")
    X = _sine()
    cons = [ViaPoint(X[0], node=0), ViaPoint(X[-1], node=-1), Box([-np.inf, -0.8], [np.inf, 0.8])]
    rep = em.fit(X, n_nodes=30, solver="cvxpy:CLARABEL", constraints=cons)
    assert rep.converged and rep.iterations > 1
    assert rep.max_constraint_error <= 1e-6
    assert rep.max_constraint_violation <= FEASIBILITY * np.abs(X).max()
    assert np.isclose(rep.nodes[:, 1].max(), 0.8, atol=1e-6)  # the box is active
    assert np.all(np.diff(rep.energies[1:]) <= 1e-9 * rep.energies[1])  # energies[0]: the map before the box


@pytest.mark.parametrize("name", ["cvxpy:CLARABEL", "cvxpy:OSQP"])
def test_fit_without_constraints_equals_the_closed_form(name):
    installed(name)
    X = _sine()
    ref = em.fit(X, n_nodes=30, solver="closed-form")
    rep = em.fit(X, n_nodes=30, solver=name)
    assert rep.iterations == ref.iterations
    np.testing.assert_array_equal(rep.assignment, ref.assignment)
    assert np.abs(rep.nodes - ref.nodes).max() <= ACCURACY * np.abs(X).max()
