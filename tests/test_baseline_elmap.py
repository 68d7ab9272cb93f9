"""Elastic maps behind the baselines' interface (issue 16, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx import baselines
from elmap_cvx.baselines.elmap import node_phases, sample_at_phases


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
