"""The order-preserving assignment (issue 17, item 3) against brute-force enumeration."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from elmap_cvx.core.monotone import MonotoneAssignment, monotone_assignment, shared_monotone_assignment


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


# ---------------------------------------------------------------------------------------------------
# the stricter sets: every node used ("monotone-onto") and one assignment shared by all demonstrations
# ("monotone-shared"), each against brute-force enumeration of its set


def _cost(D, a):
    return D[np.arange(len(a)), a].sum()


@pytest.mark.parametrize("seed", range(40))
def test_onto_equals_brute_force_enumeration(seed):
    rng = np.random.default_rng(100 + seed)
    N, d = int(rng.integers(1, 5)), int(rng.integers(1, 4))
    T = int(rng.integers(N, 8))
    X, Y, w = rng.standard_normal((T, d)), rng.standard_normal((N, d)), rng.random(T) + 0.1
    w[rng.random(T) < 0.2] = 0.0  # zero weights are allowed
    D = w[:, None] * ((X[:, None, :] - Y[None]) ** 2).sum(-1)
    onto = [
        np.array(a) for a in itertools.combinations_with_replacement(range(N), T) if len(set(a)) == N
    ]  # the non-decreasing sequences that use every node
    best = min(_cost(D, a) for a in onto)
    a = monotone_assignment(X, Y, w, onto=True)
    assert set(np.diff(a).tolist()) <= {0, 1} and a[0] == 0 and a[-1] == N - 1
    assert _cost(D, a) == pytest.approx(best, rel=1e-12, abs=1e-15)
    # the onto set is a subset of the monotone one: never cheaper
    assert _cost(D, monotone_assignment(X, Y, w)) <= _cost(D, a) + 1e-12


@pytest.mark.parametrize("seed", range(40))
def test_shared_equals_brute_force_enumeration(seed):
    rng = np.random.default_rng(200 + seed)
    T, N, d, m = int(rng.integers(1, 7)), int(rng.integers(1, 5)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
    X = rng.standard_normal((T, m, d))
    Y = rng.standard_normal((N, d))
    W = rng.random((T, m))
    W[rng.random((T, m)) < 0.2] = 0.0  # including samples whose weights are all zero

    def cost(a):  # the full data term over every demonstration, not the mean's
        return sum(W[t, k] * np.sum((X[t, k] - Y[a[t]]) ** 2) for t in range(T) for k in range(m))

    best = min(cost(a) for a in itertools.combinations_with_replacement(range(N), T))
    a = shared_monotone_assignment(X, Y, W)
    assert (np.diff(a) >= 0).all()
    assert cost(a) == pytest.approx(best, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("kind", ["monotone", "monotone-onto", "monotone-shared"])
def test_e_step_kinds_on_interleaved_rows(kind):
    rng = np.random.default_rng(3)
    T, m, N = 40, 3, 12
    demos = [np.cumsum(rng.standard_normal((T, 2)), axis=0) for _ in range(m)]
    G = np.vstack([np.stack(demos, axis=1).reshape(T * m, 2), [[0.0, 0.0]]])
    w = rng.random(len(G)) + 0.5
    Y = G[: T * m : 10][:N]
    a, dist = MonotoneAssignment(G, w, m, n_extra=1, kind=kind)(Y)
    labels = np.stack([a[k : T * m : m] for k in range(m)])
    if kind == "monotone-shared":
        assert (labels == labels[0]).all()
        W = np.stack([w[k : T * m : m] for k in range(m)], axis=1)
        np.testing.assert_array_equal(labels[0], shared_monotone_assignment(np.stack(demos, axis=1), Y, W))
    else:
        for k in range(m):
            ref = monotone_assignment(demos[k], Y, w[k : T * m : m], onto=kind == "monotone-onto")
            np.testing.assert_array_equal(labels[k], ref)
    if kind == "monotone-onto":
        assert all(set(row.tolist()) == set(range(N)) for row in labels)
    assert a[-1] == np.argmin(((Y - G[-1]) ** 2).sum(1))
    np.testing.assert_allclose(dist, np.linalg.norm(G - Y[a], axis=1))


def test_bad_kinds_and_sizes_are_named():
    G = np.zeros((6, 2))
    with pytest.raises(ValueError, match="assignment must be one of"):
        MonotoneAssignment(G, np.ones(6), 2, kind="sorted")
    with pytest.raises(ValueError, match="weights must have shape"):
        MonotoneAssignment(G, np.ones(5), 2)
    with pytest.raises(ValueError, match=r"T=3\) as nodes \(N=4\)"):
        MonotoneAssignment(G, np.ones(6), 2, kind="monotone-onto")(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="onto needs"):
        monotone_assignment(np.zeros((2, 2)), np.zeros((3, 2)), onto=True)
    with pytest.raises(ValueError, match=r"\(T, m, d\)"):
        shared_monotone_assignment(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=">= 0"):
        monotone_assignment(np.zeros((3, 2)), np.zeros((2, 2)), -np.ones(3))
    with pytest.raises(ValueError, match="finite"):
        monotone_assignment(np.full((3, 2), np.nan), np.zeros((2, 2)))
    X = np.arange(6.0).reshape(3, 2)
    before = X.copy()
    monotone_assignment(X, X[:2])
    np.testing.assert_array_equal(X, before)  # input not modified


@pytest.mark.parametrize("kind", ["monotone-onto", "monotone-shared"])
def test_fit_with_the_stricter_kinds(kind):
    import elmap_cvx as em

    demos = em.datasets.lasa("Sshape")[:3]
    rep = em.fit(demos, n_nodes=60, lam=0.1, mu=0.01, assignment=kind)
    m, T = 3, demos[0].n_samples
    labels = np.stack([rep.assignment[k : T * m : m] for k in range(m)])
    assert (np.diff(labels, axis=1) >= 0).all()
    if kind == "monotone-shared":
        assert (labels == labels[0]).all()
    else:
        assert all(set(row.tolist()) == set(range(60)) for row in labels)
    assert (np.diff(rep.energies) <= 1e-12 * np.abs(rep.energies).max()).all()
    assert rep.stop_reason == "assignment"
    with pytest.raises(ValueError, match="accelerate"):
        em.fit(demos, n_nodes=60, assignment=kind, accelerate=True)


def test_rail_scenarios_path_length_within_1_2_of_the_mean_demo(shared_data):
    """Issue 17: on the RAIL figure's four scenarios at the paper's settings (N = 100, lambda = 0.01,
    mu = 0.1, distance init, curvature weights) the map of the shared order-preserving assignment is at
    most 1.2 x as long as the mean demonstration; the nearest-node map of the first one is not."""
    from elmap_cvx import fit, metrics
    from elmap_cvx.paper import rail_experiment as R

    ratios = {}
    for scenario in R.DEFAULT_SCENARIOS:
        demos, _ = R.load_scenario(scenario, shared_data / "rail")
        mean_demo = np.mean([d.positions for d in demos], axis=0)
        rep = fit(demos, **R.PAPER_SETTINGS, assignment="monotone-shared")
        ratios[scenario.label] = metrics.path_length(rep.nodes) / metrics.path_length(mean_demo)
        assert (np.diff(rep.energies) <= 1e-12 * np.abs(rep.energies).max()).all()
    assert max(ratios.values()) <= 1.2, ratios
    demos, _ = R.load_scenario(R.DEFAULT_SCENARIOS[0], shared_data / "rail")
    nearest = fit(demos, **R.PAPER_SETTINGS)
    mean_demo = np.mean([d.positions for d in demos], axis=0)
    assert metrics.path_length(nearest.nodes) / metrics.path_length(mean_demo) > 2.0  # the winding it removes


def test_compare_assignments_core_on_one_scenario(shared_data):
    """The experiment's core (paper/rail_experiment.compare_assignments) on one scenario, two E-steps:
    its numbers are those of the maps it returns."""
    from elmap_cvx import metrics
    from elmap_cvx.paper import rail_experiment as R

    scenario = R.Scenario("pushing", 3)
    base, runs = R.compare_assignments(scenario, shared_data / "rail", ("nearest", "monotone-shared"))
    assert [r.assignment for r in runs] == ["nearest", "monotone-shared"]
    for r in runs:
        assert r.free_ratio == pytest.approx(metrics.path_length(r.free.nodes) / metrics.path_length(base.mean_demo))
        assert len(r.frechet_demos) == len(base.demos) == 5
        assert r.frechet_demos[0] == pytest.approx(metrics.frechet(base.demos[0].positions, r.free.nodes))
        np.testing.assert_array_equal(r.held_out.nodes[0], base.held_out.positions[0])  # the hard start
        assert r.energy_monotone and r.seconds > 0
    assert runs[1].free_ratio < runs[0].free_ratio


def test_assignment_runs_without_a_held_out_demonstration():
    """assignment_runs on demonstrations of different lengths (the UR5e case): the mean demonstration is
    taken after resampling to a common length, and without a held-out one there is no hard fit."""
    from elmap_cvx import metrics
    from elmap_cvx.core.demonstration import Demonstration, common_length
    from elmap_cvx.paper.rail_experiment import assignment_runs

    demos = []
    for k, T in enumerate((150, 190)):
        s = np.linspace(0.0, 1.0, T)
        demos.append(Demonstration(np.c_[s, np.sin(3 * s) + 0.05 * k, 0.1 * s], np.linspace(0.0, 2.0, T)))
    runs = assignment_runs(demos, ("nearest", "monotone-shared"), n_nodes=30)
    mean_demo = np.mean([d.positions for d in common_length(demos)], axis=0)
    for r in runs:
        assert r.held_out is None and np.isnan(r.held_out_ratio) and np.isnan(r.frechet_held_out)
        assert r.free_ratio == pytest.approx(metrics.path_length(r.free.nodes) / metrics.path_length(mean_demo))
        assert r.free.data.shape[0] == 2 * 190  # resampled to the longest


@pytest.mark.parametrize("onto", [False, True])
def test_the_python_recursion_equals_the_compiled_one(onto):
    """Without Numba the same function runs as Python: the same assignment as the compiled kernel."""
    from elmap_cvx.core import monotone

    rng = np.random.default_rng(7)
    X, Y, w = rng.standard_normal((40, 3)), rng.standard_normal((9, 3)), rng.random(40)
    back = np.empty((40, 9), dtype=np.int32)
    a = monotone._dp(X, w, np.ascontiguousarray(Y.T), back, onto)
    np.testing.assert_array_equal(a, monotone_assignment(X, Y, w, onto=onto))


def test_distances_are_numpys_row_norms_bit_for_bit():
    """The E-step's distances (compiled where Numba is) equal sqrt(sum((G - Y[a])**2, axis=1)) exactly,
    so the energies EM reports do not depend on which path computed them."""
    rng = np.random.default_rng(11)
    for d in (1, 2, 3, 7):
        G = rng.standard_normal((300, d)) * 10.0 ** rng.integers(-3, 4)
        Y = G[::30] + 1e-3 * rng.standard_normal((10, d))
        a, dist = MonotoneAssignment(G, rng.random(300), 3)(Y)
        np.testing.assert_array_equal(dist, np.sqrt(((G - Y[a]) ** 2).sum(axis=1)))
