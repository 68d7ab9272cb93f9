"""The order-preserving assignment (issue 17, item 3) against brute-force enumeration."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from elmap_cvx.core.monotone import MonotoneAssignment, monotone_assignment


def _brute(X, Y, w):
    """Every non-decreasing assignment of T points to N nodes, the least weighted squared distance
    (first in lexicographic order on ties)."""
    D = w[:, None] * ((X[:, None, :] - Y[None]) ** 2).sum(-1)
    best, arg = np.inf, None
    for a in itertools.combinations_with_replacement(range(len(Y)), len(X)):
        cost = D[np.arange(len(X)), a].sum()
        if cost < best - 1e-15:
            best, arg = cost, np.array(a)
    return arg, best


@pytest.mark.parametrize("seed", range(40))
def test_equals_brute_force_enumeration(seed):
    rng = np.random.default_rng(seed)
    T, N, d = int(rng.integers(1, 8)), int(rng.integers(1, 5)), int(rng.integers(1, 4))
    X = rng.standard_normal((T, d))
    Y = rng.standard_normal((N, d))
    w = rng.random(T) + 0.1
    a = monotone_assignment(X, Y, w)
    ref, best = _brute(X, Y, w)
    D = w[:, None] * ((X[:, None, :] - Y[None]) ** 2).sum(-1)
    assert (np.diff(a) >= 0).all()
    assert D[np.arange(T), a].sum() == pytest.approx(best, rel=1e-12, abs=1e-15)


def test_equals_nearest_when_nearest_is_already_in_order():
    t = np.linspace(0, 1, 50)
    X = np.column_stack([t, np.sin(3 * t)])
    Y = X[::7]
    nearest = np.argmin(((X[:, None] - Y[None]) ** 2).sum(-1), axis=1)
    assert (np.diff(nearest) >= 0).all()
    np.testing.assert_array_equal(monotone_assignment(X, Y), nearest)


def test_a_demonstration_that_returns_near_itself_keeps_its_order():
    """A loop whose end passes the start: nearest-node would send the last points to the first nodes."""
    s = np.linspace(0, 1.9 * np.pi, 200)
    X = np.column_stack([np.cos(s), np.sin(s)])
    Y = X[np.linspace(0, 199, 20).round().astype(int)]
    a = monotone_assignment(X, Y)
    assert (np.diff(a) >= 0).all() and a[-1] == 19


def test_interleaved_demonstrations_and_extra_rows():
    rng = np.random.default_rng(1)
    T, m = 30, 3
    demos = [np.cumsum(rng.standard_normal((T, 2)), axis=0) for _ in range(m)]
    G = np.stack(demos, axis=1).reshape(T * m, 2)  # G[t m + k] = X^k[t]
    extra = np.array([[0.0, 0.0]])
    G2 = np.vstack([G, extra])
    Y = G[::9][:8]
    e = MonotoneAssignment(G2, np.ones(len(G2)), m, n_extra=1)
    a, dist = e(Y)
    for k in range(m):
        np.testing.assert_array_equal(a[k : T * m : m], monotone_assignment(demos[k], Y))
    assert a[-1] == np.argmin(((Y - extra) ** 2).sum(1))
    np.testing.assert_allclose(dist, np.linalg.norm(G2 - Y[a], axis=1))


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="same d"):
        monotone_assignment(np.zeros((3, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="weights"):
        monotone_assignment(np.zeros((3, 2)), np.zeros((2, 2)), np.ones(2))
    with pytest.raises(ValueError, match="interleaved"):
        MonotoneAssignment(np.zeros((7, 2)), np.ones(7), 3)


def test_fit_with_the_monotone_assignment():
    """fit(assignment="monotone"): every demonstration's assignment is non-decreasing, EM's energy
    never rises, and the map ends where the plain E-step would leave the same assignment's M-step."""
    import elmap_cvx as em

    demos = em.datasets.lasa("Sshape")[:3]
    rep = em.fit(demos, n_nodes=60, lam=0.1, mu=0.01, assignment="monotone")
    m, T = 3, demos[0].n_samples
    for k in range(m):
        assert (np.diff(rep.assignment[k : T * m : m]) >= 0).all()
    assert (np.diff(rep.energies) <= 1e-12 * np.abs(rep.energies).max()).all()
    assert rep.stop_reason == "assignment"
    with pytest.raises(ValueError, match="assignment"):
        em.fit(demos, n_nodes=60, assignment="sorted")
    with pytest.raises(ValueError, match="accelerate"):
        em.fit(demos, n_nodes=60, assignment="monotone", accelerate=True)
