"""Keep-out regions (elmap_cvx.core.keepout): geometry against brute force, the SCP guarantee (every node
and segment outside by the margin, via-points exact, energy monotone), refusals with named errors."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.constraints import compile_constraints
from elmap_cvx.core.keepout import KeepOutError, clearances, route_around, segment_nearest, support

from conftest import wavy_curve

REGIONS = [em.Sphere([1.0, 0.5], 0.7), em.Capsule([0.0, 0.0], [2.0, 1.0], 0.4), em.Box([0.0, -0.5], [1.5, 0.8])]


def _brute_distance(region, X):
    """Distance of points X to the region by dense sampling of its surface and inside (brute force)."""
    rng = np.random.default_rng(0)
    if isinstance(region, em.Sphere):
        u = rng.standard_normal((20000, region.dim))
        u /= np.linalg.norm(u, axis=1)[:, None]
        S = region.centre + region.radius * u
    elif isinstance(region, em.Capsule):
        t = rng.random(20000)[:, None]
        u = rng.standard_normal((20000, region.dim))
        u /= np.linalg.norm(u, axis=1)[:, None]
        S = region.a + t * (region.b - region.a) + region.radius * u
    else:
        S = rng.uniform(region.lower, region.upper, (20000, region.dim))
        k = rng.integers(0, region.dim, 20000)
        side = rng.integers(0, 2, 20000).astype(bool)
        S[np.arange(20000), k] = np.where(side, region.upper[k], region.lower[k])
    return np.min(np.linalg.norm(X[:, None, :] - S[None], axis=2), axis=1)


@pytest.mark.parametrize("region", REGIONS, ids=repr)
def test_clearance_matches_brute_force_outside(region):
    rng = np.random.default_rng(1)
    X = rng.uniform(-2.5, 4.0, (200, 2))
    keep = em.KeepOut(region, margin=0.1)
    c = keep.clearance(X)
    outside = c > -0.1
    np.testing.assert_allclose(c[outside] + 0.1, _brute_distance(region, X[outside]), atol=0.02)


@pytest.mark.parametrize("region", REGIONS, ids=repr)
def test_support_plane_separates(region):
    """The plane n . (y - p) = 0 at the nearest point supports the region: every region point is on the
    inner side, the query point at distance n . (x - p) = dist(x, K)."""
    rng = np.random.default_rng(2)
    X = rng.uniform(-2.5, 4.0, (100, 2))
    keep = em.KeepOut(region)
    X = X[keep.clearance(X) > 1e-3]
    P, n = support(region, X)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(np.einsum("ij,ij->i", n, X - P), keep.clearance(X), rtol=1e-12, atol=1e-12)
    inside = np.random.default_rng(3).uniform(-2.5, 4.0, (5000, 2))
    inside = inside[keep.clearance(inside) <= 0]
    assert inside.shape[0] > 100
    assert np.max(np.einsum("kd,sd->ks", n, inside) - np.einsum("kd,kd->k", n, P)[:, None]) <= 1e-12


@pytest.mark.parametrize("region", REGIONS, ids=repr)
def test_segment_clearance_matches_dense_sampling(region):
    rng = np.random.default_rng(4)
    A, B = rng.uniform(-2.5, 4.0, (60, 2)), rng.uniform(-2.5, 4.0, (60, 2))
    keep = em.KeepOut(region, margin=0.05)
    t, c = segment_nearest(keep, A, B)
    s = np.linspace(0, 1, 4001)
    dense = np.array([keep.clearance(a + s[:, None] * (b - a)).min() for a, b in zip(A, B)])
    assert np.all(c <= dense + 1e-12)  # never above the sampled minimum
    np.testing.assert_allclose(c, dense, atol=2e-3)
    np.testing.assert_allclose(keep.clearance(A + t[:, None] * (B - A)), c, atol=1e-12)


def test_route_around_gives_a_clean_initial_map():
    Y = np.column_stack([np.linspace(-3, 3, 40), 0.01 * np.sin(np.arange(40))])
    keep = em.KeepOut(em.Sphere([0.0, 0.0], 1.0), margin=0.1)
    Z = route_around(Y, [keep], [0, 39], 4.0)
    node, seg = clearances(Z, [keep])
    assert node.min() >= 0 and seg.min() >= 0
    np.testing.assert_array_equal(Z[[0, 39]], Y[[0, 39]])
    assert Y[20, 1] == 0.01 * np.sin(20)  # the input is not modified


@pytest.mark.parametrize(
    "region",
    [em.Sphere([5.0, 0.4], 1.2), em.Capsule([4.5, -1.0], [5.5, 1.5], 0.6), em.Box([4.2, -1.0], [5.8, 1.2])],
    ids=repr,
)
def test_fit_keeps_nodes_and_segments_out_and_energy_monotone(region):
    X = wavy_curve(300, 2, seed=5)
    keep = em.KeepOut(region, margin=0.1)
    vias = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1)]
    rep = em.fit(X, n_nodes=60, constraints=vias + [keep], max_iter=400)
    node, seg = clearances(rep.nodes, [keep])
    assert node.min() >= 0 and seg.min() >= 0
    assert rep.keep_out["segment_clearance"] == seg.min()
    assert rep.max_constraint_error == 0.0
    e = rep.energies
    assert np.all(np.diff(e) <= 1e-9 * e[0])
    # the data cross the region: without the keep-out the map does too
    free = em.fit(X, n_nodes=60, constraints=vias)
    assert min(clearances(free.nodes, [keep])[1].min(), 0.0) < 0


def test_fit_in_3d_with_a_sphere():
    X = wavy_curve(300, 3, seed=6)
    keep = em.KeepOut(em.Sphere(X[150] + [0, 0.2, 0.0], 1.0), margin=0.05)
    rep = em.fit(X, n_nodes=50, constraints=[em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1), keep])
    node, seg = clearances(rep.nodes, [keep])
    assert node.min() >= 0 and seg.min() >= 0 and rep.max_constraint_error == 0.0
    assert np.all(np.diff(rep.energies) <= 1e-9 * rep.energies[0])


def test_unconstrained_fit_unchanged_by_a_far_region():
    """A region far from everything: the keep-out planes never bind, the map is the plain one."""
    X = wavy_curve(200, 2, seed=7)
    plain = em.fit(X, n_nodes=30, solver="osqp")
    far = em.fit(X, n_nodes=30, constraints=[em.KeepOut(em.Sphere([100.0, 100.0], 1.0))])
    np.testing.assert_allclose(far.nodes, plain.nodes, atol=1e-6 * np.abs(X).max())


def test_via_point_inside_a_region_is_refused():
    X = wavy_curve(200, 2, seed=8)
    keep = em.KeepOut(em.Sphere(X[100], 0.5), margin=0.1)
    with pytest.raises(em.InfeasibleConstraints, match="inside the keep-out region"):
        em.fit(X, n_nodes=30, constraints=[em.ViaPoint(X[100], node=15), keep])
    # within the margin counts as inside
    with pytest.raises(em.InfeasibleConstraints, match="keep-out"):
        compile_constraints([em.ViaPoint(X[100] + [0.55, 0], node=3), keep], 30, 2)
    # a via-point ball that reaches out of the region is fine
    compile_constraints([em.ViaPoint(X[100], node=3, radius=0.7), keep], 30, 2)


def test_unavoidable_region_ends_with_a_named_error():
    """Start and end pinned inside a capsule around the whole path would be refused up front; a region
    covering everything but the pinned ends leaves no route for the initial map."""
    X = wavy_curve(200, 2, seed=9)
    wall = em.KeepOut(em.Box([3.0, -50.0], [4.0, 50.0]))  # a wall across the whole workspace
    vias = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1)]
    with pytest.raises(KeepOutError, match="unavoidable") as info:
        em.fit(X, n_nodes=30, constraints=vias + [wall])
    assert info.value.nodes.shape == (30, 2)


def test_max_iter_without_settling_raises_with_the_last_iterate():
    X = wavy_curve(300, 2, seed=5)
    keep = em.KeepOut(em.Sphere([5.0, 0.4], 1.2), margin=0.1)
    with pytest.raises(KeepOutError, match="max_iter") as info:
        em.fit(X, n_nodes=60, constraints=[keep], max_iter=2)
    assert info.value.iteration == 2 and np.isfinite(info.value.energy)
    node, seg = clearances(info.value.nodes, [keep])
    assert node.min() >= 0 and seg.min() >= 0


@pytest.mark.parametrize(
    "bad, match",
    [
        (lambda: em.KeepOut("sphere"), "region must be"),
        (lambda: em.KeepOut(em.Sphere([0, 0], 1), margin=-1), "margin"),
        (lambda: em.Sphere([0, 0], 0), "radius"),
        (lambda: em.Sphere([np.nan, 0], 1), "centre"),
        (lambda: em.Capsule([0, 0], [1, 1, 1], 1), "different lengths"),
        (lambda: em.KeepOut(em.Box([0, -np.inf], [1, 1])), "bounded"),
        (lambda: em.KeepOut(em.Box([0, 0], [1, 1], nodes=[1])), "no nodes"),
    ],
)
def test_bad_regions_have_clear_errors(bad, match):
    with pytest.raises(ValueError, match=match):
        bad()


def test_keep_out_refuses_acceleration_and_wrong_dimension():
    X = wavy_curve(200, 2, seed=1)
    keep = em.KeepOut(em.Sphere([5.0, 0.0], 1.0))
    with pytest.raises(ValueError, match="accelerate"):
        em.fit(X, n_nodes=20, constraints=[keep], accelerate=True)
    with pytest.raises(ValueError, match="dimension"):
        em.fit(X, n_nodes=20, constraints=[em.KeepOut(em.Sphere([5.0, 0.0, 0.0], 1.0))])


def test_inputs_not_modified():
    X = wavy_curve(200, 2, seed=1)
    X0 = X.copy()
    centre = np.array([5.0, 0.4])
    keep = em.KeepOut(em.Sphere(centre, 1.0), margin=0.1)
    em.fit(X, n_nodes=30, constraints=[keep])
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(centre, [5.0, 0.4])


def test_a_solver_without_oblique_half_spaces_is_refused_up_front():
    X = wavy_curve(200, 2, seed=1)
    keep = em.KeepOut(em.Sphere([5.0, 0.4], 1.0))
    with pytest.raises(em.solvers.UnsupportedConstraint, match="tangent half-spaces"):
        em.fit(X, n_nodes=20, constraints=[keep], solver="active-set")
    with pytest.raises(em.solvers.SolverNotFound):
        em.fit(X, n_nodes=20, constraints=[keep], solver="no-such-solver")
    rep = em.fit(X, n_nodes=20, constraints=[keep], solver="piqp")
    assert rep.solver == "piqp" and rep.keep_out["segment_clearance"] >= 0


@pytest.mark.parametrize("seed", range(12))
def test_random_regions_either_hold_or_raise_a_named_error(seed):
    """Random curves, regions and margins in 2-D and 3-D: the fit meets the guarantee (nodes and segments
    outside, via-points exact, energy monotone) or ends with KeepOutError; never a wrong map."""
    rng = np.random.default_rng(100 + seed)
    d = 2 + seed % 2
    X = wavy_curve(250, d, seed=seed)
    mid = X[rng.integers(80, 170)] + 0.3 * rng.standard_normal(d)
    kind = seed % 3
    region = (
        em.Sphere(mid, rng.uniform(0.5, 1.5))
        if kind == 0
        else em.Capsule(mid, mid + rng.standard_normal(d), rng.uniform(0.3, 0.8))
        if kind == 1
        else em.Box(mid - rng.uniform(0.3, 1.0, d), mid + rng.uniform(0.3, 1.0, d))
    )
    keep = em.KeepOut(region, margin=rng.choice([0.0, rng.uniform(0.0, 0.2)]))
    vias = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1)]
    if min(keep.clearance(X[[0, -1]])) < 0:
        with pytest.raises(em.InfeasibleConstraints):
            em.fit(X, n_nodes=40, constraints=vias + [keep])
        return
    try:
        rep = em.fit(X, n_nodes=40, constraints=vias + [keep], assignment="monotone" if seed % 4 == 0 else "nearest")
    except KeepOutError as exc:
        node, seg = clearances(exc.nodes, [keep])
        assert exc.iteration == 0 or (node.min() >= 0 and seg.min() >= 0)
        return
    node, seg = clearances(rep.nodes, [keep])
    assert node.min() >= 0 and seg.min() >= 0
    assert rep.max_constraint_error == 0.0
    assert np.all(np.diff(rep.energies) <= 1e-9 * rep.energies[0])


def test_planes_added_only_after_the_fact_still_hold_the_guarantee(monkeypatch):
    """With no planes up front (near = 0) every node or segment that lands inside is repaired from the
    previous map's planes and the M-step solved again: the same guarantee, with re-solves."""
    from elmap_cvx.core.keepout import KeepOutMStep

    monkeypatch.setattr(KeepOutMStep, "near", 0.0)
    X = wavy_curve(300, 2, seed=5)
    keep = em.KeepOut(em.Sphere([5.0, 0.4], 1.2), margin=0.1)
    rep = em.fit(X, n_nodes=60, constraints=[em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1), keep])
    assert rep.keep_out["re_solves"] > 0 and rep.keep_out["segment_planes"] > 0
    node, seg = clearances(rep.nodes, [keep])
    assert node.min() >= 0 and seg.min() >= 0
    assert np.all(np.diff(rep.energies) <= 1e-9 * rep.energies[0])


def test_two_regions():
    """A disc and a margin-0 box (regression: a segment touching the box's corner gave a plane that cut
    the previous map, and the energy rose by 5e-3 relative)."""
    X = wavy_curve(300, 2, seed=5)
    keeps = [em.KeepOut(em.Sphere(X[90], 0.6), margin=0.05), em.KeepOut(em.Box(X[210] - 0.4, X[210] + 0.4))]
    rep = em.fit(X, n_nodes=60, constraints=[em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1), *keeps])
    node, seg = clearances(rep.nodes, keeps)
    assert node.min() >= 0 and seg.min() >= 0
    assert np.all(np.diff(rep.energies) <= 1e-9 * rep.energies[0])


def test_an_oscillation_is_a_named_error():
    """settled() sees a map come back to where it was two M-steps before: KeepOutError with that map."""
    from elmap_cvx.core.keepout import KeepOutMStep
    from elmap_cvx.solvers import MStepProblem
    from elmap_cvx.solvers.frame import Frame

    cs = compile_constraints([em.KeepOut(em.Sphere([0.0, 0.0], 1.0))], 3, 2)
    step = KeepOutMStep("auto", MStepProblem(np.zeros((3, 3)), 2, cs), Frame(np.zeros(2), 1.0))
    A = np.array([[2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    B = A + [0.1, 0.0]
    assert not step.settled(A, B)
    with pytest.raises(KeepOutError, match="oscillates") as info:
        step.settled(B, A + [1e-7, 0.0])
    np.testing.assert_array_equal(info.value.nodes, A + [1e-7, 0.0])
    assert step.settled(A, A + [1e-7, 0.0]) is True  # a small step is settled, not an oscillation
