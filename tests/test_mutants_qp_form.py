"""Tests written for the mutants of elmap_cvx/solvers/qp_form.py (issue 18, tests/MUTANTS.md): the CSC
stiffness against the dense K kron I_d (full and upper pattern, explicit zeros, diagonal positions), the
constraint rows against the constraints they express, the shifted QP, the feasibility LP's three verdicts,
and every (P, q) against a dense evaluation of the M-step energy."""

import numpy as np
import pytest
import scipy.sparse as sp

from elmap_cvx.constraints import Box, HalfSpace, ViaPoint, compile_constraints
from elmap_cvx.core.model import ElasticMap, band_to_dense
from elmap_cvx.solvers.base import MStepProblem
from elmap_cvx.solvers.qp_form import QPForm, _stiffness_csc


def _band(N, lam=0.3, mu=0.7):
    return ElasticMap.create(N, lam=lam, mu=mu).stiffness_band()


def _problem(N, d, cons=(), band=None):
    band = _band(N) if band is None else band
    return MStepProblem(band, d, compile_constraints(list(cons), N, d))


def _dense_P(band, d, factor, v=None):
    A = band_to_dense(band) + (0.0 if v is None else np.diag(v))
    return factor * np.kron(A, np.eye(d))


@pytest.mark.parametrize("N", [1, 2, 3, 4, 7])
@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("upper", [False, True])
def test_stiffness_csc_is_the_dense_kron_with_its_full_pattern(N, d, upper):
    rng = np.random.default_rng(N * 10 + d)
    band = rng.uniform(0.5, 2.0, size=(3, N))  # any upper banded storage (unused corner entries too)
    band[0, :2] = 99.0  # the unused corner of the upper banded storage must never be read
    band[1, :1] = 99.0
    P, diag_pos = _stiffness_csc(band, d, 3.5, upper_only=upper)
    K = band_to_dense(band)  # ignores the unused corner
    want = 3.5 * np.kron(K, np.eye(d))
    want = np.triu(want) if upper else want
    assert isinstance(P, sp.csc_matrix) and P.shape == (N * d, N * d)
    np.testing.assert_array_equal(P.toarray(), want)
    assert P.has_sorted_indices
    # the pattern: every (i d + k, j d + k) with |i - j| <= 2 (only i <= j for the upper part), zeros kept
    pattern = np.kron(np.abs(np.subtract.outer(np.arange(N), np.arange(N))) <= 2, np.eye(d, dtype=bool))
    pattern = np.triu(pattern) if upper else pattern
    got = np.zeros((N * d, N * d), dtype=bool)
    for j in range(N * d):
        got[P.indices[P.indptr[j] : P.indptr[j + 1]], j] = True
    np.testing.assert_array_equal(got, pattern)
    assert P.nnz == pattern.sum()
    # the diagonal positions, in x order
    assert diag_pos.shape == (N * d,)
    for j in range(N * d):
        assert P.indices[diag_pos[j]] == j and P.indptr[j] <= diag_pos[j] < P.indptr[j + 1]
    np.testing.assert_array_equal(P.data[diag_pos], 3.5 * np.repeat(band[2], d))


def test_stiffness_csc_keeps_explicit_zeros():
    band = np.zeros((3, 5))
    for upper in (False, True):
        P, diag_pos = _stiffness_csc(band, 2, 2.0, upper_only=upper)
        assert P.data.size == P.indices.size > 0 and not P.data.any()
        assert P.data.size == (12 if upper else 19) * 2  # 5 + 4 + 3 upper entries per coordinate, 19 in all
        np.testing.assert_array_equal(P.indices[diag_pos], np.arange(10))


@pytest.mark.parametrize("scale", [1.0, 0.125, 3e4])
def test_cost_and_objective_against_a_dense_evaluation(scale):
    N, d = 9, 3
    band = _band(N)
    rng = np.random.default_rng(7)
    v = rng.uniform(0.0, 1.0, N)
    v[4] = 0.0
    c = rng.normal(size=(N, d))
    form = QPForm(_problem(N, d, band=band), scale)
    assert form.scale == scale and isinstance(form.scale, float)
    assert (form.n_nodes, form.dim, form.n) == (N, d, N * d)
    Pd = _dense_P(band, d, 2.0 * scale, v)
    P, q = form.cost(v, c)
    Pu, qu = form.cost(v, c, upper=True)
    np.testing.assert_allclose(P.toarray(), Pd, rtol=1e-15, atol=0)
    np.testing.assert_allclose(Pu.toarray(), np.triu(Pd), rtol=1e-15, atol=0)
    np.testing.assert_array_equal(q, -2.0 * scale * c.reshape(-1))
    np.testing.assert_array_equal(qu, q)
    Pdense, qdense = form.cost_dense(v, c)
    np.testing.assert_allclose(Pdense, Pd, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(qdense, q)
    # a second call with other shares: the template and the cached dense P are not changed
    v2 = v + 1.0
    np.testing.assert_allclose(form.cost_dense(v2, c)[0], _dense_P(band, d, 2.0 * scale, v2), rtol=1e-15, atol=0)
    np.testing.assert_allclose(form.cost(v2, c)[0].toarray(), _dense_P(band, d, 2.0 * scale, v2), rtol=1e-15, atol=0)
    np.testing.assert_array_equal(form.P_template().toarray(), _dense_P(band, d, 2.0 * scale))
    np.testing.assert_array_equal(form.P_template(upper=True).toarray(), np.triu(_dense_P(band, d, 2.0 * scale)))
    # P_values: the data array in the upper pattern by default, the full one on request
    np.testing.assert_array_equal(form.P_values(v), Pu.data)
    np.testing.assert_array_equal(form.P_values(v, upper=False), P.data)
    np.testing.assert_array_equal(form.diag_positions(upper=True), form._diag_upper)
    np.testing.assert_array_equal(form.diag_positions(), form._diag_full)
    # the objective: s [tr(Y^T (diag(v) + K) Y) - 2 tr(c^T Y)]
    for _ in range(3):
        Y = rng.normal(size=(N, d))
        want = scale * (np.sum(Y * ((band_to_dense(band) + np.diag(v)) @ Y)) - 2.0 * np.sum(c * Y))
        assert form.objective(Y.reshape(-1), v, c) == pytest.approx(want, rel=1e-13)
        assert form.objective(Y, v, c) == pytest.approx(want, rel=1e-13)  # (N, d) is flattened node-major
        assert isinstance(form.objective(Y, v, c), float)


def test_diagonal_and_q_take_integer_input_and_return_new_arrays():
    N, d = 4, 2
    form = QPForm(_problem(N, d), 0.5)
    v = np.array([1, 2, 3, 4])
    dg = form.diagonal(v)
    assert dg.dtype == float
    np.testing.assert_array_equal(dg, [1, 1, 2, 2, 3, 3, 4, 4])
    c = np.arange(8).reshape(4, 2)
    q = form.q(c)
    assert q.dtype == float
    np.testing.assert_array_equal(q, -np.arange(8.0))
    cf = c.astype(float)
    q2 = form.q(cf)
    q2[:] = 5.0
    np.testing.assert_array_equal(cf, np.arange(8.0).reshape(4, 2))  # q is a new array
    np.testing.assert_array_equal(form.objective(np.zeros(8), v, c), 0.0)


def test_constraint_rows_by_hand_and_copies():
    N, d = 6, 2
    cons = [
        ViaPoint([1.0, -2.0], node=1),
        ViaPoint([3.0, 4.0], node=4),
        HalfSpace([0.6, 0.8], 2.0, nodes=[2, 5]),
        Box([-1.0, -np.inf], [np.inf, 7.0], nodes=[0, 3]),
    ]
    prob = _problem(N, d, cons)
    form = QPForm(prob)
    A = form.A.toarray()
    want_A = np.zeros((4, N * d))
    for r, col in enumerate([2, 3, 8, 9]):
        want_A[r, col] = 1.0
    np.testing.assert_array_equal(A, want_A)
    np.testing.assert_array_equal(form.b, [1.0, -2.0, 3.0, 4.0])
    G = form.G.toarray()
    want_G = np.zeros((2, N * d))
    want_G[0, 4:6] = want_G[1, 10:12] = [0.6, 0.8]
    np.testing.assert_allclose(G, want_G, rtol=1e-15)
    np.testing.assert_allclose(form.h, [2.0, 2.0], rtol=1e-15)
    assert form.h.dtype == float and form.b.dtype == float
    assert isinstance(form.A, sp.csc_matrix) and isinstance(form.G, sp.csc_matrix)
    lb, ub = form.lb.reshape(N, d), form.ub.reshape(N, d)
    assert lb[0, 0] == lb[3, 0] == -1.0 and ub[0, 1] == ub[3, 1] == 7.0
    assert np.isneginf(lb[[0, 3], 1]).all() and np.isposinf(ub[[0, 3], 0]).all()
    # the rows are private copies: changing them does not change the constraint set, and back
    cs = prob.constraints
    lower_before = np.array(cs.lower, copy=True)
    form.lb[:] = 0.0
    form.ub[:] = 0.0
    form.b[:] = 0.0
    form.h[:] = 0.0
    np.testing.assert_array_equal(cs.lower, lower_before)
    np.testing.assert_array_equal(cs.pinned_positions(), [[1.0, -2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(cs.halfspace_rows()[2], [2.0, 2.0])
    dense = form.dense_constraints()
    np.testing.assert_array_equal(dense[0], G)
    np.testing.assert_array_equal(dense[2], A)
    assert dense[1] is form.h and dense[3] is form.b and dense[4] is form.lb and dense[5] is form.ub
    assert form.has_constraints


@pytest.mark.parametrize(
    "cons",
    [[ViaPoint([1.0, 2.0], node=0)], [HalfSpace([0.0, 1.0], 1.0)], [Box([-1.0, -1.0], [1.0, 1.0])]],
    ids=["pins", "halfspaces", "bounds"],
)
def test_each_constraint_kind_alone(cons):
    form = QPForm(_problem(5, 2, cons))
    assert form.has_constraints
    kinds = {"pins": form.A is not None, "halfspaces": form.G is not None, "bounds": form.lb is not None}
    assert sum(kinds.values()) == 1
    assert (form.b is not None) == kinds["pins"] and (form.h is not None) == kinds["halfspaces"]
    assert (form.ub is not None) == kinds["bounds"]
    assert form.is_feasible() is True
    dense = form.dense_constraints()
    assert [m is not None for m in dense] == [kinds["halfspaces"]] * 2 + [kinds["pins"]] * 2 + [kinds["bounds"]] * 2


def test_shifted_by_hand():
    N, d = 5, 2
    cons = [ViaPoint([1.0, 2.0], node=0), HalfSpace([0.0, 1.0], 3.0, nodes=[1, 2]), Box([-1.0, -2.0], [4.0, 5.0])]
    form = QPForm(_problem(N, d, cons), 2.0)
    rng = np.random.default_rng(3)
    v, c = rng.uniform(0.1, 1.0, N), rng.normal(size=(N, d))
    P, q = form.cost(v, c)
    x0 = rng.normal(size=(N, d))
    x = x0.reshape(-1)
    qs, hs, bs, lbs, ubs = form.shifted(P, q, x0)
    np.testing.assert_allclose(qs, q + P.toarray() @ x, rtol=1e-13)
    np.testing.assert_allclose(hs, form.h - form.G.toarray() @ x, rtol=1e-13)
    np.testing.assert_allclose(bs, form.b - form.A.toarray() @ x, rtol=1e-13)
    np.testing.assert_array_equal(lbs, form.lb - x)
    np.testing.assert_array_equal(ubs, form.ub - x)
    # the objective in dx differs from the original by a constant: same minimiser
    dx = rng.normal(size=N * d)
    f = lambda z: 0.5 * z @ (P @ z) + q @ z  # noqa: E731
    g = lambda z: 0.5 * z @ (P @ z) + qs @ z  # noqa: E731
    assert f(x + dx) - f(x) == pytest.approx(g(dx) - g(np.zeros_like(dx)), rel=1e-10)
    # a dense P gives the same; absent constraints stay None
    qs2 = form.shifted(P.toarray(), q, x)[0]
    np.testing.assert_allclose(qs2, qs, rtol=1e-13)
    free = QPForm(_problem(N, d))
    Pf, qf = free.cost(v, c)
    out = free.shifted(Pf, qf, x0)
    assert out[1:] == (None, None, None, None)
    np.testing.assert_allclose(out[0], qf + Pf @ x, rtol=1e-13)


def test_is_feasible_three_verdicts(monkeypatch):
    N, d = 5, 2
    # pins and a half-space on the same node that contradict each other: only the LP can tell
    bad = QPForm(_problem(N, d, [ViaPoint([0.0, 2.0], node=2)]))
    bad.G = sp.csc_matrix(np.eye(1, N * d, 2 * d + 1))
    bad.h = np.array([1.0])  # y_2 <= 1 but the pin says y_2 = 2
    assert bad.is_feasible() is False
    bad.h = np.array([2.0])  # exactly on the half-space: feasible
    assert bad.is_feasible() is True
    # bounds only (no G, no A): a box that holds, and one whose sides cross
    box = QPForm(_problem(N, d, [Box([-1.0, -1.0], [1.0, 1.0])]))
    assert box.is_feasible() is True
    box.lb = box.lb.copy()
    box.lb[3] = 2.0
    assert box.is_feasible() is False
    # lower bound only, upper free (and the other way round)
    one = QPForm(_problem(N, d, [Box([0.0, -np.inf], [np.inf, np.inf])]))
    assert one.is_feasible() is True
    pin = QPForm(_problem(N, d, [ViaPoint([-5.0, 5.0], node=1)]))
    pin.lb = np.full(N * d, -1.0)
    pin.ub = None
    assert pin.is_feasible() is False
    pin.lb, pin.ub = None, np.full(N * d, 1.0)
    assert pin.is_feasible() is False
    pin.ub = np.full(N * d, 10.0)
    assert pin.is_feasible() is True

    # no verdict from the LP solver: None
    import scipy.optimize

    class _Res:
        status = 4

    monkeypatch.setattr(scipy.optimize, "linprog", lambda *a, **k: _Res())
    assert box.is_feasible() is None


def test_scale_and_kinds_are_checked_with_messages():
    prob = _problem(4, 2)
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match=r"^objective scale must be a positive finite number, got "):
            QPForm(prob, bad)
    with pytest.raises(ValueError, match=r"^constraint kinds \['balls'\] have no QP form$"):
        QPForm(_problem(4, 2, [ViaPoint([0.0, 0.0], node=1, radius=0.5)]))
    assert QPForm(prob, 1e-300).scale == 1e-300
