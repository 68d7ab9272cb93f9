"""The polish of ball and tube answers (via-point radii, tubes: ||z_i - q|| <= r) when a node's free
optimum lies far outside the sphere (rho / r up to 20, rho its distance from the centre): the polish's
Newton step on the cones' KKT conditions against an independent reference, a dense second-order cone
program solved by cvxpy with Clarabel, its active cones then made exact by a root find on the dense
KKT system. The curvature-free step that came before it
was a fixed-point iteration with factor |1 - rho / r| and diverged beyond rho = 2 r."""

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import root

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints
from elmap_cvx.core.model import ElasticMap, band_to_dense
from elmap_cvx.solvers.certificate import certify, polish

N, D = 10, 2


def _problem(seed, stiff):
    """Random data weights v (N,) and pulls c (N, D), and a stiffness band (zero when not ``stiff``)."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.2, 1.0, N)
    target = np.column_stack([np.linspace(-1.0, 1.0, N), np.sin(np.linspace(0.0, 3.0, N))])
    target = target + 0.1 * rng.normal(size=target.shape)
    band = ElasticMap.create(N, 0.05, 0.02).stiffness_band() if stiff else np.zeros((3, N))
    return v, v[:, None] * target, band


def _reference(v, c, band, cs):
    """min tr(Z^T A Z) - 2 tr(c^T Z) s.t. every ball and tube of ``cs``, A = diag(v) + band (dense):
    Clarabel's answer (an interior-point method, good to about 1e-7 here), then its active cones made
    exact by a root find on the dense KKT system 2 (A Z - c)_i + nu_j (z_i - q_j) = 0,
    (|z_i - q_j|^2 - r_j^2) / 2 = 0 (scipy's hybr, Clarabel's duals as the start), checked: nu >= 0,
    the inactive cones strictly satisfied, the residual at round-off."""
    A = band_to_dense(band) + np.diag(v)
    L = np.linalg.cholesky(A)
    cones = [(int(k), np.asarray(q, float), float(r)) for k, q, r in cs.balls]
    for nodes, centres, r in cs.tubes:
        cones += [(int(i), np.asarray(q, float), float(r)) for i, q in zip(nodes, centres)]
    Z = cp.Variable((N, D))
    cons = [cp.norm(Z[k] - q) <= r for k, q, r in cones]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(L.T @ Z) - 2.0 * cp.sum(cp.multiply(c, Z))), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert prob.status == cp.OPTIMAL, prob.status
    Z0 = Z.value
    active = [j for j, (k, q, r) in enumerate(cones) if np.linalg.norm(Z0[k] - q) >= r - 1e-6]
    # Clarabel's dual of |z - q| <= r, converted to the multiplier of (|z - q|^2 - r^2) / 2
    nu0 = [float(cons[j].dual_value) / cones[j][2] for j in active]

    def kkt(x):
        Zx, nu = x[: N * D].reshape(N, D), x[N * D :]
        grad = 2.0 * (A @ Zx - c)
        feas = []
        for lam, j in zip(nu, active):
            k, q, r = cones[j]
            grad[k] += lam * (Zx[k] - q)
            feas.append(0.5 * (np.sum((Zx[k] - q) ** 2) - r * r))
        return np.concatenate([grad.reshape(-1), feas])

    sol = root(kkt, np.concatenate([Z0.reshape(-1), nu0]), method="hybr", options={"xtol": 1e-15})
    x = sol.x
    assert np.abs(kkt(x)).max() <= 1e-12, np.abs(kkt(x)).max()
    Zr, nu = x[: N * D].reshape(N, D), x[N * D :]
    assert (nu > 0).all()
    assert all(np.linalg.norm(Zr[k] - q) < r for j, (k, q, r) in enumerate(cones) if j not in active)
    assert np.abs(Zr - Z0).max() <= 1e-5  # the two agree before the refinement's last digits
    return Zr


def _balls(v, c, band, seed):
    """Via-point balls at three nodes, each centre placed so that the node's optimum without the ball
    (the other nodes free) lies rho = ratio x r from it, ratio drawn from [0.5, 20]."""
    rng = np.random.default_rng(100 + seed)
    free = np.linalg.solve(band_to_dense(band) + np.diag(v), c)
    cons, ratios = [], []
    for k in rng.choice(np.arange(1, N - 1), size=3, replace=False):
        r, ratio = rng.uniform(0.02, 0.3), rng.uniform(0.5, 20.0)
        angle = rng.uniform(0, 2 * np.pi)
        cons.append(em.ViaPoint(free[k] - ratio * r * np.array([np.cos(angle), np.sin(angle)]), node=int(k), radius=r))
        ratios.append(ratio)
    return cons, ratios


def _tube(v, c, band, seed):
    """A tube about the line y = 0 of radius r, the nodes' free optima up to 20 r away."""
    rng = np.random.default_rng(200 + seed)
    free = np.linalg.solve(band_to_dense(band) + np.diag(v), c)
    r = np.abs(free[:, 1]).max() / rng.uniform(2.0, 20.0)
    ref = np.column_stack([np.linspace(-1.5, 1.5, 60), np.zeros(60)])
    return [em.Tube(ref, r)], [float(np.abs(free[:, 1]).max() / r)]


@pytest.mark.parametrize("stiff", [False, True], ids=["separable", "stiffness"])
@pytest.mark.parametrize("kind", ["balls", "tube"])
@pytest.mark.parametrize("seed", range(6))
def test_polish_reaches_the_conic_reference_for_far_optima(seed, kind, stiff):
    v, c, band = _problem(seed, stiff)
    cons, ratios = (_balls if kind == "balls" else _tube)(v, c, band, seed)
    cs = compile_constraints(cons, N, D)
    ref = _reference(v, c, band, cs)
    assert max(ratios) > 2.0  # some node beyond the reach of the curvature-free step
    rng = np.random.default_rng(300 + seed)
    starts = [ref + noise * rng.normal(size=ref.shape) for noise in (1e-7, 1e-4)]
    for W in starts:
        assert not certify(cs, band, v, c, W).ok  # there is something to repair
    # the data's own optima pushed onto the cones (the answer itself when there is no stiffness)
    starts.append(cs.make_feasible(c / v[:, None])[0])
    assert certify(cs, band, v, c, starts[-1]).ok is not stiff
    for W in starts:
        P, pc = polish(cs, band, v, c, W)
        assert pc.ok, (ratios, pc.describe())
        assert certify(cs, band, v, c, P).ok  # what polish reports is what certify says
        np.testing.assert_allclose(P, ref, rtol=0, atol=1e-8)


def test_one_node_far_outside_its_ball_is_the_closed_form_projection():
    """Zero stiffness: node k minimises v_k |z - a|^2 on its own, the answer is a's projection onto the
    ball, q + (a - q) r / |a - q|, for rho / r from 0.5 to 20 (the ball inactive below 1)."""
    v, c, band = _problem(0, stiff=False)
    a = c[4] / v[4]
    for ratio in (0.5, 1.5, 2.5, 5.0, 20.0):
        r = 0.05
        q = a - ratio * r * np.array([0.6, 0.8])
        cs = compile_constraints([em.ViaPoint(q, node=4, radius=r)], N, D)
        exact = c / v[:, None]
        if ratio > 1:
            exact[4] = q + (a - q) * (r / np.linalg.norm(a - q))
        W = exact + 1e-7 * np.random.default_rng(1).normal(size=exact.shape)
        P, pc = polish(cs, band, v, c, W)
        assert pc.ok, (ratio, pc.describe())
        np.testing.assert_allclose(P, exact, rtol=0, atol=1e-12)
