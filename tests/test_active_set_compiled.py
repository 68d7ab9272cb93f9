"""The compiled active-set loop (solvers/active_set.py, Numba) against the NumPy loop it replaces and
against the M-step's KKT conditions, on random problems: boxes, pins, axis-aligned half-spaces, empty
clusters, and a singular free block (lambda = 0) that must be handed to the NumPy method."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints
from elmap_cvx.core.model import ElasticMap, band_to_dense
from elmap_cvx.solvers import MStepProblem, active_set, get

pytestmark = pytest.mark.skipif(active_set.numba is None, reason="numba is not installed")


def _problem(rng, N, d, lam, mu, empty_fraction=0.0):
    v = rng.uniform(0.2, 1.5, N)
    v[rng.random(N) < empty_fraction] = 0.0
    v /= max(v.sum(), 1e-300)
    centres = np.cumsum(rng.normal(0.0, 1.0, (N, d)), axis=0)
    return v, v[:, None] * centres, ElasticMap.create(N, lam, mu), centres


def _constraints(rng, centres, d):
    lo = centres.min(axis=0) + 0.3 * np.ptp(centres, axis=0) * rng.random(d)
    hi = centres.max(axis=0) - 0.3 * np.ptp(centres, axis=0) * rng.random(d)
    mid = 0.5 * (lo + hi)
    k = int(rng.integers(1, len(centres) - 1))
    normal = np.zeros(d)
    normal[0] = 1.0 if rng.random() < 0.5 else -1.0
    offset = float(normal[0] * (mid[0] + 0.1 * (hi[0] - lo[0]) * normal[0]))
    return [
        em.Box(lo, hi),
        em.ViaPoint(mid + 0.05 * (hi - lo) * (rng.random(d) - 0.5), node=0),
        em.ViaPoint(mid, node=k),
        em.HalfSpace(normal, offset),
    ]


def _solve(name, emap, cons, d, v, c, y_prev, compiled):
    saved = active_set.COMPILED
    active_set.COMPILED = compiled
    try:
        s = get(name)(MStepProblem(emap.stiffness_band(), d, compile_constraints(cons, emap.n_nodes, d), {}))
        Y = s.solve(v, c, y_prev)
        Y2 = s.solve(v, c, Y)  # the warm start of the next EM iteration
        return Y, Y2, s.multipliers
    finally:
        active_set.COMPILED = saved


@pytest.mark.parametrize("seed", range(12))
def test_compiled_loop_equals_the_numpy_loop_and_meets_kkt(seed):
    rng = np.random.default_rng(seed)
    N, d = int(rng.integers(5, 80)), int(rng.integers(1, 4))
    v, c, emap, centres = _problem(
        rng, N, d, 10.0 ** rng.uniform(-3, 0), 10.0 ** rng.uniform(-4, -1), empty_fraction=0.3 * rng.random()
    )
    cons = _constraints(rng, centres, d)
    Yc, Yc2, lam = _solve("active-set", emap, cons, d, v, c, centres, True)
    Yn, Yn2, _ = _solve("active-set", emap, cons, d, v, c, centres, False)
    scale = 1.0 + np.abs(Yn).max()
    np.testing.assert_allclose(Yc, Yn, atol=1e-11 * scale)
    np.testing.assert_allclose(Yc2, Yn2, atol=1e-11 * scale)
    # KKT of min tr(Y^T A Y) - 2 tr(c^T Y) on the box, the pins and the half-space (checked densely)
    A = band_to_dense(emap.stiffness_band()) + np.diag(v)
    box, pins = cons[0], cons[1:3]
    assert np.all(Yc >= box.lower - 1e-12 * scale) and np.all(Yc <= box.upper + 1e-12 * scale)
    for p in pins:
        np.testing.assert_array_equal(Yc[p.node], p.position)
    hs = cons[3]
    assert np.all(Yc @ hs.normal <= hs.offset + 1e-12 * scale)
    np.testing.assert_allclose(A @ Yc2 - c + lam, 0.0, atol=1e-12 * (1.0 + np.abs(c).max()))


def test_singular_free_block_is_handed_to_the_numpy_method():
    """lambda = mu = 0 and clusters without data: A_FF is singular; the result is the minimum-norm
    step of the NumPy method (a true minimiser), not a failed factorisation."""
    rng = np.random.default_rng(5)
    N, d = 12, 2
    v = np.zeros(N)
    v[[1, 4, 8]] = [0.3, 0.3, 0.4]
    centres = rng.normal(0.0, 5.0, (N, d))
    c = v[:, None] * centres
    emap = ElasticMap.create(N, 0.0, 0.0)
    cons = [em.Box([-1.0, -1.0], [1.0, 1.0])]
    prev = rng.uniform(-1.0, 1.0, (N, d))
    Yc, _, _ = _solve("active-set", emap, cons, d, v, c, prev, True)
    Yn, _, _ = _solve("active-set", emap, cons, d, v, c, prev, False)
    np.testing.assert_allclose(Yc, Yn, atol=1e-12)
    np.testing.assert_allclose(Yc[[1, 4, 8]], np.clip(centres[[1, 4, 8]], -1.0, 1.0), atol=1e-12)


def test_hard_fit_is_the_same_with_and_without_the_compiled_loop():
    from elmap_cvx.paper.solver_comparison import lasa_task

    task = lasa_task("Angle")  # 3 via-points and a box that cuts into the demonstration
    demo, cons = task.demo, task.hard
    saved = active_set.COMPILED
    try:
        active_set.COMPILED = True
        a = em.fit(demo, 60, constraints=cons, solver="active-set")
        active_set.COMPILED = False
        b = em.fit(demo, 60, constraints=cons, solver="active-set")
    finally:
        active_set.COMPILED = saved
    assert a.iterations == b.iterations
    np.testing.assert_allclose(a.nodes, b.nodes, atol=1e-10)
    assert a.max_constraint_violation == 0.0 or a.max_constraint_violation < 1e-12
