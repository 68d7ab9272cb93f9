"""Elastic maps behind the baselines' interface (issue 16, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import baselines
from elmap_cvx.baselines.elmap import RETARGET_SPACING, node_phases, retarget_map, sample_at_phases


@pytest.fixture(scope="module")
def angle():
    return em.datasets.lasa("Angle")


def test_make_elmap_fits_and_reproduces_with_times(angle):
    model = baselines.make("elmap", lam=0.1, mu=0.01).fit(angle)
    Y = model.reproduce()
    assert Y.shape == (1000, 2)
    t = model.reproduction_times()
    assert t.shape == (1000,) and t[0] == 0 and t[-1] == pytest.approx(model.duration_)
    # the phases of the nodes follow the demonstrations' timing: non-decreasing, from 0 to 1
    assert (np.diff(model.phases_) >= 0).all() and model.phases_[0] == 0 and model.phases_[-1] == 1
    assert em.metrics.frechet(model.mean_demo_, Y) < 0.08 * np.ptp(model.mean_demo_, axis=0).max()


@pytest.mark.parametrize("source", ["lasa", "ur5e"])
def test_goal_start_and_via_points_are_met_exactly(source, angle, shared_data):
    demos = (
        angle
        if source == "lasa"
        else [em.datasets.ur5e(shared_data / "ur5e" / f"pushing_{k}.h5")[0] for k in (1, 2, 3)]
    )
    model = baselines.make("elmap").fit(demos)
    X = model.mean_demo_
    ext = np.ptp(X, axis=0).max()
    goal = X[-1] + 0.1 * ext
    start = X[0] - 0.05 * ext
    Y = model.reproduce(n_samples=200, start=start, goal=goal, via_points=[(0.5, X[len(X) // 2])])
    assert np.abs(Y[-1] - goal).max() <= 1e-6 * ext
    assert np.abs(Y[0] - start).max() <= 1e-6 * ext
    rep = model.last_reproduction_
    assert rep.max_constraint_violation <= 1e-9 * ext
    assert np.abs(rep.nodes[rep.n_nodes // 2] - X[len(X) // 2]).max() <= 1e-6 * ext
    np.testing.assert_array_equal(model.reproduce(goal=goal)[-1], goal)


def test_extra_constraints_hold_in_one_reproduction_only(angle):
    model = baselines.make("elmap").fit(angle[0])
    X = angle[0].positions
    lo, hi = X.min(0), X.max(0)
    wall = em.HalfSpace([0.0, 1.0], float(lo[1] + 0.8 * (hi[1] - lo[1])))
    model.reproduce(constraints=[wall], goal=X[-1])
    assert model.last_reproduction_.nodes[:, 1].max() <= wall.offset + 1e-9
    free = model.reproduce(goal=X[-1])
    assert free.shape == (1000, 2)


def test_inputs_are_not_modified(angle):
    X = angle[0].positions.copy()
    g = X[-1] + 1.0
    model = baselines.make("elmap", n_nodes=50).fit(X)
    model.reproduce(goal=g)
    np.testing.assert_array_equal(X, angle[0].positions)
    np.testing.assert_array_equal(g, angle[0].positions[-1] + 1.0)


def test_phases_and_sampling_helpers():
    # 2 demos of 5 samples interleaved, 3 nodes: rows r have time index r // 2
    a = np.array([0, 0, 0, 1, 1, 1, 2, 2, 2, 2])
    ph = node_phases(a, 3, 2, 5)
    np.testing.assert_allclose(ph, [0.0, (1 / 4 + 2 / 4 + 2 / 4) / 3, 1.0])  # node 1: rows 3, 4, 5
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    out = sample_at_phases(nodes, np.array([0.0, 0.5, 1.0]), 5)
    np.testing.assert_allclose(out, [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]])
    with pytest.raises(ValueError, match="n_nodes"):
        baselines.make("elmap", n_nodes=1)


# -------------------------------------------------------------------------------------------------
# re-planning: the retargeted warm start, the fixed point it reaches, and warm_start=False
# -------------------------------------------------------------------------------------------------


def _on_polyline(P: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Distance of each point of P to the polyline Y, by brute force over its segments."""
    a, b = Y[:-1], Y[1:]
    ab = b - a
    t = np.clip(np.einsum("psd,sd->ps", P[:, None] - a, ab) / np.maximum((ab * ab).sum(1), 1e-300), 0, 1)
    return np.linalg.norm(P[:, None] - (a + t[..., None] * ab), axis=2).min(axis=1)


def test_retarget_map_puts_a_segment_of_equal_steps_to_the_new_goal(angle):
    Y = baselines.make("elmap").fit(angle[0]).nodes_
    Y_before = Y.copy()
    h = np.linalg.norm(np.diff(Y, axis=0), axis=1).mean()
    g = Y[-1] + np.array([6.0, 2.0])
    Z = retarget_map(Y, goal=g)
    np.testing.assert_array_equal(Y, Y_before)  # input untouched
    k = int(round(np.linalg.norm(g - Y[-1]) / (RETARGET_SPACING * h)))
    assert Z.shape == Y.shape and k >= 2
    np.testing.assert_array_equal(Z[-1], g)
    # the last k nodes: equal steps on the segment from the learned end to g
    steps = np.diff(np.vstack([Y[-1], Z[-k:]]), axis=0)
    np.testing.assert_allclose(steps, np.tile((g - Y[-1]) / k, (k, 1)), rtol=0, atol=1e-12)
    # the others lie on the learned map, in order, from its start to its end
    middle = Z[:-k]
    assert _on_polyline(middle, Y).max() <= 1e-9
    np.testing.assert_array_equal(middle[0], Y[0])
    np.testing.assert_allclose(middle[-1], Y[-1], rtol=0, atol=1e-12)
    # a start moved as well: node 0 on it, a segment from it to the learned start
    s = Y[0] - np.array([0.0, 5.0])
    Z2 = retarget_map(Y, start=s, goal=g)
    np.testing.assert_array_equal(Z2[0], s)
    np.testing.assert_array_equal(Z2[-1], g)
    ks = int(round(5.0 / (RETARGET_SPACING * h)))
    head = np.diff(np.vstack([Z2[:ks], Y[0]]), axis=0)
    np.testing.assert_allclose(head, np.tile((Y[0] - s) / ks, (ks, 1)), rtol=0, atol=1e-12)
    # no condition, or an end where the map already is: the learned map itself
    np.testing.assert_array_equal(retarget_map(Y), Y)
    np.testing.assert_array_equal(retarget_map(Y, goal=Y[-1]), Y)
    # a goal far away takes a quarter of the nodes, no more
    far = Y[-1] + 1e4
    q = len(Y) // 4
    tail = np.diff(retarget_map(Y, goal=far)[-q - 1 :], axis=0)
    np.testing.assert_allclose(tail, np.tile((far - Y[-1]) / q, (q, 1)), rtol=1e-12)


@pytest.mark.parametrize("shape", ["Angle", "Line", "Worm"])
def test_replan_is_a_certified_fixed_point_at_the_goal_and_not_worse_than_before(shape):
    demo = em.datasets.lasa(shape)[0]
    X = demo.positions
    g = X[-1] + 0.1 * np.ptp(X, axis=0)
    model = baselines.make("elmap").fit(demo)
    rep = model.reproduce_map(goal=g)
    assert rep is model.last_reproduction_ and rep.stop_reason == "assignment"
    np.testing.assert_array_equal(rep.nodes[-1], g)
    # a fixed point of Algorithm 1: one more E-step and certified M-step keeps the assignment and the nodes
    pins = [em.ViaPoint(g, node=-1)]
    again = em.fit(demo, n_nodes=None, lam=model.lam, mu=model.mu, init=rep.nodes, constraints=pins)
    assert again.iterations == 1 and again.stop_reason == "assignment"
    np.testing.assert_allclose(again.nodes, rep.nodes, rtol=0, atol=1e-9 * np.ptp(X))
    # the previous re-plan (EM from the learned nodes, only the end moved) ends at a higher energy here
    previous = em.fit(demo, n_nodes=None, lam=model.lam, mu=model.mu, init=model.nodes_, constraints=pins)
    assert rep.energies[-1] <= previous.energies[-1]
    assert rep.iterations < previous.iterations or shape == "Line"


def test_reproduce_map_and_warm_start_false(angle):
    model = baselines.make("elmap").fit(angle)
    assert model.reproduce_map() is model.reproduction_
    X = model.mean_demo_
    g = X[-1] + 2.0
    rep = model.reproduce_map(goal=g)
    np.testing.assert_array_equal(rep.nodes[-1], g)
    # reproduce samples that map at phases, ending at g
    np.testing.assert_array_equal(model.reproduce(goal=g)[-1], g)
    # warm_start=False: the constrained fit from the initialisation, the functional fit bit for bit
    cold = baselines.make("elmap", warm_start=False).fit(angle)
    pins = [em.ViaPoint(g, node=-1)]
    np.testing.assert_array_equal(cold.reproduce_map(constraints=pins).nodes, em.fit(angle, constraints=pins).nodes)
    np.testing.assert_array_equal(cold.reproduce_map().nodes, em.fit(angle).nodes)
    # warm_start="learned": the previous re-plan, EM from the learned nodes with only the end moved
    learned = baselines.make("elmap", warm_start="learned").fit(angle)
    previous = em.fit(angle, n_nodes=None, init=learned.nodes_, constraints=pins)
    np.testing.assert_array_equal(learned.reproduce_map(constraints=pins).nodes, previous.nodes)
    assert baselines.make("elmap", warm_start=True).warm_start == "retarget"
    for bad in ("yes", None, 1):
        with pytest.raises(ValueError, match="warm_start"):
            baselines.make("elmap", warm_start=bad)
    with pytest.raises(NotImplementedError):
        baselines.make("gmr").fit(angle).reproduce(goal=g)
