"""The pin-aware start of accelerated fits with hard via-points (elmap_cvx.core.pinned_start, issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.core.initialisation import distance_interpolated
from elmap_cvx.core.pinned_start import pinned_start
from elmap_cvx.paper.solver_comparison import lasa_task


def _arc(G):
    """Cumulative arc length by a plain loop (the reference)."""
    s = [0.0]
    for a, b in zip(G[:-1], G[1:]):
        s.append(s[-1] + float(np.sqrt(np.sum((b - a) ** 2))))
    return np.array(s)


def _point_at(G, s, t):
    """The point at arc length t along the polyline G, by a walk over its segments (the reference)."""
    for j in range(len(G) - 1):
        if s[j] <= t < s[j + 1]:
            return G[j] + (t - s[j]) / (s[j + 1] - s[j]) * (G[j + 1] - G[j])
    return G[-1]


def _check_rule(G, N, pins, Y):
    """Y against the rule of the module docstring, written out node by node."""
    s = _arc(G)
    M = len(G)
    knots = {0: 0, N - 1: M - 1}
    for k, p in pins.items():
        knots[k] = int(np.argmin([np.sum((g - p) ** 2) for g in G]))
    nodes = sorted(knots)
    tol = 1e-9 * max(1.0, np.abs(G).max())
    for ka, kb in zip(nodes, nodes[1:]):
        ja, jb = knots[ka], knots[kb]
        np.testing.assert_array_equal(Y[ka], G[ja])
        np.testing.assert_array_equal(Y[kb], G[jb])
        for k in range(ka + 1, kb):
            target = s[ja] + (k - ka) / (kb - ka) * (s[jb] - s[ja])
            np.testing.assert_allclose(Y[k], _point_at(G, s, target), rtol=0, atol=tol)


@pytest.mark.parametrize("shape", ["Angle", "Line", "Sshape", "heee"])
def test_without_pins_it_is_the_interpolated_distance_initialisation(shape):
    for demo in em.datasets.lasa(shape)[:3]:
        G = demo.positions
        for N in (2, 3, 17, 100):
            Y = pinned_start(G, N, {})
            np.testing.assert_allclose(Y, distance_interpolated(G, N), rtol=0, atol=1e-12 * np.abs(G).max())


@pytest.mark.parametrize("shape", ["Angle", "Line", "JShape", "WShape"])
def test_nodes_are_spread_by_arc_length_between_the_pins(shape):
    G = em.datasets.lasa(shape)[0].positions
    rng = np.random.default_rng(3)
    for N in (5, 40, 100):
        for _ in range(5):
            nodes = np.sort(rng.choice(np.arange(1, N - 1), size=min(3, N - 2), replace=False))
            rows = np.sort(rng.choice(len(G), size=len(nodes), replace=False))
            pins = {int(k): G[j] + 1e-3 for k, j in zip(nodes, rows)}
            Y = pinned_start(G, N, pins)
            assert Y is not None
            _check_rule(G, N, pins, Y)


def test_pins_at_the_ends_replace_the_end_rows():
    G = np.c_[np.linspace(0.0, 9.0, 10), np.zeros(10)]
    Y = pinned_start(G, 4, {0: np.array([2.2, 0.0]), 3: np.array([7.9, 0.1])})
    np.testing.assert_allclose(Y[:, 0], [2.0, 4.0, 6.0, 8.0], rtol=0, atol=1e-12)


def test_pins_out_of_the_data_order_give_no_start():
    G = np.c_[np.linspace(0.0, 9.0, 10), np.zeros(10)]
    assert pinned_start(G, 5, {1: np.array([8.0, 0.0]), 3: np.array([1.0, 0.0])}) is None


def test_more_nodes_than_rows_and_zero_length_pieces():
    G = np.c_[np.arange(6.0), np.zeros(6)]
    Y = pinned_start(G, 8, {6: G[2]})
    _check_rule(G, 8, {6: G[2]}, Y)
    G2 = np.r_[G[:3], G[2:3], G[2:3], G[3:]]  # repeated rows: zero-length segments
    Y2 = pinned_start(G2, 9, {4: G2[3]})
    _check_rule(G2, 9, {4: G2[3]}, Y2)
    Y3 = pinned_start(G2, 9, {2: G2[2], 5: G2[4]})  # a piece of zero length between two pins
    np.testing.assert_array_equal(Y3[2:6], np.repeat(G2[2:3], 4, axis=0))


def test_translation_and_scale_move_the_start_alike():
    G = em.datasets.lasa("Saeghe")[0].positions
    pins = {30: G[400], 70: G[800]}
    Y = pinned_start(G, 100, pins)
    shift, scale = np.array([100.0, -3.0]), 4.0
    Y2 = pinned_start(scale * G + shift, 100, {k: scale * p + shift for k, p in pins.items()})
    np.testing.assert_allclose(Y2, scale * Y + shift, rtol=0, atol=1e-12 * np.abs(scale * G + shift).max())


def test_input_is_not_modified_and_the_result_is_a_copy():
    G = em.datasets.lasa("Angle")[0].positions.copy()
    G0 = G.copy()
    pins = {50: G[500].copy()}
    Y = pinned_start(G, 100, pins)
    Y[:] = 0.0
    assert np.array_equal(G, G0) and np.array_equal(pins[50], G0[500])


def test_bad_input_is_named():
    G = np.c_[np.arange(5.0), np.zeros(5)]
    with pytest.raises(ValueError, match="pins: node 7"):
        pinned_start(G, 5, {7: G[1]})
    with pytest.raises(ValueError, match="G: expected an"):
        pinned_start(G[:, 0], 5, {})
    with pytest.raises(ValueError, match="n_nodes"):
        pinned_start(G, 1, {})


# ---- in fit: accelerate=True starts there (acceleration_options start="pins", the default)

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001, weights="curvature")


@pytest.mark.parametrize("shape", ["Angle", "Line"])
def test_accelerated_fit_with_pins_starts_between_them(shape):
    task = lasa_task(shape)
    kw = dict(constraints=task.hard, solver="active-set", **SETTINGS)
    r = em.fit(task.demo, accelerate=True, **kw)
    start = pinned_start(task.demo, 100, r.hard_constraints.pins)
    expected, _ = r.hard_constraints.make_feasible(start)
    np.testing.assert_array_equal(r.initial_nodes, expected)
    # the old start on request: the published distance initialisation
    r_init = em.fit(task.demo, accelerate=True, acceleration_options={"start": "init"}, **kw)
    plain = em.fit(task.demo, **kw)
    np.testing.assert_array_equal(r_init.initial_nodes, plain.initial_nodes)
    # the end is a fixed point of plain EM: one more E- and M-step return the same nodes
    again = em.fit(task.demo, init=r.nodes, **kw)
    assert again.iterations == 1 and again.stop_reason == "assignment"
    np.testing.assert_allclose(again.nodes, r.nodes, rtol=0, atol=1e-12 * np.abs(task.demo).max())
    assert r.max_constraint_violation <= 1e-9 * (1 + np.abs(task.demo).max())


def test_plain_fits_and_explicit_starts_are_untouched():
    task = lasa_task("Angle")
    kw = dict(constraints=task.hard, solver="active-set", **SETTINGS)
    plain = em.fit(task.demo, **kw)
    from elmap_cvx.core.initialisation import initial_nodes

    expected, _ = plain.hard_constraints.make_feasible(initial_nodes("distance", task.demo, 100))
    np.testing.assert_array_equal(plain.initial_nodes, expected)
    Y0 = initial_nodes("naive", task.demo, 100)
    r = em.fit(task.demo, init=Y0, accelerate=True, **kw)
    np.testing.assert_array_equal(r.initial_nodes, plain.hard_constraints.make_feasible(Y0)[0])


def test_unknown_start_option_is_refused():
    with pytest.raises(ValueError, match="start"):
        em.fit(em.datasets.lasa("Angle")[0], accelerate=True, acceleration_options={"start": "middle"})
