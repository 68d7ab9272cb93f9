"""The paper's DMP (Pastor et al. 2009, LWR forcing term): checked against equations derived here.

Derivations used below (time in units of tau, s(t) = exp(-alpha t / tau)):

* kernels: c_0 = 1, c_{n-1} = cutoff, psi_i(c_{i+1}) = activation.
* LWR slope of kernel i: argmin_w sum_k psi_i(s_k) (f_k - w s_k)^2 (+ a 1e-10 ridge).
* a new goal g' = g + dg changes the rollout by e(t) with
  tau^2 e'' + D tau e' + K e = K dg (1 - s(t)), e(0) = e'(0) = 0 (the forcing term cancels);
  a new start x0' = x0 + dx0 by tau^2 e'' + D tau e' + K e = K dx0 s(t), e(0) = dx0, e'(0) = 0.
* for t >> tau the phase and the forcing term vanish and x -> g (poles of r^2 + D r + K in the left half plane).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from elmap_cvx.baselines import BASELINES, PastorDMP, make
from elmap_cvx.baselines.pastor_dmp import five_point_derivatives, kernel_centres_widths
from elmap_cvx.metrics import rmse


def reach(T: int = 1000) -> np.ndarray:
    """A 2-D rest-to-rest reach with one bump: x follows a minimum-jerk law, y a smooth hump."""
    t = np.linspace(0.0, 1.0, T)
    u = 10 * t**3 - 15 * t**4 + 6 * t**5
    return np.column_stack([2.0 * u, 0.5 * np.sin(np.pi * u) ** 2])


def test_registered_beside_the_library_dmp():
    assert BASELINES["pastor-dmp"] is PastorDMP and "dmp" in BASELINES
    m = make("pastor-dmp")
    assert (m.n_kernels, m.K, m.D, m.cutoff, m.activation) == (20, 50.0, 12.5, 0.001, 0.1)


def test_kernel_centres_and_widths():
    c, h = kernel_centres_widths(20, cutoff=0.001, activation=0.1)
    assert np.isclose(c[0], 1.0) and np.isclose(c[-1], 0.001)
    assert np.allclose(np.diff(np.log(c)), np.log(0.001) / 19)  # equally spaced in time
    psi_next = np.exp(-((c[1:] - c[:-1]) ** 2) / h[:-1])
    assert np.allclose(psi_next, 0.1)


def test_five_point_derivatives_exact_on_a_quartic():
    dt = 0.01
    t = np.arange(60) * dt
    x = t**4 - 2 * t**3 + t
    v, a = five_point_derivatives(x, dt)
    inner = slice(6, -6)  # away from the rest-extension at both ends
    assert np.allclose(v[inner], 4 * t[inner] ** 3 - 6 * t[inner] ** 2 + 1, atol=1e-10)
    # a 5-point stencil of a 5-point stencil is exact up to degree 4 except for its O(dt^4) term
    assert np.allclose(a[inner], 12 * t[inner] ** 2 - 12 * t[inner], atol=1e-3)


def test_lwr_slopes_are_the_weighted_least_squares_fit():
    X = reach(400)
    m = PastorDMP().fit(X)
    s, f = m.phases_, m.target_
    psi = m.kernels(s)
    for i in range(m.n_kernels):
        sw = np.sqrt(psi[:, i])
        w, *_ = np.linalg.lstsq((sw * s)[:, None], sw[:, None] * f, rcond=None)
        # the 1e-10 ridge shifts the slope by the factor 1 / (1 + 1e-10 / sum psi s^2)
        tol = 2e-10 / np.sum(psi[:, i] * s**2) + 1e-9
        assert np.allclose(m.weights_[i], w[0], rtol=tol, atol=1e-12)
    # the target is the transformation system solved for f
    tau, T = m.duration_, len(X)
    v, a = five_point_derivatives(X, tau / (T - 1))
    g, x0 = X[-1], X[0]
    expect = (tau**2 * a + m.D * tau * v) / m.K - (g - X) + (g - x0) * s[:, None]
    assert np.allclose(f, expect)


def test_reproduces_its_training_demo():
    X = reach()
    Y = PastorDMP().fit(X).reproduce()
    assert Y.shape == X.shape  # rolled out at the demonstration's sample count
    assert np.allclose(Y[0], X[0])
    size = np.linalg.norm(X.max(0) - X.min(0))
    assert rmse(X, Y) < 0.01 * size  # 20 kernels: the regression error of f dominates
    assert np.linalg.norm(Y[-1] - X[-1]) < 0.01 * size
    fine = PastorDMP(n_kernels=100).fit(X).reproduce()
    assert rmse(X, fine) < 0.001 * size  # more kernels, closer: the error is the regression's


def _linear_response(m: PastorDMP, rhs, e0: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """e(t) of tau^2 e'' + D tau e' + K e = rhs(t), e(0) = e0, e'(0) = 0, by scipy at tight tolerance."""
    tau, K, D = m.duration_, m.K, m.D

    def f(t, y):
        return [y[1], (rhs(t) - K * y[0] - D * tau * y[1]) / tau**2]

    t_eval = np.linspace(0.0, t_end, 201)
    sol = solve_ivp(f, (0.0, t_end), [e0, 0.0], t_eval=t_eval, rtol=1e-10, atol=1e-12)
    return sol.t, sol.y[0]


@pytest.mark.parametrize("K", [50.0, 400.0])
def test_new_goal_follows_the_derived_linear_response(K):
    X = reach(500)
    m = PastorDMP(K=K, substeps=40).fit(X)
    dg = np.array([0.3, -0.4])
    t, base, _ = m.rollout()
    _, moved, _ = m.rollout(goal=X[-1] + dg)
    for j in range(2):
        te, e = _linear_response(m, lambda tt: K * dg[j] * (1.0 - m.phase(tt)), 0.0, t[-1])
        got = np.interp(te, t, moved[:, j] - base[:, j])
        assert np.abs(got - e).max() < 2e-3 * abs(dg[j])


def test_new_start_follows_the_derived_linear_response():
    X = reach(500)
    m = PastorDMP(substeps=40).fit(X)
    dx0 = np.array([-0.2, 0.25])
    t, base, _ = m.rollout()
    _, moved, _ = m.rollout(start=X[0] + dx0)
    for j in range(2):
        te, e = _linear_response(m, lambda tt: m.K * dx0[j] * m.phase(tt), dx0[j], t[-1])
        got = np.interp(te, t, moved[:, j] - base[:, j])
        assert np.abs(got - e).max() < 2e-3 * abs(dx0[j])


def test_converges_at_the_goal():
    X = reach(300)
    m = PastorDMP().fit(X)
    goal = X[-1] + np.array([0.5, 0.5])
    t, Y, V = m.rollout(start=X[0] - 0.3, goal=goal, periods=6.0)
    assert np.isclose(t[-1], 6.0 * m.duration_)
    assert np.linalg.norm(Y[-1] - goal) < 1e-8
    assert np.linalg.norm(V[-1]) < 1e-7
    # at t = tau it has not arrived yet at K = 50 (the reproductions of the paper stop there)
    assert np.linalg.norm(Y[len(X) - 1] - goal) > 1e-4


def test_duration_does_not_change_the_shape():
    X = reach(300)
    from elmap_cvx.core.demonstration import Demonstration

    a = PastorDMP().fit(X).reproduce()
    b = PastorDMP().fit(Demonstration(X, times=np.linspace(0.0, 4.0, 300))).reproduce()
    assert np.allclose(a, b, atol=1e-9)


def test_resampled_output_matches_native_rollout():
    X = reach(301)
    m = PastorDMP().fit(X)
    native = m.reproduce()
    half = m.reproduce(n_samples=151)
    assert np.allclose(half, native[::2])


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"K": 0.0}, "K"),
        ({"D": -1.0}, "D"),
        ({"n_kernels": 1}, "n_kernels"),
        ({"cutoff": 1.5}, "cutoff"),
        ({"activation": 0.0}, "activation"),
        ({"substeps": 0}, "substeps"),
    ],
)
def test_bad_parameters(kwargs, word):
    with pytest.raises(ValueError, match=word):
        PastorDMP(**kwargs)
