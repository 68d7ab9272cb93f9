"""The per-fit set-up made cheaper for issue 14 ("single LASA fits no slower than at 1ed54ab") gives the
same answers: the compiled one-pass kernels equal the NumPy code they replace (bit for bit where the
fit's bits depend on them), every cache returns what a fresh computation does and misses when an input
changes, and a 1-D demonstration is a clear error."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import solvers
from elmap_cvx.constraints import Box, HalfSpace, Tube, ViaPoint, compile_constraints
from elmap_cvx.core import compiled, initialisation, model, weights
from elmap_cvx.core.demonstration import Demonstration, interleave, rows_look_unordered
from elmap_cvx.numerics import onepass
from elmap_cvx.solvers.base import MStepProblem, MStepSolver


def samples(rng, T, d, far=False):
    X = rng.standard_normal((T, d)).cumsum(axis=0) * rng.uniform(0.01, 100.0)
    return X + (rng.uniform(-1e6, 1e6, d) if far else 0.0)


def numpy_stencil(X, coefficients, half):
    """The NumPy path of weights.data_weights for one demonstration (the reference)."""
    Xc = X - weights._column_means(X)
    return weights._pad_ends(weights._centred_stencil_norm(Xc, coefficients), half), np.abs(Xc).max(), np.abs(X).max()


# -- the compiled stencil weights ------------------------------------------------------------------


@pytest.mark.parametrize("key", ["curvature", "jerk", "jerk-published"])
def test_compiled_stencil_weights_are_the_numpy_bits_for_d2(key):
    if not onepass.COMPILED:
        pytest.skip("numba not installed")
    coefficients, half = weights._STENCILS[key]
    rng = np.random.default_rng(3)
    n = 0
    for T in (len(coefficients), 6, 17, 100, 1000, 3001):
        for trial in range(12):
            X = samples(rng, T, 2, far=trial % 2 == 1)
            got = onepass.stencil_weights(X, coefficients, half)
            ref_w, ref_extent, ref_offset = numpy_stencil(X, coefficients, half)
            assert got is not None
            assert got[0].tobytes() == ref_w.tobytes(), (T, trial)
            assert got[1] == ref_extent and got[2] == ref_offset
            n += 1
    assert n == 72


def test_compiled_stencil_weights_decline_what_they_would_not_reproduce():
    rng = np.random.default_rng(4)
    coefficients, half = weights._STENCILS["curvature"]
    X2 = samples(rng, 50, 2)
    assert onepass.stencil_weights(samples(rng, 50, 3), coefficients, half) is None  # einsum's order for d = 3
    assert onepass.stencil_weights(samples(rng, 50, 1), coefficients, half) is None  # NumPy's mean is pairwise
    assert onepass.stencil_weights(np.asfortranarray(X2), coefficients, half) is None
    assert onepass.stencil_weights(X2[::2], coefficients, half) is None
    assert onepass.stencil_weights(X2.astype(np.float32), coefficients, half) is None


def test_data_weights_equal_the_numpy_path_for_every_layout():
    """data_weights (compiled where it applies) against the NumPy path written out here."""
    rng = np.random.default_rng(5)
    for d in (1, 2, 3):
        for layout in ("C", "F"):
            demos = [samples(rng, 200, d, far=k == 1) for k in range(3)]
            demos = [np.asfortranarray(X) if layout == "F" else X for X in demos]
            for key in ("curvature", "jerk", "jerk-published"):
                coefficients, half = weights._STENCILS[key]
                expect = interleave([numpy_stencil(X, coefficients, half)[0] for X in demos])
                got = weights.data_weights(key, demos)
                assert got.tobytes() == expect.tobytes(), (d, layout, key)
                # Demonstrations skip the second check of their positions: same weights
                as_demos = weights.data_weights(key, [Demonstration(X) for X in demos])
                assert as_demos.tobytes() == expect.tobytes()


def test_data_weights_still_refuse_straight_demonstrations():
    X = np.c_[np.linspace(0.0, 1.0, 50), np.linspace(0.0, 2.0, 50)]
    with pytest.raises(ValueError, match="all weights are zero"):
        weights.data_weights("curvature", [X])
    with pytest.raises(ValueError, match="too far from the origin"):
        weights.data_weights("curvature", [X + 1e9 + np.array([0.0, 1e-7]) * np.arange(50)[:, None] ** 2])


# -- the unordered-rows check and any_finite -----------------------------------------------------


def test_unordered_statistics_equal_the_numpy_formula():
    rng = np.random.default_rng(6)
    for T, d in ((2, 1), (100, 2), (1000, 2), (999, 3), (4097, 7)):
        X = samples(rng, T, d)
        for s in (1, 3, 15, 64):
            rows = X[::s]
            extent = np.sqrt(np.sum((rows.max(axis=0) - rows.min(axis=0)) ** 2))
            diff = X[1::s] - X[:-1:s]
            step = np.sqrt(np.einsum("ij,ij->i", diff, diff)).mean()
            got = onepass.unordered_statistics(X, s)
            np.testing.assert_allclose(got, (extent, step), rtol=1e-12, atol=0)
            np.testing.assert_allclose(onepass.unordered_statistics(np.asfortranarray(X), s), got, rtol=1e-12)


def test_rows_look_unordered_tells_a_shuffled_demonstration_from_an_ordered_one():
    X = em.datasets.lasa("Angle")[0].positions
    rng = np.random.default_rng(0)
    assert not rows_look_unordered(X)
    assert rows_look_unordered(X[rng.permutation(len(X))])
    assert not rows_look_unordered(X[::20])  # T < 100: never


def test_any_finite_is_numpys_isfinite_any():
    rng = np.random.default_rng(8)
    cases = [np.full((100, 2), -np.inf), np.full((100, 2), np.inf), np.full((3, 3), np.nan), np.zeros((0, 2))]
    A = np.full((100, 2), -np.inf)
    A[57, 1] = 3.0
    cases += [A, A.T, A[::2], A[::-1], np.arange(6).reshape(2, 3), np.array([np.nan, np.inf, -1e308])]
    cases += [np.where(rng.random((40, 3)) < 0.05, rng.standard_normal((40, 3)), np.inf) for _ in range(20)]
    for case in cases:
        assert onepass.any_finite(case) == bool(np.isfinite(case).any())
    # what has_bounds answers with it
    cs = compile_constraints([Box([0.0, -np.inf], [np.inf, np.inf], nodes=[4])], 10, 2)
    assert cs.has_bounds and "bounds" in cs.kinds()
    assert not compile_constraints([], 10, 2).has_bounds


def test_empty_boxes_are_still_found():
    with pytest.raises(em.constraints.InfeasibleConstraints, match="do not intersect"):
        compile_constraints([Box([0.0, 0.0], [1.0, 1.0], nodes=[3]), Box([2.0, 0.0], [3.0, 1.0], nodes=[3])], 10, 2)


# -- the solver-candidates cache -----------------------------------------------------------------


def problem_with(constraints, N=20, d=2):
    band = model.ElasticMap.create(N).stiffness_band()
    return MStepProblem(band, d, compile_constraints(constraints, N, d), {})


SETS = [
    [],
    [ViaPoint([0.0, 0.0], node=0)],
    [Box([-1.0, -1.0], [1.0, 1.0])],
    [HalfSpace([0.0, 1.0], 1.0)],
    [HalfSpace([1.0, 1.0], 1.0)],  # oblique: no active-set
    [ViaPoint([0.0, 0.0], node=3, radius=0.1)],
    [Tube(np.zeros((20, 2)), 0.5)],
]


def test_candidates_cache_returns_a_fresh_computation():
    for cs in SETS:
        p = problem_with(cs)
        solvers._CANDIDATES.clear()
        kinds = frozenset(p.constraints.kinds())
        oblique = any(np.count_nonzero(n) != 1 for _, n, _ in p.constraints.halfspaces)
        fresh = list(solvers._candidates(kinds, oblique))
        first, second = solvers.candidates(p), solvers.candidates(p)  # the second from the cache
        assert first == second == fresh
        # written out from the registry, independently of _candidates
        expect = [
            n
            for n in [n for n in solvers.PREFERENCE if n in solvers._REGISTRY]
            + sorted(set(solvers._REGISTRY) - set(solvers.PREFERENCE))
            if kinds <= set(solvers._REGISTRY[n].supports) and not (n == "active-set" and oblique)
        ]
        assert first == expect
        first.append("scribble")  # a copy: the cache is not changed through it
        assert "scribble" not in solvers.candidates(p)
    assert solvers.candidates(problem_with([]))[0] == "closed-form"
    assert "active-set" in solvers.candidates(problem_with(SETS[3]))
    assert "active-set" not in solvers.candidates(problem_with(SETS[4]))


def test_candidates_cache_misses_when_the_registry_changes():
    p = problem_with([HalfSpace([1.0, 1.0], 1.0)])
    before = solvers.candidates(p)

    class Everything(MStepSolver):
        name = "test:everything"
        supports = frozenset({"pins", "bounds", "halfspaces", "balls", "tubes", "custom"})

        def solve(self, v, c, y_prev):
            return y_prev

    solvers.register("test:everything", Everything)
    try:
        assert solvers.candidates(p) == before + ["test:everything"]
        Everything.supports = frozenset({"pins"})  # a changed class attribute misses too
        assert solvers.candidates(p) == before
        Everything.supports = {"pins", "bounds", "halfspaces"}  # a plain set: answered, not cached
        assert solvers.candidates(p) == before + ["test:everything"]
    finally:
        solvers._REGISTRY.pop("test:everything", None)
    assert solvers.candidates(p) == before
    kept = dict(solvers._REGISTRY)
    try:
        solvers._REGISTRY.clear()  # nothing installed: the error, not the cached list
        with pytest.raises(solvers.UnsupportedConstraint, match="no installed M-step solver"):
            solvers.candidates(p)
    finally:
        solvers._REGISTRY.update(kept)
    assert solvers.candidates(p) == before


# -- the stiffness-band cache and the scalar stiffness path ------------------------------------


def test_stiffness_band_cache_returns_fresh_bits_and_copies():
    for N, lam, mu, bending in ((100, 0.01, 0.001, "eq3"), (7, 0.5, 0.0, "printed"), (2, 1.0, 2.0, "eq3")):
        emap = model.ElasticMap.create(N, lam, mu, bending)
        fresh = emap.stretching_band() + emap.bending_band()
        a, b = emap.stiffness_band(), emap.stiffness_band()
        assert a.tobytes() == fresh.tobytes() == b.tobytes()
        a[:] = 7.0  # a copy: the cache is not changed through it
        assert emap.stiffness_band().tobytes() == fresh.tobytes()


def test_stiffness_band_cache_misses_when_a_stiffness_changes():
    base = model.ElasticMap.create(50, 0.01, 0.001)
    band = base.stiffness_band()
    rng = np.random.default_rng(2)
    for other in (
        model.ElasticMap.create(50, 0.02, 0.001),
        model.ElasticMap.create(50, 0.01, 0.002),
        model.ElasticMap.create(51, 0.01, 0.001),
        model.ElasticMap.create(50, rng.uniform(0, 1, 49), rng.uniform(0, 1, 48)),
        # the same bytes in another dtype are other values (a map built without create)
        model.ElasticMap(50, np.full(49, 0.01).view(np.int64), np.full(48, 0.001)),
    ):
        got = other.stiffness_band()
        fresh = model._difference_band(other.n_nodes, model._D1, np.asarray(other.lam, dtype=float))
        fresh = fresh + model._difference_band(other.n_nodes, model._D2, np.asarray(other.mu, dtype=float))
        assert got.tobytes() == fresh.tobytes()
        assert got.shape != band.shape or not np.array_equal(got, band)
    base.lam[3] = 5.0  # the arrays of a map are writable: a change is a new key
    fresh = base.stretching_band() + base.bending_band()
    assert base.stiffness_band().tobytes() == fresh.tobytes()


def test_scalar_stiffness_path_equals_the_array_path():
    for value in (0.0, 0.01, 3, 1e300):
        fast = model._coefficients(value, 9, "lam")
        slow = model._coefficients(np.float64(value), 9, "lam")  # a NumPy scalar takes the array path
        assert fast.tobytes() == slow.tobytes() and fast.dtype == float
    for bad, message in ((-0.1, "non-negative"), (float("nan"), "finite"), (float("inf"), "finite"), (-1, "non-neg")):
        with pytest.raises(ValueError, match=f"lam must be {message}"):
            model._coefficients(bad, 9, "lam")
        with pytest.raises(ValueError, match=f"lam must be {message}"):
            model._coefficients(np.float64(bad), 9, "lam")


# -- initialisation without the second check, interleave of one demonstration ------------------------


def test_initial_nodes_without_the_second_check_are_the_same():
    G = em.datasets.lasa("Angle")[0].positions
    for method in ("distance", "naive", "distance-interpolated", "douglas-peucker"):
        got = initialisation._initial_nodes(method, np.array(G), 30, {})
        assert got.tobytes() == initialisation.initial_nodes(method, G, 30).tobytes()
    with pytest.raises(ValueError, match="NaN or inf"):
        initialisation.initial_nodes("distance", np.r_[G[:5], [[np.nan, 0.0]]], 3)  # the public one checks


def test_interleave_of_one_array_is_a_c_ordered_copy():
    X = np.asfortranarray(np.arange(12.0).reshape(6, 2))
    G = interleave([X])
    assert G.flags.c_contiguous and not np.shares_memory(G, X) and np.array_equal(G, X)
    np.testing.assert_array_equal(interleave([X, X + 1]), np.stack([X, X + 1], axis=1).reshape(12, 2))


def test_fit_gives_the_same_bits_from_arrays_and_demonstrations():
    X = em.datasets.lasa("Sshape")[0].positions
    a, b = em.fit(np.array(X)), em.fit(Demonstration(X))
    for x, y in ((a.nodes, b.nodes), (a.energies, b.energies), (a.weights, b.weights), (a.data, b.data)):
        assert x.tobytes() == y.tobytes()
    with compiled.disabled():  # the NumPy cluster sums build G w themselves
        c = em.fit(np.array(X))
    np.testing.assert_array_equal(c.assignment, a.assignment)
    np.testing.assert_allclose(c.nodes, a.nodes, rtol=0, atol=1e-9 * np.abs(X).max())


# -- a 1-D demonstration ---------------------------------------------------------------------------


def test_a_1d_demonstration_is_a_clear_error():
    X = em.datasets.lasa("Angle")[0].positions
    for given in (X[:, 0], list(X[:, 0]), [X[:, 0], X[:, 1]]):
        with pytest.raises(ValueError, match=r"1-D array of shape \(1000,\).*X\[:, None\].*\(T, 1\)"):
            em.fit(given)
    with pytest.raises(ValueError, match=r"1-D array of shape \(1000,\)"):
        Demonstration(X[:, 0])
    r = em.fit(X[:, :1], weights="uniform")  # (T, 1): a 1-D map, as the message says
    assert r.nodes.shape == (100, 1)
    assert Demonstration(X[:, 0][:, None]).dim == 1


def test_compiled_arc_length_is_numpys_cumsum_of_row_norms():
    if not onepass.COMPILED:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(9)
    for M in (1, 2, 3, 100, 1000, 7001):
        for far in (False, True):
            G = samples(rng, M, 2, far=far)
            expect = np.zeros(M)
            np.cumsum(np.sqrt(np.einsum("ij,ij->i", G[1:] - G[:-1], G[1:] - G[:-1])), out=expect[1:])
            got = onepass.arc_length(G)
            assert got is not None and got.tobytes() == expect.tobytes(), (M, far)
            assert initialisation._arc_length(G).tobytes() == expect.tobytes()
    G3 = samples(rng, 50, 3)
    assert onepass.arc_length(G3) is None and onepass.arc_length(np.asfortranarray(G3[:, :2])) is None
