"""The pin-aware start of accelerated fits with hard via-points (elmap_cvx.core.pinned_start, issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.core.initialisation import distance_indices
from elmap_cvx.core.pinned_start import pinned_start, pinned_start_indices
from elmap_cvx.paper.solver_comparison import lasa_task


def _arc(G):
    """Cumulative arc length by a plain loop (the reference)."""
    s = [0.0]
    for a, b in zip(G[:-1], G[1:]):
        s.append(s[-1] + float(np.sqrt(np.sum((b - a) ** 2))))
    return np.array(s)


def _check_rule(G, N, pins, idx):
    """idx against the rule of the module docstring, written out node by node."""
    s = _arc(G)
    M = len(G)
    knots = {0: 0, N - 1: M - 1}
    for k, p in pins.items():
        knots[k] = int(np.argmin([np.sum((g - p) ** 2) for g in G]))
    nodes = sorted(knots)
    assert idx[0] == knots[0] and idx[-1] == knots[N - 1]
    for ka, kb in zip(nodes, nodes[1:]):
        ja, jb = knots[ka], knots[kb]
        assert idx[ka] == ja and idx[kb] == jb
        for k in range(ka + 1, kb):
            target = s[ja] + (k - ka) / (kb - ka) * (s[jb] - s[ja])
            j = idx[k]
            assert ja <= j <= jb
            slack = 1e-12 * max(1.0, s[-1])
            assert s[j] >= target - slack, (k, j, s[j], target)  # reached the target ...
            assert j == ja or s[j - 1] < target + slack, (k, j)  # ... first


@pytest.mark.parametrize("shape", ["Angle", "Line", "Sshape", "heee"])
def test_without_pins_it_is_the_distance_initialisation(shape):
    for demo in em.datasets.lasa(shape)[:3]:
        G = demo.positions
        for N in (2, 3, 17, 100):
            assert np.array_equal(pinned_start_indices(G, N, {}), distance_indices(G, N))


@pytest.mark.parametrize("shape", ["Angle", "Line", "JShape", "WShape"])
def test_nodes_are_spread_by_arc_length_between_the_pins(shape):
    G = em.datasets.lasa(shape)[0].positions
    rng = np.random.default_rng(3)
    for N in (5, 40, 100):
        for _ in range(5):
            nodes = np.sort(rng.choice(np.arange(1, N - 1), size=min(3, N - 2), replace=False))
            rows = np.sort(rng.choice(len(G), size=len(nodes), replace=False))
            pins = {int(k): G[j] + 1e-3 for k, j in zip(nodes, rows)}
            idx = pinned_start_indices(G, N, pins)
            assert idx is not None and np.all(np.diff(idx) >= 0)
            _check_rule(G, N, pins, idx)


def test_pins_at_the_ends_replace_the_end_rows():
    G = np.c_[np.linspace(0.0, 9.0, 10), np.zeros(10)]
    idx = pinned_start_indices(G, 4, {0: np.array([2.2, 0.0]), 3: np.array([7.9, 0.1])})
    assert idx.tolist() == [2, 4, 6, 8]


def test_pins_out_of_the_data_order_give_no_start():
    G = np.c_[np.linspace(0.0, 9.0, 10), np.zeros(10)]
    assert pinned_start_indices(G, 5, {1: np.array([8.0, 0.0]), 3: np.array([1.0, 0.0])}) is None
    assert pinned_start(G, 5, {1: np.array([8.0, 0.0]), 3: np.array([1.0, 0.0])}) is None


def test_more_nodes_than_rows_in_a_piece_repeat_rows():
    G = np.c_[np.arange(6.0), np.zeros(6)]
    idx = pinned_start_indices(G, 8, {6: G[2]})
    _check_rule(G, 8, {6: G[2]}, idx)
    assert idx[-2] == 2 and idx[-1] == 5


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
        pinned_start_indices(G, 5, {7: G[1]})
    with pytest.raises(ValueError, match="G: expected an"):
        pinned_start_indices(G[:, 0], 5, {})
    with pytest.raises(ValueError, match="n_nodes"):
        pinned_start_indices(G, 1, {})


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
