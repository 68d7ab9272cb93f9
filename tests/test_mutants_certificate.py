"""Tests written for the mutants of elmap_cvx/solvers/certificate.py (issue 18, tests/MUTANTS.md): the
certificate's residuals, multipliers and duality gap against answers known independently (the dense
textbook QP of tests/qp_reference.py; with a zero stiffness band every node is its own problem and the
minimiser is a projection in closed form, which covers balls and tubes), and the polish repairing
perturbed answers to those minimisers. Small problems: each test runs in well under a second."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints
from elmap_cvx.core.model import ElasticMap, band_matvec, band_to_dense
from elmap_cvx.solvers import certificate as cert
from elmap_cvx.solvers.certificate import DEFAULT_TOLERANCES, Prepared, Tolerances, certify, objective, polish

from qp_reference import reference_mstep

N, D = 10, 2
LAM, MU = 0.05, 0.02


def _data(seed=0, n=N, d=D):
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.2, 1.0, n)
    target = np.column_stack([np.linspace(-1.0, 1.0, n), np.sin(np.linspace(0, 3, n))] + [rng.normal(size=n)] * (d - 2))
    return v, v[:, None] * target[:, :d]


def _energy(band, v, c, Z):
    A = band_to_dense(band) + np.diag(v)
    return float(np.sum(Z * (A @ Z)) - 2.0 * np.sum(c * Z))


def _banded_case(cons, seed=0):
    v, c = _data(seed)
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    cs = compile_constraints(cons, N, D)
    Z = reference_mstep(v, c, LAM, MU, cons, D)
    return cs, band, v, c, Z


LINEAR_CASES = {
    "free": [],
    "pins": [em.ViaPoint([0.3, -0.2], node=0), em.ViaPoint([0.5, 0.5], node=N - 1)],
    "box": [em.Box([-0.5, -0.3], [0.4, 0.6])],
    "halfspace": [em.HalfSpace([0.6, 0.8], 0.2)],
    "mixed": [
        em.ViaPoint([0.3, -0.2], node=2),
        em.Box([-0.6, -np.inf], [np.inf, 0.5]),
        em.HalfSpace([-1.0, 1.0], 0.3, nodes=[5, 6, 7]),
    ],
}


@pytest.mark.parametrize("name", list(LINEAR_CASES))
def test_the_reference_minimiser_is_certified_with_kkt_multipliers(name):
    cs, band, v, c, Z = _banded_case(LINEAR_CASES[name])
    cf = certify(cs, band, v, c, Z)
    assert cf.ok, cf.describe()
    assert cf.primal <= 1e-12 and cf.stationarity <= 1e-9 * cf.scale and abs(cf.gap) <= 1e-10 * cf.energy_scale
    # the gradient scale and the energy scale by their definitions
    KZ, VZ = band_matvec(band, Z), v[:, None] * Z
    assert cf.scale == pytest.approx(2.0 * (np.abs(c).max() + np.abs(VZ).max() + np.abs(KZ).max()), rel=1e-12)
    assert cf.energy_scale == pytest.approx(float((Z * (KZ + VZ)).sum()) + 2 * abs(float((c * Z).sum())), rel=1e-12)
    # stationarity with the reported multipliers, rebuilt here: grad + pins + bounds + rows = 0 off the pins
    grad = 2.0 * (KZ + VZ - c)
    m = cf.multipliers
    r = grad + m["bounds"]
    for (kind, (hi, j)), lam in m["rows"].items():
        assert kind == "halfspace" and lam >= 0.0
        nodes, unit, _ = cs.halfspaces[hi]
        r[nodes[j]] += lam * unit
    pins = sorted(cs.pins)
    np.testing.assert_allclose(m["pins"][pins], -grad[pins], rtol=1e-12, atol=0)
    keep = np.ones(N, bool)
    keep[pins] = False
    assert np.abs(r[keep]).max() <= 1e-9 * cf.scale
    assert not m["pins"][keep].any()
    # bound multipliers: + at an upper bound, - at a lower one, zero off the bounds
    lower, upper = cs.lower, cs.upper
    at_up, at_lo = np.isclose(Z, upper, atol=1e-12), np.isclose(Z, lower, atol=1e-12)
    assert (m["bounds"][at_up & keep[:, None]] >= 0).all() and (m["bounds"][at_lo & keep[:, None]] <= 0).all()
    assert not m["bounds"][~(at_up | at_lo)].any()
    if name in ("box", "mixed"):
        assert np.abs(m["bounds"]).max() > 1e-3  # some bound is really active
    if name in ("halfspace", "mixed"):
        assert max(m["rows"].values()) > 1e-3
    assert cf.partial is False


@pytest.mark.parametrize("name", ["free", "far-halfspace", "far-box"])
def test_the_gap_is_the_energy_above_the_minimum_when_nothing_is_active(name):
    """Unconstrained (or constraints far away): the dual bound is the minimum itself, so the gap equals
    f(Z) - f(Z*) exactly, for any Z: (1/4) s^T A^-1 s with s = 2 (A Z - c)."""
    cons = {"free": [], "far-halfspace": [em.HalfSpace([1.0, 0.0], 50.0)], "far-box": [em.Box([-50, -50], [50, 50])]}
    cs, band, v, c, Z = _banded_case(cons[name])
    f_star = _energy(band, v, c, Z)
    rng = np.random.default_rng(1)
    for step in (1e-3, 0.1, 1.0):
        W = Z + step * rng.normal(size=Z.shape)
        cf = certify(cs, band, v, c, W)
        assert cf.gap == pytest.approx(_energy(band, v, c, W) - f_star, rel=1e-9)
        assert cf.complementarity == 0.0 and cf.primal == 0.0
        grad = 2.0 * ((band_to_dense(band) + np.diag(v)) @ W - c)
        assert cf.stationarity == pytest.approx(np.abs(grad).max(), rel=1e-12)
        assert cf.ok is False  # these are not minimisers
    assert objective(band, v, c, Z) == pytest.approx(f_star, rel=1e-13)


def test_a_violated_answer_reports_its_violation():
    cons = LINEAR_CASES["mixed"]
    cs, band, v, c, Z = _banded_case(cons)
    W = Z.copy()
    W[2] += [3e-4, -4e-4]  # the pin missed by 5e-4
    assert certify(cs, band, v, c, W).primal == pytest.approx(5e-4, rel=1e-9)
    W = Z.copy()
    W[4, 0] = -0.6 - 2e-3  # below the box's lower side
    assert certify(cs, band, v, c, W).primal == pytest.approx(2e-3, rel=1e-9)
    W = Z.copy()
    W[3, 1] = 0.5 + 7e-4  # above the box's upper side
    assert certify(cs, band, v, c, W).primal == pytest.approx(7e-4, rel=1e-9)
    W = Z.copy()
    W[6] = [0.0, 0.31]  # (-1, 1) . z <= 0.3 (the normal as given): 0.01 outside
    cf = certify(cs, band, v, c, W)
    assert cf.primal == pytest.approx(0.01, rel=1e-9)
    assert not cf.ok and cf.describe().startswith("primal violation 1.00e-02")


def _separable(cons, seed=0, d=D):
    """A zero stiffness band: every node minimises v_i |z - c_i / v_i|^2 on its own."""
    v, c = _data(seed, d=d)
    band = np.zeros((3, N))
    return compile_constraints(cons, N, d), band, v, c


def _project_ball(p, q, r):
    g = p - q
    n = np.linalg.norm(g)
    return p if n <= r else q + g * (r / n)


@pytest.mark.parametrize("kind", ["ball", "tube", "box", "halfspace", "pin"])
def test_separable_minimisers_in_closed_form_are_certified_and_polish_finds_them(kind):
    v0, c0 = _data(0)
    free = c0 / v0[:, None]  # the unconstrained minimiser of each node
    if kind == "ball":
        cons = [em.ViaPoint(free[4] + [0.3, 0.0], node=4, radius=0.1), em.ViaPoint(free[7], node=7, radius=0.2)]
    elif kind == "tube":
        ref = np.column_stack([np.linspace(-1, 1, 50), np.zeros(50)])
        cons = [em.Tube(ref, 0.5)]  # the pull on every node outside is < 2 radii
    elif kind == "box":
        cons = [em.Box([-0.4, -0.1], [0.4, 0.1])]
    elif kind == "halfspace":
        cons = [em.HalfSpace([0.6, -0.8], 0.0)]
    else:
        cons = [em.ViaPoint([0.25, 0.5], node=3)]
    cs, band, v, c = _separable(cons)
    Zs = free.copy()
    if kind == "ball":
        Zs[4] = _project_ball(free[4], free[4] + [0.3, 0.0], 0.1)
    elif kind == "tube":
        centres = np.asarray(cs.tubes[0][1])
        for i in range(N):
            Zs[i] = _project_ball(free[i], centres[i], 0.5)
    elif kind == "box":
        Zs = np.clip(free, [-0.4, -0.1], [0.4, 0.1])
    elif kind == "halfspace":
        n = np.array([0.6, -0.8])
        Zs = free - np.maximum(free @ n, 0.0)[:, None] * n
    else:
        Zs[3] = [0.25, 0.5]
    cf = certify(cs, band, v, c, Zs)
    assert cf.ok, cf.describe()
    assert abs(cf.gap) <= 1e-12 * cf.energy_scale
    # multipliers of cones: lambda = 2 v_i (|free_i - q| - r) on an active ball/tube node
    if kind in ("ball", "tube"):
        rows = cf.multipliers["rows"]
        assert all(lam >= 0 for lam in rows.values()) and max(rows.values()) > 1e-3
        if kind == "ball":
            lam = rows[("ball", (0, 0))]
            assert lam == pytest.approx(2 * v[4] * (np.linalg.norm(free[4] - (free[4] + [0.3, 0.0])) - 0.1), rel=1e-9)
            assert rows.get(("ball", (1, 0)), 0.0) == 0.0
    # a perturbed answer is not certified; polish brings it back to the minimiser
    rng = np.random.default_rng(2)
    W = Zs + 1e-4 * rng.normal(size=Zs.shape)
    assert not certify(cs, band, v, c, W).ok
    P, pc = polish(cs, band, v, c, W)
    assert pc.ok, pc.describe()
    np.testing.assert_allclose(P, Zs, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["box", "halfspace", "mixed", "pins"])
def test_polish_repairs_a_perturbed_banded_answer(name):
    cs, band, v, c, Z = _banded_case(LINEAR_CASES[name])
    rng = np.random.default_rng(3)
    for scale in (1e-6, 1e-3):
        W = Z + scale * rng.normal(size=Z.shape)
        P, pc = polish(cs, band, v, c, W)
        assert pc.ok, (scale, pc.describe())
        np.testing.assert_allclose(P, Z, rtol=0, atol=1e-9)
    # an already certified answer comes back as it is
    P, pc = polish(cs, band, v, c, Z)
    assert pc.ok and np.abs(P - Z).max() <= 1e-12


def test_polish_drops_a_wrongly_held_constraint_and_adds_a_violated_one():
    """Start at a point where a half-space that is not active at the minimiser sits within the hold
    threshold and another, active one is violated: the rounds must release the first, hold the second."""
    cons = [em.HalfSpace([0.0, 1.0], 0.2, nodes=[3]), em.HalfSpace([0.0, -1.0], 2.0, nodes=[8])]
    cs, band, v, c, Z = _banded_case(cons)
    # the minimiser: node 3 pressed onto y = 0.2, node 8 well above y = -2
    assert Z[3, 1] == pytest.approx(0.2, abs=1e-12) and Z[8, 1] > -1.9
    W = Z.copy()
    W[3, 1] = 0.2 + 1e-3  # violated
    W[8, 1] = -2.0 + 1e-6  # within the threshold of a constraint that is slack at the minimiser
    P, pc = polish(cs, band, v, c, W, threshold=1e-5)
    assert pc.ok, pc.describe()
    np.testing.assert_allclose(P, Z, rtol=0, atol=1e-9)


def test_polish_returns_the_best_answer_when_rounds_run_out():
    cs, band, v, c, Z = _banded_case(LINEAR_CASES["mixed"])
    W = Z + 1e-2
    P, pc = polish(cs, band, v, c, W, rounds=0)
    np.testing.assert_array_equal(P, W)
    assert not pc.ok
    start = certify(cs, band, v, c, W)
    assert cert._badness(pc, DEFAULT_TOLERANCES) == cert._badness(start, DEFAULT_TOLERANCES)


def test_badness_is_the_worst_residual_over_its_tolerance():
    tol = Tolerances(primal=1e-3, dual=1e-2, gap=1e-4)
    c = cert.Certificate(
        primal=2e-3, stationarity=0.5, complementarity=0.1, gap=-3e-4, scale=10.0, energy_scale=2.0, ok=False
    )
    # primal 2, stationarity 0.5 / 0.1 = 5, complementarity 1, gap 3e-4 / 2e-4 = 1.5
    assert cert._badness(c, tol) == pytest.approx(5.0)
    c2 = cert.Certificate(primal=0, stationarity=0, complementarity=0, gap=-3e-4, scale=1.0, energy_scale=2.0, ok=False)
    assert cert._badness(c2, tol) == pytest.approx(1.5)
    c3 = cert.Certificate(primal=0, stationarity=0, complementarity=0.2, gap=0, scale=1.0, energy_scale=1.0, ok=False)
    assert cert._badness(c3, tol) == pytest.approx(20.0)
    c4 = cert.Certificate(primal=5e-3, stationarity=0, complementarity=0, gap=0, scale=1.0, energy_scale=1.0, ok=False)
    assert cert._badness(c4, tol) == pytest.approx(5.0)


def test_describe_and_default_tolerances():
    c = cert.Certificate(1e-10, 2e-9, 3e-9, -4e-12, 5.0, 6.0, True)
    assert c.describe() == (
        "primal violation 1.00e-10, stationarity 2.00e-09, complementarity 3.00e-09 (relative to gradient scale "
        "5.00e+00), duality gap -4.00e-12 (energy scale 6.00e+00)"
    )
    assert DEFAULT_TOLERANCES == Tolerances(primal=1e-9, dual=1e-7, gap=1e-9, active=1e-9)
    assert c.partial is False and c.multipliers is None


def test_hessian_is_the_dense_kron():
    v, _ = _data(0)
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    for d in (1, 2, 3):
        H = cert._hessian(band, v, d).toarray()
        np.testing.assert_allclose(H, 2.0 * np.kron(band_to_dense(band) + np.diag(v), np.eye(d)), rtol=1e-14, atol=0)


def test_prepared_is_reused_only_for_its_own_constraint_set():
    cs, band, v, c, Z = _banded_case(LINEAR_CASES["mixed"])
    other = compile_constraints([], N, D)
    pr = Prepared(other)
    a = certify(cs, band, v, c, Z, prepared=pr)  # a Prepared of another set is ignored
    b = certify(cs, band, v, c, Z, prepared=Prepared(cs))
    assert a.ok and b.ok and a.gap == b.gap
    assert pr.checkable is False and Prepared(cs).checkable is True
    np.testing.assert_array_equal(Prepared(cs).pins, [2])
    np.testing.assert_array_equal(Prepared(cs).pin_pos, [[0.3, -0.2]])


def test_singular_systems_nodes_without_data():
    """Nodes without data (v = 0) and no stiffness: A is singular; a stationarity residual in its range
    is fine, one outside makes the dual bound -inf (gap inf)."""
    cs = compile_constraints([em.HalfSpace([1.0, 0.0], 5.0)], N, D)
    band = np.zeros((3, N))
    v, c = _data(0)
    v[5] = 0.0
    c[5] = 0.0
    Z = c / np.where(v > 0, v, 1.0)[:, None]
    Z[5] = [0.7, 0.1]  # any position: no energy acts on node 5
    cf = certify(cs, band, v, c, Z)
    assert cf.ok and abs(cf.gap) <= 1e-12
    c2 = c.copy()
    c2[5] = [1.0, 0.0]  # now node 5 has a pull but no curvature: unbounded below
    cf2 = certify(cs, band, v, c2, Z)
    assert cf2.gap == np.inf and not cf2.ok


def test_polish_of_a_narrow_tube_far_from_the_data():
    """rho / r up to 20 (rho: distance of a node's free optimum from its centre): the curvature-free
    cone step diverged beyond rho = 2 r (an xfail until 0ba026f); the Newton step repairs it."""
    v0, c0 = _data(0)
    free = c0 / v0[:, None]
    ref = np.column_stack([np.linspace(-1, 1, 50), np.zeros(50)])
    cs, band, v, c = _separable([em.Tube(ref, 0.05)])  # rho / r up to 20
    centres = np.asarray(cs.tubes[0][1])
    Zs = np.array([_project_ball(free[i], centres[i], 0.05) for i in range(N)])
    assert certify(cs, band, v, c, Zs).ok
    W = Zs + 1e-7 * np.random.default_rng(2).normal(size=Zs.shape)
    P, pc = polish(cs, band, v, c, W)
    assert pc.ok and np.abs(P - Zs).max() <= 1e-9


def test_update_active_holds_the_most_violated_and_releases_the_most_wrong():
    cons = [em.Box([-0.5, -0.3], [0.4, 0.6]), em.HalfSpace([0.0, 1.0], 0.5, nodes=[4])]
    cs, band, v, c, Z = _banded_case(cons)
    tol = DEFAULT_TOLERANCES
    cf = certify(cs, band, v, c, Z)
    W = Z.copy()
    W[1, 0] = 0.4 + 1e-3  # an upper bound violated by 1e-3
    W[2, 1] = -0.3 - 2e-3  # a lower bound violated by 2e-3: the worst, held at its lower side
    held = {"bounds": {}, "rows": set()}
    assert cert._update_active(cs, W, held, {}, cf, tol) is True
    assert held == {"bounds": {(2, 1): -1}, "rows": set()}
    assert cert._update_active(cs, W, held, {}, cf, tol) is True
    assert held["bounds"] == {(2, 1): -1, (1, 0): +1}
    W[4, 1] = 0.5 + 5e-3  # the half-space row now violated most (and above the box: 0.5 < 0.6)
    assert cert._update_active(cs, W, held, {}, cf, tol) is True
    assert held["rows"] == {("halfspace", (0, 0))}
    assert cert._update_active(cs, W, held, {}, cf, tol) is False  # nothing more to add or drop
    # release: the held constraint whose signed multiplier is the most negative (beyond the tolerance)
    signed = {("bounds", (2, 1)): -1.0, ("bounds", (1, 0)): -3.0, ("rows", ("halfspace", (0, 0))): 0.5}
    assert cert._update_active(cs, Z, held, signed, cf, tol) is True
    assert held["bounds"] == {(2, 1): -1} and held["rows"] == {("halfspace", (0, 0))}
    signed = {("bounds", (2, 1)): 0.1, ("rows", ("halfspace", (0, 0))): -2.0}
    assert cert._update_active(cs, Z, held, signed, cf, tol) is True
    assert held == {"bounds": {(2, 1): -1}, "rows": set()}
    # a multiplier of the wrong sign within the dual tolerance is kept
    small = -0.5 * tol.dual * cf.scale
    assert cert._update_active(cs, Z, held, {("bounds", (2, 1)): small}, cf, tol) is False
    assert held["bounds"] == {(2, 1): -1}
    assert cert._update_active(cs, Z, held, {("bounds", (2, 1)): -2.0 * tol.dual * cf.scale}, cf, tol) is True
    assert held["bounds"] == {}


def test_update_active_leaves_pinned_nodes_and_held_constraints_alone():
    cons = [em.ViaPoint([0.3, 0.4], node=1), em.Box([-0.5, -0.3], [0.4, 0.6]), em.HalfSpace([0.0, 1.0], 0.5)]
    cs, band, v, c, Z = _banded_case(cons)
    cf = certify(cs, band, v, c, Z)
    W = Z.copy()
    W[1] = [0.45, 0.7]  # the pinned node outside the box and the half-space: the pin decides there
    held = {"bounds": {}, "rows": set()}
    assert cert._update_active(cs, W, held, {}, cf, DEFAULT_TOLERANCES) is False
    W[3, 0] = 0.4 + 1e-3
    held = {"bounds": {(3, 0): +1}, "rows": set()}
    assert cert._update_active(cs, W, held, {}, cf, DEFAULT_TOLERANCES) is False  # already held


@pytest.mark.parametrize("kind", ["box", "halfspace"])
def test_polish_adds_constraints_that_its_first_solve_violates(kind):
    """Start with the active constraints well inside (slack 0.05, beyond the hold threshold): the first
    KKT solve ignores them and violates them, the rounds must hold them one by one."""
    cons = LINEAR_CASES[kind]
    cs, band, v, c, Z = _banded_case(cons)
    W = Z.copy()
    if kind == "box":
        W = np.clip(W, cs.lower + 0.05, cs.upper - 0.05)
    else:
        nodes, unit, h = cs.halfspaces[0]
        un = unit / np.linalg.norm(unit)
        slack = (h - W[nodes] @ unit) / np.linalg.norm(unit)
        W[nodes] -= np.maximum(0.05 - slack, 0.0)[:, None] * un
    assert cert._active_at(cs, W, 1e-5) == {"bounds": {}, "rows": set()}
    P, pc = polish(cs, band, v, c, W)
    assert pc.ok, pc.describe()
    np.testing.assert_allclose(P, Z, rtol=0, atol=1e-9)


def test_polish_releases_a_bound_the_minimiser_leaves():
    """A box side that the start touches but the minimiser leaves (the data pull away from it)."""
    cons = [em.Box([-10.0, -10.0], [10.0, 1.2])]
    cs, band, v, c, Z = _banded_case(cons)
    inside = Z[:, 1] < 1.15  # nodes well below the top side at the minimiser
    assert inside.sum() >= 2 and Z[:, 1].max() < 1.2
    W = Z.copy()
    W[inside, 1] = 1.2 - 1e-7  # start them at the top side, within the hold threshold
    held = cert._active_at(cs, W, 1e-5)
    assert {(int(i), 1) for i in np.flatnonzero(inside)} <= set(held["bounds"])
    P, pc = polish(cs, band, v, c, W)
    assert pc.ok, pc.describe()
    np.testing.assert_allclose(P, Z, rtol=0, atol=1e-9)


def test_active_at_by_hand():
    cons = [em.ViaPoint([0.3, 0.4], node=1), em.Box([-0.5, -0.3], [0.4, 0.6]), em.HalfSpace([0.0, 1.0], 0.5)]
    cs = compile_constraints(cons, N, D)
    Z = np.zeros((N, D))
    Z[1] = [0.45, 0.7]  # pinned: left out even though it is outside
    Z[2] = [0.4 - 1e-6, -0.3 + 1e-6]  # both sides of node 2 within the threshold
    Z[3] = [-0.5 - 1.0, 0.0]  # violated lower side
    Z[4] = [0.0, 0.5 - 1e-6]  # the half-space (and the box top at 0.6 is 0.1 away)
    Z[5] = [0.0, 0.5 - 1e-3]  # beyond the threshold
    held = cert._active_at(cs, Z, 1e-5)
    assert held["bounds"] == {(2, 0): +1, (2, 1): -1, (3, 0): -1}
    assert held["rows"] == {("halfspace", (0, 4))}
    # a coordinate within the threshold of both sides (a flat box) is held at its upper side
    flat = compile_constraints([em.Box([0.0, -1.0], [0.0, 1.0], nodes=[0])], N, D)
    assert cert._active_at(flat, np.zeros((N, D)), 1e-5)["bounds"] == {(0, 0): +1}


@pytest.mark.parametrize("kind", ["tube", "ball"])
def test_polish_reaches_a_certified_cone_answer_with_stiffness(kind):
    """With a stiffness band the cone M-step has no closed form; certify is the judge (it is held to the
    closed forms above). Repeated polish from the projected data reaches a certified answer, and a
    perturbed copy of it is polished back to the same nodes."""
    v, c = _data(0)
    free = c / v[:, None]
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    ref = np.column_stack([np.linspace(-1, 1, 50), np.zeros(50)])
    cons = [em.Tube(ref, 0.5)] if kind == "tube" else [em.ViaPoint(free[4] + [0.15, 0.0], node=4, radius=0.1)]
    cs = compile_constraints(cons, N, D)
    P = cs.make_feasible(free)[0]
    for _ in range(8):
        P, pc = polish(cs, band, v, c, P)
        if pc.ok:
            break
    assert pc.ok, pc.describe()
    assert certify(cs, band, v, c, P).ok
    assert max(pc.multipliers["rows"].values()) > 1e-3  # the cone is active
    W = P + 1e-7 * np.random.default_rng(1).normal(size=P.shape)
    P2, pc2 = polish(cs, band, v, c, W)
    assert pc2.ok, pc2.describe()
    np.testing.assert_allclose(P2, P, rtol=0, atol=1e-6)


def _dual_by_hand(cs, band, v, c, Z, m):
    """f(Z) - q(lambda), q the Lagrangian's minimum for the certificate's multipliers ``m`` (dense, pinned
    nodes held at their positions): the definition the gap must meet."""
    n_, d = Z.shape
    A = band_to_dense(band) + np.diag(v)
    lin = np.zeros((n_, d))  # linear terms of the constraints in L
    const = 0.0
    diag = np.zeros(n_)  # cones (|z - q|^2 - r^2) / (2 r): lambda / (2 r) on A's diagonal
    bm = m["bounds"]
    up = np.where(bm > 0, cs.upper, 0.0)
    lo = np.where(bm < 0, cs.lower, 0.0)
    lin += bm
    const -= float((bm * np.where(bm > 0, up, lo)).sum())
    for (kind, (a, b)), lam in m["rows"].items():
        if kind == "halfspace":
            nodes, unit, h = cs.halfspaces[a]
            lin[nodes[b]] += lam * unit
            const -= lam * h
        else:
            if kind == "ball":
                i, q, r = cs.balls[a]
            else:
                nodes, centres, r = cs.tubes[a]
                i, q = int(nodes[b]), centres[b]
            diag[i] += lam / (2 * r)
            lin[i] -= lam * q / r
            const += lam * (q @ q - r * r) / (2 * r)
    keep = np.ones(n_, bool)
    keep[sorted(cs.pins)] = False
    H = A + np.diag(diag)
    rhs = c - 0.5 * lin - H[:, ~keep] @ Z[~keep]
    Y = Z.copy()
    Y[keep] = np.linalg.solve(H[np.ix_(keep, keep)], rhs[keep])

    def lagrangian(W):
        return float(np.sum(W * (H @ W)) - 2 * np.sum(c * W) + np.sum(lin * W)) + const

    return _energy(band, v, c, Z) - lagrangian(Y)


CORNER = [em.Box([-np.inf, 0.3], [np.inf, np.inf]), em.HalfSpace([-1.0, 0.0], 0.8), em.HalfSpace([1.0, 0.0], 0.8)]


@pytest.mark.parametrize("case", ["corner", "box", "pins-and-corner", "halfspace"])
def test_the_gap_is_f_minus_the_dual_bound_of_its_own_multipliers(case):
    """At feasible answers that are not optimal (so the multipliers, the complementarity terms and the
    stationarity residual are all far from zero), gap = f(Z) - q(lambda) exactly, and it bounds f(Z) - f*."""
    cons = {
        "corner": CORNER,
        "box": LINEAR_CASES["box"],
        "pins-and-corner": [*CORNER, em.ViaPoint([0.1, 0.6], node=5)],
        "halfspace": LINEAR_CASES["halfspace"],
    }[case]
    cs, band, v, c, Zs = _banded_case(cons)
    cf = certify(cs, band, v, c, Zs)
    assert cf.ok, cf.describe()
    if case != "halfspace" and case != "box":
        # nodes 0 and N - 1 sit in corners: a half-space and the lower bound both active on one node
        assert Zs[0, 1] == pytest.approx(0.3, abs=1e-12) and Zs[0, 0] == pytest.approx(-0.8, abs=1e-12)
        assert cf.multipliers["bounds"][0, 1] < -1e-3 and cf.multipliers["rows"][("halfspace", (0, 0))] > 1e-3
    f_star = _energy(band, v, c, Zs)
    rng = np.random.default_rng(4)
    for step in (1e-3, 3e-2):
        W = cs.make_feasible(Zs + step * rng.normal(size=Zs.shape))[0]
        assert certify(cs, band, v, c, W).primal <= 1e-12
        cw = certify(cs, band, v, c, W, tol=Tolerances(active=1e-2))
        want = _dual_by_hand(cs, band, v, c, W, cw.multipliers)
        assert cw.gap == pytest.approx(want, rel=1e-9, abs=1e-13)
        assert cw.gap >= _energy(band, v, c, W) - f_star - 1e-12


def test_the_gap_of_a_cone_answer_is_f_minus_its_dual_bound():
    v0, c0 = _data(0)
    free = c0 / v0[:, None]
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    cons = [em.ViaPoint(free[4] + [0.15, 0.0], node=4, radius=0.1), em.HalfSpace([0.0, 1.0], 0.9)]
    cs = compile_constraints(cons, N, D)
    W = cs.make_feasible(free)[0]
    for active in (1e-9, 1e-1):
        cw = certify(cs, band, v0, c0, W, tol=Tolerances(active=active))
        assert cw.gap == pytest.approx(_dual_by_hand(cs, band, v0, c0, W, cw.multipliers), rel=1e-9, abs=1e-13)


def test_scales_of_an_all_zero_problem_and_primal_of_interior_answers():
    cs = compile_constraints([em.Box([-1.0, -1.0], [1.0, 1.0]), em.HalfSpace([1.0, 0.0], 5.0)], N, D)
    band = np.zeros((3, N))
    z = np.zeros((N, D))
    cf = certify(cs, band, np.ones(N), z, z)
    assert cf.scale == 1.0 and cf.energy_scale == 1.0 and cf.ok and cf.primal == 0.0
    cs2 = compile_constraints([em.Box([-1.0, -1.0], [1.0, 1.0])], N, D)  # the compiled bounds-only pass
    cf2 = certify(cs2, band, np.ones(N), z, z)
    assert cf2.scale == 1.0 and cf2.energy_scale == 1.0 and cf2.ok and cf2.primal == 0.0
    # two pins missed by different amounts: the primal violation is the larger miss
    cs3 = compile_constraints([em.ViaPoint([0.0, 0.0], node=2), em.ViaPoint([0.0, 0.0], node=6)], N, D)
    Z = np.zeros((N, D))
    Z[2] = [3e-4, 4e-4]
    Z[6] = [0.0, 2e-4]
    for extra in ([], [em.HalfSpace([1.0, 0.0], 5.0)]):
        cs3 = compile_constraints([em.ViaPoint([0.0, 0.0], node=2), em.ViaPoint([0.0, 0.0], node=6), *extra], N, D)
        assert certify(cs3, band, np.ones(N), Z, Z).primal == pytest.approx(5e-4, rel=1e-12)


def test_active_at_holds_a_constraint_met_exactly_at_threshold_zero():
    """``slack <= threshold``: with threshold 0 a node exactly on a bound or a half-space is held."""
    cons = [em.Box([-0.5, -0.25], [0.5, 0.75]), em.HalfSpace([0.0, 1.0], 0.5, nodes=[4])]
    cs = compile_constraints(cons, N, D)
    Z = np.zeros((N, D))
    Z[2] = [0.5, -0.25]  # on the upper side of x and the lower side of y, exactly
    Z[4] = [0.0, 0.5]  # on the half-space y <= 0.5, exactly
    held = cert._active_at(cs, Z, 0.0)
    assert held["bounds"] == {(2, 0): +1, (2, 1): -1}
    assert held["rows"] == {("halfspace", (0, 0))}


@pytest.mark.parametrize("target", [1e-4, 1e-2, 0.5])
@pytest.mark.parametrize("far", ["box", "halfspace"])
def test_the_stationarity_gap_is_exact_unless_its_bound_is_negligible(far, target):
    """Nothing active: gap = (1/4) s^T A^-1 s (A = K + diag v, s = 2 (A W - c)). The shortcut
    |s|^2 / (4 min v) may replace it only when that bound is below 1e-3 x the gap tolerance x energy
    scale; then the gap lies between the exact value and the bound. Small data (energy scale << 1)
    and a residual placed at ``target`` x the gap tolerance, below and above the shortcut's limit."""
    cons = [em.Box([-50.0, -50.0], [50.0, 50.0])] if far == "box" else [em.HalfSpace([1.0, 0.0], 50.0)]
    v, c = _data()
    c = 0.01 * c
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    cs = compile_constraints(cons, N, D)
    A = band_to_dense(band) + np.diag(v)
    Z = np.linalg.solve(A, c)
    delta = np.random.default_rng(3).normal(size=Z.shape)
    s1 = 2.0 * A @ delta
    e0 = certify(cs, band, v, c, Z + 1e-9 * delta).energy_scale
    W = Z + np.sqrt(target * DEFAULT_TOLERANCES.gap * e0 / (0.25 * np.sum(s1 * s1) / v.min())) * delta
    cf = certify(cs, band, v, c, W)
    assert cf.energy_scale < 0.01 and cf.complementarity == 0.0 and cf.primal == 0.0
    s = 2.0 * (A @ W - c)
    exact = 0.25 * float(np.sum(s * np.linalg.solve(A, s)))
    bound = 0.25 * float(np.sum(s * s)) / v.min()
    assert bound > 1.2 * exact  # the two differ, so the test tells which was returned
    negligible = 1e-3 * DEFAULT_TOLERANCES.gap * cf.energy_scale
    if bound > negligible:
        assert cf.gap == pytest.approx(exact, rel=1e-6, abs=0.0)
    else:
        assert exact * (1 - 1e-9) <= cf.gap <= bound * (1 + 1e-12)


def test_tolerances_scale_with_the_problem():
    """Large data (scale, energy scale >> 1): an answer with stationarity 1e-6 and gap ~1e-12 is
    within tol.dual x scale and tol.gap x energy scale, and not within them divided by the scales."""
    for cons in ([em.Box([-5e3, -5e3], [5e3, 5e3])], [em.HalfSpace([1.0, 0.0], 5e3)]):
        v, c = _data()
        c = 100.0 * c
        band = ElasticMap.create(N, LAM, MU).stiffness_band()
        cs = compile_constraints(cons, N, D)
        A = band_to_dense(band) + np.diag(v)
        delta = np.random.default_rng(4).normal(size=(N, D))
        W = np.linalg.solve(A, c) + 1e-6 * delta / np.abs(2.0 * A @ delta).max()
        cf = certify(cs, band, v, c, W)
        tol = DEFAULT_TOLERANCES
        assert cf.scale > 100 and cf.energy_scale > 1e3
        assert tol.dual / cf.scale < cf.stationarity <= tol.dual * cf.scale
        assert tol.gap / cf.energy_scale < cf.gap <= tol.gap * cf.energy_scale
        assert cf.ok is True


def test_every_node_pinned_has_no_gap():
    """Every node pinned where the data pull elsewhere: the pins' multipliers take the whole
    gradient, nothing is left to a gap; with a half-space, too (certify's own path)."""
    v, c = _data()
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    Z = np.column_stack([np.linspace(0.0, 0.5, N), np.zeros(N)])
    pins = [em.ViaPoint(Z[k], node=k) for k in range(N)]
    for extra in ([], [em.HalfSpace([1.0, 0.0], 5.0)]):
        cs = compile_constraints(pins + extra, N, D)
        cf = certify(cs, band, v, c, Z)
        assert cf.gap == 0.0 and cf.stationarity == 0.0 and cf.ok is True
        grad = 2.0 * ((band_to_dense(band) + np.diag(v)) @ Z - c)
        np.testing.assert_allclose(cf.multipliers["pins"], -grad, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    "cons",
    [
        [em.ViaPoint([-1.0, 0.2], node=0), em.HalfSpace([0.0, 1.0], 0.2)],  # a pinned node on the half-space, first
        [em.Box([-0.75, -0.25], [0.75, 0.6]), em.HalfSpace([1.0, 0.0], 50.0)],  # bounds through certify's own path
        [em.Box([-0.5, -np.inf], [0.5, 0.6]), em.HalfSpace([-1.0, 1.0], 0.3)],
    ],
    ids=["pinned-on-the-row", "box-with-far-row", "box-and-row"],
)
def test_reference_minimisers_with_rows_are_certified(cons):
    """The reference minimiser is certified when a pinned node lies on an active half-space (its
    row is skipped, the others still get multipliers) and when bounds go through certify's row path
    (complementarity from the active side's slack)."""
    cs, band, v, c, Z = _banded_case(cons)
    cf = certify(cs, band, v, c, Z)
    assert cf.ok is True, cf.describe()
    assert cf.complementarity <= 1e-9 * cf.scale
    assert abs(cf.gap) <= 1e-9 * cf.energy_scale
    assert np.any(cf.multipliers["bounds"] != 0.0) or any(lam > 0 for lam in cf.multipliers["rows"].values())


def test_row_multipliers_are_keyed_by_kind():
    """The certificate's row multipliers are keyed ("tube" | "ball" | "halfspace", (constraint, row))."""
    centres = np.column_stack([np.linspace(-1.0, 1.0, N), np.zeros(N)])
    cons = [em.HalfSpace([0.0, 1.0], 1.0), em.Tube(centres, 0.25)]
    cs = compile_constraints(cons, N, D)
    v, c = _data()
    band = ElasticMap.create(N, LAM, MU).stiffness_band()
    Z = centres.copy()
    Z[:, 1] = 0.25  # every node on the tube's surface
    Z[3, 1] = 1.0  # node 3 on the half-space (outside the tube: not certified, but keyed)
    kinds = {key[0] for key in certify(cs, band, v, c, Z).multipliers["rows"]}
    assert kinds == {"tube", "halfspace"}


def _project_onto_disk_and_half_plane(a, q, r, normal, offset):
    """The nearest point to a of {|z - q| <= r} and {normal . z <= offset} in 2-D (by cases)."""
    s = np.linalg.norm(normal)
    n, b = normal / s, offset / s
    dist = np.linalg.norm(a - q)
    p1 = a if dist <= r else q + (a - q) * (r / dist)
    if n @ p1 <= b:
        return p1, "disk"
    p2 = a - max(n @ a - b, 0.0) * n
    if np.linalg.norm(p2 - q) <= r:
        return p2, "plane"
    foot = q - (n @ q - b) * n
    h = np.sqrt(r * r - np.sum((foot - q) ** 2))
    t = np.array([-n[1], n[0]])
    ends = [foot + h * t, foot - h * t]
    return min(ends, key=lambda e: np.linalg.norm(e - a)), "corner"


def test_polish_of_a_narrow_tube_far_from_the_data_with_a_slanted_half_space():
    """Zero stiffness (each node on its own: the answer is the projection of its data optimum onto its tube
    disk and the half-plane), the nodes' optima up to 8 radii from the tube's centres, and a non-axis-aligned
    half-space held at some of them: held half-space rows sort before the tube rows, and every tube still
    needs its curvature for the Newton step to converge."""
    N, D = 10, 2
    rng = np.random.default_rng(4)
    v = rng.uniform(0.2, 1.0, N)
    a = np.column_stack([np.linspace(-1.0, 1.0, N), 0.8 * np.sin(np.linspace(0.0, 3.0, N))])
    band = np.zeros((3, N))
    ref_line = np.column_stack([np.linspace(-1.5, 1.5, 60), np.zeros(60)])
    r = float(np.abs(a[:, 1]).max()) / 8.0
    normal = np.array([1.0, 1.0])
    tube = em.Tube(ref_line, r)
    centres = tube.centres(N)
    # a half-plane at each of the three nodes whose optimum lies furthest along the normal, cutting its
    # disk halfway between the centre and the disk's nearest point to the optimum
    nhat = normal / np.linalg.norm(normal)
    u = [(p - q) / np.linalg.norm(p - q) for p, q in zip(a, centres)]
    picked = np.argsort([nhat @ ui for ui in u])[-3:]
    offsets = {int(k): float(np.linalg.norm(normal) * (nhat @ centres[k] + 0.5 * r * (nhat @ u[k]))) for k in picked}
    halfspaces = [em.HalfSpace(normal, off, nodes=[k]) for k, off in offsets.items()]
    cs = compile_constraints([tube, *halfspaces], N, D)
    assert cs.halfspaces and cs.tubes  # a row, not a bound
    exact, cases = np.empty_like(a), []
    for i in range(N):
        if i in offsets:
            exact[i], case = _project_onto_disk_and_half_plane(a[i], centres[i], r, normal, offsets[i])
            cases.append(case)
        else:
            exact[i] = centres[i] + r * u[i] if np.linalg.norm(a[i] - centres[i]) > r else a[i]
    assert "disk" not in cases, cases
    assert max(np.linalg.norm(a[i] - centres[i]) for i in range(N)) > 4 * r
    assert certify(cs, band, v, v[:, None] * a, exact).ok
    W = exact + 1e-7 * rng.normal(size=exact.shape)
    assert not certify(cs, band, v, v[:, None] * a, W).ok
    P, pc = polish(cs, band, v, v[:, None] * a, W)
    assert pc.ok, pc.describe()
    np.testing.assert_allclose(P, exact, rtol=0, atol=1e-10)


def test_polish_with_a_node_without_data_solves_its_singular_kkt_system():
    """Zero stiffness and no data at node 3: its row of the KKT matrix is zero, the sparse LU refuses the
    singular system and the minimum-norm least-squares step leaves node 3 where it is; the other nodes
    reach their closed-form answers (a ball far from node 6's optimum)."""
    v, c = _data(0)
    v[3], c[3] = 0.0, 0.0
    free = np.where(v[:, None] > 0, c / np.where(v > 0, v, 1.0)[:, None], 0.0)
    q, r = free[6] + [0.9, 0.0], 0.3  # node 6's optimum three radii from the centre
    cs = compile_constraints([em.ViaPoint(q, node=6, radius=r)], N, D)
    band = np.zeros((3, N))
    exact = free.copy()
    exact[6] = _project_ball(free[6], q, r)
    rng = np.random.default_rng(5)
    W = exact + 1e-7 * rng.normal(size=exact.shape)
    W[3] = [0.25, -0.5]  # any point minimises at node 3
    assert not certify(cs, band, v, c, W).ok
    P, pc = polish(cs, band, v, c, W)
    assert pc.ok, pc.describe()
    np.testing.assert_allclose(np.delete(P, 3, axis=0), np.delete(exact, 3, axis=0), rtol=0, atol=1e-10)
    np.testing.assert_allclose(P[3], W[3], rtol=0, atol=1e-12)


def test_polish_judges_by_the_tolerances_it_is_given():
    """Tolerances no answer in floating point meets: polish reports not ok, with the certificate certify gives
    under those tolerances (at the start when no round runs, at its best answer otherwise)."""
    cs, band, v, c, Z = _banded_case(LINEAR_CASES["mixed"])
    assert certify(cs, band, v, c, Z).ok
    strict = Tolerances(primal=1e-300, dual=1e-300, gap=1e-300)
    P0, pc0 = polish(cs, band, v, c, Z, tol=strict, rounds=0)
    np.testing.assert_array_equal(P0, Z)
    assert not pc0.ok
    assert cert._badness(pc0, strict) == cert._badness(certify(cs, band, v, c, Z, strict), strict)
    P, pc = polish(cs, band, v, c, Z, tol=strict)
    assert not pc.ok
    assert cert._badness(pc, strict) == cert._badness(certify(cs, band, v, c, P, strict), strict)
    np.testing.assert_allclose(P, Z, rtol=0, atol=1e-9)
